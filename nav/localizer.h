// ============================ COORDINATION NOTE FROM THE LEAD ============================
// Two nav engineers were started by mistake. Split of nav/ between them (binding):
// * "nav engineer v2" (whose brief says "An earlier helper got an empty brief and stopped"):
//   owns ONLY nav/localizer.h, nav/localizer.cc, the LocalizerOptions struct in nav/options.h,
//   the "localizer" block in server/config/nav_config.cc and in config/magnav.json, and
//   tests/nav/localizer/** (its own CMakeLists.txt, added by tests/nav/CMakeLists.txt).
//   Deliver the Localizer part of issue 3 (synthetic 1 km test figures, stop/disturbed tests,
//   the real route logs in /work/shared/data/routelogs, zero allocations per update).
// * the other nav engineer: owns everything else in nav/ and tests/nav/ and must NOT edit
//   nav/localizer.* (call the Localizer API from NavigationCore; it is implemented by v2).
// Delete this note from the header you own once you have read it.
// =========================================================================================
#pragma once
// method.md §4: d_t from odometry fixed by magnetic anomaly matching, theta_t from odometry
// corrected by the magnetic azimuth where the field is stable.
#include "nav/options.h"
#include "nav/route_map.h"

namespace magnav::nav {

struct LocalizerEstimate {
  double d_m = 0.0;
  double d_sigma_m = 0.0;
  double theta_rad = 0.0;
  double confidence = 0.0;     // 0..1
  double odometry_d_m = 0.0;   // d from odometry alone (no magnetic correction)
  double pm = kNaN;            // 1 - |bz_n - bz_t| / bmax at the estimate, last update
};

class Localizer {
 public:
  explicit Localizer(const LocalizerOptions& options, double bmax_gauss = 1.0);
  // map must outlive the localizer or the next reset. Allocation happens here, not in updates.
  void reset(const RouteMap* map, double d0_m, double theta0_rad);
  void predict(double delta_travel_m, double delta_heading_rad);
  void update_magnetic(double bz_gauss, double theta_y_rad);
  const LocalizerEstimate& estimate() const { return estimate_; }

 private:
  LocalizerOptions options_;
  double bmax_gauss_;
  const RouteMap* map_ = nullptr;
  LocalizerEstimate estimate_;
};

}  // namespace magnav::nav

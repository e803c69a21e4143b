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

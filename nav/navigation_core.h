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
// The navigation core: one call per control cycle, sensor snapshot in, command and the whole
// decision out. Pure: no I/O, no clock, no threads; never throws; no heap allocation per step
// after set_route()/start().
#include <memory>
#include <optional>
#include <string>

#include "nav/localizer.h"
#include "nav/options.h"
#include "nav/route_map.h"
#include "nav/telemetry.h"
#include "nav/types.h"

namespace magnav::nav {

class NavigationCore {
 public:
  explicit NavigationCore(const NavOptions& options);

  // Validates the map; on failure returns the reason and every later step stops (kInvalidRoute).
  std::optional<std::string> set_route(std::shared_ptr<const RouteMap> route);
  void set_method(Method method) { method_ = method; }
  Method method() const { return method_; }
  // Begins a repeat run at travel distance d0_m with heading theta0_rad (defaults: the route's
  // first node). Resets the localizer, arbiter state and sensor ages.
  void start(double stamp_s, double d0_m = 0.0, std::optional<double> theta0_rad = std::nullopt);

  // One control cycle. The returned reference stays valid until the next call.
  const Telemetry& step(const SensorFrame& frame);

  const NavOptions& options() const { return options_; }
  const RouteMap* route() const { return route_.get(); }

 private:
  NavOptions options_;
  Method method_ = Method::kDcs;
  std::shared_ptr<const RouteMap> route_;
  std::optional<std::string> route_error_;
  Localizer localizer_;
  Telemetry telemetry_;
};

}  // namespace magnav::nav

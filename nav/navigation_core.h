#pragma once
// The navigation core: one call per control cycle, sensor snapshot in, command and the whole
// decision out. Pure: no I/O, no clock, no threads; never throws; no heap allocation per step
// after set_route()/start().
#include <array>
#include <memory>
#include <optional>
#include <string>

#include "nav/arbiter.h"
#include "nav/lateral_windows.h"
#include "nav/localizer.h"
#include "nav/options.h"
#include "nav/compass_bias.h"
#include "nav/dynamic_returns.h"
#include "nav/recovery.h"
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
  // first node). Resets the localizer, arbiter state and sensor ages. A step() without a
  // start() since set_route() starts at d = 0 on the first frame's stamp.
  void start(double stamp_s, double d0_m = 0.0, std::optional<double> theta0_rad = std::nullopt);

  // One control cycle. The returned reference stays valid until the next call.
  const Telemetry& step(const SensorFrame& frame);

  const NavOptions& options() const { return options_; }
  const RouteMap* route() const { return route_.get(); }
  const Localizer& localizer() const { return localizer_; }

 private:
  bool validate_frame(const SensorFrame& frame);  // false: telemetry_ says why
  void stop(StopReason reason, const char* detail);
  void set_detail(const char* text);

  // The phases of step(), in order (navigation_core.cc); Cycle carries one step's state.
  struct Cycle;
  void ingest_odometry(const OdometrySample& o, Cycle& c);
  void ingest_magnetometer(const MagnetometerSample& m, Cycle& c);
  void locate(Cycle& c) const;
  bool ingest_scan(const LidarScan& s, Cycle& c);
  void measure_lateral(const LidarScan& s, const Cycle& c);
  void update_obstacle(const Cycle& c);
  void advance_travel(Cycle& c);
  void report_localization(const Cycle& c);
  void gather_evidence(Cycle& c) const;
  void assess_evidence(Cycle& c) const;
  void apply_recovery(Cycle& c);
  void learn_compass_bias(const Cycle& c);
  void report_evidence(const Cycle& c);
  void run_navigators(Cycle& c);
  void integrate_lateral_offsets(const Cycle& c);
  void report_navigators(const Cycle& c);
  void arbitrate(Cycle& c);
  bool stop_if_needed(const Cycle& c);
  void drive(double proposed_omega_radps, double dt_s);

  NavOptions options_;
  double absent_min_lateral_m_;  // R cos(alpha) of options_.lateral, for the arbiter
  Method method_ = Method::kDcs;
  std::shared_ptr<const RouteMap> route_;
  std::optional<std::string> route_error_;
  Localizer localizer_;
  Telemetry telemetry_;

  // Run state, reset by start().
  bool started_ = false;
  bool done_ = false;
  double last_step_stamp_s_ = kNaN;
  double odometry_stamp_s_ = kNaN, magnetometer_stamp_s_ = kNaN, lidar_stamp_s_ = kNaN;
  MagnetometerSample magnetometer_{};
  LateralDistances lateral_{};
  ObstacleCheck obstacle_check_{};
  bool obstacle_ = false;
  double obstacle_clear_since_s_ = kNaN;
  double omega_radps_ = 0.0;  // last command's omega, for the slew limit
  Pose2 pose_;
  std::uint8_t winner_ = kNoWinner;
  std::array<double, kNavigatorCount> eligible_since_s_{};  // NaN: not eligible now
  // Integral of the lateral offset over travel [m*m], per navigator (geometric and MNPC use it).
  std::array<double, kNavigatorCount> lateral_integral_m2_{};
  double last_travel_d_m_ = kNaN;  // odometric travel at the previous step
  LateralRecovery recovery_;       // extension dcs_recovery only
  CompassBiasEstimator compass_bias_;  // extension dcs_recovery only
  DynamicReturnFilter dynamic_;        // extension dcs_recovery only
  LidarScan filtered_scan_;            // the last scan less its moved-in returns (dynamic_)
};

}  // namespace magnav::nav

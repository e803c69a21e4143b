#pragma once
// Builds the linear magnetic map from a teach run: exactly one node per spacing_m of travel,
// interpolated between samples (method.md §2).
#include <optional>
#include <string>
#include <vector>

#include "nav/lateral_windows.h"
#include "nav/options.h"
#include "nav/route_map.h"
#include "nav/types.h"

namespace magnav::nav {

// One teach sample: cumulative odometric travel and heading plus the readings at that moment.
struct TeachSample {
  double stamp_s = kNaN;
  double travel_m = 0.0;     // cumulative odometric travel, must not decrease
  double theta_rad = 0.0;    // odometric heading
  double x_m = 0.0, y_m = 0.0;
  double bz_gauss = kNaN;
  double theta_y_rad = kNaN;
  double gl_m = kNaN;        // NaN = absent
  double gr_m = kNaN;
};

class TeachRecorder {
 public:
  explicit TeachRecorder(double spacing_m = RouteMap::kDefaultSpacingMeters,
                         double backwards_tolerance_m = 1e-4);
  // Adds a sample; returns the reason when it is rejected (travel going backwards beyond the
  // tolerance, time going backwards, NaN in travel/heading/bz/theta_y). A rejected sample
  // changes nothing.
  std::optional<std::string> add(const TeachSample& sample);
  std::size_t node_count() const;
  // Travel since the first sample [m].
  double travel_m() const;
  // The map so far (at least the node at d = 0 once a sample was added).
  RouteMap finish() const;

 private:
  double spacing_m_;
  double backwards_tolerance_m_;
  bool has_last_ = false;
  TeachSample last_{};        // travel_m clamped to the maximum reached so far
  double origin_travel_m_ = 0.0;  // travel of the first sample: d = travel - origin
  std::vector<RouteNode> nodes_;
};

// Teaching straight from sensor frames: dead-reckons from wheel odometry (nominal wheel base),
// computes g with LateralWindows and feeds a TeachRecorder.
class SensorTeacher {
 public:
  explicit SensorTeacher(const NavOptions& options);
  std::optional<std::string> step(const SensorFrame& frame);
  const TeachRecorder& recorder() const { return recorder_; }
  RouteMap finish() const { return recorder_.finish(); }
  Pose2 pose() const { return pose_; }

 private:
  NavOptions options_;
  TeachRecorder recorder_;
  Pose2 pose_;
  double travel_m_ = 0.0;
  MagnetometerSample last_mag_{};
  LateralDistances last_g_{};
  bool have_mag_ = false;
};

}  // namespace magnav::nav

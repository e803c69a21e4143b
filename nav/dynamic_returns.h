#pragma once
// Extension method `dcs_recovery` (nav/README.md "Moving returns"): returns that moved in. A
// return of this scan is taken out of the lateral windows when one of up to reference_count held
// scans (the newest at least 1, 2, ... times reference_travel_meters of odometric travel back) saw
// through the place it is now: its beams towards that place ended more than
// see_through_margin_meters beyond it. People walking
// alongside, crossing or passing move into space the earlier scan saw free; walls, parked bicycles
// and a person standing do not. Fixed size: the scans are held in buffers sized at configure().
#include <array>
#include <vector>

#include "nav/options.h"
#include "nav/telemetry.h"
#include "nav/types.h"

namespace magnav::nav {

class DynamicReturnFilter {
 public:
  // Sizes the buffers for scans of `beams` beams (construction time, not in the loop). Only
  // returns that the lateral windows can take are judged: bearings within 20 deg of the windows
  // [90 deg - alpha, 90 deg] either side (the route and node frames turn them by the heading error).
  void configure(const DynamicReturnOptions& options, const LateralWindowOptions& windows,
                 std::size_t beams);
  // Forget every held scan; the odometric pose restarts at the origin.
  void reset();
  // One odometry increment: forward travel [m] and turn [rad] of the axle centre.
  void advance(double ds_m, double dtheta_rad);
  // `scan` with the returns that moved in made invalid, into *out (sized like scan). The scan is
  // then held as a future reference when store_spacing_meters have passed since the last held
  // one. lidar_forward_m: the LIDAR origin ahead of the axle centre. Fills the telemetry.
  void filter(const LidarScan& scan, double lidar_forward_m, LidarScan* out);
  const DynamicReturnsTelemetry& telemetry() const { return telemetry_; }

 private:
  struct Held {
    double travel_m = 0.0;
    Pose2 pose{};
    double angle_min_rad = 0.0;
    double angle_increment_rad = 0.0;
    std::vector<float> ranges_m;
    std::vector<std::uint8_t> valid;
    bool used = false;
  };
  // The newest held scan at least `min_back_m` back (and not beyond the maximum); nullptr: none.
  const Held* reference(double min_back_m) const;
  bool seen_through(const Held& ref, double x_m, double y_m) const;
  void hold(const LidarScan& scan);
  void tabulate(const LidarScan& scan);

  DynamicReturnOptions options_{};
  std::array<Held, DynamicReturnOptions::kMaxHeld> held_{};
  int next_ = 0;
  double travel_m_ = 0.0;
  Pose2 pose_{};
  double last_held_travel_m_ = kNaN;
  DynamicReturnsTelemetry telemetry_{};
  // |bearing| band judged [rad], and the per-beam cos/sin of the scan geometry last seen.
  double min_abs_bearing_rad_ = 0.0;
  double max_abs_bearing_rad_ = 0.0;
  double table_angle_min_rad_ = kNaN;
  double table_increment_rad_ = kNaN;
  std::vector<double> cos_, sin_;
  std::vector<std::uint8_t> judged_;  // the beam's bearing is in the band
};

}  // namespace magnav::nav

#pragma once
// method.md §3: geometric information g = (gl, gr) and the front obstacle box, from one scan.
#include "nav/options.h"
#include "nav/types.h"

namespace magnav::nav {

struct LateralDistances {
  // One window's measurement. The defaults are those of an absent side.
  struct Side {
    double g_m = kNaN;  // min |y| of valid returns in the window; NaN = absent
    int points = 0;     // valid returns in the window
    // The turn and the shift the side was measured with: those asked for, or 0 where it fell
    // back to the robot frame (compute_lateral_distances).
    double rotation_rad = 0.0;
    double shift_m = 0.0;
    // What a change of g means laterally (LateralWindowOptions::front_edge_correction): a
    // lateral offset of the robot moves g by gain times it, so the side's offset is
    // (g_n - g_t) / gain. 1 for a minimum inside the window (the paper's g_n - g_t); the fitted
    // k where the front edge clips the minimum; 0 where the side carries no lateral offset this
    // scan. 1 when absent.
    double gain = 1.0;
    bool clipped = false;  // the minimum is clipped by the window's front edge
  };
  Side left;   // gl: bearings [90deg - alpha, 90deg]
  Side right;  // gr: bearings [-90deg, -90deg + alpha]
};

// Left window: bearings in [90deg - alpha, 90deg], right: [-90deg, -90deg + alpha], range <= R.
// rotation_rad turns the scan before the windows are applied: a return at bearing b is taken
// at b + rotation_rad (the route frame when rotation_rad = robot heading - node heading).
// shift_m then moves the returns forward (x' = x + shift_m): the windows are laid, and R counted,
// from a point shift_m behind the LIDAR (the node frame when shift_m = d_t - d_n: g_t measured
// where g_n was taught). A side whose placed window reaches past +-90 deg (turned past it, or
// laid behind the LIDAR) and holds no return while its robot-frame window does is measured in
// the robot frame (the scanner need not see beyond +-90 deg); Side::rotation_rad and
// Side::shift_m say which. Side::gain: the front-edge correction in the frame the side was
// measured in (options). One side is measured at a time (measure_side in the .cc).
LateralDistances compute_lateral_distances(const LidarScan& scan,
                                           const LateralWindowOptions& options,
                                           double rotation_rad = 0.0, double shift_m = 0.0);

struct ObstacleCheck {
  bool inside = false;         // at least min_points valid returns inside the box this scan
  double nearest_m = kNaN;     // forward distance of the nearest return in the box
  int points = 0;
};

ObstacleCheck check_obstacle(const LidarScan& scan, const ObstacleOptions& options);

}  // namespace magnav::nav

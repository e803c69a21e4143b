#pragma once
// Header-only bridge from the driver's Scan to the navigation core's nav::LidarScan. Kept out of
// the magnav_hokuyo library so that the driver depends on std + POSIX only; whoever includes this
// links magnav_nav (the runtime, the CLI, tests).
#include <cmath>

#include "nav/types.h"
#include "server/drivers/hokuyo/scan.h"

namespace magnav::drivers::hokuyo {

// mount_yaw_rad: the sensor's forward axis in the robot frame (counter-clockwise). A NaN range
// becomes valid = 0 with range 0 (the core rejects NaN in a scan's buffers).
inline void to_nav_scan(const Scan& s, double mount_yaw_rad, nav::LidarScan* out) {
  out->stamp_s = s.host_stamp_s;
  out->angle_min_rad = s.angle_min_rad + mount_yaw_rad;
  out->angle_increment_rad = s.angle_increment_rad;
  out->range_min_m = s.range_min_m;
  out->range_max_m = s.range_max_m;
  out->ranges_m.resize(s.ranges_m.size());
  out->valid.resize(s.ranges_m.size());
  for (std::size_t i = 0; i < s.ranges_m.size(); ++i) {
    const bool ok = std::isfinite(s.ranges_m[i]);
    out->ranges_m[i] = ok ? s.ranges_m[i] : 0.0f;
    out->valid[i] = ok ? 1 : 0;
  }
}

}  // namespace magnav::drivers::hokuyo

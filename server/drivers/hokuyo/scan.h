#pragma once
// A Hokuyo scan in SI units, in the sensor's frame (x forward = step AFRT, angles
// counter-clockwise), with NaN for a beam without a usable reading. Convert to the navigation
// core's nav::LidarScan with to_nav_scan() (nav_scan.h).
#include <cstdint>
#include <vector>

#include "server/drivers/hokuyo/scip_messages.h"

namespace magnav::drivers::hokuyo {

struct Scan {
  std::uint64_t sequence = 0;        // scans decoded by this session, from 0
  std::uint32_t timestamp_ms24 = 0;  // the sensor's raw 24-bit millisecond counter
  double sensor_stamp_s = 0;         // unwrapped sensor time [s]
  double host_stamp_s = 0;           // the same instant on the host clock [s] (ClockMapper)
  double host_arrival_s = 0;         // when its last byte was read [s]
  double angle_min_rad = 0;          // bearing of beam 0
  double angle_increment_rad = 0;    // between beams (cluster * 2 pi / ARES)
  double range_min_m = 0;            // DMIN
  double range_max_m = 0;            // DMAX
  std::vector<float> ranges_m;       // NaN: below DMIN (error codes), above DMAX
};

// Geometry and ranges from a decoded scan and the PP parameters (no time; the session stamps).
// A beam made of a cluster of steps is placed at the cluster's centre step. Readings below DMIN
// or above DMAX are NaN. false and *error when the request lies outside AMIN..AMAX.
bool make_scan(const RawScan& raw, const SensorParameters& pp, Scan* out, std::string* error);

}  // namespace magnav::drivers::hokuyo

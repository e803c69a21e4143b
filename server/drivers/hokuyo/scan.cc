#include "server/drivers/hokuyo/scan.h"

#include <cmath>
#include <limits>

namespace magnav::drivers::hokuyo {

bool make_scan(const RawScan& raw, const SensorParameters& pp, Scan* out, std::string* error) {
  const ScanRequest& q = raw.request;
  if (q.start_step < pp.amin || q.end_step > pp.amax) {
    *error = "scan steps " + std::to_string(q.start_step) + ".." + std::to_string(q.end_step) +
             " outside AMIN..AMAX " + std::to_string(pp.amin) + ".." + std::to_string(pp.amax);
    return false;
  }
  out->timestamp_ms24 = raw.timestamp_ms24;
  const double step_rad = 2.0 * M_PI / pp.ares;
  out->angle_min_rad = pp.step_angle_rad(q.start_step + 0.5 * (q.cluster - 1));
  out->angle_increment_rad = q.cluster * step_rad;
  out->range_min_m = pp.dmin_mm * 1e-3;
  out->range_max_m = pp.dmax_mm * 1e-3;
  out->ranges_m.resize(raw.values_mm.size());
  const auto dmin = static_cast<std::uint32_t>(pp.dmin_mm);
  const auto dmax = static_cast<std::uint32_t>(pp.dmax_mm);
  for (std::size_t i = 0; i < raw.values_mm.size(); ++i) {
    const std::uint32_t v = raw.values_mm[i];
    out->ranges_m[i] = (v < dmin || v > dmax) ? std::numeric_limits<float>::quiet_NaN()
                                              : static_cast<float>(v * 1e-3);
  }
  return true;
}

}  // namespace magnav::drivers::hokuyo

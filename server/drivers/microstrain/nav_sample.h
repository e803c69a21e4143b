#pragma once
// Header-only bridge from a MIP sample to the navigation core's nav::MagnetometerSample. Kept out
// of magnav_microstrain so that the driver depends on std + POSIX only; whoever includes this
// links magnav_nav.
#include "nav/types.h"
#include "server/drivers/microstrain/mag_heading.h"
#include "server/drivers/microstrain/session.h"

namespace magnav::drivers::microstrain {

// Stamped with the host arrival time. false (and *error) without a magnetometer field, or when
// mag_heading refuses (no accelerometer, |f| not gravity).
inline bool to_nav_sample(const ImuSample& s, const HeadingOptions& o, nav::MagnetometerSample* out,
                          std::string* error) {
  if (!s.data.mag_gauss) {
    *error = "sample has no scaled magnetometer field (0x06)";
    return false;
  }
  MagHeading h;
  if (!mag_heading(s.data.accel_g ? &*s.data.accel_g : nullptr, *s.data.mag_gauss, o, &h, error)) {
    return false;
  }
  out->stamp_s = s.host_arrival_s;
  out->bz_gauss = h.bz_gauss;
  out->theta_y_rad = h.theta_y_rad;
  return true;
}

}  // namespace magnav::drivers::microstrain

#include "server/drivers/microstrain/mag_heading.h"

#include <cmath>

namespace magnav::drivers::microstrain {
namespace {
using V = std::array<double, 3>;
double dot(const V& a, const V& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
V cross(const V& a, const V& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
V axpy(double s, const V& x, const V& y) { return {y[0] + s * x[0], y[1] + s * x[1], y[2] + s * x[2]}; }
bool finite(const V& v) { return std::isfinite(v[0]) && std::isfinite(v[1]) && std::isfinite(v[2]); }
}  // namespace

bool mag_heading(const V* accel_g, const V& m, const HeadingOptions& o, MagHeading* out,
                 std::string* error) {
  if (!finite(m)) {
    *error = "magnetometer reading is not finite";
    return false;
  }
  V u{0, 0, -1};  // level: up is the device's -z
  if (accel_g) {
    if (!finite(*accel_g)) {
      *error = "accelerometer reading is not finite";
      return false;
    }
    const double n = std::sqrt(dot(*accel_g, *accel_g));
    if (!(std::fabs(n - 1.0) <= o.max_accel_deviation_g)) {
      *error = "accelerometer |f| = " + std::to_string(n) + " g is not gravity alone (tolerance " +
               std::to_string(o.max_accel_deviation_g) + " g)";
      return false;
    }
    u = {(*accel_g)[0] / n, (*accel_g)[1] / n, (*accel_g)[2] / n};
  } else if (!o.level_without_accel) {
    *error = "no accelerometer reading to tilt-compensate with";
    return false;
  }
  const double bz = dot(m, u);
  const V mh = axpy(-bz, u, m);
  V fh = axpy(-u[0], u, V{1, 0, 0});
  const double fn = std::sqrt(dot(fh, fh));
  if (fn < 1e-6) {
    *error = "device x axis is vertical: no heading";
    return false;
  }
  fh = {fh[0] / fn, fh[1] / fn, fh[2] / fn};
  const V rh = cross(V{-u[0], -u[1], -u[2]}, fh);
  out->bz_gauss = bz;
  out->theta_y_rad = std::atan2(dot(mh, rh), dot(mh, fh));
  out->tilt_rad = std::acos(std::fmin(1.0, std::fmax(-1.0, -u[2])));
  return true;
}

}  // namespace magnav::drivers::microstrain

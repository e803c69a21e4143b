#pragma once
// Angle helpers [rad].
#include <cmath>

namespace magnav::nav {

// Wraps to [-pi, pi].
inline double wrap_angle(double a) {
  if (a >= -M_PI && a <= M_PI) return a;
  a = std::remainder(a, 2.0 * M_PI);
  return a;
}

}  // namespace magnav::nav

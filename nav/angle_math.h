#pragma once
// Angle helpers for the navigators, the arbiter and the teach recorder [rad]. Header-only,
// allocation-free.
#include <cmath>

namespace magnav::nav {

// Wraps to [-pi, pi).
inline double wrap_pi(double a) {
  if (a >= -M_PI && a < M_PI) return a;
  a = std::fmod(a + M_PI, 2.0 * M_PI);
  if (a < 0.0) a += 2.0 * M_PI;
  return a - M_PI;
}

// The signed smallest rotation from b to a, in [-pi, pi): a heading error "a - b".
inline double heading_difference(double a, double b) { return wrap_pi(a - b); }

}  // namespace magnav::nav

#pragma once
// A synthetic straight-ish route for localizer tests: a vertical field profile bz(s) along the
// true arc length s (earth field, a slow background, buried dipoles every 10-40 m), a teach map
// sampled from it with noise, and repeat runs with odometry scale error, noise and stops.
// Everything is seeded: the same seed gives the same route and run.
#include <cmath>
#include <random>
#include <vector>

#include "nav/route_map.h"

namespace magnav::nav::testing {

struct Dipole {
  double s_m;        // along the route [m]
  double depth_m;    // below the sensor
  double moment_g;   // bz at the centre [G] (sign: polarity)
};

struct Texture {
  double wavenumber_per_m;
  double amplitude_gauss;
  double phase;
};

struct SyntheticField {
  std::vector<Dipole> dipoles;
  double earth_gauss = 0.35;
  double background_gauss = 0.0008;  // slow variation amplitude
  double background_phase = 0.0;
  // Small-scale texture of the ground (rebar, pipes, soil), wavelengths 2-20 m; none inside
  // the featureless intervals.
  std::vector<Texture> texture;
  std::vector<std::pair<double, double>> featureless;

  // Vertical field of a buried vertical dipole at depth h: bz ~ (2h^2 - x^2) / (x^2 + h^2)^2.5,
  // normalised to moment_g at x = 0.
  static double dipole_bz(const Dipole& d, double s) {
    const double x = s - d.s_m, h = d.depth_m;
    if (std::abs(x) > 8.0 * h + 2.0) return 0.0;
    const double r2 = x * x + h * h;
    return d.moment_g * (2.0 * h * h - x * x) / std::pow(r2, 2.5) * std::pow(h, 3) / 2.0;
  }
  double bz(double s) const {
    double b = earth_gauss + background_gauss * std::sin(s / 23.0 + background_phase) +
               0.5 * background_gauss * std::sin(s / 7.3 + 2.0 * background_phase);
    for (const Dipole& d : dipoles) b += dipole_bz(d, s);
    for (const auto& [lo, hi] : featureless) {
      if (s >= lo && s <= hi) return b;
    }
    for (const Texture& t : texture) b += t.amplitude_gauss * std::sin(t.wavenumber_per_m * s + t.phase);
    return b;
  }
  // Magnetic azimuth deviation [rad] near anomalies (the horizontal field bends there).
  double azimuth_deviation(double s) const {
    double a = 0.0;
    for (const Dipole& d : dipoles) {
      const double x = s - d.s_m;
      if (std::abs(x) < 4.0) a += 0.15 * (d.moment_g / 0.03) * x * std::exp(-x * x);
    }
    return a;
  }
};

// Dipoles every 10-40 m (uniform), |moment| 0.01-0.05 G, depth 0.3-0.8 m; texture of
// texture_rms_gauss (RMS) from 12 random sinusoids with wavelengths 2-20 m.
inline SyntheticField make_field(double length_m, std::mt19937_64& rng,
                                 double texture_rms_gauss = 0.002) {
  SyntheticField f;
  std::uniform_real_distribution<double> gap(10.0, 40.0), mom(0.01, 0.05), depth(0.3, 0.8),
      phase(0.0, 6.28), wavelength(2.0, 20.0);
  std::bernoulli_distribution sign(0.5);
  f.background_phase = phase(rng);
  constexpr int kWaves = 12;
  for (int i = 0; i < kWaves; ++i) {
    // RMS of a sum of kWaves sinusoids of amplitude a is a * sqrt(kWaves / 2).
    f.texture.push_back({2.0 * M_PI / wavelength(rng),
                         texture_rms_gauss / std::sqrt(kWaves / 2.0), phase(rng)});
  }
  for (double s = gap(rng) * 0.5; s < length_m; s += gap(rng)) {
    f.dipoles.push_back({s, depth(rng), (sign(rng) ? 1.0 : -1.0) * mom(rng)});
  }
  return f;
}

// The route heading along s [rad]: gentle curves.
inline double route_heading(double s) { return 0.4 * std::sin(s / 60.0); }

// Teach map: a node every 0.1 m of teach odometry. Teach odometry reads travel * teach_scale,
// so the true arc length at node d is d / teach_scale.
inline RouteMap make_map(const SyntheticField& field, double length_m, double teach_scale,
                         double bz_noise_gauss, std::mt19937_64& rng) {
  std::normal_distribution<double> noise(0.0, bz_noise_gauss), az_noise(0.0, 0.003);
  std::vector<RouteNode> nodes;
  const double spacing = RouteMap::kDefaultSpacingMeters;
  const int count = static_cast<int>(std::floor(length_m * teach_scale / spacing)) + 1;
  double x = 0.0, y = 0.0;
  for (int k = 0; k < count; ++k) {
    const double d = k * spacing;
    const double s = d / teach_scale;
    RouteNode n;
    n.d_m = d;
    n.theta_rad = route_heading(s);
    n.bz_gauss = field.bz(s) + noise(rng);
    n.theta_y_rad = route_heading(s) + field.azimuth_deviation(s) + az_noise(rng);
    n.gl_m = 2.0;
    n.gr_m = 2.0;
    n.x_m = x;
    n.y_m = y;
    x += spacing * std::cos(n.theta_rad);
    y += spacing * std::sin(n.theta_rad);
    nodes.push_back(n);
  }
  return RouteMap(std::move(nodes));
}

}  // namespace magnav::nav::testing

// The LIDAR: moving things and static geometry by angular sweep, the realism sources
// (footprint, surfaces, motion skew, incidence noise, ground strikes) and the range noise.
#include <algorithm>
#include <cmath>
#include <type_traits>

#include "server/drivers/sim/lidar_kernels.h"
#include "server/drivers/sim/simulator_impl.h"

namespace magnav::sim {

// One scan: the moving things and the static geometry by angular sweep into one z-buffer,
// the realism sources that act on it, the ground, the range noise.
void Simulator::Impl::sample_scan() {
  const LidarSpec& L = sc->lidar;
  const double c = std::cos(pose.theta_rad), s = std::sin(pose.theta_rad);
  const Vec2 o(pose.x_m + c * L.forward_offset_m, pose.y_m + s * L.forward_offset_m);
  const std::size_t n = beam_cos.size();
  // Moving things first (pedestrians: circles, vehicles: their four sides), then the static
  // geometry, both by angular sweep into one z-buffer: per beam the nearest hit of any moving
  // thing (at any distance) or of the static geometry within range_max.
  collect_moving_things(o);
  fan_dirs.resize(n);
  fan_best.resize(n);
  const ScanEffects fx = scan_effects();
  const int lo = first_usable, hi = last_usable;
  if (fx.any()) ensure_effect_buffers();
  // With a divergence of one angular step (the default) the footprint's edges lie halfway
  // between the beams: the centres and the edges are one fan of half steps, swept once.
  const bool shared = lo <= hi && shared_edges(fx);
  if (lo <= hi) {
    for (int i = lo; i <= hi; ++i) fan_dirs[static_cast<std::size_t>(i)] = beam_direction(static_cast<std::size_t>(i), c, s);
    if (shared) {
      fan_dirs[static_cast<std::size_t>(hi + 1)] = beam_direction(static_cast<std::size_t>(hi + 1), c, s);
      cast_centres_and_edges(o);
    } else {
      cast_solid(o, 0.0, fan_best.data(), hi);
    }
  }
  if (fx.any() && lo <= hi) {
    cast_effect_fans(o, fx, shared);
    // Motion skew: beam i is measured (hi - i) beam periods before the scan's stamp (the
    // last usable beam), from where the robot was then. Applied once to the combined
    // returns (footprint, surfaces) and their losses: the parts of one footprint are
    // measured at the same instant. The combined returns go to skew_tmp, the skewed ones
    // to fan_best.
    combine_returns(fx, fx.skew ? skew_tmp.data() : fan_best.data());
    if (fx.skew) {
      const double beam_dt = L.sweep_period_s * scan.angle_increment_rad / (2.0 * M_PI);
      // Losses only come from the surface fans (fan_lost is all 0 without them).
      const bool losses = fx.hedge || fx.glass || fx.dark;
      if (losses) std::copy(fan_lost.begin() + lo, fan_lost.begin() + hi + 1, lost_tmp.begin() + lo);
      skew_buffer(skew_tmp.data(), fan_best.data(), beam_dt, losses ? lost_tmp.data() : nullptr,
                  fan_lost.data());
    }
  }
  if (L.ground_strikes && !terrain.empty() && lo <= hi) ground_strikes(o, lo, hi);
  scan.stamp_s = t;
  add_range_noise(fx.any(), fx.hedge || fx.glass || fx.dark);
}

Vec2 Simulator::Impl::beam_direction(std::size_t i, double c, double s) const {
  return Vec2(c * beam_cos[i] - s * beam_sin[i], s * beam_cos[i] + c * beam_sin[i]);
}

// The pedestrians (circles) and vehicles (their four sides) within reach of the LIDAR at o.
void Simulator::Impl::collect_moving_things(const Vec2& o) {
  const LidarSpec& L = sc->lidar;
  dyn_circles.clear();
  dyn_segments.clear();
  for (const Pedestrian& p : peds) {
    if (!p.active || p.gone) continue;
    const double r = sc->pedestrians[static_cast<std::size_t>(p.group)].radius_m;
    if ((p.pos - o).norm() > L.range_max_m + r) continue;
    dyn_circles.push_back({p.pos, r});
  }
  for (const VehicleState& v : vehicles) {
    if (!v.present || (v.box.center - o).norm() > L.range_max_m + v.box.length_m) continue;
    const auto k4 = box_corners(v.box);
    for (std::size_t e = 0; e < 4; ++e) dyn_segments.push_back({k4[e], k4[(e + 1) % 4]});
  }
}

Simulator::Impl::ScanEffects Simulator::Impl::scan_effects() const {
  const LidarSpec& L = sc->lidar;
  ScanEffects fx;
  fx.footprint = L.beam_divergence_rad > 0;
  fx.incidence = L.incidence_noise;
  fx.skew = L.sweep_period_s > 0 && (body_v != 0 || body_omega != 0);
  fx.hedge = has_items(hedge_geometry);
  fx.glass = has_items(glass_geometry);
  fx.dark = has_items(dark_geometry);
  return fx;
}

// The realism sources' work buffers, +inf outside the usable beams.
void Simulator::Impl::ensure_effect_buffers() {
  const std::size_t n = beam_cos.size();
  if (fan_lost.size() == n) return;
  for (auto* v : {&fan_left, &fan_right, &fan_hedge, &fan_glass, &fan_dark, &fan_geo, &fan_sigma, &skew_tmp, &skew_f})
    v->assign(n, kInf);
  fan_lost.assign(n, 0);
  lost_tmp.assign(n, 0);
}

// Whether the footprint's right edge of beam i is the left edge of beam i + 1 (a divergence
// of one angular step, the default) and beam last_usable + 1 exists to give the last edge.
bool Simulator::Impl::shared_edges(const ScanEffects& fx) const {
  return fx.footprint && std::abs(sc->lidar.beam_divergence_rad - scan.angle_increment_rad) < 1e-12 &&
         last_usable + 1 < static_cast<int>(beam_cos.size());
}

// The centre fan (into fan_best) and the footprint's edges (fan_left, fan_right) as one fan of
// half steps: index 2i + 1 is beam i, index 2i its left edge (turned by -divergence / 2). The
// directions are those of cast_solid's two fans, the hits per beam the same doubles (the same
// items in the same near-to-far order, the same arithmetic); the items are gathered, sorted
// and bounded once instead of twice.
void Simulator::Impl::cast_centres_and_edges(const Vec2& o) {
  const LidarSpec& L = sc->lidar;
  const int lo = first_usable, hi = last_usable;
  const std::size_t m = 2 * beam_cos.size() + 2;
  if (half_dirs.size() != m) {
    half_dirs.assign(m, Vec2::Zero());
    half_z.assign(m, kInf);
  }
  const double offset = -0.5 * L.beam_divergence_rad;
  const double co = std::cos(offset), so = std::sin(offset);
  Vec2* const hd = half_dirs.data();
  for (int i = lo; i <= hi + 1; ++i) {
    const Vec2& d = fan_dirs[static_cast<std::size_t>(i)];
    hd[2 * i] = Vec2(co * d.x() - so * d.y(), so * d.x() + co * d.y());
    hd[2 * i + 1] = d;
  }
  const int first = 2 * lo, last = 2 * (hi + 1);
  double* const z = half_z.data();
  kernels::fill_inf(z, first, last);
  const double half_inc = 0.5 * scan.angle_increment_rad;
  const double half_min = scan.angle_min_rad - half_inc;
  cast_fan_items(o, pose.theta_rad, half_min, half_inc, first, last, hd, dyn_segments.data(),
                 dyn_segments.size(), dyn_circles.data(), dyn_circles.size(), kInf, z);
  static_geometry.cast_fan(o, pose.theta_rad, half_min, half_inc, first, last, hd, L.range_max_m, z);
  kernels::split_half_steps(z, lo, hi, fan_best.data(), fan_left.data(), fan_right.data());
}

// The fans the realism sources need besides the centre one: the footprint's two edges (unless
// cast with the centres) and one per surface class present (hedge, glass, dark); the losses
// reset.
void Simulator::Impl::cast_effect_fans(const Vec2& o, const ScanEffects& fx, bool edges_done) {
  const LidarSpec& L = sc->lidar;
  const int lo = first_usable, hi = last_usable;
  std::fill(fan_lost.begin() + lo, fan_lost.begin() + hi + 1, std::uint8_t{0});
  // The footprint's two edges (a Gaussian beam: 1/4 of the energy each, 1/2 at the centre).
  if (fx.footprint && !edges_done) {
    cast_solid(o, -0.5 * L.beam_divergence_rad, fan_left.data(), hi);
    cast_solid(o, 0.5 * L.beam_divergence_rad, fan_right.data(), hi);
  }
  auto cast_class = [&](const RayCaster& caster, double* z) {
    std::fill(z + lo, z + hi + 1, kInf);
    caster.cast_fan(o, pose.theta_rad, scan.angle_min_rad, scan.angle_increment_rad, lo, hi,
                    fan_dirs.data(), L.range_max_m, z);
  };
  if (fx.hedge) cast_class(hedge_geometry, fan_hedge.data());
  if (fx.glass) cast_class(glass_geometry, fan_glass.data());
  if (fx.dark) cast_class(dark_geometry, fan_dark.data());
}

// Per usable beam, the return of the footprint and the surfaces (hedge depth, glass incidence
// and transmission, dark targets' signal) into out (fan_best or skew_tmp), its losses into
// fan_lost and its range noise (incidence) into fan_sigma.
void Simulator::Impl::combine_returns(const ScanEffects& fx, double* out) {
  const LidarSpec& L = sc->lidar;
  const int lo = first_usable, hi = last_usable;
  const bool footprint = fx.footprint, surfaces = fx.hedge || fx.glass || fx.dark;
  if (!surfaces && L.incidence_noise) {
    footprint_incidence(footprint, out);
    return;
  }
  const double sep = L.mixed_pixel_max_separation_m;
  double* const best = fan_best.data();
  const double* const left = fan_left.data();
  const double* const right = fan_right.data();
  const double* const hedge = fan_hedge.data();
  const double* const glass = fan_glass.data();
  const double* const dark = fan_dark.data();
  double* const geo = fan_geo.data();
  double* const sigma_of = fan_sigma.data();
  if (surfaces) {
    for (int i = lo; i <= hi; ++i) geo[i] = std::min(std::min(best[i], hedge[i]), std::min(glass[i], dark[i]));
  } else {
    std::copy(best + lo, best + hi + 1, geo + lo);
  }
  // The footprint's return, then the surfaces where one of their fans is
  // nearer (each test of surface_return needs its fan nearer than the return).
  if (footprint) {
    for (int i = lo; i <= hi; ++i) best[i] = kernels::footprint_range(left[i], best[i], right[i], sep);
  }
  Rng rs = rng_surface;
  if (surfaces) {
    for (int i = lo; i <= hi; ++i) {
      if (std::min(std::min(dark[i], hedge[i]), glass[i]) < best[i]) best[i] = surface_return(i, best[i], &rs);
    }
  }
  rng_surface = rs;
  const double near_limit = L.near_limit_m, sigma_near = L.noise_sigma_near_m, sigma_far = L.noise_sigma_far_m;
  if (!L.incidence_noise) {
    for (int i = lo; i <= hi; ++i) sigma_of[i] = best[i] <= near_limit ? sigma_near : sigma_far;
  } else {
    const double footprint_k = L.beam_divergence_rad / std::sqrt(12.0);
    for (int i = lo; i <= hi; ++i) sigma_of[i] = incidence_sigma(best[i], tan_incidence(geo, i), footprint_k);
  }
  if (out != best) std::copy(best + lo, best + hi + 1, out + lo);
}

// combine_returns without surface fans, with the incidence noise: the footprint's return
// into out, its sigma into fan_sigma, from the centres (fan_best; out may be fan_best
// itself). The same arithmetic as the general path (tan_incidence over the centres,
// incidence_sigma), in loops without branches on the data so that their divisions and
// square roots overlap.
void Simulator::Impl::footprint_incidence(bool footprint, double* out) {
  const LidarSpec& L = sc->lidar;
  const int lo = first_usable, hi = last_usable;
  const double sep = L.mixed_pixel_max_separation_m, inc = scan.angle_increment_rad;
  const double footprint_k = L.beam_divergence_rad / std::sqrt(12.0);
  const double* const geo = fan_best.data();
  const double* const left = fan_left.data();
  const double* const right = fan_right.data();
  double* const sigma_of = fan_sigma.data();
  double* const fp = out != geo ? out : fan_geo.data();
  if (footprint) {
    kernels::footprint(left, geo, right, sep, lo, hi, fp);
  } else if (fp != geo) {
    std::copy(geo + lo, geo + hi + 1, fp + lo);
  }
  sigma_of[lo] = incidence_sigma(fp[lo], tan_incidence(geo, lo), footprint_k);
  const kernels::Incidence k{kSlopeRel, inc, kMaxTanIncidence, footprint_k,
                             L.near_limit_m, L.noise_sigma_near_m, L.noise_sigma_far_m};
  kernels::incidence_sigma(geo, fp, lo + 1, hi - 1, k, sigma_of);
  if (hi > lo) sigma_of[hi] = incidence_sigma(fp[hi], tan_incidence(geo, hi), footprint_k);
  if (fp != out) std::copy(fp + lo, fp + hi + 1, out + lo);
}

// Beam i's return r (footprint or centre) met by the surface fans: a dark target nearer, the
// free path into a hedge, glass by its incidence and transmission; the losses into fan_lost.
double Simulator::Impl::surface_return(int i, double r, Rng* rs) {
  const Materials& mat = sc->materials;
  const auto k = static_cast<std::size_t>(i);
  bool on_dark = false;
  if (fan_dark[k] < r) {
    r = fan_dark[k];
    on_dark = true;
  }
  if (fan_hedge[k] < r) {
    // Free path into the foliage (Beer-Lambert) from an irregular face.
    const double depth = -mat.hedge_mean_free_path_m * std::log(1.0 - rs->uniform()) -
                         mat.hedge_roughness_m * rs->uniform();
    if (depth <= mat.hedge_thickness_m) {
      const double h = std::max(fan_hedge[k] + depth, 0.0);
      if (h < r) {
        r = h;
        on_dark = false;
      }
    }
  }
  if (fan_glass[k] < r) {
    const double tan_inc = tan_incidence(fan_glass.data(), i);
    if (tan_inc <= std::tan(mat.glass_specular_cone_rad)) {
      r = fan_glass[k];
      on_dark = false;
    } else if (rs->uniform() >= mat.glass_transmission) {
      fan_lost[k] = 1;  // reflected away
    }
  }
  if (on_dark) {
    // Received power ~ reflectivity / r^2 (extended Lambertian target); 1 at the range
    // where the datasheet's white sheet reaches range_max.
    const LidarSpec& L = sc->lidar;
    const double dark_snr_scale = mat.dark_reflectivity / kWhiteKentReflectivity * L.range_max_m * L.range_max_m;
    const double snr = dark_snr_scale / (r * r);
    const double p_lost = snr <= 1.0 ? 1.0 : std::exp(-3.0 * (snr - 1.0));
    if (rs->uniform() < p_lost) fan_lost[k] = 1;
  }
  return r;
}

// The scan from fan_best: Gaussian range noise (fan_sigma when the realism sources gave one),
// dropouts, losses, the range limits; behind the armour the robot's own body.
void Simulator::Impl::add_range_noise(bool effects, bool losses) {
  const LidarSpec& L = sc->lidar;
  const std::size_t n = beam_cos.size();
  // The noise loop works on local copies (the stream state, the spec) so that the stores into
  // the scan, a uint8_t array that may alias anything, do not force them through memory. The
  // same draws in the same order: one fast_gaussian, then one uniform if dropouts are on.
  Rng rng = rng_lidar;
  const double range_min = L.range_min_m, range_max = L.range_max_m, near_limit = L.near_limit_m;
  const double sigma_near = L.noise_sigma_near_m, sigma_far = L.noise_sigma_far_m;
  const double p_dropout = L.dropout_probability;
  // uniform() = m 2^-53 with m = next() >> 11 < 2^53, exactly; m 2^-53 < p <=> m < p 2^53 (exact:
  // a power of two) <=> m < ceil(p 2^53) for an integer m.
  const auto dropout_below = static_cast<std::uint64_t>(std::ceil(p_dropout * 0x1.0p53));
  const auto armour_range = static_cast<float>(0.5 * range_min);
  const auto invalid_range = static_cast<float>(range_max);
  float* const ranges = scan.ranges_m.data();
  std::uint8_t* const valid = scan.valid.data();
  const double* const best_of = fan_best.data();
  const double* const sigma_of = effects ? fan_sigma.data() : nullptr;
  const std::uint8_t* const lost_of = effects ? fan_lost.data() : nullptr;
  const double* const table = normal_table().data();  // Rng::fast_gaussian's
  // Behind the armour: the beam sees the robot's own body (the usable beams are one run).
  const int lo = first_usable, hi = last_usable;
  const auto armour_end = static_cast<std::size_t>(lo <= hi ? lo : static_cast<int>(n));
  const auto armour_again = static_cast<std::size_t>(lo <= hi ? hi + 1 : static_cast<int>(n));
  std::fill(ranges, ranges + armour_end, armour_range);
  std::fill(valid, valid + armour_end, std::uint8_t{0});
  std::fill(ranges + armour_again, ranges + n, armour_range);
  std::fill(valid + armour_again, valid + n, std::uint8_t{0});
  // Branch-free per beam (hits and misses alternate unpredictably along a scan); one loop per
  // combination of the per-scan choices (sigma from the realism sources, losses from the
  // surface fans), so that none is tested per beam.
  auto beams = [&](auto with_sigma, auto with_losses) {
    for (int k = lo; k <= hi; ++k) {
      const auto i = static_cast<std::size_t>(k);
      const double best = best_of[i];
      double noise_sigma;
      if constexpr (decltype(with_sigma)::value) {
        noise_sigma = sigma_of[i];
      } else {
        noise_sigma = best <= near_limit ? sigma_near : sigma_far;
      }
      const double noisy = best + noise_sigma * table[rng.next() >> (64 - 13)];
      // rng.uniform() < p_dropout, on the integer the uniform is made of (exact, above)
      const bool dropout = p_dropout > 0 && (rng.next() >> 11) < dropout_below;
      bool lost = false;
      if constexpr (decltype(with_losses)::value) lost = lost_of[i] != 0;
      const bool ok = static_cast<bool>(std::isfinite(best) & !dropout & !lost & !(noisy < range_min) &
                                        !(noisy > range_max));
      ranges[i] = ok ? static_cast<float>(noisy) : invalid_range;
      valid[i] = ok ? 1 : 0;
    }
  };
  using Yes = std::true_type;
  using No = std::false_type;
  if (!sigma_of) beams(No{}, No{});
  else if (losses) beams(Yes{}, Yes{});
  else beams(Yes{}, No{});
  rng_lidar = rng;
}

// Where the tilted scan plane meets the ground: beam i (bearing a in the robot frame) rises
// sin(pitch) cos(a) + cos(pitch) sin(roll) sin(a) per metre of its length; the ground is the
// terrain's features and the level datum. The nearer of that and the geometry's hit.
void Simulator::Impl::ground_strikes(const Vec2& o, int lo, int hi) {
  const LidarSpec& L = sc->lidar;
  const double oz = attitude.ground_m + L.height_m;
  const double sp = std::sin(attitude.pitch_rad), cp = std::cos(attitude.pitch_rad);
  const double sr = std::sin(attitude.roll_rad);
  double max_height = 0;
  terrain.features_near(o.x(), o.y(), L.range_max_m, &terrain_near, &max_height);
  // Without features only the level datum: reachable within range only under a steep tilt.
  const double max_dip = std::abs(sp) + std::abs(cp * sr);
  if (terrain_near.empty() && (oz <= 0 || max_dip * L.range_max_m < oz)) return;
  // No beam descends from oz to the highest feature (or the datum below it) within range:
  // nothing to meet (exact: a beam drops at most max_dip per metre of its length).
  if (oz - max_height > max_dip * L.range_max_m) return;
  for (int i = lo; i <= hi; ++i) {
    const auto k = static_cast<std::size_t>(i);
    const double dz = sp * beam_cos[k] + cp * sr * beam_sin[k];
    // The exact test below without its square root and divisions, with a relative margin
    // (1e-9) far above their rounding: a beam it skips, the exact test skips too. (A falling
    // beam drops -dz per metre of its slant length; rising ones only meet features above it.)
    if (dz >= 0 ? max_height <= oz
                : oz - max_height > -dz * std::min(fan_best[k], L.range_max_m) * (1.0 + 1e-9)) {
      continue;
    }
    const double horizontal = std::sqrt(std::max(1.0 - dz * dz, 1e-12));
    const double rise = dz / horizontal;  // per metre of horizontal travel
    const double slant = 1.0 / horizontal;
    const Vec2& d = fan_dirs[k];
    const double s_max = std::min(fan_best[k], L.range_max_m) / slant;
    // This beam cannot reach the ground before its hit (exact bounds, as above): rising
    // beams only meet features higher than the sensor, falling ones only where they have
    // come down to the highest feature.
    if (rise >= 0 ? max_height <= oz : oz - max_height > -rise * s_max) continue;
    const double s = terrain.ground_strike(o.x(), o.y(), oz, d.x(), d.y(), rise, s_max, terrain_near,
                                           max_height);
    if (s * slant < fan_best[k]) {
      fan_best[k] = s * slant;
      if (!fan_sigma.empty() && fan_sigma.size() == fan_best.size())
        fan_sigma[k] = fan_best[k] <= L.near_limit_m ? L.noise_sigma_near_m : L.noise_sigma_far_m;
    }
  }
}

// The solid geometry and the moving things into z (reset to +inf) for the fan turned by
// `offset` (footprint edges).
void Simulator::Impl::cast_solid(const Vec2& o, double offset, double* z, int hi) {
  const LidarSpec& L = sc->lidar;
  const int lo = first_usable;
  std::fill(z + lo, z + hi + 1, kInf);
  const Vec2* dirs = fan_dirs.data();
  if (offset != 0.0) {
    off_dirs.resize(fan_dirs.size());
    const double co = std::cos(offset), so = std::sin(offset);
    for (int i = lo; i <= hi; ++i) {
      const Vec2& d = fan_dirs[static_cast<std::size_t>(i)];
      off_dirs[static_cast<std::size_t>(i)] = Vec2(co * d.x() - so * d.y(), so * d.x() + co * d.y());
    }
    dirs = off_dirs.data();
  }
  cast_fan_items(o, pose.theta_rad, scan.angle_min_rad + offset, scan.angle_increment_rad, lo, hi,
                 dirs, dyn_segments.data(), dyn_segments.size(), dyn_circles.data(),
                 dyn_circles.size(), kInf, z);
  static_geometry.cast_fan(o, pose.theta_rad, scan.angle_min_rad + offset, scan.angle_increment_rad,
                           lo, hi, dirs, L.range_max_m, z);
}

// Beam i of the fan zs measured dt = (hi - i) beam_dt before the stamp: from the pose then
// (heading omega dt less, origin v dt behind), to first order: the range at bearing
// a - omega dt + v dt sin(a) / r, plus v dt cos(a). Interpolated linearly between beams of
// one surface, nearest across a depth edge; into z. The losses ls (null: none) likewise into
// lost (left as they are without).
void Simulator::Impl::skew_buffer(const double* zs, double* z, double beam_dt, const std::uint8_t* ls,
                                  std::uint8_t* lost) {
  const int lo = first_usable, hi = last_usable;
  const double inc = scan.angle_increment_rad, v = body_v, omega = body_omega;
  // 1. Each beam's source as a fractional beam index. 2. The range there.
  double* const fs = skew_f.data();
  const kernels::Skew k{beam_dt, v, omega, inc, lo, hi, kEdgeAbs, kEdgeRel};
  kernels::skew_source(zs, beam_sin.data(), k, fs);
  kernels::skew_apply(zs, fs, beam_cos.data(), k, z);
  // The losses: those of the nearer beam.
  if (ls) {
    for (int i = lo; i <= hi; ++i) {
      const int j = std::min(static_cast<int>(fs[i]), hi), j1 = std::min(j + 1, hi);
      lost[i] = ls[fs[i] - j < 0.5 ? j : j1];
    }
  }
}

}  // namespace magnav::sim

#pragma once
// The per-beam arithmetic of the LIDAR's realism sources over a whole scan (simulator_lidar.cc):
// the footprint's return, the incidence noise's sigma, the motion skew's source beam. Two beams
// at a time with SSE2 where the compiler targets it (every x86-64), else one at a time. Both
// paths do the same IEEE operations (+ - * / sqrt, comparisons, selections) in the same order,
// so they give the same doubles; tests/sim/lidar_kernels_test.cc compares them bit for bit.
// Why: a division or a square root per beam each, and the divider is the bottleneck of these
// loops; SSE2 divides and takes square roots of two doubles per instruction.
#include <cmath>

namespace magnav::sim::kernels {

// std::min / std::max's values (the first argument when neither is less), on values: GCC keeps
// them in registers (minsd / maxsd) where it spills std::min's references in a loop.
inline double min_of(double a, double b) { return b < a ? b : a; }
inline double max_of(double a, double b) { return a < b ? b : a; }

// The footprint's return from its three parts (edges 1/4 of the energy, centre 1/2): the
// energy-weighted mean when the parts that return lie within the pulse separation sep (a mixed
// pixel at a depth edge, the centre on a plane), else the nearest part (the first echo). +inf
// when no part returns.
double footprint_range_partial(double left, double centre, double right, double sep);
inline double footprint_range(double left, double centre, double right, double sep) {
  // Every part returns (the sum is finite only then): weight 1, the mean the sum itself (the
  // same doubles as footprint_range_partial, whose division by 1 is exact).
  if (std::isfinite(left + centre + right)) {
    const double near = min_of(min_of(left, centre), right);
    const double far = max_of(max_of(left, centre), right);
    const double sum = 0.25 * left + 0.5 * centre + 0.25 * right;
    return far - near <= sep ? sum : near;
  }
  return footprint_range_partial(left, centre, right, sep);
}
// fp[i] = footprint_range(left[i], centre[i], right[i], sep) for i in [i0, i1].
void footprint(const double* left, const double* centre, const double* right, double sep, int i0,
               int i1, double* fp, bool simd = true);

// The incidence noise: for i in [i0, i1] (both neighbours of each within the buffers),
// tan_inc from the range profile geo (central difference over neighbours within slope_rel r,
// one-sided at an edge, 0 alone, capped at max_tan), then sigma[i] = sqrt(base^2 + (fp[i]
// footprint_k tan_inc)^2) with base the datasheet's sigma at fp[i] (base where fp[i] is not
// finite).
struct Incidence {
  double slope_rel, inc, max_tan, footprint_k, near_limit, sigma_near, sigma_far;
};
void incidence_sigma(const double* geo, const double* fp, int i0, int i1, const Incidence& k,
                     double* sigma, bool simd = true);

// The motion skew's source of beam i in [lo, hi], measured dt = (hi - i) beam_dt before the
// stamp: fs[i] = clamp(i + (lateral - omega dt) / inc, lo, hi), lateral = v dt sin(a_i) / zs[i]
// (0 where zs[i] is not finite or not positive: a miss, the LIDAR inside a circle).
struct Skew {
  double beam_dt, v, omega, inc;
  int lo, hi;
  double edge_abs, edge_rel;  // a depth edge between two beams: |a - b| >= abs + rel min(a, b)
};
void skew_source(const double* zs, const double* bsin, const Skew& k, double* fs, bool simd = true);
// The range at each source: z[i] = zs at fs[i], linear between the two beams around it where
// they lie on one surface (both finite, no depth edge), else the nearer of them; plus
// v dt cos(a_i).
void skew_apply(const double* zs, const double* fs, const double* bcos, const Skew& k, double* z,
                bool simd = true);

// z[k] = +inf for k in [first, last].
void fill_inf(double* z, int first, int last);
// A fan of half steps (index 2 i + 1 beam i, 2 i its left edge, 2 i + 2 its right edge) split
// into centre[i], left[i], right[i] for i in [lo, hi], and left[hi + 1].
void split_half_steps(const double* z, int lo, int hi, double* centre, double* left, double* right);

}  // namespace magnav::sim::kernels

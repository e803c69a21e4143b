#include "server/drivers/sim/lidar_kernels.h"

#include <algorithm>
#include <limits>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace magnav::sim::kernels {
namespace {
constexpr double kInf = std::numeric_limits<double>::infinity();

double incidence_one(const double* geo, const double* fp, int i, const Incidence& k) {
  // +inf neighbours (and an +inf r) fail the comparisons.
  const double r = geo[i], zl = geo[i - 1], zr = geo[i + 1];
  const double tol = k.slope_rel * r;
  const bool l = std::abs(zl - r) < tol, rr = std::abs(zr - r) < tol;
  const double diff = l ? (rr ? 0.5 * (zr - zl) : r - zl) : (rr ? zr - r : 0.0);
  const double tan_raw = min_of(std::abs(diff) / (r * k.inc), k.max_tan);
  const double tan_inc = (l || rr) ? tan_raw : 0.0;
  const double f = fp[i];
  const double base = f <= k.near_limit ? k.sigma_near : k.sigma_far;
  const double spread = f * k.footprint_k * tan_inc;
  const double with_spread = std::sqrt(base * base + spread * spread);
  return std::isfinite(f) ? with_spread : base;
}

double skew_one(const double* zs, const double* bsin, int i, const Skew& k) {
  const double dt = (k.hi - i) * k.beam_dt;
  const double r0 = zs[i];
  const double q = k.v * dt * bsin[i] / r0;
  // A miss, and a zero range (the LIDAR inside a circle: 0 / 0 when v dt sin a is 0 too, a NaN
  // the cast to a beam index would not survive), have no lateral offset.
  const double lateral = std::isfinite(r0) && r0 > 0.0 ? q : 0.0;
  // std::clamp's value (also for -0 and NaN) as minsd / maxsd instead of two branches.
  return min_of(max_of(i + (lateral - k.omega * dt) / k.inc, static_cast<double>(k.lo)),
                static_cast<double>(k.hi));
}

double skew_one_apply(const double* zs, const double* fs, const double* bcos, int i, const Skew& k) {
  const double dt = (k.hi - i) * k.beam_dt;
  const double f = fs[i];
  const int j = std::min(static_cast<int>(f), k.hi);  // f >= lo >= 0: truncation is floor
  const int j1 = std::min(j + 1, k.hi);
  const double w = f - j;
  const double a = zs[j], b = zs[j1];
  // Both candidates computed, one selected (depth edges are unpredictable). (As ints: clang's
  // -Wbitwise-instead-of-logical rejects '&' on bools.)
  const bool one_surface = (static_cast<int>(std::isfinite(a)) & static_cast<int>(std::isfinite(b)) &
                            static_cast<int>(std::abs(a - b) < k.edge_abs + k.edge_rel * min_of(a, b))) != 0;
  const double r = one_surface ? a + w * (b - a) : (w < 0.5 ? a : b);
  return r + k.v * dt * bcos[i];  // (+inf stays +inf: the offset is finite)
}

#if defined(__SSE2__)
// Lane-wise: m ? a : b, |x|, x finite (false for inf and NaN), and the scalar helpers'
// equivalents: min_of(a, b) = b < a ? b : a = minpd(b, a) (minpd(x, y) = x < y ? x : y),
// max_of(a, b) = a < b ? b : a = maxpd(b, a).
inline __m128d select(__m128d m, __m128d a, __m128d b) { return _mm_or_pd(_mm_and_pd(m, a), _mm_andnot_pd(m, b)); }
inline __m128d abs2(__m128d x) { return _mm_andnot_pd(_mm_set1_pd(-0.0), x); }
inline __m128d finite2(__m128d x) { return _mm_cmplt_pd(abs2(x), _mm_set1_pd(kInf)); }
inline __m128d min_of2(__m128d a, __m128d b) { return _mm_min_pd(b, a); }
inline __m128d max_of2(__m128d a, __m128d b) { return _mm_max_pd(b, a); }
#endif
}  // namespace

double footprint_range_partial(double left, double centre, double right, double sep) {
  // Branch-free: a part without a return (+inf) weighs 0 and counts neither as near nor far.
  const bool fl = std::isfinite(left), fc = std::isfinite(centre), fr = std::isfinite(right);
  const double near = min_of(min_of(left, centre), right);
  const double far = max_of(max_of(fl ? left : -kInf, fc ? centre : -kInf), fr ? right : -kInf);
  const double weight = 0.25 * fl + 0.5 * fc + 0.25 * fr;
  const double sum = 0.25 * (fl ? left : 0.0) + 0.5 * (fc ? centre : 0.0) + 0.25 * (fr ? right : 0.0);
  if (weight == 0) return kInf;
  return far - near <= sep ? sum / weight : near;
}

void footprint(const double* left, const double* centre, const double* right, double sep, int i0,
               int i1, double* fp, [[maybe_unused]] bool simd) {
  int i = i0;
#if defined(__SSE2__)
  if (simd) {
    const __m128d q = _mm_set1_pd(0.25), h = _mm_set1_pd(0.5), s = _mm_set1_pd(sep);
    for (; i + 1 <= i1; i += 2) {
      const __m128d l = _mm_loadu_pd(left + i), c = _mm_loadu_pd(centre + i), r = _mm_loadu_pd(right + i);
      const __m128d near = min_of2(min_of2(l, c), r);
      if (_mm_movemask_pd(finite2(_mm_add_pd(_mm_add_pd(l, c), r))) == 3) {  // footprint_range
        const __m128d far = max_of2(max_of2(l, c), r);
        const __m128d sum = _mm_add_pd(_mm_add_pd(_mm_mul_pd(q, l), _mm_mul_pd(h, c)), _mm_mul_pd(q, r));
        _mm_storeu_pd(fp + i, select(_mm_cmple_pd(_mm_sub_pd(far, near), s), sum, near));
        continue;
      }
      // footprint_range_partial, lane by lane (+inf where no part returns)
      const __m128d fl = finite2(l), fc = finite2(c), fr = finite2(r), none = _mm_set1_pd(-kInf);
      if (_mm_movemask_pd(_mm_or_pd(_mm_or_pd(fl, fc), fr)) == 0) {
        _mm_storeu_pd(fp + i, _mm_set1_pd(kInf));
        continue;
      }
      const __m128d far = max_of2(max_of2(select(fl, l, none), select(fc, c, none)), select(fr, r, none));
      const __m128d weight = _mm_add_pd(_mm_add_pd(_mm_and_pd(fl, q), _mm_and_pd(fc, h)), _mm_and_pd(fr, q));
      const __m128d sum = _mm_add_pd(_mm_add_pd(_mm_mul_pd(q, _mm_and_pd(fl, l)), _mm_mul_pd(h, _mm_and_pd(fc, c))),
                                     _mm_mul_pd(q, _mm_and_pd(fr, r)));
      const __m128d mixed = select(_mm_cmple_pd(_mm_sub_pd(far, near), s), _mm_div_pd(sum, weight), near);
      _mm_storeu_pd(fp + i, select(_mm_cmpeq_pd(weight, _mm_setzero_pd()), _mm_set1_pd(kInf), mixed));
    }
  }
#endif
  for (; i <= i1; ++i) fp[i] = footprint_range(left[i], centre[i], right[i], sep);
}

void incidence_sigma(const double* geo, const double* fp, int i0, int i1, const Incidence& k,
                     double* sigma, [[maybe_unused]] bool simd) {
  int i = i0;
#if defined(__SSE2__)
  if (simd) {
    const __m128d slope = _mm_set1_pd(k.slope_rel), inc = _mm_set1_pd(k.inc), cap = _mm_set1_pd(k.max_tan);
    const __m128d fk = _mm_set1_pd(k.footprint_k), near_limit = _mm_set1_pd(k.near_limit);
    const __m128d sn = _mm_set1_pd(k.sigma_near), sf = _mm_set1_pd(k.sigma_far), half = _mm_set1_pd(0.5);
    for (; i + 1 <= i1; i += 2) {
      const __m128d f = _mm_loadu_pd(fp + i);
      const __m128d base = select(_mm_cmple_pd(f, near_limit), sn, sf);
      const __m128d finite = finite2(f);
      if (_mm_movemask_pd(finite) == 0) {  // two misses: base (what the select below gives)
        _mm_storeu_pd(sigma + i, base);
        continue;
      }
      const __m128d r = _mm_loadu_pd(geo + i), zl = _mm_loadu_pd(geo + i - 1), zr = _mm_loadu_pd(geo + i + 1);
      const __m128d tol = _mm_mul_pd(slope, r);
      const __m128d l = _mm_cmplt_pd(abs2(_mm_sub_pd(zl, r)), tol);
      const __m128d rr = _mm_cmplt_pd(abs2(_mm_sub_pd(zr, r)), tol);
      const __m128d both = _mm_mul_pd(half, _mm_sub_pd(zr, zl));
      const __m128d diff = select(l, select(rr, both, _mm_sub_pd(r, zl)), _mm_and_pd(rr, _mm_sub_pd(zr, r)));
      const __m128d tan_raw = min_of2(_mm_div_pd(abs2(diff), _mm_mul_pd(r, inc)), cap);
      const __m128d tan_inc = _mm_and_pd(_mm_or_pd(l, rr), tan_raw);
      const __m128d spread = _mm_mul_pd(_mm_mul_pd(f, fk), tan_inc);
      const __m128d with_spread = _mm_sqrt_pd(_mm_add_pd(_mm_mul_pd(base, base), _mm_mul_pd(spread, spread)));
      _mm_storeu_pd(sigma + i, select(finite, with_spread, base));
    }
  }
#endif
  for (; i <= i1; ++i) sigma[i] = incidence_one(geo, fp, i, k);
}

void skew_source(const double* zs, const double* bsin, const Skew& k, double* fs,
                 [[maybe_unused]] bool simd) {
  int i = k.lo;
#if defined(__SSE2__)
  if (simd) {
    const __m128d beam_dt = _mm_set1_pd(k.beam_dt), v = _mm_set1_pd(k.v), omega = _mm_set1_pd(k.omega);
    const __m128d inc = _mm_set1_pd(k.inc), dlo = _mm_set1_pd(k.lo), dhi = _mm_set1_pd(k.hi);
    const int hi = k.hi;  // (a local: the stores into fs could alias k)
    for (; i + 1 <= hi; i += 2) {
      const __m128d dt = _mm_mul_pd(_mm_set_pd(hi - i - 1, hi - i), beam_dt);
      const __m128d r0 = _mm_loadu_pd(zs + i);
      const __m128d usable = _mm_and_pd(finite2(r0), _mm_cmpgt_pd(r0, _mm_setzero_pd()));
      // (two misses: lateral 0 without the division)
      const __m128d lateral =
          _mm_movemask_pd(usable) == 0
              ? _mm_setzero_pd()
              : _mm_and_pd(usable, _mm_div_pd(_mm_mul_pd(_mm_mul_pd(v, dt), _mm_loadu_pd(bsin + i)), r0));
      const __m128d x = _mm_div_pd(_mm_sub_pd(lateral, _mm_mul_pd(omega, dt)), inc);
      const __m128d f = _mm_add_pd(_mm_set_pd(i + 1, i), x);
      _mm_storeu_pd(fs + i, min_of2(max_of2(f, dlo), dhi));
    }
  }
#endif
  for (; i <= k.hi; ++i) fs[i] = skew_one(zs, bsin, i, k);
}

void fill_inf(double* z, int first, int last) {
  int i = first;
#if defined(__SSE2__)
  const __m128d inf = _mm_set1_pd(kInf);
  for (; i + 1 <= last; i += 2) _mm_storeu_pd(z + i, inf);
#endif
  for (; i <= last; ++i) z[i] = kInf;
}

void split_half_steps(const double* z, int lo, int hi, double* centre, double* left, double* right) {
  int i = lo;
#if defined(__SSE2__)
  for (; i + 1 <= hi; i += 2) {
    // (l_i, c_i), (l_i+1, c_i+1), (l_i+2, c_i+2): the last exists, index 2 hi + 2 is the last edge
    const __m128d a = _mm_loadu_pd(z + 2 * i), b = _mm_loadu_pd(z + 2 * i + 2);
    const __m128d c = _mm_load_sd(z + 2 * i + 4);
    _mm_storeu_pd(left + i, _mm_unpacklo_pd(a, b));
    _mm_storeu_pd(centre + i, _mm_unpackhi_pd(a, b));
    _mm_storeu_pd(right + i, _mm_unpacklo_pd(b, c));
  }
#endif
  for (; i <= hi; ++i) {
    centre[i] = z[2 * i + 1];
    left[i] = z[2 * i];
    right[i] = z[2 * i + 2];
  }
  left[hi + 1] = z[2 * hi + 2];
}

void skew_apply(const double* zs, const double* fs, const double* bcos, const Skew& k, double* z,
                [[maybe_unused]] bool simd) {
  int i = k.lo;
#if defined(__SSE2__)
  if (simd) {
    const __m128d beam_dt = _mm_set1_pd(k.beam_dt), v = _mm_set1_pd(k.v), half = _mm_set1_pd(0.5);
    const __m128d edge_abs = _mm_set1_pd(k.edge_abs), edge_rel = _mm_set1_pd(k.edge_rel);
    const int hi = k.hi;  // (a local: the stores into z could alias k)
    for (; i + 1 <= hi; i += 2) {
      const __m128d f = _mm_loadu_pd(fs + i);
      const int j0 = std::min(static_cast<int>(fs[i]), hi), j1 = std::min(static_cast<int>(fs[i + 1]), hi);
      const int n0 = std::min(j0 + 1, hi), n1 = std::min(j1 + 1, hi);
      const __m128d w = _mm_sub_pd(f, _mm_set_pd(j1, j0));
      const __m128d a = _mm_set_pd(zs[j1], zs[j0]), b = _mm_set_pd(zs[n1], zs[n0]);
      const __m128d edge = _mm_cmplt_pd(abs2(_mm_sub_pd(a, b)), _mm_add_pd(edge_abs, _mm_mul_pd(edge_rel, min_of2(a, b))));
      const __m128d one_surface = _mm_and_pd(_mm_and_pd(finite2(a), finite2(b)), edge);
      const __m128d interp = _mm_add_pd(a, _mm_mul_pd(w, _mm_sub_pd(b, a)));
      const __m128d r = select(one_surface, interp, select(_mm_cmplt_pd(w, half), a, b));
      const __m128d dt = _mm_mul_pd(_mm_set_pd(hi - i - 1, hi - i), beam_dt);
      _mm_storeu_pd(z + i, _mm_add_pd(r, _mm_mul_pd(_mm_mul_pd(v, dt), _mm_loadu_pd(bcos + i))));
    }
  }
#endif
  for (; i <= k.hi; ++i) z[i] = skew_one_apply(zs, fs, bcos, i, k);
}

}  // namespace magnav::sim::kernels

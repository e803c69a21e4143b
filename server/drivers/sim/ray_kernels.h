#pragma once
// Internal to ray_caster.cc: the exact ray-segment and ray-circle tests of the fan sweep
// (FanSweep::segment / circle): ray_segment's arithmetic without its second division, one beam
// and two at a time; ray_circle's two at a time.
#include <cmath>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include "server/drivers/sim/geometry.h"

namespace magnav::sim::ray_detail {

// Whether u = nu / den (|den| >= 1e-12) is in [0, 1], the same answer as the rounded quotient
// gives (ray_segment's u < 0 || u > 1), without the division where the quotient is clearly
// inside or outside: n = nu sign(den) against |den| with relative margins (1e-12) far above
// the products' rounding (1e-16) and an absolute one (1e-300 |den|) that keeps the quotient
// far from underflow to -0; divides only in the narrow bands near 0 and 1.
inline bool unit_quotient(double nu, double den) {
  const double a = std::abs(den), n = den > 0 ? nu : -nu;
  const double tiny = a * 1e-300, below_one = a * (1 - 1e-12), above_one = a * (1 + 1e-12);
  if (n >= tiny && n <= below_one) return true;  // 0 < u <= 1
  if (n < -tiny || n > above_one) return false;  // u < 0 or u > 1
  const double u = nu / den;
  return !(u < 0 || u > 1);
}

#if defined(__SSE2__)
// The test of FanSweep::segment on two beams at once (SSE2: the same IEEE operations per lane,
// so the same doubles): z[k] = t where each of ray_segment's tests holds. False, with z
// untouched, where a beam would need unit_quotient's division (u near 0 or 1).
class SegmentPair {
 public:
  SegmentPair(const Vec2& e, const Vec2& w, double wxe, double prune, double max_range)
      : ex_(_mm_set1_pd(e.x())), ey_(_mm_set1_pd(e.y())), wx_(_mm_set1_pd(w.x())), wy_(_mm_set1_pd(w.y())),
        wxe_(_mm_set1_pd(wxe)), prune_(_mm_set1_pd(prune)), max_range_(_mm_set1_pd(max_range)) {}
  bool test(const Vec2* d, double* z) const {
    const __m128d zz = _mm_loadu_pd(z);
    const __m128d live = _mm_cmpgt_pd(zz, prune_);
    if (_mm_movemask_pd(live) == 0) return true;
    const __m128d d0 = _mm_loadu_pd(d[0].data()), d1 = _mm_loadu_pd(d[1].data());
    const __m128d dx = _mm_unpacklo_pd(d0, d1), dy = _mm_unpackhi_pd(d0, d1);
    const __m128d sign = _mm_set1_pd(-0.0), zero = _mm_setzero_pd();
    const __m128d den = _mm_sub_pd(_mm_mul_pd(dx, ey_), _mm_mul_pd(dy, ex_));
    const __m128d a = _mm_andnot_pd(sign, den);
    const __m128d t = _mm_div_pd(wxe_, den);
    // !(|den| < 1e-12), !(t < 0), t < z, t <= max_range
    const __m128d cand = _mm_and_pd(
        _mm_and_pd(live, _mm_cmpnlt_pd(a, _mm_set1_pd(1e-12))),
        _mm_and_pd(_mm_cmpnlt_pd(t, zero), _mm_and_pd(_mm_cmplt_pd(t, zz), _mm_cmple_pd(t, max_range_))));
    if (_mm_movemask_pd(cand) == 0) return true;
    // unit_quotient without its division
    const __m128d nu = _mm_sub_pd(_mm_mul_pd(wx_, dy), _mm_mul_pd(wy_, dx));
    const __m128d pos = _mm_cmpgt_pd(den, zero);
    const __m128d n = _mm_or_pd(_mm_and_pd(pos, nu), _mm_andnot_pd(pos, _mm_xor_pd(nu, sign)));
    const __m128d tiny = _mm_mul_pd(a, _mm_set1_pd(1e-300));
    const __m128d inside = _mm_and_pd(_mm_cmpge_pd(n, tiny), _mm_cmple_pd(n, _mm_mul_pd(a, _mm_set1_pd(1 - 1e-12))));
    const __m128d outside = _mm_or_pd(_mm_cmplt_pd(n, _mm_xor_pd(tiny, sign)),
                                      _mm_cmpgt_pd(n, _mm_mul_pd(a, _mm_set1_pd(1 + 1e-12))));
    if (_mm_movemask_pd(_mm_andnot_pd(_mm_or_pd(inside, outside), cand)) != 0) return false;
    const __m128d hit = _mm_and_pd(cand, inside);
    _mm_storeu_pd(z, _mm_or_pd(_mm_and_pd(hit, t), _mm_andnot_pd(hit, zz)));
    return true;
  }

 private:
  __m128d ex_, ey_, wx_, wy_, wxe_, prune_, max_range_;
};

// The test of FanSweep::circle on two beams at once: bb = w . d, disc = bb^2 - cc, t = -bb -
// sqrt(disc) where disc >= 0, z = t where t >= 0, t < z, t <= max_range (ray_circle's
// arithmetic per lane; a lane with disc < 0 takes the square root of a negative and is
// discarded).
class CirclePair {
 public:
  CirclePair(const Vec2& w, double cc, double prune, double max_range)
      : wx_(_mm_set1_pd(w.x())), wy_(_mm_set1_pd(w.y())), cc_(_mm_set1_pd(cc)), prune_(_mm_set1_pd(prune)),
        max_range_(_mm_set1_pd(max_range)) {}
  void test(const Vec2* d, double* z) const {
    const __m128d zz = _mm_loadu_pd(z);
    const __m128d live = _mm_cmpgt_pd(zz, prune_);
    if (_mm_movemask_pd(live) == 0) return;
    const __m128d d0 = _mm_loadu_pd(d[0].data()), d1 = _mm_loadu_pd(d[1].data());
    const __m128d dx = _mm_unpacklo_pd(d0, d1), dy = _mm_unpackhi_pd(d0, d1);
    const __m128d bb = _mm_add_pd(_mm_mul_pd(wx_, dx), _mm_mul_pd(wy_, dy));
    const __m128d disc = _mm_sub_pd(_mm_mul_pd(bb, bb), cc_);
    const __m128d zero = _mm_setzero_pd();
    const __m128d t = _mm_sub_pd(_mm_xor_pd(bb, _mm_set1_pd(-0.0)), _mm_sqrt_pd(disc));
    const __m128d hit = _mm_and_pd(_mm_and_pd(live, _mm_cmpnlt_pd(disc, zero)),
                                   _mm_and_pd(_mm_cmpge_pd(t, zero), _mm_and_pd(_mm_cmplt_pd(t, zz), _mm_cmple_pd(t, max_range_))));
    _mm_storeu_pd(z, _mm_or_pd(_mm_and_pd(hit, t), _mm_andnot_pd(hit, zz)));
  }

 private:
  __m128d wx_, wy_, cc_, prune_, max_range_;
};
#endif

}  // namespace magnav::sim::ray_detail

// The LIDAR's per-beam kernels (server/drivers/sim/lidar_kernels.h): the two-beam SSE2 path
// gives the same doubles, bit for bit, as the one-beam path (footprint, incidence sigma, skew
// source and range; the half-step split and the fill by value), on scans with misses (+inf),
// zeros, depth edges, planes, values at the thresholds, odd and even beam counts; and the
// footprint's fast path (every part returns) the same doubles as its general form.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <vector>

#include <gtest/gtest.h>

#include "server/drivers/sim/lidar_kernels.h"
#include "server/drivers/sim/rng.h"

namespace magnav::sim::kernels {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

std::uint64_t bits(double x) {
  std::uint64_t b;
  std::memcpy(&b, &x, sizeof b);
  return b;
}

// A range profile: runs of planes (slowly varying), depth edges, misses, exact zeros and
// repeated values, so that every selection of the kernels is taken.
std::vector<double> profile(Rng& rng, int n) {
  std::vector<double> z(static_cast<std::size_t>(n));
  double r = 5.0, slope = 0.0;
  for (auto& v : z) {
    const double u = rng.uniform();
    if (u < 0.04) r = rng.uniform(0.1, 30.0);         // a depth edge
    if (u > 0.96) slope = rng.uniform(-0.3, 0.3);     // another inclination
    r = std::max(0.0, r + slope + 0.01 * rng.gaussian());
    const double w = rng.uniform();
    v = w < 0.08 ? kInf : w < 0.09 ? 0.0 : w < 0.10 ? 10.0 : r;  // misses, zeros, near_limit
  }
  return z;
}

TEST(LidarKernels, TwoBeamPathEqualsOneBeamPathBitForBit) {
  Rng rng(7, 26);
  std::size_t compared = 0;
  for (int trial = 0; trial < 400; ++trial) {
    const int n = 40 + static_cast<int>(rng.next() % 60);  // odd and even counts
    const int lo = 1 + static_cast<int>(rng.next() % 3), hi = n - 2 - static_cast<int>(rng.next() % 3);
    const auto geo = profile(rng, n), left = profile(rng, n), right = profile(rng, n);
    std::vector<double> fp1(geo.size(), -1.0), fp2(geo.size(), -1.0);
    const double sep = trial % 5 == 0 ? 0.0 : 0.6;
    footprint(left.data(), geo.data(), right.data(), sep, lo, hi, fp1.data(), false);
    footprint(left.data(), geo.data(), right.data(), sep, lo, hi, fp2.data(), true);
    const Incidence k{0.2, 0.25 * M_PI / 180, 11.43, 0.25 * M_PI / 180 / std::sqrt(12.0), 10.0, 0.01, 0.0167};
    std::vector<double> s1(geo.size(), -1.0), s2(geo.size(), -1.0);
    incidence_sigma(geo.data(), fp1.data(), lo, hi, k, s1.data(), false);
    incidence_sigma(geo.data(), fp1.data(), lo, hi, k, s2.data(), true);
    std::vector<double> bsin(geo.size());
    for (auto& b : bsin) b = rng.uniform(-1.0, 1.0);
    // (turning fast: sources up to ~20 beams away, across the ends)
    const Skew sk{0.025 / 1440 * 50, rng.uniform(-1.0, 1.0), rng.uniform(-2.0, 2.0), 0.25 * M_PI / 180, lo, hi,
                  0.05, 0.02};
    std::vector<double> f1(geo.size(), -1.0), f2(geo.size(), -1.0);
    skew_source(fp1.data(), bsin.data(), sk, f1.data(), false);
    skew_source(fp1.data(), bsin.data(), sk, f2.data(), true);
    // (skew_apply only where every source is a beam: a zero range has none)
    std::vector<double> src = fp1, z1(geo.size(), -1.0), z2(geo.size(), -1.0);
    for (auto& x : src) x = x == 0 ? 1.0 : x;
    std::vector<double> g1(geo.size(), -1.0);
    skew_source(src.data(), bsin.data(), sk, g1.data(), false);
    skew_apply(src.data(), g1.data(), bsin.data(), sk, z1.data(), false);
    skew_apply(src.data(), g1.data(), bsin.data(), sk, z2.data(), true);
    // The fan of half steps split into centres and edges.
    std::vector<double> half(2 * geo.size() + 2);
    for (std::size_t h = 0; h < half.size(); ++h) half[h] = h % 7 == 0 ? kInf : 0.01 * static_cast<double>(h);
    std::vector<double> hc(geo.size(), -1.0), hl(geo.size(), -1.0), hr(geo.size(), -1.0);
    split_half_steps(half.data(), lo, hi, hc.data(), hl.data(), hr.data());
    for (int b = lo; b <= hi; ++b) {
      const auto u = static_cast<std::size_t>(b);
      ASSERT_EQ(bits(hc[u]), bits(half[2 * u + 1]));
      ASSERT_EQ(bits(hl[u]), bits(half[2 * u]));
      ASSERT_EQ(bits(hr[u]), bits(half[2 * u + 2]));
    }
    ASSERT_EQ(bits(hl[static_cast<std::size_t>(hi + 1)]), bits(half[2 * static_cast<std::size_t>(hi) + 2]));
    std::vector<double> filled(geo.size(), -1.0);
    fill_inf(filled.data(), lo, hi);
    for (std::size_t b = 0; b < filled.size(); ++b) {
      const bool inside = static_cast<int>(b) >= lo && static_cast<int>(b) <= hi;
      ASSERT_EQ(filled[b], inside ? kInf : -1.0);
    }
    for (std::size_t i = 0; i < geo.size(); ++i) {
      ASSERT_EQ(bits(fp1[i]), bits(fp2[i])) << "footprint, trial " << trial << " beam " << i;
      ASSERT_EQ(bits(s1[i]), bits(s2[i])) << "sigma, trial " << trial << " beam " << i;
      ASSERT_EQ(bits(f1[i]), bits(f2[i])) << "skew, trial " << trial << " beam " << i;
      ASSERT_EQ(bits(z1[i]), bits(z2[i])) << "skewed range, trial " << trial << " beam " << i;
      const bool inside = static_cast<int>(i) >= lo && static_cast<int>(i) <= hi;
      if (!inside) {
        ASSERT_EQ(fp1[i], -1.0) << "written outside [lo, hi]";
        continue;
      }
      if (fp1[i] != 0) {  // (a zero range, inside a circle, has no lateral offset to speak of)
        ASSERT_GE(f1[i], lo);
        ASSERT_LE(f1[i], hi);
      }
      ++compared;
    }
  }
  EXPECT_GT(compared, 20000u);
}

// A zero range (the LIDAR's origin inside a circle: a pedestrian against the robot) with nothing
// to move it sideways (the robot standing, the scan's last beam, a beam straight ahead) once gave
// 0 / 0: a NaN source index, cast to an int. Now it has no lateral offset: every source is a beam
// in [lo, hi], the same on both paths, and the range at it is read from the scan.
TEST(LidarKernels, AZeroRangeHasABeamAsItsSkewSource) {
  const int n = 41, lo = 2, hi = 38;
  std::vector<double> zs(n, 3.0), bsin(n, 0.5), bcos(n, 0.8);
  for (int i : {lo, lo + 1, 20, hi - 1, hi}) zs[i] = 0.0;
  bsin[20] = 0.0;
  for (const double v : {0.0, 0.6}) {
    const Skew sk{0.025 / 1440, v, 0.3, 0.25 * M_PI / 180, lo, hi, 0.05, 0.02};
    std::vector<double> f1(n, -1.0), f2(n, -1.0), z1(n, -1.0), z2(n, -1.0);
    skew_source(zs.data(), bsin.data(), sk, f1.data(), false);
    skew_source(zs.data(), bsin.data(), sk, f2.data(), true);
    for (int i = lo; i <= hi; ++i) {
      ASSERT_TRUE(std::isfinite(f1[i])) << "beam " << i << " v " << v;
      EXPECT_GE(f1[i], lo);
      EXPECT_LE(f1[i], hi);
      EXPECT_EQ(bits(f1[i]), bits(f2[i])) << "beam " << i << " v " << v;
    }
    skew_apply(zs.data(), f1.data(), bcos.data(), sk, z1.data(), false);
    skew_apply(zs.data(), f1.data(), bcos.data(), sk, z2.data(), true);
    for (int i = lo; i <= hi; ++i) {
      ASSERT_TRUE(std::isfinite(z1[i])) << "beam " << i;
      EXPECT_EQ(bits(z1[i]), bits(z2[i])) << "beam " << i;
    }
  }
}

TEST(LidarKernels, FootprintFastPathEqualsTheGeneralForm) {
  Rng rng(3, 26);
  for (int trial = 0; trial < 200000; ++trial) {
    const double base = rng.uniform(0.0, 30.0);
    const double l = base + rng.uniform(-1.0, 1.0), c = base + rng.uniform(-1.0, 1.0), r = base + rng.uniform(-1.0, 1.0);
    const double sep = trial % 2 ? 0.6 : rng.uniform(0.0, 2.0);
    ASSERT_EQ(bits(footprint_range(l, c, r, sep)), bits(footprint_range_partial(l, c, r, sep)))
        << l << " " << c << " " << r << " " << sep;
  }
  // Parts without a return: the nearest part, or the mean of those that return.
  EXPECT_EQ(footprint_range(kInf, kInf, kInf, 0.6), kInf);
  EXPECT_EQ(footprint_range(kInf, 5.0, kInf, 0.6), 5.0);
  EXPECT_DOUBLE_EQ(footprint_range(5.0, 5.2, kInf, 0.6), (0.25 * 5.0 + 0.5 * 5.2) / 0.75);
  EXPECT_EQ(footprint_range(5.0, 8.0, 8.0, 0.6), 5.0);  // a depth edge: the first echo
  EXPECT_DOUBLE_EQ(footprint_range(5.0, 5.2, 5.4, 0.6), 5.2);  // a plane: the centre
}

}  // namespace
}  // namespace magnav::sim::kernels

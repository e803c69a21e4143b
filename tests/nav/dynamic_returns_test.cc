// Extension dcs_recovery (nav/dynamic_returns.h): returns that moved into space an earlier scan
// saw free are taken out of the lateral windows; walls and things that stand still are not.
#include "nav/dynamic_returns.h"

#include <gtest/gtest.h>

#include <cmath>
#include <optional>

#include "nav/lateral_windows.h"

namespace magnav::nav {
namespace {

constexpr int kBeams = 1081;
constexpr double kStep = 0.015;  // 0.6 m/s at 40 Hz

struct Circle {
  double x, y, r;
};

// Nearest hit of a ray from (ox, oy) at heading a with a circle, or nothing.
std::optional<double> hit(double ox, double oy, double a, const Circle& c) {
  const double dx = std::cos(a), dy = std::sin(a);
  const double fx = ox - c.x, fy = oy - c.y;
  const double b = fx * dx + fy * dy, q = fx * fx + fy * fy - c.r * c.r;
  const double disc = b * b - q;
  if (disc < 0.0) return std::nullopt;
  const double t = -b - std::sqrt(disc);
  if (t <= 0.0) return std::nullopt;
  return t;
}

// The robot at (x, 0) heading along +x; a wall y = 3 on the left, y = -3.5 on the right, a
// person (radius 0.2) at (x + 0.3 + ahead, 0.75) walking with the robot, a post at (12, 1.2).
LidarScan scan_at(double x, bool person, double ahead = 0.0) {
  LidarScan s;
  s.stamp_s = x / 0.6;
  s.angle_min_rad = -135.0 * M_PI / 180.0;
  s.angle_increment_rad = 0.25 * M_PI / 180.0;
  s.range_max_m = 30.0;
  s.ranges_m.assign(kBeams, 0.0f);
  s.valid.assign(kBeams, 0);
  const Circle walker{x + 0.3 + ahead, 0.75, 0.2}, post{12.0, 1.2, 0.1};
  for (int i = 0; i < kBeams; ++i) {
    const double a = s.angle_min_rad + i * s.angle_increment_rad;
    double r = 1e9;
    if (std::sin(a) > 1e-9) r = 3.0 / std::sin(a);
    if (std::sin(a) < -1e-9) r = -3.5 / std::sin(a);
    if (auto t = hit(x, 0.0, a, post)) r = std::min(r, *t);
    if (person) {
      if (auto t = hit(x, 0.0, a, walker)) r = std::min(r, *t);
    }
    if (r <= s.range_max_m) {
      s.ranges_m[static_cast<std::size_t>(i)] = static_cast<float>(r);
      s.valid[static_cast<std::size_t>(i)] = 1;
    }
  }
  return s;
}

// scan_at with a second person 1 m ahead of the first, both keeping pace with the robot: the
// first one's place was the second one's 1 m of travel back.
LidarScan scan_two_walkers(double x) {
  LidarScan s = scan_at(x, true);
  const Circle front{x + 1.3, 0.75, 0.2};
  for (int i = 0; i < kBeams; ++i) {
    const double a = s.angle_min_rad + i * s.angle_increment_rad;
    if (auto t = hit(x, 0.0, a, front)) {
      const auto k = static_cast<std::size_t>(i);
      if (!s.valid[k] || *t < s.ranges_m[k]) s.ranges_m[k] = static_cast<float>(*t);
      s.valid[k] = 1;
    }
  }
  return s;
}

// Drives to `to_m` from `*x`, one scan per step; returns the last filtered scan.
LidarScan drive(DynamicReturnFilter& f, double* x, double to_m, bool person) {
  LidarScan out;
  while (*x < to_m) {
    f.advance(kStep, 0.0);
    *x += kStep;
    f.filter(scan_at(*x, person), 0.0, &out);
  }
  return out;
}

TEST(DynamicReturns, APersonWalkingAlongsideIsTakenOutOfTheWindowTheWallIsNot) {
  DynamicReturnOptions o;
  DynamicReturnFilter f;
  f.configure(o, LateralWindowOptions{}, kBeams);
  double x = 0.0;
  const LidarScan out = drive(f, &x, 6.0, true);
  const DynamicReturnsTelemetry& t = f.telemetry();
  EXPECT_NEAR(t.reference_travel_m, 1.0, 0.3);
  EXPECT_GT(t.moved_in, 10);
  // Every return taken out is the person's (within 0.25 m of it), none is the wall's or the post's.
  const LidarScan raw = scan_at(x, true);
  for (int i = 0; i < kBeams; ++i) {
    const auto k = static_cast<std::size_t>(i);
    if (raw.valid[k] && !out.valid[k]) {
      const double a = raw.angle_min_rad + i * raw.angle_increment_rad;
      const double px = raw.ranges_m[k] * std::cos(a), py = raw.ranges_m[k] * std::sin(a);
      EXPECT_LT(std::hypot(px - 0.3, py - 0.75), 0.25) << "beam " << i;
    }
  }
  // The paper's left window sees the person (g 0.55 m); without the moved-in returns, the wall.
  LateralWindowOptions lw;
  EXPECT_NEAR(compute_lateral_distances(raw, lw).left.g_m, 0.55, 0.02);
  EXPECT_NEAR(compute_lateral_distances(out, lw).left.g_m, 3.0, 0.02);
  EXPECT_NEAR(compute_lateral_distances(out, lw).right.g_m, 3.5, 0.02);
}

TEST(DynamicReturns, AColumnOfWalkersNeedsAReferenceFartherBack) {
  // Two people 1 m apart walking with the robot: about 1 m back, the rear one's place held the
  // front one (all but its front edge), so one reference leaves the rear one in the left window
  // (g about 0.56 m); 2 m back it was free.
  LateralWindowOptions lw;
  for (int count : {1, 3}) {
    DynamicReturnOptions o;
    o.reference_count = count;
    o.max_reference_travel_meters = 3.5;
    DynamicReturnFilter f;
    f.configure(o, lw, kBeams);
    double x = 0.0;
    LidarScan out;
    while (x < 6.0) {
      f.advance(kStep, 0.0);
      x += kStep;
      f.filter(scan_two_walkers(x), 0.0, &out);
    }
    EXPECT_NEAR(f.telemetry().reference_travel_m, 1.0, 0.3);
    EXPECT_NEAR(compute_lateral_distances(scan_two_walkers(x), lw).left.g_m, 0.55, 0.02);
    const double g = compute_lateral_distances(out, lw).left.g_m;
    if (count == 1) {
      EXPECT_LT(g, 0.7) << "one reference: the rear walker stays";
    } else {
      EXPECT_NEAR(g, 3.0, 0.02) << count << " references: the wall";
    }
  }
  // And three references take nothing out of a static world.
  DynamicReturnOptions o;
  o.reference_count = 3;
  o.max_reference_travel_meters = 3.5;
  DynamicReturnFilter f;
  f.configure(o, lw, kBeams);
  double x = 0.0;
  drive(f, &x, 8.0, false);
  EXPECT_GT(f.telemetry().checked, 300);
  EXPECT_EQ(f.telemetry().moved_in, 0);
}

TEST(DynamicReturns, NothingIsTakenOutOfAStaticWorld) {
  DynamicReturnOptions o;
  DynamicReturnFilter f;
  f.configure(o, LateralWindowOptions{}, kBeams);
  double x = 0.0;
  drive(f, &x, 8.0, false);
  EXPECT_GT(f.telemetry().checked, 300);
  EXPECT_EQ(f.telemetry().moved_in, 0);
}

TEST(DynamicReturns, WithoutAScanFarEnoughBackNothingIsJudged) {
  DynamicReturnOptions o;
  DynamicReturnFilter f;
  f.configure(o, LateralWindowOptions{}, kBeams);
  double x = 0.0;
  const LidarScan out = drive(f, &x, 0.9, true);  // less than reference_travel_meters
  EXPECT_FALSE(std::isfinite(f.telemetry().reference_travel_m));
  EXPECT_EQ(f.telemetry().moved_in, 0);
  EXPECT_EQ(out.valid, scan_at(x, true).valid);
  // A robot that stands still keeps its reference: a person who walks in while it waits is
  // not judged either (no held scan is 1 m back), and the reset forgets every held scan.
  f.reset();
  LidarScan after;
  f.filter(scan_at(x, true), 0.0, &after);
  EXPECT_EQ(f.telemetry().moved_in, 0);
}

TEST(DynamicReturns, APersonStandingStillIsRealGeometry) {
  // The same person standing at (3.3, 0.75) while the robot drives past: not moved in.
  DynamicReturnOptions o;
  DynamicReturnFilter f;
  f.configure(o, LateralWindowOptions{}, kBeams);
  LidarScan out;
  double x = 0.0;
  int taken_near_person = 0;
  while (x < 3.0) {
    f.advance(kStep, 0.0);
    x += kStep;
    const LidarScan raw = scan_at(x, true, 3.0 - x);  // the walker's centre fixed at 3.3
    f.filter(raw, 0.0, &out);
    taken_near_person += f.telemetry().moved_in;
  }
  EXPECT_EQ(taken_near_person, 0);
}

}  // namespace
}  // namespace magnav::nav

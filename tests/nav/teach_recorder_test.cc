// TeachRecorder / SensorTeacher: exactly one node per 0.10 m of travel (method.md §2).
#include "nav/teach_recorder.h"

#include <gtest/gtest.h>

#include <cmath>
#include <iostream>
#include <random>

#include "nav_test_util.h"

namespace magnav::nav {
namespace {

TeachSample sample(double t, double travel) {
  TeachSample s;
  s.stamp_s = t;
  s.travel_m = travel;
  s.theta_rad = 0.001 * travel;
  s.x_m = travel;
  s.y_m = 0.0;
  s.bz_gauss = 0.4 + 1e-4 * travel;  // linear: interpolation is exact
  s.theta_y_rad = 0.2;
  s.gl_m = 2.0;
  s.gr_m = kNaN;
  return s;
}

// 1 km of driving at 10 Hz..100 Hz sample rates, speeds 0..2 m/s, stops of up to 20 s and
// sensor gaps of up to 2 s: spacing 0.10 m to 1e-9 and the exact node count.
TEST(TeachRecorder, OneKilometreWithStopsAndGaps) {
  std::mt19937_64 rng(20140721);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  TeachRecorder rec;
  double t = 0.0, travel = 0.0, speed = 0.5;
  std::size_t samples = 0, stopped_samples = 0;
  ASSERT_FALSE(rec.add(sample(t, travel)));
  while (travel < 1000.0) {
    double dt = 0.01 + 0.09 * u(rng);
    if (u(rng) < 0.002) dt = 2.0 * u(rng);  // sensor gap
    const double r = u(rng);
    if (r < 0.003) {
      speed = 0.0;  // stop
    } else if (r < 0.02) {
      speed = 2.0 * u(rng);  // new speed, slow or fast
    }
    t += dt;
    travel = std::min(1000.0, travel + speed * dt);
    if (speed == 0.0) ++stopped_samples;
    if (speed == 0.0 && u(rng) < 0.01) speed = 0.8;  // resume
    ASSERT_FALSE(rec.add(sample(t, travel))) << "at travel " << travel;
    ++samples;
  }
  const RouteMap map = rec.finish();
  ASSERT_FALSE(map.validate()) << *map.validate();
  EXPECT_EQ(map.size(), 10001u);  // d = 0, 0.1, ..., 1000.0
  double worst = 0.0;
  for (std::size_t i = 1; i < map.size(); ++i) {
    worst = std::max(worst, std::abs(map[i].d_m - map[i - 1].d_m - 0.1));
    // Interpolation between samples is exact for values linear in travel.
    ASSERT_NEAR(map[i].bz_gauss, 0.4 + 1e-4 * map[i].d_m, 1e-12) << i;
    ASSERT_NEAR(map[i].x_m, map[i].d_m, 1e-9);
  }
  EXPECT_LE(worst, 1e-9);
  std::cout << "teach: " << samples << " samples (" << stopped_samples << " stopped), "
            << map.size() << " nodes, worst spacing error " << worst << " m\n";
  ::testing::Test::RecordProperty("worst_spacing_error_m", std::to_string(worst));
}

TEST(TeachRecorder, NodeCountMatchesTravel) {
  TeachRecorder rec;
  ASSERT_FALSE(rec.add(sample(0.0, 5.0)));  // travel need not start at 0: d counts from here
  ASSERT_FALSE(rec.add(sample(1.0, 5.0 + 0.349)));
  EXPECT_EQ(rec.node_count(), 4u);  // 0, 0.1, 0.2, 0.3
  ASSERT_FALSE(rec.add(sample(2.0, 5.0 + 0.35)));
  EXPECT_EQ(rec.node_count(), 4u);
  EXPECT_NEAR(rec.travel_m(), 0.35, 1e-12);
  ASSERT_FALSE(rec.add(sample(2.5, 5.4)));
  EXPECT_EQ(rec.node_count(), 5u);
  EXPECT_DOUBLE_EQ(rec.finish()[4].d_m, 0.4);
}

TEST(TeachRecorder, InterpolatesAnglesAcrossTheWrap) {
  TeachRecorder rec;
  TeachSample a = sample(0.0, 0.0);
  a.theta_rad = M_PI - 0.05;
  a.theta_y_rad = -M_PI + 0.05;
  TeachSample b = sample(1.0, 0.2);
  b.theta_rad = -M_PI + 0.05;  // +0.1 rad across the wrap
  b.theta_y_rad = M_PI - 0.05;  // -0.1 rad across the wrap
  ASSERT_FALSE(rec.add(a));
  ASSERT_FALSE(rec.add(b));
  const RouteMap m = rec.finish();
  ASSERT_EQ(m.size(), 3u);
  EXPECT_NEAR(std::abs(m[1].theta_rad), M_PI, 1e-9);  // halfway: exactly at the wrap
  EXPECT_NEAR(std::abs(m[1].theta_y_rad), M_PI, 1e-9);
  EXPECT_NEAR(m[2].theta_rad, -M_PI + 0.05, 1e-9);
}

TEST(TeachRecorder, AbsentLateralDistanceIsNotInterpolated) {
  TeachRecorder rec;
  TeachSample a = sample(0.0, 0.0);
  TeachSample b = sample(1.0, 1.0);
  a.gl_m = 2.0;
  b.gl_m = kNaN;
  a.gr_m = 1.0;
  b.gr_m = 3.0;
  ASSERT_FALSE(rec.add(a));
  ASSERT_FALSE(rec.add(b));
  const RouteMap m = rec.finish();
  ASSERT_EQ(m.size(), 11u);
  EXPECT_DOUBLE_EQ(m[4].gl_m, 2.0);  // nearer to a
  EXPECT_TRUE(std::isnan(m[6].gl_m));  // nearer to b
  EXPECT_NEAR(m[5].gr_m, 2.0, 1e-12);  // both present: linear
}

TEST(TeachRecorder, BackwardsIsAnErrorAndChangesNothing) {
  TeachRecorder rec;
  ASSERT_FALSE(rec.add(sample(0.0, 0.0)));
  ASSERT_FALSE(rec.add(sample(1.0, 1.0)));
  const auto error = rec.add(sample(2.0, 0.9));
  ASSERT_TRUE(error);
  EXPECT_NE(error->find("backwards"), std::string::npos) << *error;
  EXPECT_EQ(rec.node_count(), 11u);
  // Jitter within the tolerance (1e-4 m) is standing still, not an error.
  EXPECT_FALSE(rec.add(sample(2.0, 1.0 - 5e-5)));
  EXPECT_FALSE(rec.add(sample(2.1, 1.0 - 2e-5)));
  EXPECT_TRUE(rec.add(sample(2.2, 1.0 - 2e-4)));  // creeping back accumulates against the max
  ASSERT_FALSE(rec.add(sample(3.0, 1.2)));
  EXPECT_EQ(rec.node_count(), 13u);
}

TEST(TeachRecorder, RejectsTimeBackwardsAndNaN) {
  TeachRecorder rec;
  ASSERT_FALSE(rec.add(sample(1.0, 0.0)));
  EXPECT_TRUE(rec.add(sample(0.5, 0.1)));
  TeachSample s = sample(2.0, 0.1);
  s.bz_gauss = kNaN;
  EXPECT_TRUE(rec.add(s));
  s = sample(2.0, kNaN);
  EXPECT_TRUE(rec.add(s));
  s = sample(2.0, 0.1);
  s.gl_m = std::numeric_limits<double>::infinity();
  EXPECT_TRUE(rec.add(s));
  EXPECT_EQ(rec.node_count(), 1u);
}

// SensorTeacher: a straight drive between two walls from raw sensor frames.
TEST(SensorTeacher, StraightDriveBetweenWalls) {
  NavOptions o;
  SensorTeacher teacher(o);
  LidarScan scan = testing::empty_scan(0.0);
  testing::add_wall(scan, 2.0);
  testing::add_wall(scan, -3.0);
  OdometrySample odo;
  MagnetometerSample mag;
  for (int k = 0; k <= 400; ++k) {  // 40 Hz, 0.5 m/s: 5 m in 10 s
    const double t = 0.025 * k;
    odo = OdometrySample{t, k == 0 ? 0.0 : 0.0125, k == 0 ? 0.0 : 0.0125};
    mag = MagnetometerSample{t, 0.45, 0.3};
    scan.stamp_s = t;
    SensorFrame f{t, &odo, &mag, &scan};
    ASSERT_FALSE(teacher.step(f));
  }
  const RouteMap m = teacher.finish();
  ASSERT_FALSE(m.validate());
  EXPECT_EQ(m.size(), 51u);
  EXPECT_NEAR(m.length_m(), 5.0, 1e-9);
  EXPECT_NEAR(m[30].gl_m, 2.0, 1e-5);
  EXPECT_NEAR(m[30].gr_m, 3.0, 1e-5);
  EXPECT_NEAR(m[30].x_m, 3.0, 1e-9);
  EXPECT_NEAR(teacher.pose().x_m, 5.0, 1e-9);
  // Driving backwards is an error with a reason.
  odo = OdometrySample{10.1, -0.01, -0.01};
  SensorFrame back{10.1, &odo, nullptr, nullptr};
  const auto error = teacher.step(back);
  ASSERT_TRUE(error);
  EXPECT_NE(error->find("backwards"), std::string::npos);
}

}  // namespace
}  // namespace magnav::nav

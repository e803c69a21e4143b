// nav/compass_check.h: a route whose compass turns against the robot is refused when it is
// taught, imported or driven; routes that turn too little to tell are let through.
#include "nav/compass_check.h"

#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <random>
#include <vector>

#include "nav/navigation_core.h"
#include "tests/nav/nav_test_util.h"

namespace magnav::nav {
namespace {

// A 7.6 x 4 m rectangle driven clockwise (four right turns of 90 deg, each over 1 m), the
// compass reading sense * heading + a fixed offset + a local deviation of up to +-deviation_rad
// that varies along the route (disturbed indoor field), seeded.
std::shared_ptr<RouteMap> rectangle(double sense, double deviation_rad, unsigned seed = 7) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-deviation_rad, deviation_rad);
  const double sides[4] = {7.6, 4.0, 7.6, 4.0};
  std::vector<RouteNode> nodes;
  double d = 0.0, heading = 0.0, deviation = 0.0;
  for (int side = 0; side < 4; ++side) {
    const int n = static_cast<int>(std::lround(sides[side] / 0.1));
    for (int k = 0; k < n; ++k) {
      if (k < 10 && side > 0) heading -= 0.5 * M_PI / 10.0;  // the corner
      if (k % 5 == 0) deviation = u(rng);
      RouteNode node;
      node.d_m = d;
      node.theta_rad = std::remainder(heading, 2.0 * M_PI);
      node.theta_y_rad = std::remainder(sense * heading + 0.8 + deviation, 2.0 * M_PI);
      node.bz_gauss = 0.45;
      node.gl_m = node.gr_m = kNaN;
      nodes.push_back(node);
      d += 0.1;
    }
  }
  for (std::size_t i = 0; i < nodes.size(); ++i) nodes[i].d_m = 0.1 * static_cast<double>(i);
  return std::make_shared<RouteMap>(std::move(nodes), 0.1);
}

TEST(CompassCheck, CompassTurningWithTheRobotPasses) {
  const CompassCheckOptions o;
  for (double deviation_deg : {0.0, 10.0, 30.0}) {
    const auto map = rectangle(+1.0, deviation_deg * kDegToRad);
    const CompassSense s = compass_sense(*map, o);
    EXPECT_TRUE(s.determined);
    EXPECT_NEAR(s.turned_rad, 1.5 * M_PI, 0.2) << deviation_deg;  // three corners in full steps
    EXPECT_GT(s.slope, 0.7) << deviation_deg;
    EXPECT_FALSE(check_compass_sense(*map, o).has_value()) << deviation_deg;
  }
}

TEST(CompassCheck, ClockwiseCompassIsRefusedWithTheFigures) {
  const CompassCheckOptions o;
  const auto map = rectangle(-1.0, 10.0 * kDegToRad);
  const CompassSense s = compass_sense(*map, o);
  ASSERT_TRUE(s.determined);
  EXPECT_LT(s.slope, -0.7);
  const auto why = check_compass_sense(*map, o);
  ASSERT_TRUE(why.has_value());
  EXPECT_NE(why->find("does not turn with the robot"), std::string::npos) << *why;
  EXPECT_NE(why->find("clockwise"), std::string::npos) << *why;
  // A compass that does not turn at all (stuck, or a constant reading) is refused too.
  std::vector<RouteNode> stuck = map->nodes();
  for (RouteNode& n : stuck) n.theta_y_rad = 0.3;
  EXPECT_TRUE(check_compass_sense(RouteMap(stuck, 0.1), o).has_value());
}

TEST(CompassCheck, RouteThatBarelyTurnsIsNotJudged) {
  const CompassCheckOptions o;
  // Straight, with a compass that does not follow the (absent) turns.
  const auto straight = testing::straight_route(50.0);
  EXPECT_FALSE(compass_sense(*straight, o).determined);
  EXPECT_FALSE(check_compass_sense(*straight, o).has_value());
  // Below min_turn: judged only when the threshold is lowered.
  CompassCheckOptions strict = o;
  strict.min_turn_radians = 0.0;
  const auto reversed = rectangle(-1.0, 0.0);
  CompassCheckOptions loose = o;
  loose.min_turn_radians = 10.0 * M_PI;
  EXPECT_FALSE(check_compass_sense(*reversed, loose).has_value());
  EXPECT_TRUE(check_compass_sense(*reversed, strict).has_value());
}

TEST(CompassCheck, NavigationCoreRefusesToDriveAReversedCompassRoute) {
  NavigationCore core{NavOptions{}};
  const auto why = core.set_route(rectangle(-1.0, 0.0));
  ASSERT_TRUE(why.has_value());
  EXPECT_NE(why->find("does not turn with the robot"), std::string::npos) << *why;
  // The robot stays stopped and says why (the detail is the reason, truncated to fit).
  SensorFrame f{1.0, nullptr, nullptr, nullptr};
  const Telemetry& t = core.step(f);
  EXPECT_EQ(t.stop, StopReason::kInvalidRoute);
  EXPECT_EQ(t.command.v_mps, 0.0);
  EXPECT_EQ(t.command.omega_radps, 0.0);
  EXPECT_NE(std::string(t.detail.data()).find("magnetic azimuth"), std::string::npos)
      << t.detail.data();
  EXPECT_FALSE(core.set_route(rectangle(+1.0, 0.0)).has_value());
}

}  // namespace
}  // namespace magnav::nav

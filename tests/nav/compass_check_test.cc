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

// A 7.6 x 4 m rectangle driven clockwise (three right turns of 90 deg, each over 1 m), the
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
  // A compass that does not turn at all (stuck, or a constant reading) is refused too, and the
  // reason says so rather than blaming the sense.
  std::vector<RouteNode> stuck = map->nodes();
  for (RouteNode& n : stuck) n.theta_y_rad = 0.3;
  const auto stuck_why = check_compass_sense(RouteMap(stuck, 0.1), o);
  ASSERT_TRUE(stuck_why.has_value());
  EXPECT_NE(stuck_why->find("does not follow the turns"), std::string::npos) << *stuck_why;
  EXPECT_EQ(stuck_why->find("clockwise"), std::string::npos) << *stuck_why;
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

// Out 30 m, a U-turn on the spot (no travel: the whole turn falls between two nodes, where its
// sense is lost to wrapping), back 30 m, with a 90 deg corner on each leg so that the route is
// judged; compass right, 3 deg noise. The U-turn step is left out, so no seed is refused, and a
// reversed compass is refused on every seed.
std::shared_ptr<RouteMap> out_and_back(double sense, double uturn_rad, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0.0, 3.0 * kDegToRad);
  std::vector<RouteNode> nodes;
  double heading = 0.0;
  for (int i = 0; i <= 600; ++i) {
    if (i == 300) heading += uturn_rad;                            // on the spot
    if ((i >= 100 && i < 110) || (i >= 450 && i < 460)) heading += 0.5 * M_PI / 10.0;  // corners
    RouteNode n;
    n.d_m = 0.1 * i;
    n.theta_rad = std::remainder(heading, 2.0 * M_PI);
    n.theta_y_rad = std::remainder(sense * heading - 0.4 + noise(rng), 2.0 * M_PI);
    n.bz_gauss = 0.45;
    n.gl_m = n.gr_m = kNaN;
    nodes.push_back(n);
  }
  return std::make_shared<RouteMap>(std::move(nodes), 0.1);
}

TEST(CompassCheck, AUTurnOnTheSpotDoesNotDecideTheSense) {
  const CompassCheckOptions o;
  for (double uturn_deg : {175.0, 178.0, 180.0, -179.0}) {
    int refused_right = 0, passed_reversed = 0;
    for (unsigned seed = 0; seed < 200; ++seed) {
      refused_right += check_compass_sense(*out_and_back(+1.0, uturn_deg * kDegToRad, seed), o).has_value();
      passed_reversed += !check_compass_sense(*out_and_back(-1.0, uturn_deg * kDegToRad, seed), o).has_value();
    }
    EXPECT_EQ(refused_right, 0) << uturn_deg;
    EXPECT_EQ(passed_reversed, 0) << uturn_deg;
  }
}

// Odometric heading drift is not turning: a 400 m straight route whose odometric heading drifts
// 0.3 deg per metre (the compass, rightly, does not follow) is not judged.
TEST(CompassCheck, HeadingDriftOnAStraightRouteIsNotTurning) {
  std::vector<RouteNode> nodes;
  for (int i = 0; i <= 4000; ++i) {
    RouteNode n;
    n.d_m = 0.1 * i;
    n.theta_rad = std::remainder(0.03 * kDegToRad * i, 2.0 * M_PI);
    n.theta_y_rad = 0.7;
    n.bz_gauss = 0.45;
    n.gl_m = n.gr_m = kNaN;
    nodes.push_back(n);
  }
  const RouteMap map(std::move(nodes), 0.1);
  const CompassSense s = compass_sense(map, CompassCheckOptions{});
  EXPECT_FALSE(s.determined);
  EXPECT_EQ(s.steps, 0);
  EXPECT_FALSE(check_compass_sense(map, CompassCheckOptions{}).has_value());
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

// method.md §3: the lateral windows and the obstacle box, on hand-built scans.
#include "nav/lateral_windows.h"
#include "nav/navigators.h"

#include <algorithm>

#include <gtest/gtest.h>

#include "nav_test_util.h"

namespace magnav::nav {
namespace {

using testing::add_point;
using testing::add_segment;
using testing::add_wall;
using testing::empty_scan;

TEST(LateralWindows, WallsGiveTheirLateralDistance) {
  LidarScan s = empty_scan(0.0);
  add_wall(s, 2.0);
  add_wall(s, -3.5);
  const LateralDistances g = compute_lateral_distances(s, LateralWindowOptions{});
  // The beam at exactly +90 deg hits the wall perpendicularly: min |y| = 2.0 (float ranges).
  EXPECT_NEAR(g.left.g_m, 2.0, 1e-5);
  EXPECT_NEAR(g.right.g_m, 3.5, 1e-5);
  // Left window [60, 90] deg at 0.25 deg: 121 beams; range <= 6 m: r = 2/sin(b) <= 6 for all.
  EXPECT_EQ(g.left.points, 121);
  // Right: 3.5/sin(b) <= 6 needs sin(b) >= 0.583 (b >= 35.7 deg): all of [60, 90] qualify.
  EXPECT_EQ(g.right.points, 121);
}

TEST(LateralWindows, AbsentWhenNothingWithinRadius) {
  LidarScan s = empty_scan(0.0);
  add_wall(s, 7.0);  // beyond R = 6 m everywhere
  const LateralDistances g = compute_lateral_distances(s, LateralWindowOptions{});
  EXPECT_TRUE(std::isnan(g.left.g_m));
  EXPECT_TRUE(std::isnan(g.right.g_m));
  EXPECT_EQ(g.left.points, 0);
}

TEST(LateralWindows, OnlyTheWindowBearingsCount) {
  LidarScan s = empty_scan(0.0);
  add_point(s, 1.0, 0.5);   // bearing 26.6 deg: outside [60, 90]
  add_point(s, 1.0, 3.0);   // bearing 71.6 deg: inside, |y| = 3
  add_point(s, -0.5, 1.0);  // bearing 116.6 deg: behind the window
  add_point(s, 0.5, -2.0);  // bearing -76 deg: right window, |y| = 2
  const LateralDistances g = compute_lateral_distances(s, LateralWindowOptions{});
  EXPECT_NEAR(g.left.g_m, 3.0, 3e-3);  // on the nearest beam: bearing off by <= 0.125 deg
  EXPECT_EQ(g.left.points, 1);
  EXPECT_NEAR(g.right.g_m, 2.0, 1e-2);
  EXPECT_EQ(g.right.points, 1);
}

TEST(LateralWindows, InvalidBeamsAreIgnored) {
  LidarScan s = empty_scan(0.0);
  add_wall(s, 2.0);
  for (auto& v : s.valid) v = 0;
  const LateralDistances g = compute_lateral_distances(s, LateralWindowOptions{});
  EXPECT_TRUE(std::isnan(g.left.g_m));
}

// The route frame (method.md §3 as nav/README.md measures it): the robot on the path at 2 m from
// a wall on the left and 3.5 m from one on the right, turned 0.2 rad (11.5 deg) to the left of
// the taught heading. Turned back by that heading error, g is the distance from the path again.
TEST(LateralWindows, RouteFrameMeasuresSquareToThePath) {
  constexpr double kTurn = 0.2;
  LidarScan s = empty_scan(0.0);
  add_wall(s, 2.0, 30.0, kTurn);
  add_wall(s, -3.5, 30.0, kTurn);
  const LateralDistances route = compute_lateral_distances(s, LateralWindowOptions{}, kTurn);
  // The beam nearest the path's normal is within half a beam (0.125 deg) of it.
  EXPECT_NEAR(route.left.g_m, 2.0, 1e-4);
  EXPECT_NEAR(route.right.g_m, 3.5, 1e-4);
  // In the robot frame the windows see the walls slanting: the left wall comes nearer towards the
  // window's front edge (1.83 m), the right one recedes (3.57 m): together a 0.12 m offset to
  // the left that is only the turn.
  const LateralDistances robot = compute_lateral_distances(s, LateralWindowOptions{});
  EXPECT_NEAR(robot.left.g_m, 1.827, 0.005);
  EXPECT_NEAR(robot.right.g_m, 3.571, 0.005);
  EXPECT_EQ(robot.left.rotation_rad, 0.0);
  // A turn of the scan moves the windows with it: the left window still spans [60, 90] deg of the
  // path's frame, i.e. [48.54, 78.54] deg of the robot's: 120 beams at 0.25 deg (121 unturned).
  EXPECT_EQ(robot.left.points, 121);
  EXPECT_EQ(route.left.points, 120);
  EXPECT_EQ(route.left.rotation_rad, kTurn);
  EXPECT_EQ(route.right.rotation_rad, kTurn);
}

// The node frame (nav/README.md): the map's g_n was taught at the node; the robot is 0.2 m past
// it. On the left a wall runs square to the path 1.0 m ahead of the node (a door frame, a
// building's corner): the window's front edge (60 deg) meets it at |y| = 1.0 tan 60 = 1.73 m
// from the node but at 0.8 tan 60 = 1.39 m from the robot, a 0.35 m "offset" that is only the
// along-track displacement. Laid back by d_t - d_n = 0.2 m, the windows see what the node saw.
TEST(LateralWindows, NodeFrameMeasuresWhereTheNodeWasTaught) {
  constexpr double kAhead = 0.2;  // robot past the node
  auto scene = [](double at_x) {  // the scan of a LIDAR at x = at_x (node at 0)
    LidarScan s = empty_scan(0.0);
    add_segment(s, 1.0 - at_x, 1.0, 1.0 - at_x, 3.0);    // square to the path, left
    add_segment(s, -5.0 - at_x, 3.0, 1.0 - at_x, 3.0);   // the left wall behind it
    add_wall(s, -2.0);                                   // right wall, parallel
    return s;
  };
  const LateralDistances at_node = compute_lateral_distances(scene(0.0), LateralWindowOptions{});
  EXPECT_NEAR(at_node.left.g_m, std::tan(M_PI / 3), 0.01);
  const LidarScan now = scene(kAhead);
  const LateralDistances robot = compute_lateral_distances(now, LateralWindowOptions{});
  EXPECT_NEAR(robot.left.g_m, 0.8 * std::tan(M_PI / 3), 0.01);
  const LateralDistances node = compute_lateral_distances(now, LateralWindowOptions{}, 0.0, kAhead);
  EXPECT_NEAR(node.left.g_m, at_node.left.g_m, 0.01);
  EXPECT_NEAR(node.right.g_m, 2.0, 1e-4);  // a parallel wall reads the same from anywhere along it
  EXPECT_EQ(node.left.shift_m, kAhead);
  EXPECT_EQ(node.right.shift_m, kAhead);
  EXPECT_EQ(node.left.rotation_rad, 0.0);
  // Behind the node (robot 0.2 m short of it) the windows are laid ahead of the LIDAR.
  const LateralDistances short_of = compute_lateral_distances(scene(-kAhead), LateralWindowOptions{},
                                                              0.0, -kAhead);
  // (The beams from 1.2 m short of the door frame meet it 0.016 m apart near the window's edge.)
  EXPECT_NEAR(short_of.left.g_m, at_node.left.g_m, 0.02);
  EXPECT_NEAR(short_of.right.g_m, 2.0, 1e-4);
  // R counts from the node. A: 6.1 m from the node 0.5 m behind the LIDAR (bearing 75 deg there),
  // 5.99 m from the LIDAR. B: 5.95 m from the node (bearing 85 deg). In the robot frame A is the
  // minimum; laid at the node, A is beyond R and B is.
  LidarScan far = empty_scan(0.0);
  add_point(far, 6.1 * std::cos(75 * kDegToRad) - 0.5, 6.1 * std::sin(75 * kDegToRad));
  add_point(far, 5.95 * std::cos(85 * kDegToRad) - 0.5, 5.95 * std::sin(85 * kDegToRad));
  EXPECT_NEAR(compute_lateral_distances(far, LateralWindowOptions{}).left.g_m, 5.892, 0.01);
  const LateralDistances far_node = compute_lateral_distances(far, LateralWindowOptions{}, 0.0, 0.5);
  EXPECT_NEAR(far_node.left.g_m, 5.927, 0.01);
  EXPECT_EQ(far_node.left.points, 1);
  EXPECT_EQ(far_node.left.shift_m, 0.5);
}

// Laid back behind a 180-deg scanner (-90 .. +89 deg) the window near a close wall can lie where
// the scanner does not see: then that side is measured in the robot frame, not "absent".
TEST(LateralWindows, AWindowLaidBehindTheScannersViewFallsBackToTheRobotFrame) {
  LidarScan s = empty_scan(0.0, 180);
  s.angle_min_rad = -M_PI / 2;
  s.angle_increment_rad = M_PI / 180.0;
  add_wall(s, 0.5);
  add_wall(s, -3.0);
  // 0.4 m back, the left window [60, 90] deg at the node spans x in [-0.4, -0.11] m at |y| 0.5 m:
  // behind the scanner. The right one, at 3 m, still reaches in front of it.
  const LateralDistances node = compute_lateral_distances(s, LateralWindowOptions{}, 0.0, 0.4);
  EXPECT_NEAR(node.left.g_m, 0.5, 1e-4);
  EXPECT_EQ(node.left.shift_m, 0.0);
  EXPECT_NEAR(node.right.g_m, 3.0, 1e-4);
  EXPECT_EQ(node.right.shift_m, 0.4);
}

// Turned towards a side, the window there stays inside +-90 deg: what it does not hold is absent,
// even if the robot's own window holds something (here a wall on the left that ends 0.1 m behind
// the LIDAR, so the route-frame window, which points a little forward, misses it).
TEST(LateralWindows, ATurnedWindowInsideTheViewThatHoldsNothingIsAbsent) {
  constexpr double kTurn = 0.2;
  LidarScan s = empty_scan(0.0);
  for (std::size_t i = 0; i < s.ranges_m.size(); ++i) {
    const double b = testing::bearing(s, i) + kTurn;  // bearing in the path's frame
    if (std::sin(b) <= 1e-9) continue;
    const double r = 1.5 / std::sin(b);
    if (r * std::cos(b) > -0.1) continue;  // the wall runs from far behind to 0.1 m behind
    s.ranges_m[i] = static_cast<float>(r);
    s.valid[i] = 1;
  }
  const LateralDistances robot = compute_lateral_distances(s, LateralWindowOptions{});
  ASSERT_GT(robot.left.points, 0);  // the robot's own window reaches 11.5 deg behind the path's
  const LateralDistances route = compute_lateral_distances(s, LateralWindowOptions{}, kTurn);
  EXPECT_TRUE(std::isnan(route.left.g_m));
  EXPECT_EQ(route.left.points, 0);
  EXPECT_EQ(route.left.rotation_rad, kTurn);
}

// A 180-deg scanner (-90 .. +89 deg at 1 deg, as the SICK in the CARMEN logs) turned 0.6 rad
// (34 deg, more than alpha) to the right of the path: the turned left window lies wholly beyond
// +90 deg, where the scanner sees nothing. That side is then measured in the robot frame (a turn
// alone never reads as "absent"); the right one, in view, in the route frame.
TEST(LateralWindows, ATurnedWindowBeyondTheScannersViewFallsBackToTheRobotFrame) {
  constexpr double kTurn = -0.6;
  LidarScan s = empty_scan(0.0, 180);
  s.angle_min_rad = -M_PI / 2;
  s.angle_increment_rad = M_PI / 180.0;
  add_wall(s, 2.0, 30.0, kTurn);
  add_wall(s, -3.0, 30.0, kTurn);
  const LateralDistances route = compute_lateral_distances(s, LateralWindowOptions{}, kTurn);
  const LateralDistances robot = compute_lateral_distances(s, LateralWindowOptions{});
  ASSERT_GT(robot.left.points, 0);
  EXPECT_EQ(route.left.rotation_rad, 0.0);
  EXPECT_EQ(route.left.g_m, robot.left.g_m);
  EXPECT_EQ(route.left.points, robot.left.points);
  EXPECT_EQ(route.right.rotation_rad, kTurn);
  EXPECT_NEAR(route.right.g_m, 3.0, 5e-4);  // the nearest 1-deg beam to the path's normal
  // The same with the beams in the other order (negative increment).
  LidarScan r = s;
  r.angle_min_rad = 89.0 * M_PI / 180.0;
  r.angle_increment_rad = -M_PI / 180.0;
  std::reverse(r.ranges_m.begin(), r.ranges_m.end());
  std::reverse(r.valid.begin(), r.valid.end());
  const LateralDistances reversed = compute_lateral_distances(r, LateralWindowOptions{}, kTurn);
  EXPECT_NEAR(reversed.left.g_m, route.left.g_m, 1e-6);
  EXPECT_EQ(reversed.left.rotation_rad, 0.0);
  EXPECT_NEAR(reversed.right.g_m, route.right.g_m, 1e-6);
}

// The front-edge correction (LateralWindowOptions::front_edge_correction, nav/README.md).
// k = sin(b) cos(phi) / sin(b - phi) for the edge at b = 60 deg and a surface at phi to the path.
double edge_gain(double phi_rad) {
  const double b = 60.0 * kDegToRad;
  return std::sin(b) * std::cos(phi_rad) / std::sin(b - phi_rad);
}

// A wall converging on the path from the left at 20 deg: y = y0 - x tan(20 deg).
void add_converging_wall(LidarScan& s, double y0, double sign = 1.0) {
  const double t = std::tan(20.0 * kDegToRad);
  add_segment(s, 0.0, sign * y0, 8.0, sign * (y0 - 8.0 * t));
}

TEST(FrontEdge, AConvergingWallGivesTheGainOfItsAngle) {
  const LateralWindowOptions o;
  LidarScan s = empty_scan(0.0);
  add_converging_wall(s, 3.0);
  const LateralDistances g = compute_lateral_distances(s, o);
  // The nearest return in [60, 90] deg is where the 60-deg ray meets the wall.
  ASSERT_TRUE(g.left.clipped);
  EXPECT_NEAR(g.left.gain, edge_gain(-20.0 * kDegToRad), 1e-3);  // 0.826
  // What the gain claims, checked by moving the robot 0.05 m to the left.
  LidarScan moved = empty_scan(0.0);
  add_converging_wall(moved, 2.95);
  const LateralDistances gm = compute_lateral_distances(moved, o);
  EXPECT_NEAR((g.left.g_m - gm.left.g_m) / 0.05, g.left.gain, 0.01);
  // The navigator's offset is then the 0.05 m it moved, where the paper's g_n - g_t says 0.041.
  EXPECT_NEAR(lateral_offset(g.left.g_m, gm.left.g_m, kNaN, kNaN, gm.left.gain, 1.0), 0.05, 1e-3);
  // The same on the right, mirrored; and in the node frame (laid 0.3 m back) the wall's angle is
  // the same.
  LidarScan right = empty_scan(0.0);
  add_converging_wall(right, 3.0, -1.0);
  const LateralDistances gr = compute_lateral_distances(right, o);
  ASSERT_TRUE(gr.right.clipped);
  EXPECT_NEAR(gr.right.gain, g.left.gain, 1e-3);
  const LateralDistances laid = compute_lateral_distances(s, o, 0.0, 0.3);
  ASSERT_TRUE(laid.left.clipped);
  EXPECT_NEAR(laid.left.gain, g.left.gain, 1e-3);
}

TEST(FrontEdge, AWallSquareAcrossThePathCarriesNoLateralOffset) {
  LateralWindowOptions o;
  LidarScan s = empty_scan(0.0);
  add_segment(s, 1.5, 0.3, 1.5, 5.0);  // ahead, square across the path, left of it
  const LateralDistances g = compute_lateral_distances(s, o);
  // g is where the 60-deg ray meets it (1.5 tan 60 = 2.60 m) wherever the robot is laterally.
  EXPECT_NEAR(g.left.g_m, 1.5 * std::tan(60.0 * kDegToRad), 1e-4);
  EXPECT_TRUE(g.left.clipped);
  EXPECT_EQ(g.left.gain, 0.0);
  EXPECT_TRUE(
      std::isnan(lateral_offset(g.left.g_m, g.left.g_m + 0.2, kNaN, kNaN, g.left.gain, 1.0)));
  // Off: the paper's g_n - g_t.
  o.front_edge_correction = false;
  const LateralDistances paper = compute_lateral_distances(s, o);
  EXPECT_EQ(paper.left.g_m, g.left.g_m);
  EXPECT_FALSE(paper.left.clipped);
  EXPECT_EQ(paper.left.gain, 1.0);
}

TEST(FrontEdge, AMinimumInsideTheWindowKeepsThePapersDifference) {
  const LateralWindowOptions o;
  LidarScan s = empty_scan(0.0);
  add_wall(s, 2.0);                        // parallel: the minimum is abeam
  add_segment(s, 0.0, -2.0, 8.0, -4.0);    // diverging on the right: nearest at -90 deg
  const LateralDistances g = compute_lateral_distances(s, o);
  EXPECT_FALSE(g.left.clipped);
  EXPECT_FALSE(g.right.clipped);
  EXPECT_EQ(g.left.gain, 1.0);
  EXPECT_EQ(g.right.gain, 1.0);
  // Returns on beams apart are no surface: not clipped. Two on neighbouring beams across the edge
  // are clipped, but two returns give no fit: the paper's difference.
  LidarScan apart = empty_scan(0.0);
  add_point(apart, 1.0, 1.8);  // 60.9 deg
  add_point(apart, 1.2, 1.7);  // 54.8 deg: across the edge, nearer the path, 24 beams away
  const LateralDistances a = compute_lateral_distances(apart, o);
  EXPECT_FALSE(a.left.clipped);
  EXPECT_EQ(a.left.gain, 1.0);
  LidarScan two = empty_scan(0.0);
  const double b1 = 60.0 * kDegToRad, b2 = 59.75 * kDegToRad;  // neighbouring beams
  add_point(two, 2.0 * std::cos(b1), 2.0 * std::sin(b1));  // on the edge, |y| 1.732
  add_point(two, 1.9 * std::cos(b2), 1.9 * std::sin(b2));  // across it, |y| 1.641
  const LateralDistances t = compute_lateral_distances(two, o);
  EXPECT_NEAR(t.left.g_m, 1.732, 1e-3);
  EXPECT_TRUE(t.left.clipped);
  EXPECT_EQ(t.left.gain, 1.0);
}

TEST(FrontEdge, AGainBelowTheMinimumCarriesNoOffset) {
  // A clipped minimum always under-reads the offset (k < 1: the wall converges on the path, or
  // leans away past the edge's own angle, k < 0); the steeper the wall, the smaller k.
  LateralWindowOptions o;
  LidarScan steep = empty_scan(0.0);
  add_segment(steep, 0.0, 4.0, 4.0, 4.0 - 4.0 * std::tan(40.0 * kDegToRad));
  const double k40 = edge_gain(-40.0 * kDegToRad);  // sin 60 cos 40 / sin 100 = 0.674
  EXPECT_NEAR(compute_lateral_distances(steep, o).left.gain, k40, 1e-3);
  o.front_edge_min_gain = 0.7;
  EXPECT_EQ(compute_lateral_distances(steep, o).left.gain, 0.0);
  LidarScan s = empty_scan(0.0);
  add_converging_wall(s, 3.0);  // 0.826
  EXPECT_NEAR(compute_lateral_distances(s, o).left.gain, edge_gain(-20.0 * kDegToRad), 1e-3);
  o.front_edge_min_gain = 0.9;
  EXPECT_EQ(compute_lateral_distances(s, o).left.gain, 0.0);
}

TEST(ObstacleBox, PointsInsideTheBoxStop) {
  ObstacleOptions o;  // 1.0 m long, 0.8 m wide, 2 points
  LidarScan s = empty_scan(0.0);
  add_point(s, 0.7, 0.1);
  EXPECT_FALSE(check_obstacle(s, o).inside);  // one point is below min_points
  add_point(s, 0.6, -0.2);
  const ObstacleCheck c = check_obstacle(s, o);
  EXPECT_TRUE(c.inside);
  EXPECT_EQ(c.points, 2);
  EXPECT_NEAR(c.nearest_m, 0.6, 2e-3);
}

TEST(ObstacleBox, PointsOutsideTheBoxDoNot) {
  ObstacleOptions o;
  LidarScan s = empty_scan(0.0);
  add_point(s, 1.2, 0.0);    // too far
  add_point(s, 1.3, 0.05);
  add_point(s, 0.5, 0.6);    // too wide
  add_point(s, 0.5, 0.65);
  add_point(s, 0.05, 0.0);   // nearer than min_range (the robot's body)
  add_point(s, 0.05, 0.01);
  add_point(s, -0.5, 0.0);   // behind
  const ObstacleCheck c = check_obstacle(s, o);
  EXPECT_FALSE(c.inside);
  EXPECT_EQ(c.points, 0);
  EXPECT_TRUE(std::isnan(c.nearest_m));
}

}  // namespace
}  // namespace magnav::nav

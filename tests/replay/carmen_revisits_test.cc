#include "server/drivers/replay/carmen_revisits.h"

#include <array>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include <gtest/gtest.h>

namespace magnav::replay {
namespace {

// A FLASER line (180 beams, 1 deg, from -90 deg) of a robot at (x, y, theta) in a corridor
// along the world x axis with walls at y = left_wall and y = right_wall (NaN: no wall).
std::string flaser(double x, double y, double theta, double left_wall, double right_wall) {
  std::string line = "FLASER 180";
  char buf[64];
  for (int i = 0; i < 180; ++i) {
    const double a = theta - M_PI / 2 + i * M_PI / 180;
    double r = 81.83;
    if (std::sin(a) > 1e-9 && !std::isnan(left_wall)) r = std::min(r, (left_wall - y) / std::sin(a));
    if (std::sin(a) < -1e-9 && !std::isnan(right_wall)) r = std::min(r, (right_wall - y) / std::sin(a));
    std::snprintf(buf, sizeof buf, " %.3f", r);
    line += buf;
  }
  std::snprintf(buf, sizeof buf, " %.4f %.4f %.4f %.4f %.4f %.4f 1.0 pippo 1.0\n", x, y, theta, x,
                y, theta);
  return line + buf;
}

// Two passes along the corridor, the second offset by `offset` to the left.
std::string two_passes(double offset, double right_wall) {
  std::string text;
  for (int i = 0; i <= 24; ++i) text += flaser(0.5 * i, 0.0, 0.0, 1.0, right_wall);
  for (int i = 0; i <= 24; ++i) text += flaser(0.5 * i, offset, 0.0, 1.0, right_wall);
  return text;
}

TEST(CarmenRevisits, LateralOffsetFromBothWindowsMatchesThePoses) {
  const auto log = parse_carmen_log_text(two_passes(0.2, -1.5), "corridor");
  ASSERT_TRUE(log) << log.error();
  const auto r = evaluate_carmen_revisits(log.value(), CarmenRevisitOptions{});
  ASSERT_TRUE(r) << r.error();
  EXPECT_EQ(r->scans_used, 50u);
  // Every scan of the second pass revisits the first (0.2 m < 0.5 m, >= 10 m travel earlier).
  ASSERT_EQ(r->revisits.size(), 25u);
  EXPECT_EQ(r->both_usable, 25);
  for (const auto& v : r->revisits) {
    EXPECT_EQ(v.map, v.current - 25);
    EXPECT_NEAR(v.true_offset_m, 0.2, 1e-6);
    EXPECT_NEAR(v.left_offset_m, 0.2, 2e-3);   // gl_n - gl_t: positive when left of the path
    EXPECT_NEAR(v.right_offset_m, 0.2, 2e-3);  // gr_t - gr_n
    EXPECT_NEAR(v.error_m, 0.0, 2e-3);
  }
  EXPECT_LT(r->both.median, 2e-3);
}

// The second pass 0.2 m left of the first and turned 0.15 rad to the left. The route frame (and
// the node frame, the default, built on it) turns the current scan back by the heading difference and recovers
// 0.2 m; the robot frame reads the slanted walls and is off by several centimetres.
TEST(CarmenRevisits, RouteFrameRemovesTheHeadingDifference) {
  std::string text;
  for (int i = 0; i <= 24; ++i) text += flaser(0.5 * i, 0.0, 0.0, 1.0, -1.5);
  for (int i = 0; i <= 24; ++i) text += flaser(0.5 * i, 0.2, 0.15, 1.0, -1.5);
  const auto log = parse_carmen_log_text(text, "turned");
  ASSERT_TRUE(log) << log.error();
  CarmenRevisitOptions options;
  options.windows.frame = nav::LateralFrame::kRoute;
  const auto route = evaluate_carmen_revisits(log.value(), options);
  ASSERT_TRUE(route) << route.error();
  ASSERT_EQ(route->both_usable, 25);
  // The 1-deg beams put the nearest one within 0.5 deg of the normal: |y| within 1 cm of it.
  EXPECT_LT(route->both.max, 5e-3);
  options.windows.frame = nav::LateralFrame::kRobot;
  const auto robot = evaluate_carmen_revisits(log.value(), options);
  ASSERT_TRUE(robot) << robot.error();
  EXPECT_GT(robot->both.median, 0.03);
  // Each run reports every frame's figure beside its own.
  const int kRobot = static_cast<int>(nav::LateralFrame::kRobot);
  const int kRoute = static_cast<int>(nav::LateralFrame::kRoute);
  EXPECT_DOUBLE_EQ(route->both_by_frame[kRobot].median, robot->both.median);
  EXPECT_DOUBLE_EQ(robot->both_by_frame[kRoute].median, route->both.median);
  EXPECT_DOUBLE_EQ(route->both_by_frame[kRoute].median, route->both.median);
}

// A FLASER line of a robot at (x, y, theta) among wall segments {x0, y0, x1, y1} (world frame).
std::string flaser_segments(double x, double y, double theta,
                            const std::vector<std::array<double, 4>>& walls) {
  std::string line = "FLASER 180";
  char buf[64];
  for (int i = 0; i < 180; ++i) {
    const double a = theta - M_PI / 2 + i * M_PI / 180;
    const double dx = std::cos(a), dy = std::sin(a);
    double r = 81.83;
    for (const auto& w : walls) {
      const double ex = w[2] - w[0], ey = w[3] - w[1], px = w[0] - x, py = w[1] - y;
      const double den = dx * ey - dy * ex;
      if (std::fabs(den) < 1e-12) continue;
      const double t = (px * ey - py * ex) / den, u = (px * dy - py * dx) / den;
      if (t > 0.0 && u >= 0.0 && u <= 1.0) r = std::min(r, t);
    }
    std::snprintf(buf, sizeof buf, " %.4f", r);
    line += buf;
  }
  std::snprintf(buf, sizeof buf, " %.4f %.4f %.4f %.4f %.4f %.4f 1.0 pippo 1.0\n", x, y, theta, x,
                y, theta);
  return line + buf;
}

// A corridor (walls at y = 1 and y = -1.5) whose left wall has door frames standing 0.5 m into
// it every 1.5 m, driven twice along y = 0: 25 scans 0.5 m apart, then 24 displaced by
// second_pass_m along it.
auto door_frame_corridor(double second_pass_m) {
  std::vector<std::array<double, 4>> walls = {{-5.0, 1.0, 20.0, 1.0}, {-5.0, -1.5, 20.0, -1.5}};
  for (double fx = 0.7; fx < 20.0; fx += 1.5) walls.push_back({fx, 0.5, fx, 1.0});
  std::string text;
  for (int i = 0; i <= 24; ++i) text += flaser_segments(0.5 * i, 0.0, 0.0, walls);
  for (int i = 1; i <= 24; ++i) text += flaser_segments(0.5 * i + second_pass_m, 0.0, 0.0, walls);
  return parse_carmen_log_text(text, "door frames");
}

// The door-frame corridor with the second pass's scans 0.2 m short of the first pass's. The left
// window's front edge (60 deg) meets the next door frame at a lateral distance that depends on
// how far ahead the frame is: in the route frame the along-track displacement reads as an
// offset; in the node frame (the default, as in the core) the windows, laid 0.2 m ahead of the
// scanner, see what the map scan saw. (Laid behind a 180-deg scanner they would miss what lies
// behind it: the fallback, lateral_windows_test.)
TEST(CarmenRevisits, NodeFrameRemovesTheAlongTrackDisplacement) {
  const auto log = door_frame_corridor(-0.2);
  ASSERT_TRUE(log) << log.error();
  CarmenRevisitOptions options;
  ASSERT_EQ(options.windows.frame, nav::LateralFrame::kNode);
  // The paper's g_n - g_t: the front-edge correction (next test) would drop the door frames.
  options.windows.front_edge_correction = false;
  const auto r = evaluate_carmen_revisits(log.value(), options);
  ASSERT_TRUE(r) << r.error();
  ASSERT_EQ(r->revisits.size(), 24u);
  for (const auto& v : r->revisits) EXPECT_NEAR(v.along_offset_m, -0.2, 1e-6);
  const auto& node = r->both_by_frame[static_cast<int>(nav::LateralFrame::kNode)];
  const auto& route = r->both_by_frame[static_cast<int>(nav::LateralFrame::kRoute)];
  EXPECT_EQ(node.median, r->both.median);
  ASSERT_GT(node.count, 20u);
  // 1-deg beams: the beam nearest the map scan's minimum is within 0.5 deg of it.
  EXPECT_LT(node.max, 0.02);
  EXPECT_GT(route.max, 0.05);
}

// The same corridor in the route frame with the front-edge correction (the default): where the
// left window's minimum is on a door frame's face, square across the path at the 60-deg edge, its
// g says where the frame is along the path, not where the robot is across it; that side carries
// no offset (gain 0) and the right wall gives the estimate.
TEST(CarmenRevisits, FrontEdgeCorrectionDropsADoorFrameSquareAcrossThePath) {
  const auto log = door_frame_corridor(-0.2);
  ASSERT_TRUE(log) << log.error();
  CarmenRevisitOptions options;
  ASSERT_TRUE(options.windows.front_edge_correction);
  options.windows.frame = nav::LateralFrame::kRoute;
  const auto r = evaluate_carmen_revisits(log.value(), options);
  ASSERT_TRUE(r) << r.error();
  ASSERT_EQ(r->revisits.size(), 24u);
  int dropped = 0;
  for (const auto& v : r->revisits) {
    if (v.now_g.left.gain == 0.0) {
      ++dropped;
      EXPECT_TRUE(v.now_g.left.clipped);
      EXPECT_TRUE(std::isnan(v.left_offset_m));
      EXPECT_EQ(v.usable_windows, 1);
    }
    if (v.usable_windows > 0) {
      EXPECT_LT(std::fabs(v.error_m), 0.02) << "revisit of scan " << v.current;
    }
  }
  EXPECT_GT(dropped, 5);
  // Without it the route frame reads the door frames' along-track displacement as an offset.
  const auto& paper = r->both_by_front_edge[0];
  EXPECT_GT(paper.max, 0.05);
}

// The same corridor with the second pass 0.2 m ahead of the first: the node-frame windows are
// laid 0.2 m behind the 180-deg scanner, whose view ends at +89 deg, so the part of each window
// abeam of the node is unseen; the door frames' inner ends, seen in the rest, still give the map
// scan's g, and where a window holds nothing it is measured in the robot frame.
TEST(CarmenRevisits, NodeFrameLaidBehindTheScannerStillSeesTheMapsMinimum) {
  const auto log = door_frame_corridor(0.2);
  ASSERT_TRUE(log) << log.error();
  const auto r = evaluate_carmen_revisits(log.value(), CarmenRevisitOptions{});
  ASSERT_TRUE(r) << r.error();
  ASSERT_EQ(r->revisits.size(), 24u);
  for (const auto& v : r->revisits) EXPECT_NEAR(v.along_offset_m, 0.2, 1e-6);
  const auto& node = r->both_by_frame[static_cast<int>(nav::LateralFrame::kNode)];
  const auto& route = r->both_by_frame[static_cast<int>(nav::LateralFrame::kRoute)];
  ASSERT_GT(node.count, 20u);
  // Measured: node median 0.000 m (max 0.239 where a door frame's minimum was abeam of the node,
  // out of view), route 0.067 m.
  EXPECT_LT(node.median, 0.02);
  EXPECT_LT(node.median, route.median);
}

TEST(CarmenRevisits, RightOfThePathIsNegativeAndOneWallGivesOneWindow) {
  const auto log = parse_carmen_log_text(two_passes(-0.3, nav::kNaN), "open right");
  ASSERT_TRUE(log) << log.error();
  const auto r = evaluate_carmen_revisits(log.value(), CarmenRevisitOptions{});
  ASSERT_TRUE(r) << r.error();
  ASSERT_EQ(r->revisits.size(), 25u);
  EXPECT_EQ(r->one_usable, 25);
  EXPECT_EQ(r->both_usable, 0);
  EXPECT_NEAR(r->revisits[3].true_offset_m, -0.3, 1e-6);
  EXPECT_NEAR(r->revisits[3].estimate_m, -0.3, 2e-3);
  EXPECT_EQ(r->both.count, 0u);
  EXPECT_LT(r->one.median, 2e-3);
}

TEST(CarmenRevisits, NoRevisitWithinTenMetresOrAcrossTheHeadingLimit) {
  std::string text;
  for (int i = 0; i <= 8; ++i) text += flaser(0.5 * i, 0.0, 0.0, 1.0, -1.5);  // 4 m
  for (int i = 0; i <= 8; ++i) text += flaser(0.5 * i, 0.1, 0.0, 1.0, -1.5);  // +4 m jump
  for (int i = 0; i <= 8; ++i) text += flaser(0.5 * i, 0.1, 0.4, 1.0, -1.5);  // heading 0.4
  const auto log = parse_carmen_log_text(text, "short");
  ASSERT_TRUE(log) << log.error();
  const auto r = evaluate_carmen_revisits(log.value(), CarmenRevisitOptions{});
  ASSERT_TRUE(r) << r.error();
  // The second pass is 8 m of travel after the first; the third (16 m) turned by 0.4 rad.
  EXPECT_TRUE(r->revisits.empty());
  // With a 0.5 rad heading limit the third pass revisits the first.
  CarmenRevisitOptions wide;
  wide.revisit_heading_radians = 0.5;
  const auto w = evaluate_carmen_revisits(log.value(), wide);
  ASSERT_TRUE(w) << w.error();
  ASSERT_FALSE(w->revisits.empty());
  for (const auto& v : w->revisits) {
    EXPECT_GE(w->scans[v.current].travel_m - w->scans[v.map].travel_m, 10.0);
    EXPECT_LT(v.map, 9u);
  }
}

TEST(CarmenRevisits, WindowsOutsideTheScanOrNoPoseAreErrors) {
  // 4 beams from -45 deg: RAWLASER1 with 30 deg resolution covers -45..45 deg only.
  auto log = parse_carmen_log_text(
      "ODOM 0 0 0 0 0 0 1 h 1\nRAWLASER1 0 -0.785 1.57 0.5236 20 0.01 0 4 1 1 1 1 0 2 h 2\n", "n");
  ASSERT_TRUE(log) << log.error();
  auto r = evaluate_carmen_revisits(log.value(), CarmenRevisitOptions{});
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().find("n:2: the windows"), std::string::npos) << r.error();
  log = parse_carmen_log_text("RAWLASER1 0 -1.5708 3.1416 1.5708 20 0.01 0 3 1 1 1 0 2 h 2\n", "p");
  ASSERT_TRUE(log) << log.error();
  r = evaluate_carmen_revisits(log.value(), CarmenRevisitOptions{});
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().find("p:1: RAWLASER1 has no pose"), std::string::npos) << r.error();
}

}  // namespace
}  // namespace magnav::replay

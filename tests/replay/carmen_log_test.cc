#include "server/drivers/replay/carmen_log.h"

#include <cmath>
#include <string>

#include <gtest/gtest.h>

namespace magnav::replay {
namespace {

TEST(CarmenLog, ParsesFlaserOdomParamAndSkipsOtherMessages) {
  const auto r = parse_carmen_log_text(
      "# message formats defined: PARAM SYNC ODOM FLASER\n"
      "PARAM robot_frontlaser_offset 0.0 nohost 0\n"
      "ODOM 1.5 2.5 0.1 0.3 0.01 0 12.5 host 12.6\n"
      "FLASER 4 1.0 2.0 81.83 0.5 3.0 4.0 0.25 9 9 9 13.0 pippo 13.1\n"
      "NEFF 14.8\n"
      "\n",
      "log");
  ASSERT_TRUE(r) << r.error();
  ASSERT_EQ(r->odometry.size(), 1u);
  EXPECT_DOUBLE_EQ(r->odometry[0].pose.x_m, 1.5);
  EXPECT_DOUBLE_EQ(r->odometry[0].tv_mps, 0.3);
  EXPECT_DOUBLE_EQ(r->odometry[0].stamp_s, 12.5);
  ASSERT_EQ(r->scans.size(), 1u);
  const CarmenScan& s = r->scans[0];
  EXPECT_EQ(s.line, 4);
  EXPECT_EQ(s.laser_id, 1);
  ASSERT_EQ(s.ranges_m.size(), 4u);
  EXPECT_FLOAT_EQ(s.ranges_m[1], 2.0f);
  EXPECT_DOUBLE_EQ(s.pose.x_m, 3.0);  // x y theta, not odom_x odom_y odom_theta
  EXPECT_DOUBLE_EQ(s.pose.theta_rad, 0.25);
  EXPECT_DOUBLE_EQ(s.stamp_s, 13.0);
  EXPECT_DOUBLE_EQ(s.start_angle_rad, -M_PI / 2);
  EXPECT_DOUBLE_EQ(s.angle_increment_rad, M_PI / 3);  // 180 deg over 4 beams
  EXPECT_EQ(r->params.at("robot_frontlaser_offset"), "0.0");
  EXPECT_EQ(r->skipped.at("NEFF"), 1);

  const nav::LidarScan scan = to_lidar_scan(s);
  ASSERT_EQ(scan.valid.size(), 4u);
  EXPECT_EQ(scan.valid[0], 1);
  EXPECT_EQ(scan.valid[2], 0);  // 81.83 m: no return (>= 80 m)
  EXPECT_EQ(scan.valid[3], 1);
}

TEST(CarmenLog, SickGeometryAsCarmenGuessesIt) {
  EXPECT_DOUBLE_EQ(carmen_guess_angle_increment(180), M_PI / 180);
  EXPECT_DOUBLE_EQ(carmen_guess_angle_increment(181), M_PI / 180);
  EXPECT_DOUBLE_EQ(carmen_guess_angle_increment(361), M_PI / 360);
  EXPECT_DOUBLE_EQ(carmen_guess_angle_increment(401), M_PI / 720);
}

TEST(CarmenLog, ParsesRobotlaserAndRawlaser) {
  const auto r = parse_carmen_log_text(
      // type start fov res maxrange acc remmode n ranges m remissions laserpose robotpose
      // tv rv fwd side turn ts host lts
      "ROBOTLASER1 0 -1.5 3.0 1.0 30 0.01 0 3 1 2 3 0 1.1 2.1 0.6 1.0 2.0 0.5 "
      "0.2 0 1 1 1 55.5 h 55.6\n"
      "ODOM 7 8 0.3 0 0 0 56 h 56\n"
      "RAWLASER2 0 -2.0 4.0 2.0 20 0.01 0 3 1 2 3 2 9 9 57 h 57\n",
      "log");
  ASSERT_TRUE(r) << r.error();
  ASSERT_EQ(r->scans.size(), 2u);
  const CarmenScan& robot = r->scans[0];
  EXPECT_EQ(robot.laser_id, 1);
  EXPECT_DOUBLE_EQ(robot.start_angle_rad, -1.5);
  EXPECT_DOUBLE_EQ(robot.angle_increment_rad, 1.0);
  EXPECT_DOUBLE_EQ(robot.max_range_m, 30.0);
  EXPECT_DOUBLE_EQ(robot.pose.x_m, 1.0);
  EXPECT_NEAR(robot.mount_rad, 0.1, 1e-12);
  EXPECT_DOUBLE_EQ(robot.stamp_s, 55.5);
  EXPECT_NEAR(to_lidar_scan(robot).angle_min_rad, -1.4, 1e-12);
  const CarmenScan& raw = r->scans[1];
  EXPECT_EQ(raw.laser_id, 2);
  EXPECT_TRUE(raw.has_pose);
  EXPECT_DOUBLE_EQ(raw.pose.x_m, 7.0);  // the last ODOM pose
  EXPECT_DOUBLE_EQ(raw.stamp_s, 57.0);
}

struct BadCase {
  const char* name;
  const char* text;
  const char* expected;
};

TEST(CarmenLog, BadLinesAreErrorsNamingTheLine) {
  const BadCase cases[] = {
      {"too few ranges", "ODOM 0 0 0 0 0 0 1 h 1\nFLASER 5 1 2 3\n",
       "l:2: FLASER: expected 5 range readings, line has only 3"},
      {"missing trailer", "FLASER 2 1 2 0 0 0 0 0 0 13.0\n", "l:1: FLASER: missing field 'hostname'"},
      {"extra field", "FLASER 2 1 2 0 0 0 0 0 0 13.0 h 13 77\n", "l:1: FLASER: 1 unexpected extra"},
      {"bad range", "FLASER 2 1 x 0 0 0 0 0 0 13.0 h 13\n",
       "l:1: FLASER: field 'range readings' is not a number: 'x'"},
      {"bad count", "FLASER -3 1 2\n", "l:1: FLASER: field 'num_readings' is not a count"},
      {"huge count", "FLASER 99999999999 1\n", "l:1: FLASER: field 'num_readings'"},
      {"odom short", "ODOM 1 2 3 4 5\n", "l:1: ODOM: missing field 'accel'"},
      {"odom nan", "ODOM 1 2 nan 0 0 0 1 h 1\n", "l:1: ODOM: field 'theta' is not a number"},
      {"garbage", "ODOM 0 0 0 0 0 0 1 h 1\n3.14 hello\n", "l:2: not a CARMEN message: '3.14 hello'"},
      {"lowercase", "flaser 2 1 2\n", "l:1: not a CARMEN message"},
      {"prose", "A line of text\n", "l:1: not a CARMEN message"},
      {"robotlaser short", "ROBOTLASER1 0 -1.5 3.0 1.0 30 0.01 0 3 1 2 3 0 1 2\n",
       "l:1: ROBOTLASER1: missing field 'laser_theta'"},
      {"rawlaser zero res", "RAWLASER1 0 -2.0 4.0 0 20 0.01 0 1 1 0 57 h 57\n",
       "l:1: RAWLASER1: angular_resolution and maximum_range must be positive"},
      {"param short", "PARAM onlyname\n", "l:1: PARAM: expected"},
  };
  for (const auto& c : cases) {
    const auto r = parse_carmen_log_text(c.text, "l");
    ASSERT_FALSE(r) << c.name;
    EXPECT_NE(r.error().find(c.expected), std::string::npos) << c.name << ": " << r.error();
  }
  EXPECT_FALSE(load_carmen_log("/nonexistent/x.log"));
}

// Found by tests/fuzz (carmen_log): a range that is a finite double but past FLT_MAX became an
// infinity in the float ranges (a "valid" beam at infinite distance). Now a bad field.
TEST(CarmenLog, RangeBeyondFloatIsAnErrorNotAnInfinity) {
  const auto r = parse_carmen_log_text(
      "RAWLASER1 0 -2.35619 4.71239 0.0043633 30.0 0.03 0 4 0.5 0.6 1e39 0.8 0 1000.5 h 1000.5\n", "log");
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error(), "log:1: RAWLASER1: range readings out of the float range: '1e39'");
  const auto ok = parse_carmen_log_text("FLASER 2 3.4e38 -3.4e38 0 0 0 0 0 0 1 h 1\n", "log");
  ASSERT_TRUE(ok) << ok.error();
  EXPECT_TRUE(std::isfinite(ok->scans[0].ranges_m[0]));
}

}  // namespace
}  // namespace magnav::replay

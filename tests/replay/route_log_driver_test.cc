#include "server/drivers/replay/route_log_driver.h"

#include <cmath>

#include <gtest/gtest.h>

namespace magnav::replay {
namespace {

TEST(RouteLogDriver, PlaysRowsAsOdometryAndMagnetometerFrames) {
  const auto log = parse_route_log_text(
      "# magnav route log v1; t\n"
      "t_s,odom_m,heading_rad,bz_gauss,theta_y_rad,gl_m,gr_m,truth_along_m\n"
      "0.0,0.0,0.0,-0.5,1.0,,,0.0\n"
      "0.1,0.1,0.2,-0.6,1.1,,,\n"
      "0.2,0.3,0.1,-0.7,1.2,,,0.29\n");
  ASSERT_TRUE(log) << log.error();
  RouteLogDriver driver(log.value(), 0.5);
  EXPECT_EQ(driver.name(), "replay");
  EXPECT_NEAR(driver.period_s(), 0.1, 1e-12);
  nav::SensorFrame frame;
  ASSERT_TRUE(driver.cycle({}, &frame));
  ASSERT_NE(frame.odometry, nullptr);
  EXPECT_DOUBLE_EQ(frame.odometry->delta_left_m, 0.0);
  ASSERT_TRUE(driver.truth().has_value());
  EXPECT_DOUBLE_EQ(driver.truth()->along_m, 0.0);
  ASSERT_TRUE(driver.cycle({}, &frame));
  EXPECT_DOUBLE_EQ(frame.stamp_s, 0.1);
  EXPECT_NEAR(frame.odometry->delta_left_m, 0.1 - 0.25 * 0.2, 1e-12);
  EXPECT_NEAR(frame.odometry->delta_right_m, 0.1 + 0.25 * 0.2, 1e-12);
  ASSERT_NE(frame.magnetometer, nullptr);
  EXPECT_DOUBLE_EQ(frame.magnetometer->bz_gauss, -0.6);
  EXPECT_EQ(frame.scan, nullptr);
  EXPECT_FALSE(driver.truth().has_value());  // no truth on this row
  ASSERT_TRUE(driver.cycle({}, &frame));
  EXPECT_NEAR(frame.odometry->delta_right_m - frame.odometry->delta_left_m, 0.5 * -0.1, 1e-12);
  EXPECT_DOUBLE_EQ(driver.truth()->along_m, 0.29);
  EXPECT_FALSE(driver.cycle({}, &frame));  // end of the log
  EXPECT_DOUBLE_EQ(driver.time_s(), 0.2);
}

// The supervisor's playback: the recording stands still while the robot is commanded to stop,
// and the rows after a hold are shifted by the time held, so stamps keep increasing.
TEST(RouteLogDriver, WhileCommandedHoldsOnStopAndShiftsTheRowsAfter) {
  const auto log = parse_route_log_text(
      "# magnav route log v1; t\n"
      "t_s,odom_m,heading_rad,bz_gauss,theta_y_rad,gl_m,gr_m,truth_along_m\n"
      "0.0,0.0,0.0,-0.5,1.0,,,0.0\n"
      "0.1,0.1,0.0,-0.6,1.1,,,0.1\n"
      "0.2,0.2,0.0,-0.7,1.2,,,0.2\n",
      "hold.csv");
  ASSERT_TRUE(log) << log.error();
  RouteLogDriver driver(log.value(), 0.5, RouteLogDriver::Playback::kWhileCommanded);
  nav::Command go;
  go.v_mps = 0.6;
  go.omega_radps = 0.3;  // ignored: a recording cannot be steered
  const nav::Command stop;
  nav::SensorFrame f;
  ASSERT_TRUE(driver.cycle(stop, &f));  // the first row is where the robot stands
  EXPECT_EQ(driver.rows_played(), 1u);
  double last = f.stamp_s;
  for (int i = 0; i < 5; ++i) {  // idle: held
    ASSERT_TRUE(driver.cycle(stop, &f));
    EXPECT_GT(f.stamp_s, last);
    last = f.stamp_s;
    ASSERT_NE(f.odometry, nullptr);
    EXPECT_EQ(f.odometry->delta_left_m, 0.0);
    EXPECT_EQ(f.odometry->delta_right_m, 0.0);
    ASSERT_NE(f.magnetometer, nullptr);
    EXPECT_DOUBLE_EQ(f.magnetometer->bz_gauss, -0.5);
    EXPECT_DOUBLE_EQ(f.magnetometer->stamp_s, f.stamp_s);
  }
  EXPECT_EQ(driver.rows_played(), 1u);
  EXPECT_NEAR(driver.time_held_s(), 0.5, 1e-12);
  ASSERT_TRUE(driver.cycle(go, &f));  // row 2, shifted by the hold
  EXPECT_NEAR(f.stamp_s, 0.1 + 0.5, 1e-12);
  EXPECT_NEAR(f.odometry->delta_left_m, 0.1, 1e-12);
  EXPECT_NEAR(f.odometry->delta_right_m, 0.1, 1e-12);
  ASSERT_TRUE(driver.truth().has_value());
  EXPECT_DOUBLE_EQ(driver.truth()->along_m, 0.1);
  EXPECT_TRUE(std::isnan(driver.truth()->pose.x_m));  // no true pose in a route log
  ASSERT_TRUE(driver.cycle(go, &f));
  EXPECT_FALSE(driver.cycle(go, &f));
  EXPECT_NE(driver.error().find("end of the recording hold.csv (3 rows)"), std::string::npos)
      << driver.error();
  EXPECT_TRUE(driver.finished());  // an end, not a failure
  EXPECT_FALSE(driver.cycle(stop, &f));  // ended stays ended
}

TEST(RouteLogDriver, FlipAzimuthSenseNegatesThetaYOnly) {
  auto log = parse_route_log_text(
      "# magnav route log v1; t\n"
      "t_s,odom_m,heading_rad,bz_gauss,theta_y_rad,gl_m,gr_m,truth_along_m\n"
      "0.0,0.0,0.3,-0.5,1.0,,,\n"
      "0.1,0.1,0.3,-0.5,-3.1,,,\n");
  ASSERT_TRUE(log) << log.error();
  flip_azimuth_sense(&log.value());
  EXPECT_DOUBLE_EQ(log->rows[0].theta_y_rad, -1.0);
  EXPECT_NEAR(log->rows[1].theta_y_rad, 3.1, 1e-12);
  EXPECT_DOUBLE_EQ(log->rows[0].heading_rad, 0.3);
}

}  // namespace
}  // namespace magnav::replay

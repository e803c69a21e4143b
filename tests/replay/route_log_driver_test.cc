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

}  // namespace
}  // namespace magnav::replay

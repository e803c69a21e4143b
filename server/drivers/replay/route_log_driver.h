#pragma once
// A RobotDriver that plays a route log (format v1) back as sensor frames, one row per cycle:
// wheel odometry increments (from odom_m and heading_rad, split over a nominal wheel base) and
// the magnetometer sample. A recorded log cannot be steered: commands are ignored, and the
// frames carry no LIDAR scan (route logs hold g = (gl, gr), not raw scans). Ground truth is the
// log's truth_along_m where present. Called from the control-loop thread only.
#include <string>

#include "server/drivers/replay/route_log.h"
#include "server/drivers/robot_driver.h"

namespace magnav::replay {

class RouteLogDriver : public drivers::RobotDriver {
 public:
  RouteLogDriver(RouteLog log, double wheel_base_m);
  bool cycle(const nav::Command& cmd, nav::SensorFrame* frame) override;
  double time_s() const override { return time_s_; }
  double period_s() const override { return period_s_; }
  std::optional<drivers::GroundTruth> truth() const override;
  std::string error() const override { return error_; }
  std::string name() const override { return "replay"; }
  std::size_t rows_played() const { return next_; }

 private:
  RouteLog log_;
  double wheel_base_m_;
  double period_s_ = 0.1;  // median row spacing
  double time_s_ = 0.0;
  std::size_t next_ = 0;
  nav::OdometrySample odometry_;
  nav::MagnetometerSample magnetometer_;
  std::string error_;
};

}  // namespace magnav::replay

#pragma once
// A RobotDriver that plays a route log (format v1) back as sensor frames, one row per cycle:
// wheel odometry increments (from odom_m and heading_rad, split over a nominal wheel base) and
// the magnetometer sample. A recorded log cannot be steered: commands are ignored, and the
// frames carry no LIDAR scan (route logs hold g = (gl, gr), not raw scans). Ground truth is the
// log's truth_along_m where present (no true pose: NaN). Called from the control-loop thread only.
//
// Playback kContinuous plays one row per cycle whatever the command (the CLI, tests).
// kWhileCommanded is the supervisor's: the recording moves on only while the supervisor commands
// motion (v > 0); while it commands a stop (idle before a run, paused, e-stopped, an obstacle
// stop) the robot holds at the current row: the clock advances by one period per cycle with zero
// odometry increments and the same magnetometer reading, and the rows after it are shifted by
// the time held, so stamps always increase.
#include <string>

#include "server/drivers/replay/route_log.h"
#include "server/drivers/robot_driver.h"

namespace magnav::replay {

// Negates theta_y on every row: for logs whose azimuth is clockwise (a compass bearing, or the
// field's direction in the sensor frame) while format v1 says counter-clockwise.
void flip_azimuth_sense(RouteLog* log);

class RouteLogDriver : public drivers::RobotDriver {
 public:
  enum class Playback { kContinuous, kWhileCommanded };
  RouteLogDriver(RouteLog log, double wheel_base_m, Playback playback = Playback::kContinuous);
  bool cycle(const nav::Command& cmd, nav::SensorFrame* frame) override;
  double time_s() const override { return time_s_; }
  double period_s() const override { return period_s_; }
  std::optional<drivers::GroundTruth> truth() const override;
  std::string error() const override { return error_; }
  bool finished() const override { return finished_; }
  std::string name() const override { return "replay"; }
  std::size_t rows_played() const { return next_; }
  std::size_t row_count() const { return log_.rows.size(); }
  double time_held_s() const { return held_s_; }

 private:
  RouteLog log_;
  double wheel_base_m_;
  Playback playback_;
  double held_s_ = 0.0;  // time spent holding, added to the stamps of the rows after
  double period_s_ = 0.1;  // median row spacing
  double time_s_ = 0.0;
  std::size_t next_ = 0;
  nav::OdometrySample odometry_;
  nav::MagnetometerSample magnetometer_;
  std::string error_;
  bool finished_ = false;
};

}  // namespace magnav::replay

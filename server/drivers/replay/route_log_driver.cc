#include "server/drivers/replay/route_log_driver.h"

#include <algorithm>
#include <cmath>
#include <vector>

namespace magnav::replay {

void flip_azimuth_sense(RouteLog* log) {
  for (RouteLogRow& row : log->rows) row.theta_y_rad = std::remainder(-row.theta_y_rad, 2.0 * M_PI);
}

RouteLogDriver::RouteLogDriver(RouteLog log, double wheel_base_m, Playback playback)
    : log_(std::move(log)), wheel_base_m_(wheel_base_m), playback_(playback) {
  std::vector<double> dt;
  for (std::size_t i = 1; i < log_.rows.size(); ++i) dt.push_back(log_.rows[i].t_s - log_.rows[i - 1].t_s);
  if (!dt.empty()) {
    std::nth_element(dt.begin(), dt.begin() + static_cast<long>(dt.size() / 2), dt.end());
    period_s_ = dt[dt.size() / 2];
  }
  if (!log_.rows.empty()) time_s_ = log_.rows.front().t_s;
  if (!(period_s_ > 0.0)) period_s_ = 0.1;
  if (!(wheel_base_m_ > 0.0)) error_ = "wheel base must be positive";
}

bool RouteLogDriver::cycle(const nav::Command& cmd, nav::SensorFrame* frame) {
  // The command's omega is ignored: a recording cannot be steered.
  if (!error_.empty()) return false;
  if (next_ > 0 && playback_ == Playback::kWhileCommanded && !(cmd.v_mps > 0.0)) {
    // Hold: the robot stands at the last row played.
    held_s_ += period_s_;
    time_s_ += period_s_;
    odometry_ = {time_s_, 0.0, 0.0};
    magnetometer_.stamp_s = time_s_;
    *frame = nav::SensorFrame{};
    frame->stamp_s = time_s_;
    frame->odometry = &odometry_;
    frame->magnetometer = &magnetometer_;
    return true;
  }
  if (next_ >= log_.rows.size()) {
    error_ = "end of the recording " + log_.source + " (" + std::to_string(log_.rows.size()) +
             " rows)";
    finished_ = true;
    return false;
  }
  const RouteLogRow& row = log_.rows[next_];
  const double stamp = row.t_s + held_s_;
  double ds = 0.0, dtheta = 0.0;
  if (next_ > 0) {
    const RouteLogRow& prev = log_.rows[next_ - 1];
    ds = row.odom_m - prev.odom_m;
    dtheta = std::remainder(row.heading_rad - prev.heading_rad, 2.0 * M_PI);
  }
  // Differential drive: ds = (l + r) / 2, dtheta = (r - l) / b.
  odometry_ = {stamp, ds - 0.5 * wheel_base_m_ * dtheta, ds + 0.5 * wheel_base_m_ * dtheta};
  magnetometer_ = {stamp, row.bz_gauss, row.theta_y_rad};
  *frame = nav::SensorFrame{};
  frame->stamp_s = stamp;
  frame->odometry = &odometry_;
  frame->magnetometer = &magnetometer_;
  time_s_ = stamp;
  ++next_;
  return true;
}

std::optional<drivers::GroundTruth> RouteLogDriver::truth() const {
  if (next_ == 0) return std::nullopt;
  const RouteLogRow& row = log_.rows[next_ - 1];
  if (std::isnan(row.truth_along_m)) return std::nullopt;
  drivers::GroundTruth t;
  t.stamp_s = time_s_;
  t.pose = {nav::kNaN, nav::kNaN, nav::kNaN};
  t.along_m = row.truth_along_m;
  return t;
}

}  // namespace magnav::replay

#include "server/drivers/replay/route_log_driver.h"

#include <algorithm>
#include <cmath>
#include <vector>

namespace magnav::replay {

RouteLogDriver::RouteLogDriver(RouteLog log, double wheel_base_m)
    : log_(std::move(log)), wheel_base_m_(wheel_base_m) {
  std::vector<double> dt;
  for (std::size_t i = 1; i < log_.rows.size(); ++i) dt.push_back(log_.rows[i].t_s - log_.rows[i - 1].t_s);
  if (!dt.empty()) {
    std::nth_element(dt.begin(), dt.begin() + static_cast<long>(dt.size() / 2), dt.end());
    period_s_ = dt[dt.size() / 2];
  }
  if (!log_.rows.empty()) time_s_ = log_.rows.front().t_s;
  if (!(wheel_base_m_ > 0.0)) error_ = "wheel base must be positive";
}

bool RouteLogDriver::cycle(const nav::Command& /*cmd: a recording cannot be steered*/,
                           nav::SensorFrame* frame) {
  if (!error_.empty() || next_ >= log_.rows.size()) return false;
  const RouteLogRow& row = log_.rows[next_];
  double ds = 0.0, dtheta = 0.0;
  if (next_ > 0) {
    const RouteLogRow& prev = log_.rows[next_ - 1];
    ds = row.odom_m - prev.odom_m;
    dtheta = std::remainder(row.heading_rad - prev.heading_rad, 2.0 * M_PI);
  }
  // Differential drive: ds = (l + r) / 2, dtheta = (r - l) / b.
  odometry_ = {row.t_s, ds - 0.5 * wheel_base_m_ * dtheta, ds + 0.5 * wheel_base_m_ * dtheta};
  magnetometer_ = {row.t_s, row.bz_gauss, row.theta_y_rad};
  *frame = nav::SensorFrame{};
  frame->stamp_s = row.t_s;
  frame->odometry = &odometry_;
  frame->magnetometer = &magnetometer_;
  time_s_ = row.t_s;
  ++next_;
  return true;
}

std::optional<drivers::GroundTruth> RouteLogDriver::truth() const {
  if (next_ == 0) return std::nullopt;
  const RouteLogRow& row = log_.rows[next_ - 1];
  if (std::isnan(row.truth_along_m)) return std::nullopt;
  drivers::GroundTruth t;
  t.stamp_s = row.t_s;
  t.along_m = row.truth_along_m;
  return t;
}

}  // namespace magnav::replay

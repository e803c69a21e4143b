#include "server/drivers/robot/route_log_writer.h"

#include <cmath>
#include <cstdio>

#include "nav/lateral_windows.h"

namespace magnav::drivers::robot {

namespace {
double wrap(double a) { return std::remainder(a, 2.0 * M_PI); }
std::string field(double v, const char* fmt) {
  if (!std::isfinite(v)) return "";
  char b[48];
  std::snprintf(b, sizeof b, fmt, v);
  return b;
}
}  // namespace

RouteLogWriter::RouteLogWriter(const std::string& path, const std::string& comment, const nav::NavOptions& nav,
                               int flush_rows)
    : out_(path, std::ios::out | std::ios::trunc), nav_(nav), flush_rows_(flush_rows > 0 ? flush_rows : 1) {
  if (!out_) {
    error_ = path + ": cannot open for writing";
    return;
  }
  out_ << "# magnav route log v1; " << comment << "\n"
       << "t_s,odom_m,heading_rad,bz_gauss,theta_y_rad,gl_m,gr_m,truth_along_m\n";
  out_.flush();
  if (!out_) error_ = path + ": write failed";
}

RouteLogWriter::~RouteLogWriter() {
  if (out_.is_open()) out_.flush();
}

void RouteLogWriter::step(const nav::SensorFrame& f) {
  if (!ok()) return;
  if (f.magnetometer && std::isfinite(f.magnetometer->bz_gauss) && std::isfinite(f.magnetometer->theta_y_rad)) {
    mag_ = *f.magnetometer;
    have_mag_ = true;
  }
  if (f.scan && f.scan->ranges_m.size() == f.scan->valid.size() && !f.scan->ranges_m.empty()) {
    const nav::LateralDistances g = nav::compute_lateral_distances(*f.scan, nav_.lateral);
    gl_ = g.left.g_m;
    gr_ = g.right.g_m;
  }
  if (!f.odometry || !std::isfinite(f.odometry->delta_left_m) || !std::isfinite(f.odometry->delta_right_m)) return;
  const double ds = 0.5 * (f.odometry->delta_left_m + f.odometry->delta_right_m);
  heading_ = wrap(heading_ + (f.odometry->delta_right_m - f.odometry->delta_left_m) / nav_.wheel_base_meters);
  travel_ += std::max(ds, 0.0);  // the format's travel never decreases; reversing is not counted
  if (!have_mag_) return;
  const double t = f.stamp_s;
  if (!std::isfinite(t)) return;
  if (!started_) {
    started_ = true;
    t0_ = t;
  }
  if (t - t0_ <= last_t_) return;  // time must increase
  last_t_ = t - t0_;
  out_ << field(last_t_, "%.4f") << ',' << field(travel_, "%.5f") << ',' << field(heading_, "%.6f") << ','
       << field(mag_.bz_gauss, "%.7f") << ',' << field(mag_.theta_y_rad, "%.6f") << ',' << field(gl_, "%.4f") << ','
       << field(gr_, "%.4f") << ",\n";
  if (++rows_ % static_cast<std::uint64_t>(flush_rows_) == 0) out_.flush();
  if (!out_) error_ = "route log: write failed (disk full?)";
}

}  // namespace magnav::drivers::robot

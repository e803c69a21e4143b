#include "server/drivers/replay/route_replay.h"

#include <cmath>

#include "nav/localizer.h"
#include "nav/teach_recorder.h"

namespace magnav::replay {
namespace {

double wrap(double a) { return std::remainder(a, 2.0 * M_PI); }

}  // namespace

ParseResult<nav::RouteMap> teach_route_map(const RouteLog& teach, double spacing_m) {
  using Result = ParseResult<nav::RouteMap>;
  nav::TeachRecorder recorder(spacing_m);
  double x = 0.0, y = 0.0;
  for (std::size_t i = 0; i < teach.rows.size(); ++i) {
    const RouteLogRow& row = teach.rows[i];
    if (i > 0) {
      // Dead reckoning for drawing only: the increment along the mean heading of the interval.
      const RouteLogRow& prev = teach.rows[i - 1];
      const double ds = row.odom_m - prev.odom_m;
      const double mid = prev.heading_rad + 0.5 * wrap(row.heading_rad - prev.heading_rad);
      x += ds * std::cos(mid);
      y += ds * std::sin(mid);
    }
    nav::TeachSample s;
    s.stamp_s = row.t_s;
    s.travel_m = row.odom_m;
    s.theta_rad = row.heading_rad;
    s.x_m = x;
    s.y_m = y;
    s.bz_gauss = row.bz_gauss;
    s.theta_y_rad = row.theta_y_rad;
    s.gl_m = row.gl_m;
    s.gr_m = row.gr_m;
    if (const auto why = recorder.add(s)) {
      return Result::fail(teach.source + ":" + std::to_string(row.line) + ": teach recorder: " +
                          *why);
    }
  }
  nav::RouteMap map = recorder.finish();
  if (const auto why = map.validate()) {
    return Result::fail(teach.source + ": the taught route map is not usable: " + *why);
  }
  return Result::ok(std::move(map));
}

RepeatReport replay_repeat(const nav::RouteMap& map, const RouteLog& repeat,
                           const RepeatOptions& options) {
  RepeatReport report;
  report.route_length_m = map.length_m();
  report.has_truth = repeat.has_truth();
  if (map.empty() || repeat.rows.empty()) return report;
  const double theta0 = map.nearest(options.start_d_m).theta_rad;
  nav::Localizer magnetic(options.localizer, options.bmax_gauss);
  nav::Localizer odometry(options.localizer, options.bmax_gauss);
  magnetic.reset(&map, options.start_d_m, theta0);
  odometry.reset(&map, options.start_d_m, theta0);
  std::vector<double> err, err_odo;
  report.samples.reserve(repeat.rows.size());
  for (std::size_t i = 0; i < repeat.rows.size(); ++i) {
    const RouteLogRow& row = repeat.rows[i];
    if (i > 0) {
      const RouteLogRow& prev = repeat.rows[i - 1];
      const double ds = row.odom_m - prev.odom_m;
      const double dtheta = wrap(row.heading_rad - prev.heading_rad);
      magnetic.predict(ds, dtheta);
      odometry.predict(ds, dtheta);
    }
    magnetic.update_magnetic(row.bz_gauss, row.theta_y_rad);
    const nav::LocalizerEstimate& e = magnetic.estimate();
    RepeatSample s;
    s.line = row.line;
    s.t_s = row.t_s;
    s.truth_along_m = row.truth_along_m;
    s.d_m = e.d_m;
    s.d_sigma_m = e.d_sigma_m;
    s.confidence = e.confidence;
    s.theta_rad = e.theta_rad;
    s.odometry_d_m = odometry.estimate().d_m;
    if (!std::isnan(row.truth_along_m)) {
      s.error_m = s.d_m - row.truth_along_m;
      s.odometry_error_m = s.odometry_d_m - row.truth_along_m;
      err.push_back(s.error_m);
      err_odo.push_back(s.odometry_error_m);
    }
    report.samples.push_back(s);
  }
  report.magnetic = summarize_abs(err);
  report.odometry = summarize_abs(err_odo);
  return report;
}

}  // namespace magnav::replay

#pragma once
// Route logs through the navigation core: the teach log becomes a RouteMap by nav::TeachRecorder,
// the repeat log is localized by nav::Localizer (predict with the odometry increments between
// rows, update_magnetic with bz/theta_y of every row). The same repeat log is also run with the
// magnetic correction off (predict only), for comparison.
#include <vector>

#include "nav/options.h"
#include "nav/route_map.h"
#include "server/drivers/replay/error_stats.h"
#include "server/drivers/replay/parse_result.h"
#include "server/drivers/replay/route_log.h"

namespace magnav::replay {

// Error naming the row that the recorder rejected, or the map's validation failure.
// x/y of the nodes are dead-reckoned from odom_m and heading_rad.
ParseResult<nav::RouteMap> teach_route_map(const RouteLog& teach,
                                           double spacing_m = nav::RouteMap::kDefaultSpacingMeters);

struct RepeatSample {
  int line = 0;
  double t_s = 0.0;
  double truth_along_m = nav::kNaN;
  double d_m = 0.0;             // with magnetic correction
  double d_sigma_m = 0.0;
  double confidence = 0.0;
  double theta_rad = 0.0;
  double odometry_d_m = 0.0;    // magnetic correction off (a second Localizer, predict only)
  double error_m = nav::kNaN;           // d_m - truth
  double odometry_error_m = nav::kNaN;  // odometry_d_m - truth
};

struct RepeatReport {
  std::vector<RepeatSample> samples;
  bool has_truth = false;
  ErrorStats magnetic;   // |d - truth| with the magnetic correction
  ErrorStats odometry;   // the same, odometry only
  double route_length_m = 0.0;
};

struct RepeatOptions {
  nav::LocalizerOptions localizer;
  double bmax_gauss = 1.0;
  double start_d_m = 0.0;  // the repeat starts at this travel distance on the route
};

// The robot starts at start_d_m with the route's heading there.
RepeatReport replay_repeat(const nav::RouteMap& map, const RouteLog& repeat,
                           const RepeatOptions& options);

}  // namespace magnav::replay

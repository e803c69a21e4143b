#pragma once
// Route log format v1 (../shared/data/README.md): one comment line `# magnav route log v1; ...`,
// the header `t_s,odom_m,heading_rad,bz_gauss,theta_y_rad,gl_m,gr_m,truth_along_m`, one row per
// sample. Parsing is strict: a missing or extra column, a value that is not a finite number,
// time that does not increase, odometric travel that decreases, a negative lateral distance
// or an unknown header is an error naming the line. Empty lines are skipped.
#include <istream>
#include <string>
#include <string_view>
#include <vector>

#include "nav/types.h"
#include "server/drivers/replay/parse_result.h"

namespace magnav::replay {

struct RouteLogRow {
  int line = 0;                      // 1-based line number in the source
  double t_s = 0.0;                  // time since the log's start [s]
  double odom_m = 0.0;               // cumulative odometric travel [m]
  double heading_rad = 0.0;          // odometric heading, counter-clockwise [rad]
  double bz_gauss = 0.0;             // vertical field [G]
  double theta_y_rad = 0.0;          // magnetic azimuth, counter-clockwise [rad]
  double gl_m = nav::kNaN;           // left lateral distance [m]; NaN = absent
  double gr_m = nav::kNaN;           // right lateral distance [m]; NaN = absent
  double truth_along_m = nav::kNaN;  // true along-track position [m]; NaN = unknown
};

struct RouteLog {
  std::string source;   // file name (or "<text>") used in messages
  std::string comment;  // the first line without "# "
  std::vector<RouteLogRow> rows;
  bool has_truth() const;  // at least one row has truth_along_m
};

inline constexpr std::string_view kRouteLogHeader =
    "t_s,odom_m,heading_rad,bz_gauss,theta_y_rad,gl_m,gr_m,truth_along_m";
inline constexpr std::string_view kRouteLogMagic = "# magnav route log v1";

// Travel may go backwards by this much between rows (float rounding in a writer) and no more.
inline constexpr double kRouteLogTravelToleranceMeters = 1e-6;

ParseResult<RouteLog> parse_route_log(std::istream& in, std::string_view source);
ParseResult<RouteLog> parse_route_log_text(std::string_view text,
                                           std::string_view source = "<text>");
ParseResult<RouteLog> load_route_log(const std::string& path);

}  // namespace magnav::replay

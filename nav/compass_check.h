#pragma once
// Does the compass turn with the robot? A route taught with a compass whose azimuth turns
// against the odometric heading (a clockwise bearing, or a magnetometer mounted upside down)
// would make the magnetic navigator and MNPC steer the wrong way: e_m = theta_y,n - theta_y,t
// then grows when the robot turns to reduce it. The taught map shows it: over the route's turns
// theta_y,n must change like theta_n (slope about +1; local deviations of the field scatter it
// but do not follow the turns). Checked when a route is taught, imported and driven.
#include <optional>
#include <string>

#include "nav/options.h"
#include "nav/route_map.h"

namespace magnav::nav {

struct CompassSense {
  double turned_rad = 0.0;  // sum of |heading change| over the steps used
  double slope = 0.0;       // least-squares d(theta_y) / d(theta) over those steps
  bool determined = false;  // turned_rad >= options.min_turn_radians
  int steps = 0;            // steps used (turning between min and max_step_turn_radians)
};

// Steps of options.step_meters along the map (about 1 m: long enough that encoder jitter and the
// field's small-scale deviations average out, short enough to resolve a corner); only steps
// that turn between min_step_turn_radians and max_step_turn_radians are used.
CompassSense compass_sense(const RouteMap& map, const CompassCheckOptions& options);

// nullopt when the sense is right or the route turns too little to tell; otherwise the reason,
// naming the slope and how much the route turned.
std::optional<std::string> check_compass_sense(const RouteMap& map,
                                               const CompassCheckOptions& options);

// Why a map cannot be taught, stored or driven: RouteMap::validate(), then the compass check.
std::optional<std::string> check_route(const RouteMap& map, const CompassCheckOptions& options);

}  // namespace magnav::nav

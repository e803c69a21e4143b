#include "nav/compass_check.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "nav/angle_math.h"

namespace magnav::nav {

CompassSense compass_sense(const RouteMap& map, const CompassCheckOptions& options) {
  CompassSense out;
  if (map.size() < 2 || !(map.spacing_m() > 0.0)) return out;
  const std::size_t step = std::max<std::size_t>(
      1, static_cast<std::size_t>(std::lround(options.step_meters / map.spacing_m())));
  const std::vector<RouteNode>& nodes = map.nodes();
  double hh = 0.0, hy = 0.0;
  for (std::size_t i = 0; i + step < nodes.size(); i += step) {
    const double dh = wrap_pi(nodes[i + step].theta_rad - nodes[i].theta_rad);
    if (!(std::abs(dh) >= options.min_step_turn_radians) ||
        !(std::abs(dh) <= options.max_step_turn_radians)) {
      continue;
    }
    const double dy = wrap_pi(nodes[i + step].theta_y_rad - nodes[i].theta_y_rad);
    hh += dh * dh;
    hy += dh * dy;
    out.turned_rad += std::abs(dh);
    ++out.steps;
  }
  out.slope = hh > 0.0 ? hy / hh : 0.0;
  out.determined = out.turned_rad >= options.min_turn_radians && hh > 0.0;
  return out;
}

std::optional<std::string> check_compass_sense(const RouteMap& map,
                                               const CompassCheckOptions& options) {
  const CompassSense s = compass_sense(map, options);
  if (!s.determined || s.slope >= options.min_azimuth_turn_per_heading_turn) return std::nullopt;
  // A negative slope is a compass turning the other way; a slope near zero one that does not
  // follow the turns at all.
  const char* cause = s.slope < 0.0
                          ? "the compass reads clockwise or is mounted upside down"
                          : "the compass does not follow the turns (stuck, disconnected, or a "
                            "field disturbed along the whole route)";
  char buf[400];
  std::snprintf(buf, sizeof buf,
                "the magnetic azimuth does not turn with the robot: d(theta_y)/d(theta) = %.2f "
                "over %.0f deg of turning (expected about +1, at least %.2f); %s, and the "
                "magnetic navigators would steer the wrong way",
                s.slope, s.turned_rad / kDegToRad, options.min_azimuth_turn_per_heading_turn,
                cause);
  return std::string(buf);
}

std::optional<std::string> check_route(const RouteMap& map, const CompassCheckOptions& options) {
  if (auto why = map.validate()) return why;
  return check_compass_sense(map, options);
}

}  // namespace magnav::nav

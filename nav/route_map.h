#pragma once
// The linear magnetic map of method.md §2 (the paper's "database", Table 1): one node every
// 0.10 m of travel along the taught route.
#include <cstddef>
#include <optional>
#include <string>
#include <vector>

namespace magnav::nav {

struct RouteNode {
  double d_m = 0.0;          // travel distance from the route start [m]
  double theta_rad = 0.0;    // odometric heading during teach [rad]
  double bz_gauss = 0.0;     // vertical field [G]
  double theta_y_rad = 0.0;  // magnetic azimuth [rad]
  double gl_m = 0.0;         // left lateral distance [m]; NaN = absent (no return in the window)
  double gr_m = 0.0;         // right lateral distance [m]; NaN = absent
  double x_m = 0.0;          // teach-run odometric position, for drawing the route [m]
  double y_m = 0.0;
};

class RouteMap {
 public:
  static constexpr double kDefaultSpacingMeters = 0.10;

  RouteMap() = default;
  explicit RouteMap(std::vector<RouteNode> nodes, double spacing_m = kDefaultSpacingMeters);

  // Why the map cannot be used, or nullopt when it can: at least two nodes, d starting at 0 and
  // increasing by spacing_m (to 1e-6 m), finite d/theta/bz/theta_y/x/y, gl/gr finite and >= 0 or
  // NaN (absent). Infinity is never valid.
  std::optional<std::string> validate() const;

  const std::vector<RouteNode>& nodes() const { return nodes_; }
  std::size_t size() const { return nodes_.size(); }
  bool empty() const { return nodes_.empty(); }
  double spacing_m() const { return spacing_m_; }
  double length_m() const { return nodes_.empty() ? 0.0 : nodes_.back().d_m; }
  const RouteNode& operator[](std::size_t i) const { return nodes_[i]; }

  // Index of the node nearest to travel distance d_m (clamped to the route). O(1).
  std::size_t nearest_index(double d_m) const;
  const RouteNode& nearest(double d_m) const { return nodes_[nearest_index(d_m)]; }

 private:
  std::vector<RouteNode> nodes_;
  double spacing_m_ = kDefaultSpacingMeters;
};

}  // namespace magnav::nav

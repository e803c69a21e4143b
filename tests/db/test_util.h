#pragma once
// Helpers of the db tests: a fresh directory per test and seeded routes.
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <random>
#include <string>

#include "nav/route_map.h"
#include "nav/types.h"

namespace magnav::db::testing {

// A fresh, empty directory under the build tree, removed by the destructor.
class TempDir {
 public:
  // in_memory_fs: under /dev/shm (tmpfs) when it exists, where fsync costs nothing.
  explicit TempDir(const std::string& tag, bool in_memory_fs = false) {
    static int counter = 0;
    const std::filesystem::path base =
        in_memory_fs && std::filesystem::is_directory("/dev/shm")
            ? std::filesystem::path("/dev/shm") / "magnav-db-test"
            : std::filesystem::path(MAGNAV_BINARY_DIR) / "tmp-db";
    path_ = base / (tag + "-" + std::to_string(::getpid()) + "-" + std::to_string(counter++));
    std::filesystem::remove_all(path_);
    std::filesystem::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  std::string file(const std::string& name) const { return (path_ / name).string(); }

 private:
  std::filesystem::path path_;
};

// A valid route of n nodes at 0.1 m: a gentle curve with a field, some absent g.
inline nav::RouteMap make_route(std::size_t n, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<nav::RouteNode> nodes(n);
  double theta = u(rng), x = 0.0, y = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    nav::RouteNode& node = nodes[i];
    node.d_m = static_cast<double>(i) * 0.1;
    theta += 0.01 * u(rng);
    x += 0.1 * std::cos(theta);
    y += 0.1 * std::sin(theta);
    node.theta_rad = theta;
    node.bz_gauss = 0.35 + 0.05 * u(rng);
    node.theta_y_rad = theta + 0.2 * u(rng);
    node.gl_m = u(rng) > 0.6 ? nav::kNaN : 2.0 + u(rng);
    node.gr_m = u(rng) > 0.6 ? nav::kNaN : 3.0 + u(rng);
    node.x_m = i == 0 ? 0.0 : x;
    node.y_m = i == 0 ? -0.0 : y;  // -0.0 survives as +0.0: the checksum canonicalises it
  }
  return nav::RouteMap(std::move(nodes), 0.1);
}

inline bool same_nodes(const nav::RouteMap& a, const nav::RouteMap& b) {
  if (a.size() != b.size() || a.spacing_m() != b.spacing_m()) return false;
  auto eq = [](double p, double q) { return (std::isnan(p) && std::isnan(q)) || p == q; };
  for (std::size_t i = 0; i < a.size(); ++i) {
    const auto &p = a[i], &q = b[i];
    if (!eq(p.d_m, q.d_m) || !eq(p.theta_rad, q.theta_rad) || !eq(p.bz_gauss, q.bz_gauss) ||
        !eq(p.theta_y_rad, q.theta_y_rad) || !eq(p.gl_m, q.gl_m) || !eq(p.gr_m, q.gr_m) ||
        !eq(p.x_m, q.x_m) || !eq(p.y_m, q.y_m)) {
      return false;
    }
  }
  return true;
}

}  // namespace magnav::db::testing

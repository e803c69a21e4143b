#include "server/cli/serve_robot.h"

#include <cstdio>

#include "server/runtime/robot_backend.h"

namespace magnav::cli {

std::optional<runtime::RobotBackend> robot_backend_for_serve(const std::string& path, const config::Config& cfg,
                                                             std::string* error) {
  try {
    const auto robot = runtime::load_robot_file(path, cfg.server.control_rate_hz);
    if (auto misfit = runtime::check_robot_against_nav(robot, cfg.nav)) {
      *error = path + ": " + *misfit;
      return std::nullopt;
    }
    std::printf("magnav serve: robot '%s' from %s: lidar %s, magnetometer %s, base %s (opened by the control "
                "loop; reopened with backoff when they fail); teach by teleop from the dashboard\n",
                robot.name.c_str(), path.c_str(), robot.lidar.url.c_str(), robot.magnetometer.url.c_str(),
                robot.base.url.c_str());
    return runtime::make_robot_backend(robot);
  } catch (const std::exception& e) {
    *error = e.what();
    return std::nullopt;
  }
}

}  // namespace magnav::cli

#include "server/runtime/replay_backend.h"

#include "server/drivers/replay/route_log_driver.h"

namespace magnav::runtime {

RobotBackend make_replay_backend(std::shared_ptr<const replay::RouteLog> repeat, const std::string& name,
                                 double wheel_base_m) {
  RobotBackend b;
  b.scenario = name;
  b.world_json = "null";
  b.recording = true;
  b.make_driver = [repeat, wheel_base_m](int /*day*/, std::uint64_t /*seed*/) -> std::unique_ptr<drivers::RobotDriver> {
    return std::make_unique<replay::RouteLogDriver>(*repeat, wheel_base_m,
                                                    replay::RouteLogDriver::Playback::kWhileCommanded);
  };
  return b;
}

}  // namespace magnav::runtime

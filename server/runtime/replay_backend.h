#pragma once
// A recorded route log (format v1) as the robot: each run plays the repeat log from its start
// through the same runtime, navigation core, storage and dashboard as the simulator. The
// recording moves on only while the supervisor commands motion and cannot be steered
// (replay::RouteLogDriver, Playback::kWhileCommanded): what the dashboard shows is what the
// navigation core decides on real data. No teach pilot (the teach log is the route), no world
// drawing, truth = the log's truth_along_m.
#include <memory>
#include <string>

#include "server/drivers/replay/route_log.h"
#include "server/runtime/runtime.h"

namespace magnav::runtime {

RobotBackend make_replay_backend(std::shared_ptr<const replay::RouteLog> repeat, const std::string& name,
                                 double wheel_base_m);

}  // namespace magnav::runtime

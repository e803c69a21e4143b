// Teaching a route: start and stop (any thread; the lambdas run on the loop thread), the check
// of a taught map and its end on the loop, the save posted to the run sink.
#include "server/runtime/runtime.h"

#include "db/route_repository.h"
#include "nav/compass_check.h"

namespace magnav::runtime {

std::optional<std::string> Runtime::taught_route_unusable(const nav::RouteMap& map) const {
  return nav::check_route(map, nav_options_.compass_check);
}

void Runtime::finish_teach(std::promise<CommandResult>* reply) {
  (void)reply;
  if (!teacher_) return;
  command_ = {};
  (void)mission_.finish_teach();
  nav::RouteMap map = teacher_->finish();
  teacher_.reset();
  pilot_.reset();
  auto traj = std::move(teach_trajectory_);
  teach_trajectory_.clear();
  const std::string name = teach_name_, description = teach_description_;
  const std::string scenario = backend_.scenario;  // taught in it (the route remembers)
  if (auto err = taught_route_unusable(map)) {
    emit("teach", "error", EventCode::kTeachFailed, "taught route unusable: " + *err, true);
    return;
  }
  emit("teach", "info", EventCode::kTeachDone,
       "taught '" + name + "': " + std::to_string(map.size()) + " nodes", false);
  // Stored by the writer, not here; the outcome comes back as an event.
  auto taught = std::make_shared<std::pair<nav::RouteMap, std::vector<nav::Pose2>>>(std::move(map), std::move(traj));
  sink_.post([this, name, description, scenario, taught] {
    try {
      const auto saved =
          store_.save_route(name, description, taught->first, taught->second, {scenario});
      post_event("teach", "info", EventCode::kRouteStored,
                 "route '" + name + "' stored: id " + std::to_string(saved.route_id) + " v" +
                     std::to_string(saved.version),
                 false);
    } catch (const std::exception& e) {
      post_event("teach", "error", EventCode::kRouteStoreFailed,
                 "taught route '" + name + "' not stored: " + e.what(), true);
    }
  });
}

CommandResult Runtime::start_teach(const std::string& name, const std::string& description) {
  if (name.empty()) return {CommandStatus::kInvalid, "a route name is required"};
  try {
    db::check_route_name(name);  // refused now, not after the whole teach run
  } catch (const db::DbError& e) {
    return {CommandStatus::kUnprocessable, e.what()};
  }
  auto fn = [this, name, description]() -> CommandResult {
    // On the loop thread, which owns backend_.
    if (backend_.recording) {
      return {CommandStatus::kConflict, "the robot is a recording (" + backend_.scenario +
                   "): it cannot be driven to teach; its teach log is the route"};
    }
    if (auto err = mission_.start_teach()) return {CommandStatus::kConflict, *err};
    const Mission before = Mission::kIdle;
    const std::uint64_t seed = next_seed();
    if (backend_.make_driver) {
      driver_ = backend_.make_driver(0, seed);
      driver_ok_ = driver_ != nullptr;
      frame_ = {};  // its pointers belonged to the old driver
      frame_has_scan_ = false;
    }
    pilot_ = backend_.make_teach_pilot ? backend_.make_teach_pilot(seed) : std::nullopt;
    teacher_ = std::make_unique<nav::SensorTeacher>(nav_options_);
    teach_trajectory_.clear();
    teach_name_ = name;
    teach_description_ = description;
    teach_driver_ = pilot_ ? TeachDriver::kPilot : TeachDriver::kNobody;
    has_telemetry_ = false;
    route_.reset();
    command_ = {};
    on_mission_change(before);
    emit("teach", "info", EventCode::kTeachStarted, "teaching '" + name + "'", true);
    publish(true);
    return {CommandStatus::kOk, ""};
  };
  return call(fn);
}

CommandResult Runtime::stop_teach() {
  // The loop hands the map over; this thread stores it (storage may take a while).
  struct Taught {
    nav::RouteMap map;
    std::vector<nav::Pose2> traj;
    std::string name, description, scenario;
  };
  auto taught = std::make_shared<Taught>();
  CommandResult r = call([this, taught]() -> CommandResult {
    if (mission_.state() != Mission::kTeaching || !teacher_) return {CommandStatus::kConflict, "not teaching"};
    const Mission before = mission_.state();
    (void)mission_.finish_teach();
    taught->map = teacher_->finish();
    taught->traj = std::move(teach_trajectory_);
    taught->name = teach_name_;
    taught->description = teach_description_;
    taught->scenario = backend_.scenario;
    teacher_.reset();
    pilot_.reset();
    command_ = {};
    on_mission_change(before);
    if (auto err = taught_route_unusable(taught->map)) {
      emit("teach", "error", EventCode::kTeachFailed, "taught route unusable: " + *err, true);
      publish(true);
      return {CommandStatus::kConflict, "taught route unusable: " + *err};
    }
    emit("teach", "info", EventCode::kTeachDone,
         "taught '" + taught->name + "': " + std::to_string(taught->map.size()) + " nodes", false);
    publish(true);
    return {CommandStatus::kOk, ""};
  });
  if (!r.ok()) return r;
  // On the requesting thread: the loop has handed the map over and drives on.
  try {
    const storage::RouteStore::SavedVersion saved =
        store_.save_route(taught->name, taught->description, taught->map, taught->traj,
                          {taught->scenario});
    r.id = saved.route_id;
    r.version = saved.version;
  } catch (const std::exception& e) {
    post_event("teach", "error", EventCode::kRouteStoreFailed,
               "taught route '" + taught->name + "' not stored: " + e.what(), true);
    throw;
  }
  post_event("teach", "info", EventCode::kRouteStored,
             "route '" + taught->name + "' stored: id " + std::to_string(r.id) + " v" +
                 std::to_string(r.version),
             false);
  return r;
}

}  // namespace magnav::runtime

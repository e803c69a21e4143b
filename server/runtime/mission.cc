#include "server/runtime/mission.h"

namespace magnav::runtime {

std::string_view to_string(Mission m) {
  switch (m) {
    case Mission::kIdle: return "idle";
    case Mission::kTeaching: return "teaching";
    case Mission::kRepeating: return "repeating";
    case Mission::kPaused: return "paused";
    case Mission::kObstacleStop: return "obstacle_stop";
    case Mission::kEstopped: return "estopped";
    case Mission::kDone: return "done";
    case Mission::kFailed: return "failed";
  }
  return "unknown";
}

namespace {
bool at_rest(Mission m) { return m == Mission::kIdle || m == Mission::kDone || m == Mission::kFailed; }
}  // namespace

std::optional<std::string> MissionStateMachine::refuse(std::string_view what) const {
  return std::string(what) + " is not allowed while " + std::string(to_string(state_));
}

std::optional<std::string> MissionStateMachine::start_teach() {
  if (!at_rest(state_)) return refuse("teach/start");
  state_ = Mission::kTeaching;
  teach_active_ = true;
  return std::nullopt;
}

std::optional<std::string> MissionStateMachine::finish_teach() {
  if (state_ != Mission::kTeaching) return refuse("teach/stop");
  state_ = Mission::kIdle;
  teach_active_ = false;
  return std::nullopt;
}

std::optional<std::string> MissionStateMachine::start_run() {
  if (!at_rest(state_)) return refuse("starting a run");
  state_ = Mission::kRepeating;
  run_active_ = true;
  return std::nullopt;
}

std::optional<std::string> MissionStateMachine::pause() {
  if (state_ != Mission::kRepeating && state_ != Mission::kObstacleStop) return refuse("pause");
  state_ = Mission::kPaused;
  return std::nullopt;
}

std::optional<std::string> MissionStateMachine::resume() {
  if (state_ != Mission::kPaused) return refuse("resume");
  state_ = Mission::kRepeating;
  return std::nullopt;
}

std::optional<std::string> MissionStateMachine::stop() {
  if (state_ == Mission::kRepeating || state_ == Mission::kPaused ||
      state_ == Mission::kObstacleStop || state_ == Mission::kTeaching) {
    state_ = Mission::kIdle;
    run_active_ = false;
    teach_active_ = false;
    return std::nullopt;
  }
  return refuse("stop");
}

void MissionStateMachine::estop() { state_ = Mission::kEstopped; }

std::optional<std::string> MissionStateMachine::release(Mission to) {
  if (state_ != Mission::kEstopped) return refuse("release");
  if (to == Mission::kPaused) {
    if (!run_active_) return std::string("release to paused needs an active run");
    state_ = Mission::kPaused;
    return std::nullopt;
  }
  if (to == Mission::kIdle) {
    state_ = Mission::kIdle;
    run_active_ = false;
    teach_active_ = false;
    return std::nullopt;
  }
  return std::string("release goes to idle or paused");
}

void MissionStateMachine::obstacle(bool present) {
  if (present && state_ == Mission::kRepeating) state_ = Mission::kObstacleStop;
  if (!present && state_ == Mission::kObstacleStop) state_ = Mission::kRepeating;
}

void MissionStateMachine::finish_run(bool success) {
  if (state_ != Mission::kRepeating && state_ != Mission::kObstacleStop &&
      state_ != Mission::kPaused)
    return;
  state_ = success ? Mission::kDone : Mission::kFailed;
  run_active_ = false;
}

}  // namespace magnav::runtime

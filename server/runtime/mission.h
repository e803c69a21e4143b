#pragma once
// The mission state machine (issue 8), pure and single-threaded: the runtime's control-loop
// thread owns the only instance, so it is the one source of truth for the robot's state.
//
//   idle/done/failed --start_teach--> teaching --finish_teach/stop--> idle
//   idle/done/failed --start_run--> repeating <--obstacle--> obstacle_stop
//   repeating/obstacle_stop --pause--> paused --resume--> repeating
//   repeating/obstacle_stop --finish_run--> done | failed
//   repeating/paused/obstacle_stop/teaching --stop--> idle
//   ANY --estop--> estopped --release(idle|paused)--> idle | paused   (paused only with a run)
// Nothing but release() leaves estopped; obstacle and finish events are ignored there.
#include <optional>
#include <string>
#include <string_view>

namespace magnav::runtime {

enum class Mission { kIdle, kTeaching, kRepeating, kPaused, kObstacleStop, kEstopped, kDone, kFailed };

std::string_view to_string(Mission m);

class MissionStateMachine {
 public:
  // Each returns nullopt on success or why the transition is refused (-> HTTP 409).
  std::optional<std::string> start_teach();
  std::optional<std::string> finish_teach();
  std::optional<std::string> start_run();
  std::optional<std::string> pause();
  std::optional<std::string> resume();
  std::optional<std::string> stop();
  void estop();  // always succeeds; idempotent
  std::optional<std::string> release(Mission to);
  // Reports of the core while a run is active; ignored in any other state.
  void obstacle(bool present);
  void finish_run(bool success);

  Mission state() const { return state_; }
  bool run_active() const { return run_active_; }      // a run exists (also when estopped)
  bool teach_active() const { return teach_active_; }
  bool robot_may_move() const { return state_ == Mission::kRepeating || state_ == Mission::kTeaching; }

 private:
  std::optional<std::string> refuse(std::string_view what) const;
  Mission state_ = Mission::kIdle;
  bool run_active_ = false;
  bool teach_active_ = false;
};

}  // namespace magnav::runtime

// The loop thread's cycle (driver step, NavigationCore::step, the mission, the run's recorder),
// events and publications. Pacing and the command queue: runtime_pacing.cc.
#include "server/runtime/runtime.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "db/route_repository.h"
#include "server/runtime/unix_time.h"

namespace magnav::runtime {

namespace {

std::string winner_name(std::uint8_t w) {
  if (w == nav::kNoWinner) return "none";
  return std::string(nav::to_string(static_cast<nav::NavigatorId>(w)));
}

}  // namespace

void Runtime::post_event(std::string id, std::string severity, EventCode code, std::string text,
                         bool active) {
  PostedEvent e{std::move(id), std::move(severity), code, std::move(text), active};
  {
    std::lock_guard lock(mutex_);
    posted_events_.push_back(std::move(e));
  }
  notify_loop();
}

void Runtime::emit_posted_events() {
  std::vector<PostedEvent> events;
  {
    std::lock_guard lock(mutex_);
    events.swap(posted_events_);
  }
  for (const auto& e : events) emit(e.id, e.severity, e.code, e.text, e.active);
}

void Runtime::report_dropped_samples() {
  // At most once per wall second while samples are being dropped.
  const std::uint64_t dropped = sink_.samples_dropped();
  if (dropped == drops_reported_) return;
  const double wall = clock_.now_s();
  if (wall - drops_reported_wall_s_ < 1.0) return;
  emit("storage_queue", "warning", EventCode::kSamplesDropped,
       std::to_string(dropped - drops_reported_) + " telemetry samples dropped (storage queue full; " +
           std::to_string(dropped) + " in total): the robot drives on, the stored run has gaps",
       false);
  drops_reported_ = dropped;
  drops_reported_wall_s_ = wall;
}

// The cycle as named phases: the guards, reading the input (the driver's cycle sends the
// previous command and fills the frame), the mission's step (the core step of a repeat run, the
// teacher, teleop), the command out, the mission's change announced, the publication. Nothing
// here allocates beyond what the phases did before they were split out (RT path).
void Runtime::cycle() {
  emit_posted_events();
  report_dropped_samples();
  const Mission before = mission_.state();
  guard_command();
  if (!driver_ || !driver_ok_) {
    publish(false);
    return;
  }
  if (!read_input()) {
    on_driver_ended(before);
    return;
  }
  step_mission(driver_->truth(), read_teleop());
  if (mission_.state() == Mission::kEstopped) command_ = {};
  send_cycle_command();
  if (before != mission_.state()) on_mission_change(before);
  publish(before != mission_.state());
}

void Runtime::guard_command() {
  // Final guard: whatever was decided last cycle, nothing moves unless the mission allows it.
  if (!mission_.robot_may_move() && mission_.state() != Mission::kIdle) command_ = {};
  if (mission_.state() == Mission::kEstopped) command_ = {};
}

bool Runtime::read_input() {
  driver_ok_ = driver_->cycle(command_, &frame_);
  if (!driver_ok_) return false;
  if (frame_.scan) frame_has_scan_ = true;
  check_device_faults();
  return true;
}

void Runtime::on_driver_ended(Mission before) {
  command_ = {};
  const std::string why = driver_->error().empty() ? "driver ended" : driver_->error();
  // A recording played to its end is no failure of the robot: the run is cut off before the
  // route end (outcome interrupted, an info event recording_ended, the mission back to idle);
  // a new run plays it again.
  const bool finished = driver_->finished();
  if (finished) {
    emit("driver", "info", EventCode::kRecordingEnded, why, false);
  } else {
    emit("driver", "error", EventCode::kDriverFailed, why, true);
  }
  if (run_ && finished) {
    (void)mission_.stop();
    end_run("interrupted");
  } else if (run_) {
    mission_.finish_run(false);
    end_run("failed");
  } else if (mission_.teach_active()) {
    (void)mission_.stop();
    teacher_.reset();
  }
  if (before != mission_.state()) on_mission_change(before);
  publish(true);
}

Runtime::TeleopInput Runtime::read_teleop() const {
  const double wall = clock_.now_s();
  std::lock_guard lock(mutex_);
  return {teleop_, wall - teleop_wall_s_ <= options_.teleop_deadman_seconds};
}

void Runtime::step_mission(const std::optional<drivers::GroundTruth>& truth,
                           const TeleopInput& teleop) {
  switch (mission_.state()) {
    case Mission::kTeaching:
      teach_step(truth, teleop);
      break;
    case Mission::kRepeating:
    case Mission::kPaused:
    case Mission::kObstacleStop:
      repeat_step(truth);
      break;
    case Mission::kIdle:
    case Mission::kDone:
    case Mission::kFailed:
      command_ = teleop.fresh && mission_.state() == Mission::kIdle ? teleop.command : nav::Command{};
      break;
    case Mission::kEstopped:
      command_ = {};
      break;
  }
}

void Runtime::teach_step(const std::optional<drivers::GroundTruth>& truth,
                         const TeleopInput& teleop) {
  if (truth && truth->collided) {
    abort_teach_on_collision(*truth);
    return;
  }
  if (teacher_) {
    if (auto err = teacher_->step(frame_))
      emit("teach", "warning", EventCode::kTeachSampleRejected, *err, true);
    if (truth && teacher_->recorder().node_count() > teach_trajectory_.size())
      teach_trajectory_.push_back(truth->pose);
  }
  teach_driver_ = teleop.fresh     ? TeachDriver::kTeleop
                  : pilot_ && truth ? TeachDriver::kPilot : TeachDriver::kNobody;
  if (teleop.fresh) {
    command_ = teleop.command;
  } else if (pilot_ && truth) {
    command_ = pilot_->command(*truth);
    if (pilot_->done()) finish_teach(nullptr);  // stops the robot
  } else {
    command_ = {};
  }
}

void Runtime::abort_teach_on_collision(const drivers::GroundTruth& truth) {
  // Driven into something (pilot or teleop): the wheels slip on and the recording would
  // count travel that never happened. Nothing is stored; the robot stops.
  // (The mission change is announced at the end of the cycle, as for any other.)
  (void)mission_.finish_teach();
  teacher_.reset();
  pilot_.reset();
  teach_trajectory_.clear();
  command_ = {};
  char where[96];
  std::snprintf(where, sizeof where, "(%.2f, %.2f)", truth.pose.x_m, truth.pose.y_m);
  emit("teach", "error", EventCode::kTeachFailed,
       std::string("teach stopped: the robot drove into something at ") + where +
           "; nothing stored",
       true);
}

void Runtime::repeat_step(const std::optional<drivers::GroundTruth>& truth) {
  if (!core_) return;
  const nav::Telemetry& tel = core_->step(frame_);
  telemetry_ = tel;
  has_telemetry_ = true;
  mission_.obstacle(tel.stop == nav::StopReason::kObstacle);
  check_obstacle_stall(tel);
  command_ = mission_.state() == Mission::kRepeating ? tel.command : nav::Command{};
  record_telemetry(tel, truth);
  tap_scan(tel);
  if (truth) account_truth(*truth);
  end_run_at_route_end(tel);
}

void Runtime::tap_scan(const nav::Telemetry& tel) {
  if (!scan_tap_ || !run_ || !frame_.scan) return;
  ScanTapItem item;
  item.run_id = run_->id;
  item.t_s = driver_->time_s();
  item.scan = *frame_.scan;
  item.estimate = tel.pose_estimate;
  scan_tap_(std::move(item));
}

void Runtime::account_truth(const drivers::GroundTruth& truth) {
  if (std::isfinite(truth.lateral_error_m)) {
    lateral_error_sum_ += std::abs(truth.lateral_error_m);
    ++lateral_error_count_;
    stats_.mean_abs_lateral_error_m = lateral_error_sum_ / static_cast<double>(lateral_error_count_);
    stats_.max_abs_lateral_error_m =
        std::isfinite(stats_.max_abs_lateral_error_m)
            ? std::max(stats_.max_abs_lateral_error_m, std::abs(truth.lateral_error_m))
            : std::abs(truth.lateral_error_m);
  }
  if (truth.collided) emit("collision", "critical", EventCode::kCollision, "the robot touched an object", true);
}

void Runtime::end_run_at_route_end(const nav::Telemetry& tel) {
  if (tel.done || tel.stop == nav::StopReason::kRouteEnd) {
    command_ = {};
    mission_.finish_run(true);
    end_run("done");
  } else if (tel.stop == nav::StopReason::kInvalidRoute) {
    command_ = {};
    mission_.finish_run(false);
    end_run("failed");
  }
}

void Runtime::record_telemetry(const nav::Telemetry& tel,
                               const std::optional<drivers::GroundTruth>& truth) {
  // Switches, drive shares and obstacle stops by the demo's rules (nav/run_counts.h).
  counter_.add(tel, command_, driver_ ? driver_->period_s() : 0.0, tel.odometry_d_m - stats_.distance_m);
  stats_.switches = counter_.counts().switches;
  stats_.obstacle_stops = counter_.counts().obstacle_stops;
  for (std::size_t i = 0; i < stats_.drive_share.size(); ++i) stats_.drive_share[i] = counter_.counts().time_share(i);
  stats_.distance_m = tel.odometry_d_m;
  stats_.duration_s = tel.stamp_s - run_start_t_s_;
  if (!run_ || !recorder_) return;
  // The one recording path: the telemetry itself, and the truth, to the run sink.
  db::GroundTruth g;
  if (truth) {
    g.x_m = truth->pose.x_m;
    g.y_m = truth->pose.y_m;
    g.theta_rad = truth->pose.theta_rad;
    g.lateral_error_m = truth->lateral_error_m;
    g.along_m = truth->along_m;
  }
  recorder_->observe(tel, truth ? &g : nullptr, &command_);
  samples_enqueued_.store(samples_offered_before_ + static_cast<std::uint64_t>(recorder_->samples_taken()));
  // The operator's winner_changed events: changes of the winner while not paused.
  if (tel.winner != last_winner_ && mission_.state() != Mission::kPaused) {
    if (last_winner_ != nav::kNoWinner || tel.winner != nav::kNoWinner) {
      emit("navigator", "info", EventCode::kWinnerChanged,
           winner_name(last_winner_) + " -> " + winner_name(tel.winner) + " (" +
               db::transition_reason(last_winner_, tel) + ")",
           true);
    }
    last_winner_ = tel.winner;
  }
}

void Runtime::check_device_faults() {
  for (const drivers::DeviceState& d : driver_->devices()) {
    std::string& known = device_faults_[d.name];
    if (d.fault == known) continue;
    // The base carries the odometry: without it nothing can drive and the robot is stopped.
    if (!d.fault.empty())
      emit("device:" + d.name, d.name == "base" ? "critical" : "warning", EventCode::kDeviceFault,
           d.name == "base" ? d.fault + ": the robot is stopped" : d.fault, true);
    else
      emit("device:" + d.name, "info", EventCode::kDeviceFault, d.name + " " + d.url + ": delivering again", false);
    known = d.fault;
  }
}

void Runtime::check_obstacle_stall(const nav::Telemetry& tel) {
  const double t = driver_ ? driver_->time_s() : 0.0;
  if (mission_.state() != Mission::kObstacleStop) {
    obstacle_since_t_s_ = -1.0;
    if (mission_.state() == Mission::kRepeating)
      for (std::size_t i = 0; i < nav::kNavigatorCount; ++i) eligible_last_[i] = tel.navigators[i].eligible;
    return;
  }
  if (obstacle_since_t_s_ < 0) {
    obstacle_since_t_s_ = t;
    eligible_before_obstacle_ = eligible_last_;
    return;
  }
  const double waited = t - obstacle_since_t_s_;
  if (options_.obstacle_stall_alert_seconds <= 0 || waited < options_.obstacle_stall_alert_seconds) return;
  // Waited long enough: nobody is told by an obstacle stop that never ends. Pause the run so that
  // nothing but the operator's resume moves the robot on, and say why.
  if (mission_.pause()) return;  // refused: not in a state that pauses (cannot happen here)
  obstacle_since_t_s_ = -1.0;
  command_ = {};
  std::string eligible;
  for (std::size_t i = 0; i < nav::kNavigatorCount; ++i)
    if (eligible_before_obstacle_[i])
      eligible += (eligible.empty() ? "" : ", ") + std::string(nav::to_string(static_cast<nav::NavigatorId>(i)));
  char text[512];
  std::snprintf(text, sizeof text,
                "stalled: an obstacle has stood in the stop box for %.0f s at d = %.1f m (nearest return %.2f m ahead, "
                "%d points in the box); eligible before the stop: %s. The run is paused: look, clear the path, "
                "then Resume",
                waited, tel.d_m, tel.obstacle_distance_m, tel.obstacle_points, eligible.empty() ? "none" : eligible.c_str());
  stall_active_ = true;
  emit("stall", "error", EventCode::kObstacleStall, text, true);
}

void Runtime::on_mission_change(Mission before) {
  const Mission now = mission_.state();
  mission_estopped_ = now == Mission::kEstopped;
  if (stall_active_ && before == Mission::kPaused && now != Mission::kEstopped) {
    stall_active_ = false;
    emit("stall", "error", EventCode::kObstacleStall,
         now == Mission::kRepeating ? "resumed by the operator" : "the run ended", false);
  }
  emit("mission", "info", EventCode::kMission, std::string(to_string(before)) + " -> " + std::string(to_string(now)), true);
  if (now == Mission::kObstacleStop) {
    emit("obstacle", "warning", EventCode::kObstacleStop, "obstacle in the stop box: waiting", true);
  } else if (before == Mission::kObstacleStop) {
    emit("obstacle", "warning", EventCode::kObstacleStop,
         now == Mission::kPaused ? "obstacle stop ended: the run is paused" : "obstacle cleared", false);
  }
  if (now == Mission::kEstopped) emit("estop", "critical", EventCode::kEstop, "emergency stop: release to continue", true);
  if (before == Mission::kEstopped) emit("estop", "critical", EventCode::kEstop, "released", false);
}

void Runtime::end_run(const std::string& outcome) {
  if (!run_) return;
  if (stall_active_) {
    stall_active_ = false;
    emit("stall", "error", EventCode::kObstacleStall, "the run ended", false);
  }
  obstacle_since_t_s_ = -1.0;
  const std::int64_t id = run_->id;
  const storage::RunStats stats = stats_;
  const double ended = detail::unix_now();
  // After the run's samples, on the writer: no SQLite on this thread.
  storage::RouteStore* store = &store_;
  sink_.post([store, id, ended, outcome, stats] { store->finish_run(id, ended, outcome, stats); });
  emit("run", outcome == "done" ? "info" : "warning",
       run_end_code(outcome).value_or(EventCode::kRunInterrupted),
       "run " + std::to_string(id) + " " + outcome, false);
  if (scan_tap_) {
    ScanTapItem item;
    item.run_id = id;
    item.t_s = driver_ ? driver_->time_s() : 0.0;
    item.run_ended = true;
    item.outcome = outcome;
    scan_tap_(std::move(item));
  }
  if (recorder_) samples_offered_before_ += static_cast<std::uint64_t>(recorder_->samples_taken());
  recorder_.reset();
  run_.reset();
}


void Runtime::emit(const std::string& id, const std::string& severity, EventCode event_code,
                   const std::string& text, bool active) {
  const std::string code(to_string(event_code));
  Event e;
  e.seq = ++event_seq_;
  e.row.t_s = driver_ ? driver_->time_s() : 0;
  e.row.id = id;
  e.row.severity = severity;
  e.row.code = code;
  e.row.text = text;
  e.row.active = active;
  pending_events_.push_back(e);
  {
    std::lock_guard lock(mutex_);
    std::erase_if(active_events_, [&](const Event& a) { return a.row.id == id; });
    if (active) active_events_.push_back(e);
  }
  if (run_) {
    db::Event d;
    d.run_id = run_->id;
    d.t_s = e.row.t_s;
    d.severity = db::parse_severity(severity);
    d.code = code;
    d.text = active ? text : text + " (cleared)";
    sink_.record_event(std::move(d));
  }
}

void Runtime::publish(bool force) {
  const double wall = clock_.now_s();
  if (!force && pending_events_.empty() && options_.publish_rate_hz > 0 &&
      wall - last_publish_wall_s_ < 0.8 / options_.publish_rate_hz)
    return;
  last_publish_wall_s_ = wall;
  auto s = std::make_shared<Snapshot>();
  s->seq = ++publish_seq_;
  s->t_s = driver_ ? driver_->time_s() : 0;
  s->published_unix_s = detail::unix_now();
  s->mission = mission_.state();
  s->driver = driver_ ? driver_->name() : "none";
  s->scenario = backend_.scenario;
  s->route = route_;
  s->run = run_;
  s->command = command_;
  s->has_telemetry = has_telemetry_;
  s->telemetry = telemetry_;
  if (driver_) s->truth = driver_->truth();
  if (driver_) s->devices = driver_->devices();
  s->stats = stats_;
  if (teacher_) {
    s->teach_nodes = teacher_->recorder().node_count();
    s->teach_travel_m = teacher_->recorder().travel_m();
    s->teach_pose = teacher_->pose();
  }
  if (s->mission == Mission::kTeaching) s->teach_driver = teach_driver_;
  if (frame_has_scan_ && frame_.scan) {
    s->has_scan = true;
    s->scan = *frame_.scan;
  }
  frame_has_scan_ = false;
  s->events = std::move(pending_events_);
  pending_events_.clear();
  std::shared_ptr<const Snapshot> snap = std::move(s);
  {
    std::lock_guard lock(mutex_);
    latest_ = snap;
    ++metrics_.publications;
  }
  if (publish_hook_) publish_hook_(snap);
}

}  // namespace magnav::runtime

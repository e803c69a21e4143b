// The commands other than teaching (any thread; the lambdas run on the loop thread): runs,
// pause/resume/stop, e-stop and its latch, release, teleop, the backend.
#include "server/runtime/runtime.h"

#include <algorithm>
#include <cmath>

#include "db/route_repository.h"
#include "server/runtime/unix_time.h"

namespace magnav::runtime {

// What a run needs, made ready on the requesting thread before the loop takes it.
struct Runtime::PreparedRun {
  std::shared_ptr<nav::NavigationCore> core;  // the route set, the method chosen
  RouteRef ref;
  std::vector<nav::Pose2> reference;  // the true taught path, or else the route's nodes
};

CommandResult Runtime::start_run(const RunRequest& req) {
  PreparedRun prepared;
  if (auto refused = prepare_run(req, prepared)) return *refused;
  // The run's row is created here, on the requesting thread, before the command reaches the
  // loop; a run the loop refuses (or never takes) is discarded again.
  const storage::RunInfo run = new_run_row(req, prepared.ref);
  const std::int64_t id = store_.create_run(run);
  struct Handover {
    std::mutex mutex;
    bool taken = false, cancelled = false;
  };
  auto handover = std::make_shared<Handover>();
  CommandResult result = call([this, req, prepared, id, run, handover]() mutable -> CommandResult {
    {
      std::lock_guard lock(handover->mutex);
      if (handover->cancelled) return {CommandStatus::kUnavailable, "the control loop did not answer in time"};
      handover->taken = true;
    }
    return begin_run(req, prepared, id, run);
  });
  if (!result.ok()) {
    bool discard = true;
    {
      std::lock_guard lock(handover->mutex);
      if (!handover->taken) handover->cancelled = true;
      // Taken but the answer came too late: the loop may be running it; leave it to end_run.
      else if (result.status == CommandStatus::kUnavailable) discard = false;
    }
    if (discard) store_.discard_run(id);
  }
  return result;
}

std::optional<CommandResult> Runtime::prepare_run(const RunRequest& req, PreparedRun& out) {
  auto info = store_.get_route(req.route_id);
  if (!info) return CommandResult{CommandStatus::kNotFound, "no route " + std::to_string(req.route_id)};
  const int version = req.version > 0 ? req.version : info->latest_version;
  if (version <= 0) return CommandResult{CommandStatus::kConflict, "route " + std::to_string(req.route_id) + " has no version"};
  auto map = store_.load_version(req.route_id, version);
  if (!map) return CommandResult{CommandStatus::kNotFound, "route " + std::to_string(req.route_id) + " has no version " + std::to_string(version)};
  auto shared_map = std::make_shared<const nav::RouteMap>(std::move(*map));
  out.reference = store_.load_trajectory(req.route_id, version);
  if (out.reference.empty())
    for (const auto& n : shared_map->nodes()) out.reference.push_back({n.x_m, n.y_m, n.theta_rad});
  nav::NavOptions opts = nav_options_;
  if (req.speed_mps) opts.control.speed_mps = *req.speed_mps;
  out.core = std::make_shared<nav::NavigationCore>(opts);
  if (auto err = out.core->set_route(shared_map)) return CommandResult{CommandStatus::kUnprocessable, "route unusable: " + *err};
  out.core->set_method(req.method);
  out.ref = RouteRef{info->id, info->name, version, shared_map->length_m()};
  return std::nullopt;
}

storage::RunInfo Runtime::new_run_row(const RunRequest& req, const RouteRef& ref) {
  storage::RunInfo run;
  run.route_id = ref.id;
  run.version = ref.version;
  run.method = std::string(nav::to_string(req.method));
  run.started_unix_s = detail::unix_now();
  run.outcome = "running";
  run.seed = req.seed ? *req.seed : next_seed();
  run.day = req.day;  // recorded with the seed: a comparison names both
  run.scenario = scenario();
  return run;
}

CommandResult Runtime::begin_run(const RunRequest& req, PreparedRun& prepared, std::int64_t id,
                                 const storage::RunInfo& run) {
  if (mission_.state() == Mission::kEstopped) return {CommandStatus::kConflict, "e-stopped: release first"};
  if (auto err = mission_.start_run()) return {CommandStatus::kConflict, *err};
  const Mission before = Mission::kIdle;
  const std::uint64_t seed = run.seed;
  if (backend_.make_driver) {
    driver_ = backend_.make_driver(req.day, seed);
    driver_ok_ = driver_ != nullptr;
    frame_ = {};  // its pointers belonged to the old driver
    frame_has_scan_ = false;
  }
  if (driver_ && backend_.prepare_repeat) backend_.prepare_repeat(*driver_, prepared.reference);
  core_ = std::move(prepared.core);
  const double t0 = driver_ ? driver_->time_s() : 0.0;
  core_->start(t0);
  run_ = RunRef{id, run.method};
  recorder_ = std::make_unique<db::RunRecorder>(sink_, id, options_.sample_rate_hz);
  route_ = prepared.ref;
  stats_ = {};
  lateral_error_sum_ = 0;
  lateral_error_count_ = 0;
  counter_ = {};
  run_start_t_s_ = t0;
  last_winner_ = nav::kNoWinner;
  has_telemetry_ = false;
  command_ = {};
  on_mission_change(before);
  const RouteRef& ref = prepared.ref;
  emit("run", "info", EventCode::kRunStarted,
       "run " + std::to_string(id) + ": " + ref.name + " v" + std::to_string(ref.version) + ", " + run.method,
       true);
  publish(true);
  CommandResult r{CommandStatus::kCreated, ""};
  r.id = id;
  r.version = ref.version;
  return r;
}

namespace {
std::optional<CommandResult> check_run(const std::optional<RunRef>& run, std::int64_t id) {
  if (!run || run->id != id) return CommandResult{CommandStatus::kConflict, "run " + std::to_string(id) + " is not the active run"};
  return std::nullopt;
}
}  // namespace

CommandResult Runtime::pause(std::int64_t run_id) {
  return call([this, run_id]() -> CommandResult {
    if (auto bad = check_run(run_, run_id)) return *bad;
    const Mission before = mission_.state();
    if (auto err = mission_.pause()) return {CommandStatus::kConflict, *err};
    command_ = {};
    on_mission_change(before);
    publish(true);
    return {CommandStatus::kOk, ""};
  });
}

CommandResult Runtime::resume(std::int64_t run_id) {
  return call([this, run_id]() -> CommandResult {
    if (auto bad = check_run(run_, run_id)) return *bad;
    const Mission before = mission_.state();
    if (auto err = mission_.resume()) return {CommandStatus::kConflict, *err};
    on_mission_change(before);
    publish(true);
    return {CommandStatus::kOk, ""};
  });
}

CommandResult Runtime::stop(std::int64_t run_id) {
  return call([this, run_id]() -> CommandResult {
    if (auto bad = check_run(run_, run_id)) return *bad;
    const Mission before = mission_.state();
    if (before == Mission::kEstopped) {
      // The run ends, the e-stop stays until released.
      end_run("stopped");
      publish(true);
      return {CommandStatus::kOk, ""};
    }
    if (auto err = mission_.stop()) return {CommandStatus::kConflict, *err};
    command_ = {};
    end_run("stopped");
    on_mission_change(before);
    publish(true);
    return {CommandStatus::kOk, ""};
  });
}

CommandResult Runtime::estop(const std::string& source) {
  const double entered_s = clock_.now_s();
  double applied_s = entered_s;
  CommandResult r = call_urgent([this, source, &applied_s]() -> CommandResult {
    const Mission before = mission_.state();
    mission_.estop();
    command_ = {};
    {
      std::lock_guard lock(mutex_);
      teleop_wall_s_ = -1e300;
    }
    CommandResult out{CommandStatus::kOk, ""};
    if (before != Mission::kEstopped) {
      on_mission_change(before);
      emit("estop", "critical", EventCode::kEstop, "emergency stop (" + source + "): release to continue", true);
      out.id = 1;  // this request e-stopped the robot: its reason is the latch's
    }
    publish(true);
    applied_s = clock_.now_s();
    return out;
  });
  if (r.ok()) {
    // Acknowledged only once it is latched on disk (off the loop thread: the robot has stopped).
    const bool first = r.id == 1;
    r.id = 0;
    if (auto err = sync_estop_latch(first ? std::optional<std::string>("emergency stop (" + source + ")") : std::nullopt))
      return {CommandStatus::kFailed, "e-stopped, but the latch was not stored: " + *err};
    record_estop_latency(applied_s - entered_s, clock_.now_s() - entered_s);
  }
  return r;
}

void Runtime::record_estop_latency(double applied_s, double acknowledged_s) {
  constexpr std::size_t kWindow = 256;
  std::lock_guard lock(mutex_);
  ++metrics_.estops;
  if (estop_applied_s_.size() < kWindow) {
    estop_applied_s_.push_back(applied_s);
    estop_acknowledged_s_.push_back(acknowledged_s);
  } else {
    estop_applied_s_[estop_next_] = applied_s;
    estop_acknowledged_s_[estop_next_] = acknowledged_s;
    estop_next_ = (estop_next_ + 1) % kWindow;
  }
}

std::optional<std::string> Runtime::sync_estop_latch(const std::optional<std::string>& new_reason) {
  // Whatever the order of concurrent e-stops and releases, the last sync writes the state the
  // mission is in now. Never called on the loop thread (a FULL-sync commit).
  std::lock_guard lock(latch_mutex_);
  if (new_reason) estop_reason_ = *new_reason;
  try {
    if (mission_estopped_) store_.latch_estop(estop_reason_);
    else store_.clear_estop_latch();
  } catch (const std::exception& e) {
    const std::string text = std::string("e-stop latch not stored: ") + e.what();
    post_event("estop_latch", "error", EventCode::kEstopLatchFailed, text, true);
    return e.what();
  }
  return std::nullopt;
}

CommandResult Runtime::release(Mission to) {
  CommandResult r = call([this, to]() -> CommandResult {
    const Mission before = mission_.state();
    const bool had_run = mission_.run_active();
    const bool had_teach = mission_.teach_active();
    if (auto err = mission_.release(to)) return {CommandStatus::kConflict, *err};
    if (to == Mission::kIdle) {
      if (had_run) end_run("estopped");
      if (had_teach) {
        teacher_.reset();
        pilot_.reset();
      }
    }
    command_ = {};
    on_mission_change(before);
    publish(true);
    return {CommandStatus::kOk, ""};
  });
  if (r.ok()) {
    // Released in memory; a latch that stays on disk only makes a restart come back e-stopped.
    if (auto err = sync_estop_latch(std::nullopt)) r.detail = "released, but the latch could not be cleared: " + *err;
  }
  return r;
}

CommandResult Runtime::teleop(double v_mps, double omega_radps, const std::string& client) {
  if (!std::isfinite(v_mps) || !std::isfinite(omega_radps)) return {CommandStatus::kInvalid, "v_mps and omega_radps must be finite"};
  const double now = clock_.now_s();
  {
    std::lock_guard lock(mutex_);
    // Per client: one client's flood never earns another's request a 429.
    if (last_teleop_request_wall_s_.size() > 256) {
      for (auto it = last_teleop_request_wall_s_.begin(); it != last_teleop_request_wall_s_.end();)
        it = now - it->second > 10.0 ? last_teleop_request_wall_s_.erase(it) : std::next(it);
    }
    auto [it, fresh] = last_teleop_request_wall_s_.try_emplace(client, -1e300);
    if (!fresh && now - it->second < 0.9 / options_.teleop_max_rate_hz)
      return {CommandStatus::kTooFast, "teleop faster than " + std::to_string(options_.teleop_max_rate_hz) + " Hz from this client"};
    it->second = now;
  }
  const double v = std::clamp(v_mps, -1.0, 1.0);
  const double w = std::clamp(omega_radps, -nav_options_.control.max_omega_radps, nav_options_.control.max_omega_radps);
  return call([this, v, w, now]() -> CommandResult {
    const Mission m = mission_.state();
    if (m != Mission::kIdle && m != Mission::kTeaching) return {CommandStatus::kConflict, "teleop is allowed while idle or teaching, not " + std::string(to_string(m))};
    std::lock_guard lock(mutex_);
    teleop_ = {v, w};
    teleop_wall_s_ = now;
    return {CommandStatus::kOk, ""};
  });
}

CommandResult Runtime::select_backend(RobotBackend backend) {
  auto shared = std::make_shared<RobotBackend>(std::move(backend));
  return call([this, shared]() mutable -> CommandResult {
    const Mission m = mission_.state();
    if (m != Mission::kIdle && m != Mission::kDone && m != Mission::kFailed)
      return {CommandStatus::kConflict, "a scenario can be selected only while idle, not " + std::string(to_string(m))};
    backend_ = std::move(*shared);
    driver_ = backend_.make_driver ? backend_.make_driver(1, next_seed()) : nullptr;
    driver_ok_ = driver_ != nullptr;
    frame_ = {};  // its pointers belonged to the old driver
    frame_has_scan_ = false;
    route_.reset();
    has_telemetry_ = false;
    {
      std::lock_guard lock(mutex_);
      scenario_name_ = backend_.scenario;
      world_json_ = backend_.world_json.empty() ? "null" : backend_.world_json;
    }
    emit("scenario", "info", EventCode::kScenarioSelected, "scenario " + backend_.scenario, false);
    publish(true);
    return {CommandStatus::kOk, ""};
  });
}

}  // namespace magnav::runtime

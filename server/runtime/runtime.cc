// The runtime's construction, start and shutdown, the command call and the readers; the loop is
// runtime_loop.cc, the commands runtime_commands.cc and runtime_teach.cc.
#include "server/runtime/runtime.h"

#include <algorithm>
#include <chrono>
#include <cstdio>

#include "server/runtime/unix_time.h"

namespace magnav::runtime {

namespace {

double quantile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  const auto k = static_cast<std::size_t>(q * static_cast<double>(v.size() - 1) + 0.5);
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
  return v[k];
}

}  // namespace

Runtime::Runtime(const RuntimeOptions& options, const nav::NavOptions& nav_options,
                 storage::RouteStore& store, Clock& clock, RobotBackend backend)
    : options_(options), nav_options_(nav_options), store_(store), sink_(store.run_sink()),
      clock_(clock), backend_(std::move(backend)) {
  // A record or job the sink could not store reaches the operator as an event.
  sink_.set_failure_hook([this](const std::string& what) {
    post_event("storage", "error", EventCode::kStorageFailed, "storage failed: " + what, true);
  });
  scenario_name_ = backend_.scenario;
  world_json_ = backend_.world_json.empty() ? "null" : backend_.world_json;
  if (backend_.make_driver) driver_ = backend_.make_driver(1, next_seed());
  periods_.reserve(options_.period_window);
  busy_.reserve(options_.period_window);
  const int aborted = store_.abort_open_runs(detail::unix_now());
  if (aborted > 0)
    std::fprintf(stderr, "magnav: %d run(s) left open by an earlier crash marked aborted\n", aborted);
  // An e-stop survives a restart, a crash and a SIGKILL: the process comes back e-stopped with
  // the original reason until an operator releases it (ISO 13850). An unreadable latch counts
  // as latched: a restart never lifts an e-stop by failing to read it.
  std::optional<std::string> latched;
  try {
    latched = store_.estop_latch();
  } catch (const std::exception& e) {
    latched = std::string("the e-stop latch could not be read (") + e.what() + ")";
  }
  if (latched) {
    (void)mission_.estop();
    mission_estopped_ = true;
    estop_reason_ = *latched;
    emit("estop", "critical", EventCode::kEstop, "emergency stop latched before the restart: " + *latched + ": release to continue",
         true);
    std::fprintf(stderr, "magnav: starting e-stopped (latched: %s)\n", latched->c_str());
  }
}

Runtime::~Runtime() { shutdown(); }

void Runtime::set_publish_hook(std::function<void(std::shared_ptr<const Snapshot>)> hook) {
  publish_hook_ = std::move(hook);
}

void Runtime::set_scan_tap(ScanTap tap) { scan_tap_ = std::move(tap); }

void Runtime::report_storage_failure(const std::string& what) {
  post_event("storage", "error", EventCode::kStorageFailed, "storage failed: " + what, false);
}

void Runtime::start() {
  std::lock_guard lock(mutex_);
  if (running_ || shut_down_) return;
  running_ = true;
  loop_thread_ = std::thread([this] { loop(); });
}

void Runtime::shutdown() {
  bool was_running;
  {
    std::lock_guard lock(mutex_);
    if (shut_down_) return;
    shut_down_ = true;
    was_running = running_;
  }
  if (was_running) {
    // The robot stops first: handled on the loop thread so that the driver sees a zero command.
    std::promise<void> stopped;
    auto done = stopped.get_future();
    {
      std::lock_guard lock(mutex_);
      commands_.push_back([this, &stopped] {
        const Mission before = mission_.state();
        if (run_) end_run("interrupted");
        if (mission_.teach_active() || mission_.run_active()) (void)mission_.stop();
        command_ = {};
        teleop_wall_s_ = -1e300;
        if (driver_ && driver_ok_) driver_ok_ = driver_->cycle(command_, &frame_);
        if (before != mission_.state()) on_mission_change(before);
        publish(true);
        std::lock_guard l(mutex_);
        stopping_ = true;
        stopped.set_value();
      });
    }
    notify_loop();
    done.wait();
    loop_thread_.join();
  }
  store_.flush();  // the sink's queue: samples, the run's end
  sink_.set_failure_hook({});
}

std::uint64_t Runtime::next_seed() { return seed_counter_.fetch_add(1); }

CommandResult Runtime::call(std::function<CommandResult()> fn, bool urgent) {
  // A command the caller gave up on is cancelled, never run later: the loop claims it (pending ->
  // running) before running it, the caller's timeout claims it (pending -> cancelled) first.
  enum : int { kPending, kRunning, kCancelled };
  auto claim = std::make_shared<std::atomic<int>>(kPending);
  auto promise = std::make_shared<std::promise<CommandResult>>();
  auto future = promise->get_future();
  {
    std::lock_guard lock(mutex_);
    if (!running_ || stopping_ || shut_down_) return {CommandStatus::kUnavailable, "the runtime is not running"};
    auto job = [promise, claim, fn = std::move(fn)] {
      int expected = kPending;
      if (!claim->compare_exchange_strong(expected, kRunning)) return;  // cancelled by its caller
      promise->set_value(fn());
    };
    // An e-stop goes before every queued command: it never waits behind them.
    if (urgent) commands_.push_front(std::move(job));
    else commands_.push_back(std::move(job));
  }
  notify_loop();
  if (future.wait_for(std::chrono::duration<double>(options_.command_timeout_seconds)) !=
      std::future_status::ready) {
    int expected = kPending;
    if (claim->compare_exchange_strong(expected, kCancelled))
      return {CommandStatus::kUnavailable, "the control loop did not answer in time: the command was cancelled, not run"};
    return future.get();  // the loop is running it now: its result is the answer
  }
  return future.get();
}

std::shared_ptr<const Snapshot> Runtime::latest() const {
  std::lock_guard lock(mutex_);
  return latest_;
}

std::vector<Event> Runtime::active_events() const {
  std::lock_guard lock(mutex_);
  return active_events_;
}

std::string Runtime::scenario() const {
  std::lock_guard lock(mutex_);
  return scenario_name_;
}

std::string Runtime::world_json() const {
  std::lock_guard lock(mutex_);
  return world_json_;
}

RuntimeMetrics Runtime::metrics() const {
  RuntimeMetrics m;
  std::vector<double> periods, busy, applied, acknowledged;
  {
    std::lock_guard lock(mutex_);
    m = metrics_;
    m.command_queue_depth = commands_.size();
    periods = periods_;
    busy = busy_;
    applied = estop_applied_s_;
    acknowledged = estop_acknowledged_s_;
  }
  m.estop_applied_p50_s = quantile(applied, 0.5);
  m.estop_applied_p99_s = quantile(applied, 0.99);
  m.estop_applied_max_s = quantile(applied, 1.0);
  m.estop_acknowledged_p50_s = quantile(acknowledged, 0.5);
  m.estop_acknowledged_p99_s = quantile(acknowledged, 0.99);
  m.estop_acknowledged_max_s = quantile(acknowledged, 1.0);
  m.period_p50_s = quantile(periods, 0.5);
  m.period_p99_s = quantile(periods, 0.99);
  m.busy_p99_s = quantile(busy, 0.99);
  m.writer_queue_depth = sink_.samples_queued();
  m.samples_dropped = sink_.samples_dropped();
  m.samples_enqueued = samples_enqueued_.load();
  return m;
}

}  // namespace magnav::runtime

#pragma once
// The runtime of architecture.md: one control-loop thread per robot on the driver's (simulated)
// clock, paced to wall time x speed; telemetry out through a latest-value mailbox; runs recorded
// through the store's one run sink (db/run_sink.h: one writer thread, one bounded queue; the loop
// never calls SQLite, run creation and route saving included); commands in through a queue that the loop drains at the top of
// every iteration (it wakes at once for a command, so an e-stop never waits for a period).
//
// Threads: every public method may be called from any thread, except where noted. The mission
// state machine, the driver, the navigation core and the teacher belong to the loop thread.
#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <future>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "nav/navigation_core.h"
#include "nav/run_counts.h"
#include "nav/teach_recorder.h"
#include "db/run_writer.h"
#include "server/storage/store.h"
#include "server/drivers/robot_driver.h"
#include "server/runtime/clock.h"
#include "server/runtime/event_code.h"
#include "server/runtime/mission.h"
#include "server/runtime/scan_tap.h"
#include "server/runtime/wake_fd.h"

namespace magnav::runtime {

// Who drives during a teach run when no operator teleoperates (sim: sim::TeachDriver, which
// may look at ground truth: it plays the human).
struct TeachPilot {
  std::function<nav::Command(const drivers::GroundTruth&)> command;
  std::function<bool()> done;
};

// The robot side besides RobotDriver: how to make drivers and pilots, and how to prepare a
// repeat run (sim: place the robot at the route start, set the reference trajectory).
struct RobotBackend {
  std::string scenario;     // name shown in state and stored with runs
  std::string world_json;   // GET /api/v1/world; "null" when there is no world drawing
  std::function<std::unique_ptr<drivers::RobotDriver>(int day, std::uint64_t seed)> make_driver;
  std::function<std::optional<TeachPilot>(std::uint64_t seed)> make_teach_pilot;  // may be null
  std::function<void(drivers::RobotDriver&, const std::vector<nav::Pose2>& reference)>
      prepare_repeat;  // may be null
  // A recording (replay): it cannot be steered, so there is nothing to teach with it.
  bool recording = false;
};

struct RuntimeOptions {
  double speed_factor = 1.0;          // simulated s per wall s; 0 = as fast as possible
  double publish_rate_hz = 40.0;      // mailbox publications per wall second, at most
  double sample_rate_hz = 10.0;       // run samples per simulated second
  double teleop_deadman_seconds = 0.5;
  double teleop_max_rate_hz = 50.0;
  double command_timeout_seconds = 5.0;  // a caller waiting for the loop gives up after this
  std::size_t period_window = 4096;       // loop periods kept for the p50/p99 figures
  // An obstacle stop longer than this (driver time) pauses the run with an obstacle_stall alert
  // naming what the stop box sees, where, and who was eligible before; only the operator's
  // resume goes on. 0: never.
  double obstacle_stall_alert_seconds = 30.0;
  // An input-paced driver (the real robot, paced by its LIDAR): a cycle runs when the pacing
  // input's next message is complete, or this many periods after the previous cycle if it is
  // late (one period once it has been late, so a silent LIDAR still gives the nominal rate).
  double paced_timeout_periods = 1.5;
  // The loop thread's nice value relative to the process (negative: ahead of the HTTP and bulk
  // threads on a loaded machine). Needs CAP_SYS_NICE below 0; without it the loop runs at the
  // process's priority and metrics say so (loop_nice_applied false).
  int loop_nice_increment = 0;
  // > 0: the loop thread runs SCHED_FIFO at this priority (1-99; as ros2_control's loops do),
  // ahead of every normal thread, when speed_factor is in (0, 1] (faster than real time it stays
  // a normal thread); needs CAP_SYS_NICE (metrics: loop_nice_applied false without).
  int loop_realtime_priority = 0;
};

// How the runtime answered a command: a domain outcome, no protocol in it. The router maps it to
// an HTTP status in one place (api::http_status), the WebSocket protocol through the same map.
enum class CommandStatus {
  kOk,             // done
  kCreated,        // a run started, a route version stored
  kInvalid,        // the arguments cannot be obeyed (non-finite teleop, ...)
  kNotFound,       // no such route, version or run
  kConflict,       // not in this state (the mission, the active run, an e-stop) or a name taken
  kUnprocessable,  // the content cannot be used (a taught route that cannot be stored)
  kTooFast,        // over a rate limit (teleop per client)
  kUnavailable,    // not taken in time (cancelled, never run later) or storage busy
  kFailed,         // an internal failure (storage)
};

struct CommandResult {
  CommandStatus status = CommandStatus::kOk;
  std::string detail;      // why, when refused
  std::int64_t id = 0;     // run id / route id
  int version = 0;
  bool ok() const { return status == CommandStatus::kOk || status == CommandStatus::kCreated; }
};

struct RunRequest {
  std::int64_t route_id = 0;
  int version = 0;                 // 0: latest
  nav::Method method = nav::Method::kDcs;
  std::optional<double> speed_mps; // overrides nav.control.speed_mps for this run
  int day = 1;                     // sim: repeat day (variants of the scenario)
  std::optional<std::uint64_t> seed;
};

// Who drives the robot while teaching: the backend's teach pilot (sim: the simulated operator
// driving the desired path), the operator by teleop (a fresh teleop command overrides the
// pilot), or nobody (no pilot and no teleop: the robot stands).
enum class TeachDriver { kNobody, kPilot, kTeleop };
inline const char* to_string(TeachDriver d) {
  return d == TeachDriver::kPilot ? "pilot" : d == TeachDriver::kTeleop ? "teleop" : "none";
}

struct RouteRef {
  std::int64_t id = 0;
  std::string name;
  int version = 0;
  double length_m = 0;
};
struct RunRef {
  std::int64_t id = 0;
  std::string method;
};

struct Event {
  std::uint64_t seq = 0;
  storage::EventRow row;
};

// One publication of the loop: everything the state message and the scan frame need.
struct Snapshot {
  std::uint64_t seq = 0;
  double t_s = 0;                 // driver clock
  double published_unix_s = 0;    // system clock when the loop published (latency figures)
  Mission mission = Mission::kIdle;
  std::string driver;
  std::string scenario;
  std::optional<RouteRef> route;
  std::optional<RunRef> run;
  nav::Command command;           // what the robot is commanded now
  bool has_telemetry = false;     // the core stepped (repeat); otherwise telemetry is default
  nav::Telemetry telemetry;
  std::optional<drivers::GroundTruth> truth;
  storage::RunStats stats;
  std::size_t teach_nodes = 0;
  double teach_travel_m = 0;
  std::optional<nav::Pose2> teach_pose;
  TeachDriver teach_driver = TeachDriver::kNobody;  // while teaching; kNobody otherwise
  bool has_scan = false;          // a scan newer than the previous publication
  nav::LidarScan scan;
  std::vector<Event> events;      // new since the previous publication (never skipped)
  std::vector<drivers::DeviceState> devices;  // real robot: one per device; empty otherwise
};

struct RuntimeMetrics {
  std::uint64_t cycles = 0;
  std::uint64_t overruns = 0;          // cycles that started later than one period behind
  double period_p50_s = 0, period_p99_s = 0, period_max_s = 0;  // wall time between cycles
  double busy_p99_s = 0;               // wall time spent inside one cycle
  double target_period_s = 0;          // driver period / speed
  std::size_t command_queue_depth = 0;
  std::size_t writer_queue_depth = 0;  // samples waiting in the run sink
  std::uint64_t samples_enqueued = 0;  // samples the loop offered to the run sink
  std::uint64_t samples_dropped = 0;   // sink queue full: telemetry degraded, loop not
  std::uint64_t publications = 0;
  // E-stops (last 256): from the request entering the runtime to the loop having applied it
  // (mission estopped, command zeroed, state published), and to the acknowledgement (the latch
  // written as well: no crash of the process loses it; its fsync follows on the store's thread).
  std::uint64_t estops = 0;
  double estop_applied_p50_s = 0, estop_applied_p99_s = 0, estop_applied_max_s = 0;
  double estop_acknowledged_p50_s = 0, estop_acknowledged_p99_s = 0, estop_acknowledged_max_s = 0;
  bool loop_nice_applied = true;       // loop_nice_increment took effect (or was 0)
};

class Runtime {
 public:
  Runtime(const RuntimeOptions& options, const nav::NavOptions& nav_options, storage::RouteStore& store,
          Clock& clock, RobotBackend backend);
  ~Runtime();
  Runtime(const Runtime&) = delete;
  Runtime& operator=(const Runtime&) = delete;

  // Set before start(): called on the loop thread after every publication; must not block.
  void set_publish_hook(std::function<void(std::shared_ptr<const Snapshot>)> hook);
  // Set before start(): every scan of a run and the run's end (scan_tap.h); must not block.
  void set_scan_tap(ScanTap tap);
  // A component outside the loop (a recorder) could not store something: a storage_failed
  // event. Any thread.
  void report_storage_failure(const std::string& what);
  void start();
  // Graceful: the robot stops first (one zero-command cycle), an active run is marked aborted,
  // the writer drains and the store is flushed. Idempotent.
  void shutdown();

  CommandResult start_teach(const std::string& name, const std::string& description);
  CommandResult stop_teach();  // stores the version; id = route, version
  CommandResult start_run(const RunRequest& request);
  CommandResult pause(std::int64_t run_id);
  CommandResult resume(std::int64_t run_id);
  CommandResult stop(std::int64_t run_id);
  CommandResult estop(const std::string& source);
  CommandResult release(Mission to);
  // The rate limit (teleop_max_rate_hz) is per client: `client` names the caller (a WebSocket
  // session, a REST peer address).
  CommandResult teleop(double v_mps, double omega_radps, const std::string& client = "");
  CommandResult select_backend(RobotBackend backend);

  std::shared_ptr<const Snapshot> latest() const;
  std::vector<Event> active_events() const;
  RuntimeMetrics metrics() const;
  std::string scenario() const;
  std::string world_json() const;
  const nav::NavOptions& nav_options() const { return nav_options_; }

 private:
  // Runs fn on the loop thread and waits up to command_timeout_seconds; a command not started by
  // then is cancelled (503), never run later. Urgent commands (e-stop) go first in the queue.
  CommandResult call(std::function<CommandResult()> fn, bool urgent = false);
  CommandResult call_urgent(std::function<CommandResult()> fn) { return call(std::move(fn), true); }
  void loop();
  void apply_loop_nice();  // on the loop thread, at its start
  // Waits for the next cycle (the period, or an input-paced driver's input); true when it is due.
  bool wait_for_cycle(double next, double period_wall, bool paced, bool* input_ready);
  void timed_cycle(double start, double period_wall, double* last_start);
  bool process_commands();  // true when it ran at least one
  void send_paced_command();  // an input-paced driver: the current command out now (guards)
  void send_cycle_command();  // an input-paced driver: the cycle's command out at its end
  // Events raised off the loop thread (storage jobs, failures): queued, emitted by the loop.
  void post_event(std::string id, std::string severity, EventCode code, std::string text,
                  bool active);
  void emit_posted_events();
  void report_dropped_samples();
  void cycle();
  // The cycle's phases (loop thread; runtime_loop.cc), in the order cycle() calls them.
  struct TeleopInput {
    nav::Command command;
    bool fresh = false;  // received within teleop_deadman_seconds
  };
  void guard_command();  // nothing moves unless the mission allows it
  bool read_input();     // the driver's cycle (last command out, frame in); false: it ended
  void on_driver_ended(Mission before);
  TeleopInput read_teleop() const;
  void step_mission(const std::optional<drivers::GroundTruth>& truth, const TeleopInput& teleop);
  void teach_step(const std::optional<drivers::GroundTruth>& truth, const TeleopInput& teleop);
  void abort_teach_on_collision(const drivers::GroundTruth& truth);
  void repeat_step(const std::optional<drivers::GroundTruth>& truth);  // the core step
  void tap_scan(const nav::Telemetry& tel);
  void account_truth(const drivers::GroundTruth& truth);  // lateral error figures, collisions
  void end_run_at_route_end(const nav::Telemetry& tel);
  void publish(bool force);
  // Loop thread only.
  void emit(const std::string& id, const std::string& severity, EventCode code,
            const std::string& text, bool active);
  void on_mission_change(Mission before);
  void end_run(const std::string& outcome);
  void finish_teach(std::promise<CommandResult>* reply);
  // Why a freshly taught map cannot be stored: its structure, or a compass that does not turn
  // with the robot (nav/compass_check.h).
  std::optional<std::string> taught_route_unusable(const nav::RouteMap& map) const;
  // Writes the e-stop latch to the store as the mission is now (any thread but the loop's);
  // the error text when the store refused.
  // new_reason: the reason of an e-stop that this caller's request started.
  std::optional<std::string> sync_estop_latch(const std::optional<std::string>& new_reason);
  void record_estop_latency(double applied_s, double acknowledged_s);
  void record_telemetry(const nav::Telemetry& tel, const std::optional<drivers::GroundTruth>& truth);
  std::uint64_t next_seed();
  // start_run's steps: the route and core made ready and the run's row (the requesting thread),
  // the run begun (the loop thread).
  struct PreparedRun;
  std::optional<CommandResult> prepare_run(const RunRequest& req, PreparedRun& out);
  storage::RunInfo new_run_row(const RunRequest& req, const RouteRef& ref);
  CommandResult begin_run(const RunRequest& req, PreparedRun& prepared, std::int64_t id,
                          const storage::RunInfo& run);

  RuntimeOptions options_;
  nav::NavOptions nav_options_;
  storage::RouteStore& store_;
  db::RunSink& sink_;
  Clock& clock_;
  std::function<void(std::shared_ptr<const Snapshot>)> publish_hook_;
  ScanTap scan_tap_;

  // Loop-thread state.
  RobotBackend backend_;
  std::unique_ptr<drivers::RobotDriver> driver_;
  bool driver_ok_ = true;
  MissionStateMachine mission_;
  std::shared_ptr<nav::NavigationCore> core_;
  bool has_telemetry_ = false;
  nav::Telemetry telemetry_;
  nav::Command command_;
  std::optional<RouteRef> route_;
  std::optional<RunRef> run_;
  storage::RunStats stats_;
  double lateral_error_sum_ = 0;
  std::uint64_t lateral_error_count_ = 0;
  nav::RunCounter counter_;  // switches, drive shares, obstacle stops (nav/run_counts.h)
  double run_start_t_s_ = 0;
  std::unique_ptr<db::RunRecorder> recorder_;  // the active run's; loop thread
  std::uint64_t samples_offered_before_ = 0;   // by earlier runs' recorders
  std::uint64_t drops_reported_ = 0;
  double drops_reported_wall_s_ = -1e300;
  std::uint8_t last_winner_ = nav::kNoWinner;
  std::unique_ptr<nav::SensorTeacher> teacher_;
  std::optional<TeachPilot> pilot_;
  std::vector<nav::Pose2> teach_trajectory_;
  TeachDriver teach_driver_ = TeachDriver::kNobody;  // who drove the last teaching cycle
  std::string teach_name_, teach_description_;
  nav::SensorFrame frame_;
  bool frame_has_scan_ = false;
  nav::Command sent_command_;  // to an input-paced driver, the latest send_command()
  std::vector<Event> pending_events_;
  double last_publish_wall_s_ = -1e300;
  std::uint64_t publish_seq_ = 0;
  std::uint64_t event_seq_ = 0;
  std::atomic<std::uint64_t> seed_counter_{1};  // any thread (a run's seed is drawn by its requester)

  // Shared.
  mutable std::mutex mutex_;        // commands, mailbox, teleop, metrics, events
  std::condition_variable wake_;
  WakeFd wake_fd_;                  // wakes a loop waiting in an input-paced driver's poll
  void notify_loop() {
    wake_.notify_all();
    wake_fd_.signal();
  }
  std::deque<std::function<void()>> commands_;
  bool stopping_ = false;
  bool running_ = false;
  bool shut_down_ = false;
  std::shared_ptr<const Snapshot> latest_;
  std::vector<Event> active_events_;
  std::string scenario_name_, world_json_;
  nav::Command teleop_;
  double teleop_wall_s_ = -1e300;
  std::map<std::string, double> last_teleop_request_wall_s_;  // per client
  std::vector<double> periods_;     // ring
  std::vector<double> busy_;
  std::size_t period_next_ = 0;
  std::vector<double> estop_applied_s_, estop_acknowledged_s_;  // rings of 256
  std::size_t estop_next_ = 0;
  RuntimeMetrics metrics_;
  std::thread loop_thread_;

  // Obstacle stall (loop thread): since when the robot waits, and who was eligible just before.
  double obstacle_since_t_s_ = -1.0;  // < 0: not in an obstacle stop
  std::array<bool, nav::kNavigatorCount> eligible_before_obstacle_{};
  std::array<bool, nav::kNavigatorCount> eligible_last_{};
  bool stall_active_ = false;
  void check_obstacle_stall(const nav::Telemetry& tel);
  // Real robot: a device_fault event when a device's fault appears, changes or clears.
  void check_device_faults();
  std::map<std::string, std::string> device_faults_;  // loop thread: device -> its fault now

  // The e-stop latch (store): mirrored mission state and the reason of the current e-stop.
  std::mutex latch_mutex_;
  std::atomic<bool> mission_estopped_{false};
  std::string estop_reason_;  // latch_mutex_

  struct PostedEvent {
    std::string id, severity;
    EventCode code;
    std::string text;
    bool active;
  };
  std::vector<PostedEvent> posted_events_;  // guarded by mutex_
  std::atomic<std::uint64_t> samples_enqueued_{0};
};

}  // namespace magnav::runtime

#include "server/fleet/fleet_sim.h"

#include <condition_variable>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <mutex>
#include <optional>
#include <pthread.h>
#include <string>
#include <thread>
#include <vector>

#include "server/storage/memory_store.h"
#include "server/config/config.h"
#include "server/fleet/mqtt_link.h"
#include "server/runtime/runtime.h"
#include "server/runtime/sim_backend.h"

namespace magnav::fleet {

namespace {

const char* kUsage =
    "usage: magnav fleet-sim --robots N [--config FILE] [--scenario NAME|FILE] [--speed X]\n"
    "                        [--serial-prefix P] [--broker-url mqtt://HOST:PORT] [--drive]\n"
    "  --robots N         simulated robots (1..1000), serials <P>001..<P>N\n"
    "  --config FILE      config/magnav.json by default; its fleet.* section is every robot's link\n"
    "                     (fleet.enabled is not needed here), fleet.serial_number is replaced\n"
    "  --scenario S       the scenario every robot runs (server.scenario by default)\n"
    "  --speed X          simulated seconds per wall second (1 = real time, the default)\n"
    "  --serial-prefix P  sim by default\n"
    "  --broker-url U     overrides fleet.broker_url\n"
    "  --drive            the command line is the operator: every robot starts a run on the taught\n"
    "                     route, and a new one when a run ends done (never after an e-stop)\n"
    "Each robot: its own control loop, in-memory storage (routes and runs last until exit), its own\n"
    "MQTT client. SIGINT/SIGTERM: every link publishes OFFLINE, every robot stops.\n";

struct Robot {
  std::string serial;
  std::unique_ptr<storage::MemoryStore> store;
  std::unique_ptr<runtime::Runtime> runtime;
  std::unique_ptr<MqttLink> link;
  std::int64_t route_id = 0;
};

// The command line of fleet-sim.
struct Args {
  std::string config_path = "config/magnav.json", scenario_arg, prefix = "sim", broker_url;
  long robots = 0;
  double speed = 1.0;
  bool drive = false;
};

// Reads the command line into args; an exit code when the program ends here (--help 0, a bad
// argument 2).
std::optional<int> parse_args(const std::vector<std::string>& list, Args& args) {
  for (std::size_t i = 0; i < list.size(); ++i) {
    const std::string& a = list[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= list.size()) {
        std::fprintf(stderr, "magnav fleet-sim: %s needs a value\n%s", a.c_str(), kUsage);
        std::exit(2);
      }
      return list[++i];
    };
    if (a == "--help" || a == "-h") {
      std::printf("%s", kUsage);
      return 0;
    } else if (a == "--robots") {
      const std::string v = value();
      char* end = nullptr;
      args.robots = std::strtol(v.c_str(), &end, 10);
      if (end == v.c_str() || *end || args.robots < 1 || args.robots > 1000) {
        std::fprintf(stderr, "magnav fleet-sim: --robots must be an integer in 1..1000\n");
        return 2;
      }
    } else if (a == "--config") {
      args.config_path = value();
    } else if (a == "--scenario") {
      args.scenario_arg = value();
    } else if (a == "--speed") {
      const std::string v = value();
      char* end = nullptr;
      args.speed = std::strtod(v.c_str(), &end);
      if (end == v.c_str() || *end || !(args.speed > 0) || args.speed > 1000) {
        std::fprintf(stderr, "magnav fleet-sim: --speed must be a number in (0, 1000]\n");
        return 2;
      }
    } else if (a == "--serial-prefix") {
      args.prefix = value();
    } else if (a == "--broker-url") {
      args.broker_url = value();
    } else if (a == "--drive") {
      args.drive = true;
    } else {
      std::fprintf(stderr, "magnav fleet-sim: unknown argument '%s'\n%s", a.c_str(), kUsage);
      return 2;
    }
  }
  if (args.robots < 1) {
    std::fprintf(stderr, "magnav fleet-sim: --robots is required\n%s", kUsage);
    return 2;
  }
  return std::nullopt;
}

// What every robot shares: the config, the scenario and the route taught once in it.
struct Site {
  config::Config cfg;
  nav::Method default_method = nav::Method::kDcs;
  std::shared_ptr<const sim::Scenario> scenario;
  std::string name;
  sim::TeachResult taught;
};

std::optional<int> load_config(const Args& args, Site& site) {
  try {
    site.cfg = config::load_config_file(args.config_path);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "magnav fleet-sim: %s\n", e.what());
    return 2;
  }
  if (!args.broker_url.empty()) site.cfg.fleet.broker_url = args.broker_url;
  (void)nav::parse_method(site.cfg.server.default_method, &site.default_method);
  return std::nullopt;
}

std::optional<int> load_scenario_and_teach(const Args& args, Site& site) {
  const config::Config& cfg = site.cfg;
  const std::string scenario_path =
      sim::resolve_scenario(args.scenario_arg.empty() ? cfg.server.scenario : args.scenario_arg, cfg.server.scenarios_dir);
  try {
    site.scenario = sim::load_scenario_file(scenario_path);
    if (auto err = sim::check_against_nav(sim::scenario_info(*site.scenario), cfg.nav)) throw sim::ScenarioError(*err);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "magnav fleet-sim: scenario %s: %s\n", scenario_path.c_str(), e.what());
    return 2;
  }
  site.name = runtime::scenario_name(scenario_path);
  // One teach for all: every robot stores the same route (as robots taught by the same operator).
  site.taught = sim::run_teach(site.scenario, cfg.nav, 1);
  if (!site.taught.error.empty()) {
    std::fprintf(stderr, "magnav fleet-sim: teaching %s failed: %s\n", site.name.c_str(), site.taught.error.c_str());
    return 1;
  }
  return std::nullopt;
}

// Every robot: its store with the taught route, its runtime, its link (not started yet).
std::optional<int> make_fleet(const Args& args, const Site& site, runtime::Clock& clock,
                              std::vector<Robot>& fleet) {
  const config::Config& cfg = site.cfg;
  runtime::RuntimeOptions ro;
  ro.speed_factor = args.speed;
  ro.sample_rate_hz = cfg.storage.sample_rate_hz;
  ro.teleop_deadman_seconds = cfg.server.teleop_deadman_seconds;
  ro.obstacle_stall_alert_seconds = cfg.server.obstacle_stall_alert_seconds;
  fleet.resize(static_cast<std::size_t>(args.robots));
  try {
    for (long k = 0; k < args.robots; ++k) {
      Robot& r = fleet[static_cast<std::size_t>(k)];
      char serial[64];
      std::snprintf(serial, sizeof serial, "%s%03ld", args.prefix.c_str(), k + 1);
      r.serial = serial;
      r.store = std::make_unique<storage::MemoryStore>(cfg.storage.writer_queue_capacity);
      r.route_id = r.store->save_route(site.name, "taught once by fleet-sim", site.taught.map, site.taught.true_trajectory).route_id;
      r.runtime = std::make_unique<runtime::Runtime>(ro, cfg.nav, *r.store, clock,
                                                     runtime::make_sim_backend(site.scenario, site.name, cfg.server.control_rate_hz));
      FleetOptions fo = cfg.fleet;
      fo.serial_number = r.serial;
      fo.client_id.clear();
      r.link = std::make_unique<MqttLink>(fo, *r.runtime, site.default_method);
      MqttLink* link = r.link.get();
      r.runtime->set_publish_hook([link](std::shared_ptr<const runtime::Snapshot> s) { link->offer(std::move(s)); });
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "magnav fleet-sim: %s\n", e.what());
    return 2;
  }
  return std::nullopt;
}

// The operator of --drive, on its own thread until stopped: a run on every robot, again when
// one ends done.
class FleetDriver {
 public:
  FleetDriver(std::vector<Robot>& fleet, nav::Method method) : fleet_(fleet), method_(method) {
    thread_ = std::thread([this] { drive(); });
  }
  ~FleetDriver() { stop(); }
  void stop() {
    {
      std::lock_guard lock(mutex_);
      stop_ = true;
    }
    cv_.notify_all();
    if (thread_.joinable()) thread_.join();
  }

 private:
  void drive() {
    std::vector<bool> started(fleet_.size(), false);
    std::unique_lock lock(mutex_);
    while (!stop_) {
      lock.unlock();
      for (std::size_t k = 0; k < fleet_.size(); ++k) {
        Robot& r = fleet_[k];
        const auto s = r.runtime->latest();
        if (!s) continue;
        const bool first = !started[k] && s->mission == runtime::Mission::kIdle;
        if (!first && s->mission != runtime::Mission::kDone) continue;
        runtime::RunRequest req;
        req.route_id = r.route_id;
        req.method = method_;
        if (r.runtime->start_run(req).ok()) started[k] = true;
      }
      lock.lock();
      cv_.wait_for(lock, std::chrono::milliseconds(500), [&] { return stop_; });
    }
  }

  std::vector<Robot>& fleet_;
  nav::Method method_;
  std::mutex mutex_;
  std::condition_variable cv_;
  bool stop_ = false;
  std::thread thread_;
};

// Every robot stopped, then every link; the links' figures summed.
void stop_fleet(std::vector<Robot>& fleet) {
  std::uint64_t estops = 0, connects = 0, dropped = 0;
  for (auto& r : fleet) {
    r.runtime->shutdown();
    const auto m = r.link->metrics();
    estops += m.estops_applied;
    connects += m.connects;
    dropped += m.events_dropped;
  }
  for (auto& r : fleet) r.link->stop();
  std::printf("magnav fleet-sim: stopped; %llu e-stops applied, %llu connects, %llu events dropped\n",
              static_cast<unsigned long long>(estops), static_cast<unsigned long long>(connects),
              static_cast<unsigned long long>(dropped));
}

}  // namespace

int run_fleet_sim(const std::vector<std::string>& list) {
  Args args;
  if (auto code = parse_args(list, args)) return *code;
  Site site;
  if (auto code = load_config(args, site)) return *code;
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGINT);
  sigaddset(&signals, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);
  if (auto code = load_scenario_and_teach(args, site)) return *code;
  runtime::SteadyClock clock;
  std::vector<Robot> fleet;
  if (auto code = make_fleet(args, site, clock, fleet)) return *code;
  for (auto& r : fleet) {
    r.runtime->start();
    r.link->start();
  }
  const auto address = broker_address(site.cfg.fleet);
  std::printf("magnav fleet-sim: %ld robots (%s%03d..%s%03ld) on %s, scenario %s (%.1f m), speed x%g, broker %s:%d%s\n",
              args.robots, args.prefix.c_str(), 1, args.prefix.c_str(), args.robots, make_topics(site.cfg.fleet).base.c_str(),
              site.name.c_str(), site.taught.map.length_m(), args.speed, address.host.c_str(), address.port,
              args.drive ? ", driving" : "");
  std::fflush(stdout);
  std::optional<FleetDriver> driver;
  if (args.drive) driver.emplace(fleet, site.default_method);
  int sig = 0;
  sigwait(&signals, &sig);
  if (driver) driver->stop();
  stop_fleet(fleet);
  return 0;
}

}  // namespace magnav::fleet

// Fleet benchmark (tools/fleet/README.md; not a test, figures are printed): a real Mosquitto and
// `magnav fleet-sim --robots N --drive` on one machine; an observer (what the fleet view sees)
// measures the state rate per robot, the broker's CPU, a 10 s broker outage (robots drive on,
// reconnect), the e-stop instant action -> state shows estopped latency, p50/p99/max, and the
// last will of real `magnav serve` processes killed (SIGKILL) or hung (SIGSTOP).
//   build/bench/fleet_bench --magnav build/magnav --source . [--robots 100] [--outage-seconds 10]
//     [--window-seconds 30] [--estop-rounds 3] [--will-rounds 3] [--keepalive-seconds 5]
#include <mosquitto.h>

#include <algorithm>
#include <condition_variable>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <mutex>
#include <set>
#include <sstream>
#include <string>

#include <nlohmann/json.hpp>

#include "tests/fleet/harness.h"

using namespace magnav::fleet_testing;
using nlohmann::json;

namespace {

double secs(Clock::time_point t) { return std::chrono::duration<double>(t.time_since_epoch()).count(); }

double cpu_seconds(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/stat");
  std::string s((std::istreambuf_iterator<char>(in)), {});
  const auto close = s.rfind(')');
  if (close == std::string::npos) return 0;
  std::istringstream rest(s.substr(close + 2));
  std::string f;
  double ut = 0, st = 0;
  for (int i = 3; i <= 15 && rest >> f; ++i) {
    if (i == 14) ut = std::stod(f);
    if (i == 15) st = std::stod(f);
  }
  return (ut + st) / static_cast<double>(sysconf(_SC_CLK_TCK));
}

struct RobotSeen {
  std::vector<double> state_times;
  std::string connection;
  double connection_at = 0;  // when the latest connection message arrived
  bool estopped = false;
  double d_m = -1;
  long run_id = 0;
};

class Watcher {
 public:
  explicit Watcher(int port) {
    mosquitto_lib_init();
    mosq_ = mosquitto_new("fleet-bench-watcher", true, this);
    mosquitto_int_option(mosq_, MOSQ_OPT_PROTOCOL_VERSION, MQTT_PROTOCOL_V5);
    mosquitto_int_option(mosq_, MOSQ_OPT_TCP_NODELAY, 1);
    mosquitto_connect_v5_callback_set(mosq_, [](mosquitto* m, void* self, int rc, int, const mosquitto_property*) {
      if (rc) return;
      mosquitto_subscribe_v5(m, nullptr, "magnav/v2/magnav/+/state", 0, 0, nullptr);
      mosquitto_subscribe_v5(m, nullptr, "magnav/v2/magnav/+/connection", 1, 0, nullptr);
      auto* w = static_cast<Watcher*>(self);
      std::lock_guard lock(w->mutex_);
      w->connected_ = true;
      w->cv_.notify_all();
    });
    mosquitto_disconnect_v5_callback_set(mosq_, [](mosquitto*, void* self, int, const mosquitto_property*) {
      auto* w = static_cast<Watcher*>(self);
      std::lock_guard lock(w->mutex_);
      w->connected_ = false;
    });
    mosquitto_message_v5_callback_set(mosq_, [](mosquitto*, void* self, const mosquitto_message* m, const mosquitto_property*) {
      static_cast<Watcher*>(self)->on_message(m);
    });
    mosquitto_reconnect_delay_set(mosq_, 1, 1, false);
    const auto end = Clock::now() + std::chrono::seconds(20);
    while (mosquitto_connect_async(mosq_, "127.0.0.1", port, 5) != MOSQ_ERR_SUCCESS && Clock::now() < end)
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    mosquitto_loop_start(mosq_);
  }
  ~Watcher() {
    mosquitto_disconnect(mosq_);
    mosquitto_loop_stop(mosq_, true);
    mosquitto_destroy(mosq_);
  }
  void on_message(const mosquitto_message* m) {
    const double now = secs(Clock::now());
    const std::string topic = m->topic;
    const auto parts_end = topic.rfind('/');
    const auto serial_start = topic.rfind('/', parts_end - 1) + 1;
    const std::string serial = topic.substr(serial_start, parts_end - serial_start);
    const std::string kind = topic.substr(parts_end + 1);
    const json j = json::parse(static_cast<const char*>(m->payload), static_cast<const char*>(m->payload) + m->payloadlen, nullptr, false);
    if (!j.is_object()) return;
    std::lock_guard lock(mutex_);
    RobotSeen& r = robots_[serial];
    if (kind == "connection") {
      r.connection = j.value("connectionState", "");
      r.connection_at = now;
    } else if (kind == "state" && !m->retain) {
      r.state_times.push_back(now);
      r.estopped = j.value("estopped", false);
      r.d_m = j["dM"].is_number() ? j["dM"].get<double>() : -1;
      r.run_id = j["run"].is_object() ? j["run"]["id"].get<long>() : 0;
    }
    cv_.notify_all();
  }
  template <typename Pred>
  bool wait(Pred pred, double seconds) {
    std::unique_lock lock(mutex_);
    return cv_.wait_for(lock, std::chrono::duration<double>(seconds), [&] { return pred(robots_); });
  }
  std::map<std::string, RobotSeen> snapshot() {
    std::lock_guard lock(mutex_);
    return robots_;
  }
  bool publish(const std::string& topic, const std::string& payload) {
    return mosquitto_publish_v5(mosq_, nullptr, topic.c_str(), static_cast<int>(payload.size()), payload.data(), 1, false, nullptr) ==
           MOSQ_ERR_SUCCESS;
  }

 private:
  mosquitto* mosq_;
  std::mutex mutex_;
  std::condition_variable cv_;
  std::map<std::string, RobotSeen> robots_;
  bool connected_ = false;
};

double pct(std::vector<double> v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<std::size_t>(p / 100.0 * static_cast<double>(v.size())))];
}

struct WillOptions {
  std::string magnav, mosq_conf_dir, fleet_json;
  int rounds = 3;
  int keepalive_s = 5;
};

bool wait_connection(Watcher& w, const std::string& serial, const char* state, double after) {
  return w.wait([&](const auto& m) {
    auto it = m.find(serial);
    return it != m.end() && it->second.connection == state && it->second.connection_at > after;
  }, 60);
}

// A real `magnav serve` on the broker, serial `serial`, until its connection is ONLINE.
bool start_serve(Process& p, Watcher& w, const WillOptions& o, const std::string& serial) {
  std::ifstream in(o.fleet_json);
  json c = json::parse(in);
  c["fleet"]["enabled"] = true;
  c["fleet"]["serial_number"] = serial;
  const std::string conf = o.mosq_conf_dir + "/" + serial + ".json";
  std::ofstream(conf) << c.dump(1);
  const double t0 = secs(Clock::now());
  p.start({o.magnav, "serve", "--config", conf, "--db", "none", "--listen", "127.0.0.1:0", "--scenario", "small"},
          o.mosq_conf_dir + "/" + serial + ".log");
  return wait_connection(w, serial, "ONLINE", t0);
}

// Until a state of serial newer than `after` has arrived (a steady robot before it is stopped).
bool wait_state_after(Watcher& w, const std::string& serial, double after) {
  return w.wait([&](const auto& m) {
    auto it = m.find(serial);
    return it != m.end() && !it->second.state_times.empty() && it->second.state_times.back() > after;
  }, 60);
}

// Seconds from t0 until the watcher saw serial's connection turn CONNECTIONBROKEN; -1: not within 60 s.
double until_broken(Watcher& w, const std::string& serial, double t0) {
  if (!wait_connection(w, serial, "CONNECTIONBROKEN", t0)) return -1;
  return w.snapshot()[serial].connection_at - t0;
}

std::string figures(const std::vector<double>& v, double scale, int decimals, const char* unit) {
  char buf[160];
  std::snprintf(buf, sizeof buf, "min %.*f / median %.*f / max %.*f %s over %zu", decimals, scale * pct(v, 0), decimals,
                scale * pct(v, 50), decimals, scale * pct(v, 100), unit, v.size());
  return buf;
}

// 4. The last will, with real `magnav serve` processes on the loaded broker (what the fleet view
//    sees: fleet_model.js marks a robot offline at CONNECTIONBROKEN). SIGKILL: the kernel closes
//    the socket, the broker publishes the will at once. SIGSTOP (a hung supervisor or a dead
//    network: no FIN, no pings): the broker waits 1.5 x keep-alive (and its check period); the
//    fleet view has shown the robot stale 3.5 s after its last state before that (by its rule).
void measure_last_will(Watcher& w, const WillOptions& o) {
  std::vector<double> killed, hung;
  int missed = 0;
  for (int k = 0; k < o.rounds; ++k) {
    Process p;
    const std::string serial = "will" + std::to_string(k + 1);
    if (!start_serve(p, w, o, serial)) {
      ++missed;
      continue;
    }
    const double t0 = secs(Clock::now());
    ::kill(p.pid, SIGKILL);
    const double dt = until_broken(w, serial, t0);
    p.kill_now();
    if (dt < 0) ++missed;
    else killed.push_back(dt);
  }
  Process p;
  if (start_serve(p, w, o, "hung1")) {
    for (int k = 0; k < o.rounds; ++k) {
      if (!wait_state_after(w, "hung1", w.snapshot()["hung1"].connection_at)) break;
      const double t0 = secs(Clock::now());
      ::kill(p.pid, SIGSTOP);
      const double dt = until_broken(w, "hung1", t0);
      ::kill(p.pid, SIGCONT);
      if (dt < 0) {
        ++missed;
        break;
      }
      hung.push_back(dt);
      if (!wait_connection(w, "hung1", "ONLINE", t0 + dt)) break;  // SIGCONT: the link reconnects
    }
  }
  p.terminate();
  std::printf("fleet_bench: last will, SIGKILL of a real magnav serve -> connection CONNECTIONBROKEN seen: %s (%d missed)\n",
              figures(killed, 1e3, 0, "ms").c_str(), missed);
  std::printf("fleet_bench: last will, SIGSTOP (hung / network gone) -> CONNECTIONBROKEN seen: %s; keep-alive %d s, 1.5x = %.1f s, "
              "Mosquitto 2.0 checks every ~6 s (the fleet view marks a robot stale 3.5 s after its last state, before the will)\n",
              figures(hung, 1, 2, "s").c_str(), o.keepalive_s, 1.5 * o.keepalive_s);
}

}  // namespace

int main(int argc, char** argv) {
  std::string magnav = "build/magnav", source = ".";
  int robots = 100;
  double outage_s = 10, window_s = 30;
  int rounds = 3;  // e-stop every robot this many times (an operator releases in between)
  int keepalive_s = 5;  // fleet.keepalive_seconds of every robot (libmosquitto's minimum)
  int will_rounds = 3;  // SIGKILL / SIGSTOP a real magnav serve this many times each (0: skip)
  bool broker_nodelay = true;  // set_tcp_nodelay (config/mosquitto/mosquitto.conf ships it on)
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string a = argv[i];
    if (a == "--magnav") magnav = argv[i + 1];
    else if (a == "--source") source = argv[i + 1];
    else if (a == "--robots") robots = std::atoi(argv[i + 1]);
    else if (a == "--outage-seconds") outage_s = std::atof(argv[i + 1]);
    else if (a == "--window-seconds") window_s = std::atof(argv[i + 1]);
    else if (a == "--estop-rounds") rounds = std::atoi(argv[i + 1]);
    else if (a == "--will-rounds") will_rounds = std::atoi(argv[i + 1]);
    else if (a == "--keepalive-seconds") keepalive_s = std::atoi(argv[i + 1]);
    else if (a == "--broker-nodelay") broker_nodelay = std::string(argv[i + 1]) == "on";
  }
  const std::string mosq_bin = find_mosquitto();
  if (mosq_bin.empty()) {
    std::fprintf(stderr, "fleet_bench: mosquitto is not installed (tools/install-deps.sh)\n");
    return 1;
  }
  char tmpl[] = "/tmp/magnav-fleet-bench-XXXXXX";
  const std::string dir = mkdtemp(tmpl);
  const int port = free_port();
  std::ofstream(dir + "/mosquitto.conf") << "listener " << port << " 127.0.0.1\nallow_anonymous true\npersistence false\nmax_queued_messages 10000\n"
                                      << "set_tcp_nodelay " << (broker_nodelay ? "true" : "false") << "\n";
  Process broker;
  broker.start({mosq_bin, "-c", dir + "/mosquitto.conf"}, dir + "/mosquitto.log");
  std::ifstream in(source + "/config/magnav.json");
  json c = json::parse(in);
  c["fleet"] = {{"broker_url", "mqtt://127.0.0.1:" + std::to_string(port)}, {"keepalive_seconds", keepalive_s},
                {"reconnect_min_seconds", 1}, {"reconnect_max_seconds", 2}};
  std::ofstream(dir + "/fleet.json") << c.dump(1);
  Process sim;
  sim.start({magnav, "fleet-sim", "--robots", std::to_string(robots), "--config", dir + "/fleet.json", "--scenario", "small",
             "--drive", "--speed", "1"},
            dir + "/fleet-sim.log");
  Watcher w(port);
  const auto t_start = Clock::now();
  const bool all_online = w.wait([&](const auto& m) {
    int n = 0;
    for (const auto& [k, r] : m) n += r.connection == "ONLINE" && r.run_id > 0;
    return n >= robots;
  }, 120);
  std::printf("fleet_bench: broker set_tcp_nodelay %s\n", broker_nodelay ? "true" : "false");
  std::printf("fleet_bench: %d robots (magnav fleet-sim, one process, %d MQTT clients), all ONLINE and driving: %s after %.1f s\n",
              robots, robots, all_online ? "yes" : "NO", std::chrono::duration<double>(Clock::now() - t_start).count());
  if (!all_online) {
    std::printf("%s\n", sim.output().c_str());
    return 1;
  }
  // 1. State rate per robot and CPU over the window.
  const double cpu_b0 = cpu_seconds(broker.pid), cpu_s0 = cpu_seconds(sim.pid);
  const double w0 = secs(Clock::now());
  std::this_thread::sleep_for(std::chrono::duration<double>(window_s));  // the measuring window (a benchmark, not a sync)
  const double w1 = secs(Clock::now());
  const double cpu_b1 = cpu_seconds(broker.pid), cpu_s1 = cpu_seconds(sim.pid);
  std::vector<double> rates, gaps;
  for (const auto& [serial, r] : w.snapshot()) {
    int n = 0;
    double prev = -1;
    for (double t : r.state_times) {
      if (t < w0 || t > w1) continue;
      ++n;
      if (prev > 0) gaps.push_back(t - prev);
      prev = t;
    }
    rates.push_back(n / (w1 - w0));
  }
  std::printf("fleet_bench: state per robot over %.0f s: rate min %.2f / median %.2f / max %.2f Hz; gap between states p50 %.0f ms, p99 %.0f ms, max %.0f ms\n",
              w1 - w0, pct(rates, 0), pct(rates, 50), pct(rates, 100), 1e3 * pct(gaps, 50), 1e3 * pct(gaps, 99), 1e3 * pct(gaps, 100));
  std::printf("fleet_bench: CPU (share of one core): broker %.1f %%, fleet-sim (%d robots: loops, sims, links) %.1f %%\n",
              100 * (cpu_b1 - cpu_b0) / (w1 - w0), robots, 100 * (cpu_s1 - cpu_s0) / (w1 - w0));
  // 2. Broker killed for outage_s: robots drive on, reconnect.
  auto before = w.snapshot();
  broker.kill_now();
  const auto killed = Clock::now();
  std::this_thread::sleep_for(std::chrono::duration<double>(outage_s));  // the outage (a benchmark parameter)
  broker.start({mosq_bin, "-c", dir + "/mosquitto.conf"}, dir + "/mosquitto2.log");
  const auto restarted = Clock::now();
  std::map<std::string, std::size_t> seen_before;
  for (const auto& [k, r] : before) seen_before[k] = r.state_times.size();
  const bool back = w.wait([&](const auto& m) {
    int n = 0;
    for (const auto& [k, r] : m) n += r.connection == "ONLINE" && r.state_times.size() > seen_before[k];
    return n >= robots;
  }, 60);
  const double reconnect_s = std::chrono::duration<double>(Clock::now() - restarted).count();
  int drove = 0;
  for (const auto& [k, r] : w.snapshot()) {
    const auto& b = before[k];
    // On: d grew by more than half the outage's travel at 0.6 m/s, or a new run started (a lap ended).
    if (r.run_id != b.run_id || r.d_m > b.d_m + 0.5 * 0.6 * outage_s) ++drove;
  }
  std::printf("fleet_bench: broker killed for %.1f s: all %d back ONLINE with fresh state %s, %.1f s after the restart; %d/%d robots drove on through the outage\n",
              std::chrono::duration<double>(restarted - killed).count(), robots, back ? "yes" : "NO", reconnect_s, drove, robots);
  // 3. E-stop latency: one instantActions/estop per robot, one at a time; then an operator's
  //    releaseEstop (instantActions) and the next round.
  std::vector<double> lat;
  int failed = 0;
  for (int round = 0; round < rounds; ++round) {
    for (int k = 1; k <= robots; ++k) {
      char serial[16];
      std::snprintf(serial, sizeof serial, "sim%03d", k);
      const auto t0 = Clock::now();
      w.publish(std::string("magnav/v2/magnav/") + serial + "/instantActions/estop",
                R"({"actions":[{"actionId":"bench","actionType":"estop","blockingType":"HARD"}]})");
      if (w.wait([&](const auto& m) { auto it = m.find(serial); return it != m.end() && it->second.estopped; }, 5))
        lat.push_back(std::chrono::duration<double>(Clock::now() - t0).count());
      else
        ++failed;
    }
    if (round + 1 == rounds) break;
    for (int k = 1; k <= robots; ++k) {
      char serial[16];
      std::snprintf(serial, sizeof serial, "sim%03d", k);
      w.publish(std::string("magnav/v2/magnav/") + serial + "/instantActions",
                R"({"actions":[{"actionId":"release","actionType":"releaseEstop","actionParameters":[{"key":"to","value":"idle"}]}]})");
    }
    w.wait([&](const auto& m) {
      int n = 0;
      for (const auto& [key, r] : m) n += !r.estopped;
      return n >= robots;
    }, 30);
  }
  std::printf("fleet_bench: e-stop instantActions/estop -> state shows estopped (%zu e-stops, %d missed): p50 %.1f ms, p99 %.1f ms, max %.1f ms (target p99 <= 100 ms)\n",
              lat.size(), failed, 1e3 * pct(lat, 50), 1e3 * pct(lat, 99), 1e3 * pct(lat, 100));
  if (will_rounds > 0) measure_last_will(w, WillOptions{magnav, dir, dir + "/fleet.json", will_rounds, keepalive_s});
  sim.terminate();
  broker.kill_now();
  std::filesystem::remove_all(dir);
  return failed ? 1 : 0;
}

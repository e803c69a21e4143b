// The fleet over a real Mosquitto: the broker and three `magnav serve` (simulated robots on the
// small scenario, in-memory storage) are started here on a free loopback port with their own
// configs in a temp dir; an observer client (libmosquitto) sees what a fleet view sees. Every wait
// is on a condition with a deadline. Skips with a message when mosquitto is not installed
// (tools/install-deps.sh installs it).
#include <arpa/inet.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <condition_variable>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <mutex>
#include <regex>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>
#include <mosquitto.h>
#include <nlohmann/json.hpp>

#include "tests/fleet/harness.h"

namespace {

using nlohmann::json;
namespace fs = std::filesystem;
using namespace magnav::fleet_testing;

// What a fleet view sees: the latest payload of every topic, and every message in order.
class Observer {
 public:
  explicit Observer(int port, const std::string& id = "fleet-test-observer", const std::string& user = "",
                    const std::string& password = "") {
    mosquitto_lib_init();
    mosq_ = mosquitto_new(id.c_str(), true, this);
    if (!user.empty()) mosquitto_username_pw_set(mosq_, user.c_str(), password.c_str());
    mosquitto_int_option(mosq_, MOSQ_OPT_PROTOCOL_VERSION, MQTT_PROTOCOL_V5);
    mosquitto_connect_v5_callback_set(mosq_, [](mosquitto* m, void*, int rc, int, const mosquitto_property*) {
      if (rc == 0) mosquitto_subscribe_v5(m, nullptr, "magnav/v2/magnav/#", 1, 0, nullptr);
    });
    mosquitto_message_v5_callback_set(mosq_, [](mosquitto*, void* self, const mosquitto_message* msg, const mosquitto_property*) {
      auto* o = static_cast<Observer*>(self);
      std::lock_guard lock(o->mutex_);
      o->latest_[msg->topic] = std::string(static_cast<const char*>(msg->payload), static_cast<std::size_t>(msg->payloadlen));
      o->history_[msg->topic].push_back(o->latest_[msg->topic]);
      ++o->count_[msg->topic];
      o->cv_.notify_all();
    });
    mosquitto_reconnect_delay_set(mosq_, 1, 1, false);
    // The broker may still be starting: until it accepts (libmosquitto retries lost connections,
    // not a first one that failed).
    const auto end = Clock::now() + std::chrono::seconds(20);
    while (mosquitto_connect_async(mosq_, "127.0.0.1", port, 5) != MOSQ_ERR_SUCCESS && Clock::now() < end)
      std::this_thread::sleep_for(std::chrono::milliseconds(20));  // polling a condition, not timing
    mosquitto_loop_start(mosq_);
  }
  ~Observer() {
    mosquitto_disconnect(mosq_);
    mosquitto_loop_stop(mosq_, true);
    mosquitto_destroy(mosq_);
  }
  // Waits until pred(latest JSON of topic) holds; false at the deadline.
  bool wait(const std::string& topic, const std::function<bool(const json&)>& pred, double seconds) {
    std::unique_lock lock(mutex_);
    return cv_.wait_for(lock, std::chrono::duration<double>(seconds), [&] {
      auto it = latest_.find(topic);
      if (it == latest_.end()) return false;
      const json j = json::parse(it->second, nullptr, false);
      return !j.is_discarded() && pred(j);
    });
  }
  // Waits until any message seen on topic satisfies pred (events: not only the latest).
  bool wait_any(const std::string& topic, const std::function<bool(const json&)>& pred, double seconds) {
    std::unique_lock lock(mutex_);
    return cv_.wait_for(lock, std::chrono::duration<double>(seconds), [&] {
      for (const auto& text : history_[topic]) {
        const json j = json::parse(text, nullptr, false);
        if (!j.is_discarded() && pred(j)) return true;
      }
      return false;
    });
  }
  json latest(const std::string& topic) {
    std::lock_guard lock(mutex_);
    auto it = latest_.find(topic);
    return it == latest_.end() ? json() : json::parse(it->second, nullptr, false);
  }
  void forget(const std::string& topic) {
    std::lock_guard lock(mutex_);
    latest_.erase(topic);
  }
  bool seen(const std::string& topic) {
    std::lock_guard lock(mutex_);
    return latest_.count(topic) > 0;
  }
  bool publish(const std::string& topic, const std::string& payload) {
    return mosquitto_publish_v5(mosq_, nullptr, topic.c_str(), static_cast<int>(payload.size()), payload.data(), 1, false,
                                nullptr) == MOSQ_ERR_SUCCESS;
  }
  // Publishes until it succeeds (the observer may still be reconnecting) or the deadline.
  bool publish_when_connected(const std::string& topic, const std::string& payload, double seconds) {
    const auto end = Clock::now() + std::chrono::duration<double>(seconds);
    std::unique_lock lock(mutex_);
    while (Clock::now() < end) {
      lock.unlock();
      if (publish(topic, payload)) return true;
      lock.lock();
      cv_.wait_for(lock, std::chrono::milliseconds(50));
    }
    return false;
  }

 private:
  mosquitto* mosq_ = nullptr;
  std::mutex mutex_;
  std::condition_variable cv_;
  std::map<std::string, std::string> latest_;
  std::map<std::string, int> count_;
  std::map<std::string, std::vector<std::string>> history_;
};

// GET path from a serve on loopback: the body, or "" on failure.
std::string http_get(int port, const std::string& path) {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  timeval tv{5, 0};
  setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = htons(static_cast<std::uint16_t>(port));
  std::string out;
  if (connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0) {
    const std::string req = "GET " + path + " HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n\r\n";
    (void)!write(fd, req.data(), req.size());
    char buf[8192];
    ssize_t n;
    while ((n = read(fd, buf, sizeof buf)) > 0) out.append(buf, static_cast<std::size_t>(n));
  }
  close(fd);
  const auto body = out.find("\r\n\r\n");
  return body == std::string::npos ? "" : out.substr(body + 4);
}

std::string base(int k) { return "magnav/v2/magnav/r" + std::to_string(k); }

bool has_action(const json& state, const std::string& id, const std::string& status) {
  for (const auto& a : state.value("actionStates", json::array()))
    if (a.value("actionId", "") == id && a.value("actionStatus", "") == status) return true;
  return false;
}

class FleetTest : public ::testing::Test {
 protected:
  void SetUp() override {
    mosquitto_ = find_mosquitto();
    if (mosquitto_.empty()) GTEST_SKIP() << "mosquitto is not installed (tools/install-deps.sh installs it): fleet test skipped";
    char tmpl[] = "/tmp/magnav-fleet-XXXXXX";
    dir_ = mkdtemp(tmpl);
    port_ = free_port();
    std::ofstream(dir_ + "/mosquitto.conf") << "listener " << port_ << " 127.0.0.1\nallow_anonymous true\npersistence false\nset_tcp_nodelay true\n";
    start_broker();
    std::ifstream in(std::string(MAGNAV_SOURCE_DIR) + "/config/magnav.json");
    const json shipped = json::parse(in);
    for (int k = 1; k <= 3; ++k) {
      json c = shipped;
      c["fleet"] = {{"enabled", true}, {"broker_url", "mqtt://127.0.0.1:" + std::to_string(port_)},
                    {"serial_number", "r" + std::to_string(k)}, {"state_period_seconds", 0.5},
                    {"keepalive_seconds", 5}, {"reconnect_min_seconds", 1}, {"reconnect_max_seconds", 1}};
      const std::string path = dir_ + "/r" + std::to_string(k) + ".json";
      std::ofstream(path) << c.dump(1);
      start_robot(k);
    }
  }
  void TearDown() override {
    for (auto& [k, p] : robots_) p.terminate();
    broker_.kill_now();
    if (!dir_.empty() && !HasFailure()) fs::remove_all(dir_);
    else if (!dir_.empty()) std::printf("fleet test: logs kept in %s\n", dir_.c_str());
  }
  // Robot 1 keeps its database (the e-stop latch must survive a kill); the others in memory.
  void start_robot(int k) {
    const std::string name = "r" + std::to_string(k);
    robots_[k].start({std::string(MAGNAV_BINARY_DIR) + "/magnav", "serve", "--config", dir_ + "/" + name + ".json", "--db",
                      k == 1 ? dir_ + "/r1.db" : "none", "--listen", "127.0.0.1:0", "--scenario", "small", "--speed", "1.5"},
                     dir_ + "/" + name + ".log");
  }
  void start_broker() {
    broker_.start({mosquitto_, "-c", dir_ + "/mosquitto.conf"}, dir_ + "/mosquitto.log");
  }
  int http_port(int k) {
    std::smatch m;
    const std::string out = robots_[k].output();
    static const std::regex re("dashboard at http://127\\.0\\.0\\.1:([0-9]+)/");
    return std::regex_search(out, m, re) ? std::stoi(m[1]) : 0;
  }
  // Orders a run on route 1 until it is RUNNING (the route is taught in the background at start).
  void order_run(Observer& obs, int k) {
    bool running = false;
    for (int attempt = 0; attempt < 60 && !running; ++attempt) {
      const std::string id = "order-" + std::to_string(k) + "-" + std::to_string(attempt);
      ASSERT_TRUE(obs.publish(base(k) + "/order", json{{"orderId", id}, {"orderUpdateId", 0}, {"routeId", 1}}.dump()));
      ASSERT_TRUE(obs.wait(base(k) + "/state", [&](const json& s) { return has_action(s, id, "RUNNING") || has_action(s, id, "FAILED"); }, 20))
          << "robot " << k << ": no answer to order " << id << "\n" << robots_[k].output();
      running = has_action(obs.latest(base(k) + "/state"), id, "RUNNING");
      if (running) running_order_[k] = id;
      if (!running) {  // not taught yet ("no route 1"): try again at the next state
        const long seen = obs.latest(base(k) + "/state")["headerId"].get<long>();
        obs.wait(base(k) + "/state", [&](const json& s) { return s["headerId"].get<long>() > seen; }, 5);
      }
    }
    ASSERT_TRUE(running) << robots_[k].output();
    ASSERT_TRUE(obs.wait(base(k) + "/state", [](const json& s) { return s["mission"] == "repeating" && s["driving"] == true; }, 20));
  }

  // The steps of ThreeSupervisorsStateEstopLastWillBrokerLoss, in order.
  void every_supervisor_online(Observer& obs) {
    for (int k = 1; k <= 3; ++k) {
      ASSERT_TRUE(obs.wait(base(k) + "/connection", [](const json& c) { return c["connectionState"] == "ONLINE"; }, 30))
          << robots_[k].output();
      ASSERT_TRUE(obs.wait(base(k) + "/state", [](const json& s) { return s["protocol"] == "magnav-fleet/1"; }, 30));
      const auto first = obs.latest(base(k) + "/state")["headerId"].get<long>();
      ASSERT_TRUE(obs.wait(base(k) + "/state", [&](const json& s) { return s["headerId"].get<long>() > first; }, 10));
      EXPECT_EQ(obs.latest(base(k) + "/state")["serialNumber"], "r" + std::to_string(k));
    }
  }
  // Robot 1 e-stopped through the stop-only door, latched across a kill and a restart.
  void estop_robot_1_latched(Observer& obs) {
    // 3. An e-stop through the stop-only door stops robot 1; its state says so; the action is answered.
    ASSERT_TRUE(obs.publish(base(1) + "/instantActions/estop",
                            R"({"headerId":1,"actions":[{"actionId":"stop-1","actionType":"estop","blockingType":"HARD"}]})"));
    ASSERT_TRUE(obs.wait(base(1) + "/state", [](const json& s) {
      return s["estopped"] == true && s["driving"] == false && has_action(s, "stop-1", "FINISHED");
    }, 10)) << obs.latest(base(1) + "/state").dump();
    // The door refuses to resume, and no order lifts the e-stop.
    ASSERT_TRUE(obs.publish(base(1) + "/instantActions/estop", R"({"actions":[{"actionId":"go-1","actionType":"stopPause"}]})"));
    ASSERT_TRUE(obs.publish(base(1) + "/order", R"({"orderId":"after-estop","routeId":1})"));
    ASSERT_TRUE(obs.wait(base(1) + "/state", [](const json& s) { return has_action(s, "after-estop", "FAILED") && has_action(s, "go-1", "FAILED"); }, 10))
        << obs.latest(base(1) + "/state").dump();
    EXPECT_TRUE(obs.latest(base(1) + "/state")["estopped"]);
    // The REST side agrees: the same runtime, the same e-stop.
    int http1 = http_port(1);
    ASSERT_GT(http1, 0);
    EXPECT_EQ(json::parse(http_get(http1, "/api/v1/state"))["mission"], "estopped");
    // Latched like REST's: a SIGKILL and a restart come back e-stopped.
    robots_[1].kill_now();
    ASSERT_TRUE(obs.wait(base(1) + "/connection", [](const json& c) { return c["connectionState"] == "CONNECTIONBROKEN"; }, 15));
    obs.forget(base(1) + "/state");
    start_robot(1);
    ASSERT_TRUE(obs.wait(base(1) + "/connection", [](const json& c) { return c["connectionState"] == "ONLINE"; }, 30))
        << robots_[1].output();
    ASSERT_TRUE(obs.wait(base(1) + "/state", [](const json& s) { return s["estopped"] == true; }, 15)) << obs.latest(base(1) + "/state").dump();
    http1 = 0;
    const auto http_deadline = Clock::now() + std::chrono::seconds(20);
    while (http1 == 0 && Clock::now() < http_deadline) {
      http1 = http_port(1);
      if (!http1) std::this_thread::sleep_for(std::chrono::milliseconds(20));  // polling a condition, not timing
    }
    ASSERT_GT(http1, 0);
    EXPECT_EQ(json::parse(http_get(http1, "/api/v1/state"))["mission"], "estopped");
  }
  // Operators' instantActions on robot 3: pause, resume, cancel; the run's summary and events.
  void operator_actions_on_robot_3(Observer& obs) {
    auto act = [&](const std::string& id, const std::string& type) {
      return obs.publish(base(3) + "/instantActions",
                         json{{"actions", {{{"actionId", id}, {"actionType", type}, {"blockingType", "HARD"}}}}}.dump());
    };
    ASSERT_TRUE(act("p1", "startPause"));
    ASSERT_TRUE(obs.wait(base(3) + "/state", [](const json& s) { return s["mission"] == "paused" && has_action(s, "p1", "FINISHED"); }, 10));
    ASSERT_TRUE(act("r1", "stopPause"));
    ASSERT_TRUE(obs.wait(base(3) + "/state", [](const json& s) { return s["mission"] == "repeating" && has_action(s, "r1", "FINISHED"); }, 10));
    ASSERT_TRUE(act("c1", "cancelOrder"));
    ASSERT_TRUE(obs.wait(base(3) + "/runs", [](const json& r) { return r["outcome"] == "stopped" && r["distanceM"].get<double>() > 0; }, 10));
    const std::string order_id = running_order_[3];
    ASSERT_TRUE(obs.wait(base(3) + "/state", [&](const json& s) {
      return s["mission"] == "idle" && has_action(s, "c1", "FINISHED") && has_action(s, order_id, "FAILED");
    }, 10)) << obs.latest(base(3) + "/state").dump();
    ASSERT_TRUE(obs.wait_any(base(3) + "/events", [](const json& e) { return e["code"] == "run_stopped"; }, 10));
    ASSERT_TRUE(act("x1", "fly"));
    ASSERT_TRUE(obs.wait(base(3) + "/state", [](const json& s) { return has_action(s, "x1", "FAILED"); }, 10));
  }
  // 5. The broker killed: robot 2 drives on (REST shows d growing while no broker runs), then
  //    every link reconnects and state flows again.
  void broker_loss(Observer& obs) {
    const int http2 = http_port(2);
    ASSERT_GT(http2, 0);
    auto d_of = [&] {
      const json s = json::parse(http_get(http2, "/api/v1/state"), nullptr, false);
      return s.is_object() && s["localization"]["d_m"].is_number() ? s["localization"]["d_m"].get<double>() : -1.0;
    };
    broker_.kill_now();
    obs.forget(base(2) + "/state");
    obs.forget(base(1) + "/state");
    const double d_before = d_of();
    ASSERT_GT(d_before, 0);
    bool advanced = false;
    const auto end = Clock::now() + std::chrono::seconds(30);
    double d_now = d_before;
    while (Clock::now() < end && !advanced) {
      d_now = d_of();
      advanced = d_now > d_before + 2.0;  // 2 m of driving without a broker
      if (!advanced) std::this_thread::sleep_for(std::chrono::milliseconds(50));  // polling a condition, not timing
    }
    ASSERT_TRUE(advanced) << "d " << d_before << " -> " << d_now;
    EXPECT_EQ(json::parse(http_get(http2, "/api/v1/state"))["mission"], "repeating");
    start_broker();
    for (int k = 1; k <= 2; ++k)
      ASSERT_TRUE(obs.wait(base(k) + "/connection", [](const json& c) { return c["connectionState"] == "ONLINE"; }, 30)) << k;
    ASSERT_TRUE(obs.wait(base(2) + "/state", [&](const json& s) { return s["dM"].is_number() && s["dM"].get<double>() > d_before + 2.0; }, 15));
    ASSERT_TRUE(obs.wait(base(1) + "/state", [](const json& s) { return s["estopped"] == true; }, 15));  // still latched
  }

  std::string mosquitto_, dir_;
  int port_ = 0;
  Process broker_;
  std::map<int, Process> robots_;
  std::map<int, std::string> running_order_;
};

TEST_F(FleetTest, ThreeSupervisorsStateEstopLastWillBrokerLoss) {
  Observer obs(port_);
  // 1. Every supervisor is ONLINE and its state arrives, again and again (retained, periodic).
  ASSERT_NO_FATAL_FAILURE(every_supervisor_online(obs));
  // 2. Orders start runs on all three.
  for (int k = 1; k <= 3; ++k) order_run(obs, k);
  ASSERT_TRUE(obs.wait(base(2) + "/visualization", [](const json& v) { return v["agvPosition"]["positionInitialized"] == true; }, 10));

  ASSERT_NO_FATAL_FAILURE(estop_robot_1_latched(obs));
  ASSERT_NO_FATAL_FAILURE(operator_actions_on_robot_3(obs));

  // 4. A supervisor killed: its last will marks it broken within the keep-alive (5 s x 1.5).
  robots_[3].kill_now();
  ASSERT_TRUE(obs.wait(base(3) + "/connection", [](const json& c) { return c["connectionState"] == "CONNECTIONBROKEN"; }, 15));

  ASSERT_NO_FATAL_FAILURE(broker_loss(obs));
  // 6. A clean stop says OFFLINE (not the last will).
  robots_[2].terminate();
  ASSERT_TRUE(obs.wait(base(2) + "/connection", [](const json& c) { return c["connectionState"] == "OFFLINE"; }, 15));
}

// The last will on its own: one `magnav serve` with the shortest keep-alive libmosquitto takes
// (fleet.keepalive_seconds 5). SIGSTOP is a hung supervisor or a dead network (the socket stays
// open, no pings): the broker publishes the will, CONNECTIONBROKEN, once 1.5 x the keep-alive
// passed without a packet (Mosquitto 2.0 looks every ~6 s: 8-14 s here). SIGCONT: the link finds the broker dropped it and comes back ONLINE.
// SIGKILL: the kernel closes the socket and the broker publishes the will at once. Figures are
// printed (tools/fleet/bench.sh measures them under load), never asserted; the deadlines are
// failure guards.
TEST(FleetLastWill, AHungOrKilledSupervisorIsMarkedBroken) {
  const std::string mosq = find_mosquitto();
  if (mosq.empty()) GTEST_SKIP() << "mosquitto is not installed (tools/install-deps.sh installs it): fleet test skipped";
  char tmpl[] = "/tmp/magnav-fleet-will-XXXXXX";
  const std::string dir = mkdtemp(tmpl);
  const int port = free_port();
  std::ofstream(dir + "/mosquitto.conf") << "listener " << port << " 127.0.0.1\nallow_anonymous true\npersistence false\n";
  Process broker;
  broker.start({mosq, "-c", dir + "/mosquitto.conf"}, dir + "/mosquitto.log");
  std::ifstream in(std::string(MAGNAV_SOURCE_DIR) + "/config/magnav.json");
  json c = json::parse(in);
  const int keepalive_s = 5;
  c["fleet"] = {{"enabled", true}, {"broker_url", "mqtt://127.0.0.1:" + std::to_string(port)}, {"serial_number", "w1"},
                {"keepalive_seconds", keepalive_s}, {"reconnect_min_seconds", 1}, {"reconnect_max_seconds", 1}};
  std::ofstream(dir + "/w1.json") << c.dump(1);
  Process robot;
  auto start_robot = [&] {
    robot.start({std::string(MAGNAV_BINARY_DIR) + "/magnav", "serve", "--config", dir + "/w1.json", "--db", "none",
                 "--listen", "127.0.0.1:0", "--scenario", "small"},
                dir + "/w1.log");
  };
  start_robot();
  Observer obs(port, "fleet-will-observer");
  const std::string topic = "magnav/v2/magnav/w1/connection";
  auto is = [](const char* state) { return [state](const json& j) { return j["connectionState"] == state; }; };
  ASSERT_TRUE(obs.wait(topic, is("ONLINE"), 30)) << robot.output();

  ::kill(robot.pid, SIGSTOP);
  auto t0 = Clock::now();
  ASSERT_TRUE(obs.wait(topic, is("CONNECTIONBROKEN"), 30)) << broker.output();
  std::printf("fleet last will: SIGSTOP -> CONNECTIONBROKEN after %.2f s (keep-alive %d s: 1.5x, checked every ~6 s)\n",
              std::chrono::duration<double>(Clock::now() - t0).count(), keepalive_s);
  ::kill(robot.pid, SIGCONT);
  ASSERT_TRUE(obs.wait(topic, is("ONLINE"), 30)) << robot.output();

  robot.kill_now();
  t0 = Clock::now();
  ASSERT_TRUE(obs.wait(topic, is("CONNECTIONBROKEN"), 30)) << broker.output();
  std::printf("fleet last will: SIGKILL -> CONNECTIONBROKEN after %.3f s (the socket closed)\n",
              std::chrono::duration<double>(Clock::now() - t0).count());
  // Restarted, the same supervisor says ONLINE again over its own retained will.
  start_robot();
  ASSERT_TRUE(obs.wait(topic, is("ONLINE"), 30)) << robot.output();
  robot.terminate();
  ASSERT_TRUE(obs.wait(topic, is("OFFLINE"), 15));  // a clean stop is not the will
  broker.kill_now();
  if (!HasFailure()) std::filesystem::remove_all(dir);
}

// The shipped ACL (config/mosquitto/acl) on a real Mosquitto: robots write only their own topics
// and read only their own commands; staff may only e-stop; operators may order. A refused publish
// is dropped by the broker: each is followed by an allowed one from the same client, and when
// that one has arrived the refused one has not (the broker keeps one client's order).
TEST(FleetAcl, ShippedAclBindsAccountsToTopics) {
  const std::string mosq = find_mosquitto();
  const std::string passwd_tool = access("/usr/bin/mosquitto_passwd", X_OK) == 0 ? "/usr/bin/mosquitto_passwd" : "";
  if (mosq.empty() || passwd_tool.empty()) GTEST_SKIP() << "mosquitto / mosquitto_passwd not installed (tools/install-deps.sh installs them)";
  char tmpl[] = "/tmp/magnav-fleet-acl-XXXXXX";
  const std::string dir = mkdtemp(tmpl);
  const int port = free_port();
  bool first = true;
  for (const char* user : {"r1", "r2", "operator", "staff"}) {
    Process p;
    std::vector<std::string> argv{passwd_tool};
    if (first) argv.push_back("-c");
    argv.insert(argv.end(), {"-b", dir + "/passwd", user, std::string(user) + "-pw"});
    p.start(argv, dir + "/passwd.log");
    int status = 0;
    waitpid(p.pid, &status, 0);
    p.pid = -1;
    ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << p.output();
    first = false;
  }
  // Run as root, mosquitto reads the password file after dropping to the user `mosquitto`.
  std::filesystem::permissions(dir, std::filesystem::perms::owner_all | std::filesystem::perms::group_read |
                                        std::filesystem::perms::group_exec | std::filesystem::perms::others_read |
                                        std::filesystem::perms::others_exec);
  std::filesystem::permissions(dir + "/passwd", std::filesystem::perms::owner_read | std::filesystem::perms::owner_write |
                                                    std::filesystem::perms::group_read | std::filesystem::perms::others_read);
  // The shipped ACL copied beside the password file: the broker reads both as `mosquitto`, which
  // may not traverse the checkout (a clone in a 0700 temporary directory).
  std::filesystem::copy_file(std::string(MAGNAV_SOURCE_DIR) + "/config/mosquitto/acl", dir + "/acl");
  std::filesystem::permissions(dir + "/acl", std::filesystem::perms::owner_read | std::filesystem::perms::owner_write |
                                                 std::filesystem::perms::group_read | std::filesystem::perms::others_read);
  std::ofstream(dir + "/mosquitto.conf") << "listener " << port << " 127.0.0.1\nallow_anonymous false\npersistence false\n"
                                         << "password_file " << dir << "/passwd\nacl_file " << dir << "/acl\n";
  Process broker;
  broker.start({mosq, "-c", dir + "/mosquitto.conf"}, dir + "/mosquitto.log");
  const std::string b = "magnav/v2/magnav/";
  Observer op(port, "acl-operator", "operator", "operator-pw");
  Observer r1(port, "acl-r1", "r1", "r1-pw");
  Observer staff(port, "acl-staff", "staff", "staff-pw");
  auto any = [](const json&) { return true; };
  // Both subscriptions active before anything is judged: an operator's ping reaches r1 and itself.
  bool ready = false;
  for (int attempt = 0; attempt < 100 && !ready; ++attempt) {
    ASSERT_TRUE(op.publish_when_connected(b + "r1/order", R"({"ping":true})", 20));
    ready = r1.wait(b + "r1/order", any, 0.2) && op.wait(b + "r1/order", any, 0.2);
  }
  ASSERT_TRUE(ready) << broker.output();
  op.forget(b + "r1/order");
  r1.forget(b + "r1/order");
  // A robot: its own state yes, another robot's no.
  ASSERT_TRUE(r1.publish_when_connected(b + "r2/state", R"({"forged":true})", 20)) << broker.output();
  ASSERT_TRUE(r1.publish(b + "r1/state", R"({"n":1})"));
  ASSERT_TRUE(op.wait(b + "r1/state", any, 20)) << broker.output();
  EXPECT_FALSE(op.seen(b + "r2/state")) << "a robot wrote another robot's state";
  // Staff: e-stop yes; order and the operators' instantActions no.
  ASSERT_TRUE(staff.publish_when_connected(b + "r1/order", R"({"orderId":"x","routeId":1})", 20));
  ASSERT_TRUE(staff.publish(b + "r1/instantActions", R"({"actions":[]})"));
  ASSERT_TRUE(staff.publish(b + "r1/instantActions/estop", R"({"actions":[]})"));
  ASSERT_TRUE(op.wait(b + "r1/instantActions/estop", any, 20));
  EXPECT_FALSE(op.seen(b + "r1/order")) << "staff gave an order";
  EXPECT_FALSE(op.seen(b + "r1/instantActions")) << "staff wrote the operators' instantActions";
  // An operator orders; robot r1 reads its own commands, not r2's.
  ASSERT_TRUE(op.publish(b + "r2/order", R"({"orderId":"o2","routeId":1})"));
  ASSERT_TRUE(op.publish(b + "r1/order", R"({"orderId":"o1","routeId":1})"));
  ASSERT_TRUE(op.wait(b + "r2/order", any, 20));
  ASSERT_TRUE(r1.wait(b + "r1/order", any, 20));  // after r2's order: r1 would have had it first
  ASSERT_TRUE(r1.wait(b + "r1/instantActions/estop", any, 20));  // staff's e-stop reached the robot
  EXPECT_FALSE(r1.seen(b + "r2/order")) << "robot r1 read r2's orders";
  broker.kill_now();
  std::filesystem::remove_all(dir);
}

}  // namespace

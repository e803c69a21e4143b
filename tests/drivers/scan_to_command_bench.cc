// Issue 22's latency target: the last byte of a LIDAR scan in to the base's command out, p99 <= 1 ms.
// The whole supervisor path, nothing short-cut: a Runtime (the loop thread, the navigation core
// repeating a stored route, the run's recorder, publications) drives a RealRobot paced by its
// LIDAR, whose three devices are fake devices on socketpairs (tests/drivers/scripted_devices.h).
// A feeder thread plays the devices at 40 Hz: magnetometer packets and base telemetry, then one MD
// scan; the time its write returns (the last byte is readable by the supervisor) is the start;
// the time the base link has the V/S line that the cycle on that scan sent is the end.
//
//   build/bench/scan_to_command_bench [scans=2000] [loop_nice_increment=-5] [loop_realtime_priority=0]
// The feeder (the devices) runs SCHED_FIFO when it may: real devices answer without a scheduler,
// so the figure is the supervisor's, not the bench's own wake-up.
// Prints p50 / p90 / p99 / max in microseconds and how many scans got no command within 20 ms.
#include <poll.h>
#include <pthread.h>
#include <sched.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <thread>
#include <vector>

#include "server/runtime/robot_backend.h"
#include "server/storage/memory_store.h"
#include "tests/drivers/scripted_devices.h"
#include "tests/nav/nav_test_util.h"

namespace {

using namespace magnav;
using Clock = std::chrono::steady_clock;

double now_s() { return std::chrono::duration<double>(Clock::now().time_since_epoch()).count(); }

double quantile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<std::size_t>(q * static_cast<double>(v.size())))];
}

// Reads what the supervisor wrote to the base until a complete command line (V or S) arrives or
// timeout_s passes; the fake base takes every byte. Returns the arrival time, or a negative value.
double await_command(test::ScriptedLink& link, test::FakeBase& base, double timeout_s) {
  const double deadline = now_s() + timeout_s;
  std::string got;
  for (;;) {
    const std::string in = link.read();
    if (!in.empty()) {
      const double t = now_s();
      got += in;
      const std::string reply = base.on_input(in);
      if (!reply.empty()) link.write(reply);
      if (got.find("V,") != std::string::npos || got.find("S,") != std::string::npos) return t;
    }
    const double left = deadline - now_s();
    if (left <= 0) return -1;
    pollfd p{link.device_fd(), POLLIN, 0};
    (void)::poll(&p, 1, static_cast<int>(left * 1000) + 1);
  }
}

// The paper's robot's three devices as fakes behind socketpairs.
struct Devices {
  test::FakeUrg urg;
  test::FakeMip mip;
  test::FakeBase base{[] {
    test::FakeBaseOptions bo;
    bo.track_mm = 500;
    return bo;
  }()};
  test::ScriptedRobot links;
  drivers::robot::RobotConfig config;
  Devices() {
    config.name = "bench";
    config.lidar.url = "tcp://lidar:10940";
    config.magnetometer.url = "serial:/dev/mag";
    config.base.url = "serial:/dev/base";
    config.lidar_tm_syncs = 1;
    config.wheels = {0.1, 0.1, 4096, 4096};
    config.track_m = 0.5;
    config.control_rate_hz = 40;
    links.handshake = [this](const std::string& url) {
      if (url == config.lidar.url) return test::urg_handshake(urg, 1);
      if (url == config.magnetometer.url) return test::mip_handshake(mip, 1000, 100);
      return base.on_input(drivers::base::query_line(1));
    };
  }
};

struct Figures {
  std::vector<double> latency_us;
  int missed = 0;
};

// 40 Hz: magnetometer and telemetry, then the scan; the command that answers it is timed. The run
// starts after 20 scans; the first 40 are not counted.
bool measure(Devices& d, runtime::Runtime& rt, std::int64_t route_id, int scans, Figures* f) {
  test::ScriptedLink& lidar = *d.links.link(d.config.lidar.url);
  test::ScriptedLink& mag = *d.links.link(d.config.magnetometer.url);
  test::ScriptedLink& wheels = *d.links.link(d.config.base.url);
  auto tick = Clock::now();
  for (int i = 0; i < scans + 40; ++i) {
    tick += std::chrono::microseconds(25000);
    mag.write(d.mip.produce() + d.mip.produce() + d.mip.produce());
    wheels.write(d.base.produce());
    (void)await_command(wheels, d.base, 0.0);  // whatever the supervisor sent since (none expected)
    lidar.write(d.urg.produce());
    const double last_byte = now_s();
    const double out = await_command(wheels, d.base, 0.020);
    if (i >= 40) {
      if (out < 0) ++f->missed;
      else f->latency_us.push_back((out - last_byte) * 1e6);
    }
    if (i == 20) {
      runtime::RunRequest req;
      req.route_id = route_id;
      if (const auto r = rt.start_run(req); !r.ok()) {
        std::fprintf(stderr, "scan_to_command_bench: the run did not start: %s\n", r.detail.c_str());
        return false;
      }
    }
    std::this_thread::sleep_until(tick);
  }
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  const int scans = argc > 1 ? std::max(10, std::atoi(argv[1])) : 2000;
  Devices d;
  storage::MemoryStore store(1 << 16);
  const auto saved = store.save_route("bench", "a straight 400 m route", *nav::testing::straight_route(400.0), {});
  runtime::SteadyClock clock;
  runtime::RuntimeOptions ro;
  ro.speed_factor = 1.0;
  // As serve runs it (server.control_loop_nice_increment); argv[2] overrides (0: off).
  ro.loop_nice_increment = argc > 2 ? std::atoi(argv[2]) : -5;
  // argv[3]: server.control_loop_realtime_priority (0: off, the default).
  ro.loop_realtime_priority = argc > 3 ? std::atoi(argv[3]) : 0;
  nav::NavOptions nav;
  nav.wheel_base_meters = 0.5;
  runtime::Runtime rt(ro, nav, store, clock, runtime::make_robot_backend(d.config, d.links.opener(), now_s));
  rt.start();
  // The loop opens the three links on its first cycles (the handshakes wait in them).
  for (int i = 0; i < 400 && d.links.links.size() < 3; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  if (d.links.links.size() < 3) {
    std::fprintf(stderr, "scan_to_command_bench: the devices were not opened\n");
    return 1;
  }
  sched_param fifo{};
  fifo.sched_priority = 60;
  const bool feeder_rt = ::pthread_setschedparam(::pthread_self(), SCHED_FIFO, &fifo) == 0;
  Figures f;
  if (!measure(d, rt, saved.route_id, scans, &f)) return 1;
  const auto snap = rt.latest();
  const std::string mission = snap ? std::string(runtime::to_string(snap->mission)) : "?";
  rt.shutdown();
  std::printf("scan_to_command_bench: %zu scans (mission at the end: %s, navigation core stepping: %s, loop nice %+d, "
              "realtime %d, %s; devices %s)\n",
              f.latency_us.size(), mission.c_str(), snap && snap->has_telemetry ? "yes" : "no",
              ro.loop_nice_increment, ro.loop_realtime_priority,
              rt.metrics().loop_nice_applied ? "applied" : "refused", feeder_rt ? "SCHED_FIFO" : "normal");
  std::printf("  last scan byte in -> base command out [us]: p50 %.0f  p90 %.0f  p99 %.0f  max %.0f\n",
              quantile(f.latency_us, 0.5), quantile(f.latency_us, 0.9), quantile(f.latency_us, 0.99),
              quantile(f.latency_us, 1.0));
  std::printf("  scans without a command within 20 ms: %d (target p99 <= 1000 us)\n", f.missed);
  return f.missed > scans / 100 ? 1 : 0;
}

#include "server/drivers/robot/real_robot.h"

#include <poll.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>

#include "server/drivers/base/session.h"
#include "server/drivers/hokuyo/nav_scan.h"
#include "server/drivers/hokuyo/session.h"
#include "server/drivers/microstrain/nav_sample.h"
#include "server/drivers/microstrain/session.h"

namespace magnav::drivers::robot {

namespace {
// Upper bounds on the messages taken from one stream in one cycle (a backlog after a stall is
// worked off over a few cycles; the newest sample wins either way).
constexpr int kMaxScansPerCycle = 16;
constexpr int kMaxMagPerCycle = 256;
constexpr int kMaxTelemetryPerCycle = 256;

std::string format_s(double s) {
  char b[32];
  std::snprintf(b, sizeof b, "%.2f s", s);
  return b;
}

double wrap_pi(double a) { return std::remainder(a, 2.0 * M_PI); }
}  // namespace

Opener default_opener() {
  return [](const std::string& url, int timeout_ms, io::FdStream* out) {
    io::DeviceUrl u;
    std::string error;
    if (!io::parse_device_url(url, &u, &error)) return io::IoResult{io::IoStatus::kError, 0, error};
    return io::open_device(u, timeout_ms, out);
  };
}

struct RealRobot::Lidar {
  std::unique_ptr<hokuyo::ScipSession> session;
  hokuyo::Scan scan;
  bool fresh = false;
  bool pending = false;  // wait_input() took a scan that the next cycle() delivers
};
struct RealRobot::Mag {
  std::unique_ptr<microstrain::MipSession> session;
  microstrain::ImuSample sample;
  nav::MagnetometerSample out;
  bool fresh = false;
  std::uint64_t refused = 0;
};
struct RealRobot::Base {
  std::unique_ptr<base::BaseSession> session;
  base::OdometryTracker tracker;
  bool fresh = false;
  double delta_left_m = 0, delta_right_m = 0, stamp_s = 0;
  unsigned flags = 0;
  explicit Base(const base::WheelGeometry& g) : tracker(g) {}
};

RealRobot::RealRobot(RobotConfig config, HostClock clock, Opener opener)
    : cfg_(std::move(config)), clock_(std::move(clock)), opener_(std::move(opener)) {
  lidar_slot_.state.name = "lidar";
  lidar_slot_.state.url = cfg_.lidar.url;
  mag_slot_.state.name = "magnetometer";
  mag_slot_.state.url = cfg_.magnetometer.url;
  base_slot_.state.name = "base";
  base_slot_.state.url = cfg_.base.url;
  lidar_ = std::make_unique<Lidar>();
  mag_ = std::make_unique<Mag>();
  base_ = std::make_unique<Base>(cfg_.wheels);
  now_s_ = clock_();
  for (Slot* s : {&lidar_slot_, &mag_slot_, &base_slot_}) {
    s->next_open_s = now_s_;
    s->state.fault = s->state.name + " " + s->state.url + ": not connected yet";
  }
}

RealRobot::~RealRobot() { stop_base(); }

void RealRobot::stop_base() {
  if (base_ && base_->session) (void)base_->session->send_stop();
}

void RealRobot::failed(Slot& s, const std::string& why) {
  s.state.connected = false;
  s.state.last_error = why;
  const DeviceConfig& c = &s == &lidar_slot_ ? cfg_.lidar : &s == &mag_slot_ ? cfg_.magnetometer : cfg_.base;
  s.backoff_s = s.backoff_s <= 0 ? c.reconnect_min_s : std::min(2.0 * s.backoff_s, c.reconnect_max_s);
  s.next_open_s = now_s_ + s.backoff_s;
  s.state.fault = s.state.name + " " + s.state.url + ": " + why + " (reopening with backoff)";
  if (&s == &lidar_slot_) lidar_->session.reset();
  if (&s == &mag_slot_) mag_->session.reset();
  if (&s == &base_slot_) {
    base_->session.reset();
    s.state.battery.reset();  // a lost base reports nothing
  }
}

void RealRobot::opened(Slot& s, const std::string& identity) {
  if (s.ever_opened) ++s.state.reconnects;
  s.ever_opened = true;
  s.state.connected = true;
  s.state.identity = identity;
  s.backoff_s = 0;
  s.opened_s = clock_();
}

void RealRobot::sampled(Slot& s, double host_s) {
  s.last_sample_s = host_s;
  ++s.state.samples;
  s.recent.push_back(host_s);
}

void RealRobot::update_state(Slot& s) {
  const DeviceConfig& c = &s == &lidar_slot_ ? cfg_.lidar : &s == &mag_slot_ ? cfg_.magnetometer : cfg_.base;
  s.recent.erase(s.recent.begin(), std::lower_bound(s.recent.begin(), s.recent.end(), now_s_ - 1.0));
  s.state.rate_hz = static_cast<double>(s.recent.size());
  s.state.age_s = s.last_sample_s > -1e299 ? now_s_ - s.last_sample_s : nav::kNaN;
  s.state.stale = !(s.state.age_s <= c.stale_timeout_s);
  if (!s.state.connected) return;  // fault set by failed()
  if (s.state.stale) {
    s.state.fault = s.state.name + " " + s.state.url + ": no data for more than " + format_s(c.stale_timeout_s);
  } else {
    s.state.fault.clear();
  }
}

void RealRobot::open_lidar() {
  Slot& s = lidar_slot_;
  io::FdStream st;
  const io::IoResult r = opener_(cfg_.lidar.url, cfg_.lidar.open_timeout_ms, &st);
  if (!r.ok()) return failed(s, std::string("open: ") + r.message);
  hokuyo::SessionOptions o;
  o.read_timeout_ms = cfg_.lidar.open_timeout_ms;
  o.tm_syncs = cfg_.lidar_tm_syncs;
  o.start_step = cfg_.lidar_start_step;
  o.end_step = cfg_.lidar_end_step;
  o.cluster = cfg_.lidar_cluster;
  auto session = std::make_unique<hokuyo::ScipSession>(std::move(st), clock_, o);
  if (auto e = session->open(); !e.ok()) return failed(s, "handshake: " + e.message);
  if (auto e = session->start_streaming(); !e.ok()) return failed(s, "MD: " + e.message);
  session->set_read_timeout_ms(0);
  const auto& vv = session->identity().vv;
  auto get = [&](const char* k) {
    const auto it = vv.find(k);
    return it == vv.end() ? std::string("?") : it->second;
  };
  lidar_->session = std::move(session);
  opened(s, get("PROD") + " " + get("FIRM") + " " + get("SERI"));
}

void RealRobot::open_mag() {
  Slot& s = mag_slot_;
  io::FdStream st;
  const io::IoResult r = opener_(cfg_.magnetometer.url, cfg_.magnetometer.open_timeout_ms, &st);
  if (!r.ok()) return failed(s, std::string("open: ") + r.message);
  microstrain::SessionOptions o;
  o.read_timeout_ms = cfg_.magnetometer.open_timeout_ms;
  o.rate_hz = cfg_.magnetometer_rate_hz;
  auto session = std::make_unique<microstrain::MipSession>(std::move(st), clock_, o);
  if (auto e = session->open(); !e.ok()) return failed(s, "handshake: " + e.message);
  session->set_read_timeout_ms(0);
  const auto& info = session->device_info();
  const std::string identity = info.model_name + " fw " + std::to_string(info.firmware_version) + " " + info.serial_number;
  mag_->session = std::move(session);
  opened(s, identity);
}

void RealRobot::open_base() {
  Slot& s = base_slot_;
  io::FdStream st;
  const io::IoResult r = opener_(cfg_.base.url, cfg_.base.open_timeout_ms, &st);
  if (!r.ok()) return failed(s, std::string("open: ") + r.message);
  base::SessionOptions o;
  o.read_timeout_ms = cfg_.base.open_timeout_ms;
  auto session = std::make_unique<base::BaseSession>(std::move(st), clock_, o);
  base::Identity id;
  if (auto e = session->identify(&id); !e.ok()) return failed(s, "handshake: " + e.message);
  // The base's own figures are a bring-up check: the config's geometry is what counts.
  if (id.ticks_per_rev_left != std::lround(cfg_.wheels.ticks_per_rev_left) ||
      id.ticks_per_rev_right != std::lround(cfg_.wheels.ticks_per_rev_right) ||
      id.track_mm != std::lround(cfg_.track_m * 1000.0)) {
    s.state.last_error = "the base reports " + std::to_string(id.ticks_per_rev_left) + "/" +
                         std::to_string(id.ticks_per_rev_right) + " ticks per rev and track " +
                         std::to_string(id.track_mm) + " mm; the robot file says otherwise (the file is used)";
  }
  session->set_read_timeout_ms(0);
  base_->session = std::move(session);
  base_->tracker.reset();
  opened(s, id.name + " (protocol " + std::to_string(id.protocol_version) + ")");
}

int RealRobot::read_lidar_scans(int max_scans) {
  Slot& s = lidar_slot_;
  auto& ses = *lidar_->session;
  int taken = 0;
  for (; taken < max_scans; ++taken) {
    const hokuyo::SessionStatus st = ses.read_scan(&lidar_->scan);
    if (st.code == hokuyo::SessionStatus::Code::kTimeout) break;
    if (!st.ok()) {
      failed(s, st.message);
      return -1;
    }
    sampled(s, lidar_->scan.host_arrival_s);
  }
  return taken;
}

void RealRobot::poll_lidar() {
  Slot& s = lidar_slot_;
  lidar_->fresh = lidar_->pending;
  lidar_->pending = false;
  if (!lidar_->session) {
    if (now_s_ >= s.next_open_s) open_lidar();
    if (!lidar_->session) return;
  }
  const int taken = read_lidar_scans(kMaxScansPerCycle);
  if (taken < 0) {
    lidar_->fresh = false;
    return;
  }
  if (taken > 0) lidar_->fresh = true;
  auto& ses = *lidar_->session;
  s.state.bad_messages = ses.bad_blocks() + ses.parser_stats().errors;
  if (!ses.last_error().empty()) s.state.last_error = ses.last_error();
  if (lidar_->fresh) s.state.clock_offset_s = ses.clock().offset_s(lidar_->scan.sensor_stamp_s);
  if (now_s_ - std::max(s.last_sample_s, s.opened_s) > cfg_.lidar.reopen_silence_s)
    failed(s, "silent for more than " + format_s(cfg_.lidar.reopen_silence_s));
}

bool RealRobot::wait_input(double timeout_s, int wake_fd) {
  const double deadline = clock_() + std::max(0.0, timeout_s);
  for (;;) {
    // A whole scan in the parser already (or one taken before) is ready now.
    if (lidar_->pending) return true;
    if (lidar_->session) {
      now_s_ = clock_();
      const int taken = read_lidar_scans(1);
      if (taken > 0) {
        lidar_->pending = true;
        return true;
      }
    }
    const double left = deadline - clock_();
    if (left <= 0) return false;
    pollfd fds[2];
    nfds_t n = 0;
    if (wake_fd >= 0) fds[n++] = {wake_fd, POLLIN, 0};
    if (lidar_->session) fds[n++] = {lidar_->session->fd(), POLLIN, 0};
    const timespec ts{static_cast<time_t>(left), static_cast<long>((left - std::floor(left)) * 1e9)};
    const int r = ::ppoll(fds, n, &ts, nullptr);
    if (r == 0 || (r < 0 && errno != EINTR)) return false;                 // the time is up
    if (r > 0 && wake_fd >= 0 && fds[0].revents != 0) return false;  // a command: the caller runs it
    // Bytes (or a hang-up, which read_scan reports) from the LIDAR: parse them, then wait again
    // until the scan is whole.
  }
}

void RealRobot::poll_mag() {
  Slot& s = mag_slot_;
  mag_->fresh = false;
  if (!mag_->session) {
    if (now_s_ >= s.next_open_s) open_mag();
    if (!mag_->session) return;
  }
  auto& ses = *mag_->session;
  microstrain::HeadingOptions ho;
  ho.max_accel_deviation_g = cfg_.magnetometer_max_accel_deviation_g;
  for (int i = 0; i < kMaxMagPerCycle; ++i) {
    const microstrain::SessionStatus st = ses.read_sample(&mag_->sample);
    if (st.code == microstrain::SessionStatus::Code::kTimeout) break;
    if (!st.ok()) return failed(s, st.message);
    nav::MagnetometerSample m;
    std::string error;
    if (!microstrain::to_nav_sample(mag_->sample, ho, &m, &error)) {
      ++mag_->refused;  // accelerating, or no magnetometer field: no sample this time
      s.state.last_error = "sample refused: " + error;
      continue;
    }
    m.theta_y_rad = wrap_pi(m.theta_y_rad - cfg_.magnetometer_yaw_rad);
    mag_->out = m;
    mag_->fresh = true;
    sampled(s, mag_->sample.host_arrival_s);
  }
  const auto& ps = ses.parser_stats();
  s.state.bad_messages = ps.checksum_errors + ps.layout_errors + ses.bad_samples();
  if (!ses.last_error().empty()) s.state.last_error = ses.last_error();
  if (now_s_ - std::max(s.last_sample_s, s.opened_s) > cfg_.magnetometer.reopen_silence_s)
    failed(s, "silent for more than " + format_s(cfg_.magnetometer.reopen_silence_s));
}

void RealRobot::poll_base() {
  Slot& s = base_slot_;
  base_->fresh = false;
  base_->delta_left_m = base_->delta_right_m = 0;
  if (!base_->session) {
    if (now_s_ >= s.next_open_s) open_base();
    if (!base_->session) return;
  }
  auto& ses = *base_->session;
  for (int i = 0; i < kMaxTelemetryPerCycle; ++i) {
    base::Telemetry t;
    double arrival = 0;
    const base::SessionStatus st = ses.read_telemetry(&t, &arrival);
    if (st.code == base::SessionStatus::Code::kTimeout) break;
    if (!st.ok()) return failed(s, st.message);
    base::OdometryDelta d;
    if (base_->tracker.update(t, &d)) {
      base_->delta_left_m += d.delta_left_m;
      base_->delta_right_m += d.delta_right_m;
      base_->stamp_s = arrival;
      base_->fresh = true;
    }
    base_->flags = t.flags;
    sampled(s, arrival);
  }
  if (const auto& b = ses.battery())
    s.state.battery = BatteryState{b->voltage_mv < 0 ? nav::kNaN : 1e-3 * static_cast<double>(b->voltage_mv),
                                   b->charge_pct < 0 ? nav::kNaN : static_cast<double>(b->charge_pct)};
  s.state.bad_messages = ses.invalid_lines() + ses.base_errors();
  if (!ses.last_error().empty()) s.state.last_error = ses.last_error();
  if (now_s_ - std::max(s.last_sample_s, s.opened_s) > cfg_.base.reopen_silence_s)
    failed(s, "silent for more than " + format_s(cfg_.base.reopen_silence_s));
}

bool RealRobot::cycle(const nav::Command& cmd, nav::SensorFrame* frame) {
  now_s_ = clock_();
  // The command first, unless send_command() sent this very command after the previous frame.
  if (!command_sent_ || cmd.v_mps != sent_.v_mps || cmd.omega_radps != sent_.omega_radps) command_base(cmd);
  command_sent_ = false;
  poll_base();
  poll_lidar();
  poll_mag();
  now_s_ = clock_();
  for (Slot* s : {&lidar_slot_, &mag_slot_, &base_slot_}) update_state(*s);
  if (base_->session && (base_->flags & base::kFlagWatchdog) && !base_slot_.state.stale &&
      (cmd.v_mps != 0 || cmd.omega_radps != 0)) {
    base_slot_.state.last_error = "the base's watchdog holds the wheels (commands arrive late)";
  }

  *frame = nav::SensorFrame{};
  frame->stamp_s = now_s_;
  if (base_->fresh) {
    odo_.stamp_s = base_->stamp_s;
    odo_.delta_left_m = base_->delta_left_m;
    odo_.delta_right_m = base_->delta_right_m;
    frame->odometry = &odo_;
  }
  if (mag_->fresh) {
    mag_sample_ = mag_->out;
    frame->magnetometer = &mag_sample_;
  }
  if (lidar_->fresh) {
    hokuyo::to_nav_scan(lidar_->scan, cfg_.lidar_yaw_rad, &scan_);
    // The mapped sensor time, never later than the arrival (a clock estimate must not put a
    // scan in the future of the cycle).
    scan_.stamp_s = std::min(lidar_->scan.host_stamp_s, lidar_->scan.host_arrival_s);
    frame->scan = &scan_;
  }
  return true;
}

void RealRobot::command_base(const nav::Command& cmd) {
  // A base whose telemetry is stale is told to stop whatever was asked: the supervisor does not
  // drive blind on odometry it cannot see.
  if (!base_->session) return;
  const bool stale = !(clock_() - base_slot_.last_sample_s <= cfg_.base.stale_timeout_s);
  const base::SessionStatus st = stale ? base_->session->send_stop()
                                       : base_->session->send_velocity(cmd.v_mps, cmd.omega_radps);
  if (!st.ok()) failed(base_slot_, "command: " + st.message);
}

void RealRobot::send_command(const nav::Command& cmd) {
  command_base(cmd);
  sent_ = cmd;
  command_sent_ = true;
}

std::vector<DeviceState> RealRobot::devices() const {
  return {lidar_slot_.state, mag_slot_.state, base_slot_.state};
}

}  // namespace magnav::drivers::robot

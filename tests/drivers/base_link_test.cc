// The base link: the supervisor's parser, odometry and watchdog (pure), the reference base (C)
// on its own, and the session against a fake base running the reference on a pseudo-terminal.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "magnav_base.h"
#include "server/drivers/base/base_link.h"
#include "server/drivers/base/session.h"
#include "tests/drivers/fake_base.h"

namespace magnav::drivers::base {
namespace {

TEST(BaseLink, LinesRoundTripAndChecksumsAreChecked) {
  EXPECT_EQ(velocity_line(7, 0.5, -0.25), frame_line("V,7,500,-250"));
  const std::string t = frame_line("T,4294967000,-5,2147483647,12,1");
  BaseMessage m = parse_line(std::string_view(t).substr(0, t.size() - 1));
  ASSERT_EQ(m.kind, BaseMessage::Kind::kTelemetry) << m.text;
  EXPECT_EQ(m.telemetry.base_time_us, 4294967000u);
  EXPECT_EQ(m.telemetry.left_ticks, -5);
  EXPECT_EQ(m.telemetry.right_ticks, 2147483647);
  EXPECT_EQ(m.telemetry.ack_seq, 12u);
  EXPECT_EQ(m.telemetry.flags, kFlagWatchdog);
  std::string bad = t.substr(0, t.size() - 1);
  bad[3] = '5';
  EXPECT_EQ(parse_line(bad).kind, BaseMessage::Kind::kInvalid);
  EXPECT_NE(parse_line(bad).text.find("checksum mismatch"), std::string::npos);
  EXPECT_EQ(parse_line("T,1,2,3*").kind, BaseMessage::Kind::kInvalid);
  const std::string five = frame_line("T,1,2,3,4");
  EXPECT_NE(parse_line(five.substr(0, five.size() - 1)).text.find("want T,time_us"), std::string::npos);
}

TEST(BaseLink, ParserEverySplitAndOverlongLines) {
  const std::string s = frame_line("T,1,2,3,4,0") + std::string(200, 'x') + "\n" + frame_line("E,checksum") +
                        frame_line("I,1,base,4096,4096,400");
  for (std::size_t cut = 0; cut <= s.size(); ++cut) {
    BaseLineParser p;
    p.feed(s.data(), cut);
    p.feed(s.data() + cut, s.size() - cut);
    std::vector<BaseMessage::Kind> kinds;
    BaseMessage m;
    while (p.next(m)) kinds.push_back(m.kind);
    ASSERT_EQ(kinds, (std::vector<BaseMessage::Kind>{BaseMessage::Kind::kTelemetry, BaseMessage::Kind::kInvalid,
                                                     BaseMessage::Kind::kError, BaseMessage::Kind::kIdentity}))
        << cut;
  }
}

TEST(BaseLink, OdometryAcrossTheCounterAndClockWraps) {
  OdometryTracker o(WheelGeometry{0.1, 0.1, 4096, 4096});
  Telemetry a{4294967000u, 2147483000, -100, 1, 0};
  Telemetry b{a.base_time_us + 20000u, static_cast<std::int32_t>(static_cast<std::uint32_t>(a.left_ticks) + 4096u), -100 - 2048, 2, 0};
  OdometryDelta d;
  EXPECT_FALSE(o.update(a, &d));
  ASSERT_TRUE(o.update(b, &d));
  EXPECT_NEAR(d.base_dt_s, 0.020, 1e-12);
  EXPECT_NEAR(d.delta_left_m, 2 * M_PI * 0.1, 1e-12);
  EXPECT_NEAR(d.delta_right_m, -M_PI * 0.1, 1e-12);
  EXPECT_LT(b.left_ticks, 0);  // the counter did wrap
}

// Found by the base_line fuzz target: a tick difference past 2^30 (a jump that a corrupt line
// with a valid checksum can carry) overflowed int in "dl * 2" (UBSan: undefined behaviour, in
// practice a delta of the wrong sign); the delta is now computed in double and is exact.
TEST(BaseLink, OdometryTickJumpPastTwoToTheThirtyDoesNotOverflow) {
  OdometryTracker o(WheelGeometry{0.1, 0.1, 4096, 4096});
  OdometryDelta d;
  EXPECT_FALSE(o.update(Telemetry{0, 0, 0, 1, 0}, &d));
  ASSERT_TRUE(o.update(Telemetry{20000, 1500000000, -1500000000, 2, 0}, &d));
  EXPECT_DOUBLE_EQ(d.delta_left_m, 1500000000.0 * 2 * M_PI * 0.1 / 4096);
  EXPECT_DOUBLE_EQ(d.delta_right_m, -1500000000.0 * 2 * M_PI * 0.1 / 4096);
  EXPECT_GT(d.delta_left_m, 0);
  EXPECT_LT(d.delta_right_m, 0);
}

TEST(BaseLink, SupervisorWatchdog) {
  TelemetryWatchdog w(0.25);
  EXPECT_TRUE(w.stale(0.0));  // nothing heard yet
  w.heard(10.0);
  EXPECT_FALSE(w.stale(10.25));
  EXPECT_TRUE(w.stale(10.26));
}

// The reference base on its own: commands, refusals and its watchdog, with a hand-run clock.
struct RefBase {
  magnav_base b{};
  magnav_base_config cfg{};
  magnav_base_hooks hooks{};
  int32_t left = -1, right = -1;
  std::string out;
  void* user = nullptr;  // a test's own data for its extra hooks
  RefBase() {
    cfg.name = "ref";
    cfg.watchdog_us = 300000;
    cfg.telemetry_period_us = 20000;
    cfg.max_speed_mm_s = 1000;
    cfg.max_turn_mrad_s = 2000;
    cfg.track_mm = 400;
    cfg.ticks_per_rev_left = cfg.ticks_per_rev_right = 1000;
    hooks.set_wheel_speeds = [](void* u, int32_t l, int32_t r) {
      static_cast<RefBase*>(u)->left = l;
      static_cast<RefBase*>(u)->right = r;
    };
    hooks.read_ticks = [](void*, int32_t* l, int32_t* r) { *l = *r = 0; };
    hooks.write = [](void* u, const char* s, size_t n) { static_cast<RefBase*>(u)->out.append(s, n); };
    hooks.user = this;
    magnav_base_init(&b, &cfg, &hooks, 0);
  }
  void feed(const std::string& s) { magnav_base_feed(&b, s.data(), s.size()); }
};

TEST(ReferenceBase, CommandsWatchdogAndRefusals) {
  RefBase r;
  EXPECT_EQ(r.left, 0);  // stopped at start
  r.feed(velocity_line(1, 0.5, 1.0));
  EXPECT_EQ(r.left, 500 - 200);
  EXPECT_EQ(r.right, 500 + 200);
  magnav_base_tick(&r.b, 1000);
  EXPECT_EQ(r.out, "");  // the first telemetry is one period after start
  magnav_base_tick(&r.b, 20000);
  EXPECT_NE(r.out.find("T,20000,0,0,1,0*"), std::string::npos) << r.out;
  // A stale or repeated sequence number, a bad checksum and an out-of-range speed are refused.
  r.out.clear();
  r.feed(velocity_line(1, 0.1, 0.0));
  EXPECT_NE(r.out.find("E,stale seq"), std::string::npos) << r.out;
  r.feed("V,2,100,0*00\n");
  EXPECT_NE(r.out.find("E,checksum"), std::string::npos) << r.out;
  r.feed(velocity_line(3, 2.0, 0.0));
  EXPECT_NE(r.out.find("E,out of range"), std::string::npos) << r.out;
  EXPECT_EQ(r.left, 300);  // still the last good command
  EXPECT_EQ(r.b.lines_refused, 3u);
  // No command for 300 ms: wheels stop and the flag shows.
  magnav_base_tick(&r.b, 300000);
  EXPECT_EQ(r.left, 300);
  magnav_base_tick(&r.b, 300001 + 1000);
  EXPECT_EQ(r.left, 0);
  EXPECT_EQ(r.right, 0);
  r.out.clear();
  magnav_base_tick(&r.b, 320000);
  EXPECT_NE(r.out.find(",3*"), std::string::npos) << r.out;  // flags: watchdog | refused
  r.feed(query_line(9));
  EXPECT_NE(r.out.find("I,1,ref,1000,1000,400*"), std::string::npos) << r.out;
}

TEST(BaseLink, BatteryLinesAreOptionalAndRangeChecked) {
  auto parse = [](const std::string& payload) {
    const std::string l = frame_line(payload);
    return parse_line(std::string_view(l).substr(0, l.size() - 1));
  };
  BaseMessage m = parse("B,24150,87");
  ASSERT_EQ(m.kind, BaseMessage::Kind::kBattery) << m.text;
  EXPECT_EQ(m.battery.voltage_mv, 24150);
  EXPECT_EQ(m.battery.charge_pct, 87);
  m = parse("B,-1,40");  // a base with a battery management system but no voltage reading
  ASSERT_EQ(m.kind, BaseMessage::Kind::kBattery) << m.text;
  EXPECT_EQ(m.battery.voltage_mv, -1);
  EXPECT_EQ(m.battery.charge_pct, 40);
  EXPECT_NE(parse("B,-1,-1").text.find("neither"), std::string::npos);
  EXPECT_NE(parse("B,12000,101").text.find("charge_pct must be 0..100"), std::string::npos);
  EXPECT_NE(parse("B,-5,50").text.find("voltage_mv must be"), std::string::npos);
  EXPECT_NE(parse("B,12000").text.find("want B,voltage_mv,charge_pct"), std::string::npos);
  EXPECT_EQ(parse("B,12.5,50").kind, BaseMessage::Kind::kInvalid);
}

// The reference base sends B only with a read_battery hook and a period; a reading out of range
// becomes -1 (not measured), and a reading with nothing in it sends no line.
TEST(ReferenceBase, BatteryLinesEveryPeriodOnlyWhenTheHookSaysSo) {
  RefBase plain;
  for (std::uint32_t t = 1000; t <= 3000000; t += 1000) magnav_base_tick(&plain.b, t);
  EXPECT_EQ(plain.out.find("B,"), std::string::npos);  // no hook: no battery, ever

  struct Reading {
    int ok = 1;
    int32_t mv = 24150, pct = 87;
  } reading;
  RefBase r;
  r.cfg.battery_period_us = 1000000;
  r.hooks.user = &r;
  r.hooks.read_battery = [](void* u, int32_t* mv, int32_t* pct) {
    const auto* rd = static_cast<const Reading*>(static_cast<RefBase*>(u)->user);
    *mv = rd->mv;
    *pct = rd->pct;
    return rd->ok;
  };
  r.user = &reading;
  magnav_base_init(&r.b, &r.cfg, &r.hooks, 0);
  auto run_to = [&](std::uint32_t end_us) {
    r.out.clear();
    for (std::uint32_t t = r.b.now_us + 1000; t <= end_us; t += 1000) magnav_base_tick(&r.b, t);
    std::vector<std::string> lines;
    for (std::size_t at = r.out.find("B,"); at != std::string::npos; at = r.out.find("B,", at + 1))
      lines.push_back(r.out.substr(at, r.out.find('*', at) - at));
    return lines;
  };
  EXPECT_EQ(run_to(999000).size(), 0u);  // the first one period after start
  EXPECT_EQ(run_to(3000000), (std::vector<std::string>{"B,24150,87", "B,24150,87", "B,24150,87"}));
  reading.pct = 140;  // out of range: sent as not known
  EXPECT_EQ(run_to(4000000), (std::vector<std::string>{"B,24150,-1"}));
  reading.mv = -7;  // nothing left to say: no line
  EXPECT_EQ(run_to(5000000).size(), 0u);
  reading = Reading{};
  reading.ok = 0;  // no reading now
  EXPECT_EQ(run_to(6000000).size(), 0u);
  // Every line it sends is one the supervisor's parser takes.
  const std::string l = frame_line("B,24150,-1");
  EXPECT_EQ(parse_line(std::string_view(l).substr(0, l.size() - 1)).battery.charge_pct, -1);
}

HostClock ticking_clock() {
  auto t = std::make_shared<double>(0.0);
  return [t] { return *t += 0.001; };
}

io::FdStream connect(test::FakeDevice& dev) {
  io::DeviceUrl url;
  std::string error;
  EXPECT_TRUE(io::parse_device_url(dev.url(), &url, &error)) << error;
  io::FdStream s;
  EXPECT_TRUE(io::open_device(url, 5000, &s).ok());
  dev.host_opened();
  return s;
}

SessionOptions generous() {
  SessionOptions o;
  o.read_timeout_ms = 10000;
  return o;
}

// Drive an arc, a command after every telemetry line: the odometry from the base's ticks with the
// config's geometry follows the fake's kinematics (across the tick and clock wraps).
TEST(BaseSession, OdometryFollowsTheKinematics) {
  test::FakeBaseOptions fo;
  fo.lockstep_periods = 5;  // the host commands every line: never 300 ms late
  test::FakeBase fake(fo);
  test::FakeDevice dev(test::FakeDevice::Kind::kPty, &fake);
  BaseSession s(connect(dev), ticking_clock(), generous());
  Identity id;
  SessionStatus st = s.identify(&id);
  ASSERT_TRUE(st.ok()) << st.message;
  EXPECT_EQ(id.name, "fake-base");
  EXPECT_EQ(id.ticks_per_rev_left, 4096);
  OdometryTracker odo(WheelGeometry{0.1, 0.1, 4096, 4096});
  double x = 0, y = 0, th = 0;
  Telemetry t;
  std::uint32_t first_moving_time = 0;
  bool started = false;
  for (int i = 0; i < 250; ++i) {
    ASSERT_TRUE(s.send_velocity(0.5, 0.4).ok());
    ASSERT_TRUE(s.read_telemetry(&t, nullptr).ok());
    OdometryDelta d;
    if (!started) {
      // Lines made before the base took the first V carry the watchdog flag (a base starts
      // stopped); the reference is the first line after it.
      if (t.ack_seq < 2 || (t.flags & kFlagWatchdog)) continue;
      odo.update(t, &d);
      started = true;
      first_moving_time = t.base_time_us;
      continue;
    }
    ASSERT_TRUE(odo.update(t, &d));
    EXPECT_NEAR(d.base_dt_s, 0.020, 1e-9);
    EXPECT_EQ(t.flags & kFlagWatchdog, 0u) << i;
    const double dd = 0.5 * (d.delta_left_m + d.delta_right_m), dth = (d.delta_right_m - d.delta_left_m) / 0.4;
    x += dd * std::cos(th + 0.5 * dth);
    y += dd * std::sin(th + 0.5 * dth);
    th += dth;
  }
  ASSERT_TRUE(started) << "the base never took a command";
  dev.stop();
  const auto* p0 = fake.truth_at(first_moving_time);
  const auto* p = fake.truth_at(t.base_time_us);
  ASSERT_TRUE(p0 && p);
  // Relative to the pose at the first line (the fake may have moved before it).
  const double c = std::cos(p0->theta_rad), sn = std::sin(p0->theta_rad);
  const double rx = c * (p->x_m - p0->x_m) + sn * (p->y_m - p0->y_m);
  const double ry = -sn * (p->x_m - p0->x_m) + c * (p->y_m - p0->y_m);
  EXPECT_GT(std::hypot(rx, ry), 1.5);
  EXPECT_NEAR(x, rx, 0.005);
  EXPECT_NEAR(y, ry, 0.005);
  EXPECT_NEAR(th, p->theta_rad - p0->theta_rad, 0.005);
}

// Commands stop: the base stops its wheels after its watchdog (300 ms of base time) and says so.
TEST(BaseSession, BaseWatchdogStopsTheWheels) {
  test::FakeBase fake;
  test::FakeDevice dev(test::FakeDevice::Kind::kTcp, &fake);
  BaseSession s(connect(dev), ticking_clock(), generous());
  ASSERT_TRUE(s.send_velocity(0.3, 0.0).ok());
  Telemetry t;
  // Wait for the base to accept the command.
  int guard = 0;
  do {
    ASSERT_TRUE(s.read_telemetry(&t, nullptr).ok());
  } while (t.ack_seq != s.last_seq() && ++guard < 100000);
  const std::uint32_t accepted = t.base_time_us;
  std::int32_t ticks_at_stop = 0;
  std::uint32_t stopped_at = 0;
  for (int i = 0; i < 40; ++i) {
    ASSERT_TRUE(s.read_telemetry(&t, nullptr).ok());
    if (t.flags & kFlagWatchdog) {
      if (stopped_at == 0) {
        stopped_at = t.base_time_us;
        ticks_at_stop = t.left_ticks;
      }
      EXPECT_EQ(t.left_ticks, ticks_at_stop);  // no wheel moves once stopped
    }
  }
  ASSERT_NE(stopped_at, 0u) << "the base never stopped";
  const double after_s = static_cast<double>(stopped_at - accepted) * 1e-6;
  EXPECT_GE(after_s, 0.28);
  EXPECT_LE(after_s, 0.34 + 0.02);
}

// A base with a battery: its B lines, interleaved with telemetry, are kept by the session; one
// without never has a battery.
TEST(BaseSession, KeepsTheBasesBatteryReport) {
  test::FakeBaseOptions fo;
  fo.battery_period_us = 100000;  // every fifth telemetry period
  fo.battery_voltage_mv = 24150;
  fo.battery_charge_pct = 87;
  test::FakeBase fake(fo);
  test::FakeDevice dev(test::FakeDevice::Kind::kTcp, &fake);
  BaseSession s(connect(dev), ticking_clock(), generous());
  EXPECT_FALSE(s.battery().has_value());
  Telemetry t;
  for (int i = 0; i < 20; ++i) ASSERT_TRUE(s.read_telemetry(&t, nullptr).ok());
  ASSERT_TRUE(s.battery().has_value());
  EXPECT_EQ(s.battery()->voltage_mv, 24150);
  EXPECT_EQ(s.battery()->charge_pct, 87);
  EXPECT_EQ(s.invalid_lines(), 0u);

  test::FakeBase plain;
  test::FakeDevice dev2(test::FakeDevice::Kind::kTcp, &plain);
  BaseSession s2(connect(dev2), ticking_clock(), generous());
  for (int i = 0; i < 20; ++i) ASSERT_TRUE(s2.read_telemetry(&t, nullptr).ok());
  EXPECT_FALSE(s2.battery().has_value());
}

// The supervisor's side: a base that says nothing is a timeout; an unplugged one a disconnect.
TEST(BaseSession, SilenceAndUnplug) {
  struct Silent : test::Behaviour {
    std::string on_input(const std::string&) override { return {}; }
  } silent;
  test::FakeDevice quiet(test::FakeDevice::Kind::kPty, &silent);
  SessionOptions o;
  o.read_timeout_ms = 50;  // the timeout is the path under test
  BaseSession s(connect(quiet), ticking_clock(), o);
  Telemetry t;
  SessionStatus st = s.read_telemetry(&t, nullptr);
  EXPECT_EQ(st.code, SessionStatus::Code::kTimeout);
  EXPECT_EQ(st.message, "no telemetry for 50 ms");

  test::FakeBase fake;
  test::FakeDevice dev(test::FakeDevice::Kind::kPty, &fake);
  BaseSession s2(connect(dev), ticking_clock(), generous());
  ASSERT_TRUE(s2.read_telemetry(&t, nullptr).ok());
  dev.unplug();
  int in_flight = 0;
  while ((st = s2.read_telemetry(&t, nullptr)).ok() && in_flight < 100000) ++in_flight;
  EXPECT_EQ(st.code, SessionStatus::Code::kDisconnected) << st.message;
}

}  // namespace
}  // namespace magnav::drivers::base

// The SCIP session against a fake sensor on a pseudo-terminal and on loopback TCP.
#include <gtest/gtest.h>

#include <cmath>

#include "server/drivers/device_io/device_io.h"
#include "server/drivers/hokuyo/nav_scan.h"
#include "server/drivers/hokuyo/session.h"
#include "tests/drivers/fake_urg.h"

namespace magnav::drivers::hokuyo {
namespace {

using test::FakeDevice;
using test::FakeUrg;
using test::FakeUrgOptions;

// A host clock that moves 1 ms per reading (deterministic; the session only needs it monotonic).
HostClock ticking_clock() {
  auto t = std::make_shared<double>(100.0);
  return [t] { return *t += 0.001; };
}

io::FdStream connect(FakeDevice& dev) {
  io::DeviceUrl url;
  std::string error;
  EXPECT_TRUE(io::parse_device_url(dev.url(), &url, &error)) << error;
  io::FdStream s;
  const io::IoResult r = io::open_device(url, 5000, &s);
  EXPECT_TRUE(r.ok()) << r.message;
  dev.host_opened();
  return s;
}

SessionOptions generous() {
  SessionOptions o;
  o.read_timeout_ms = 10000;  // never reached unless the test is broken; nothing asserts time
  return o;
}

void expect_scan_matches(const Scan& scan, const FakeUrgOptions& o, std::uint64_t scan_no) {
  ASSERT_EQ(scan.ranges_m.size(), 1081u);
  int invalid = 0;
  for (int b = 0; b < 1081; ++b) {
    const std::uint32_t mm = FakeUrg::range_mm(o.seed, scan_no, b, o);
    if (mm < static_cast<std::uint32_t>(o.dmin)) {
      EXPECT_TRUE(std::isnan(scan.ranges_m[static_cast<std::size_t>(b)])) << b;
      ++invalid;
    } else {
      EXPECT_FLOAT_EQ(scan.ranges_m[static_cast<std::size_t>(b)], static_cast<float>(mm * 1e-3)) << b;
    }
  }
  EXPECT_GT(invalid, 100);
}

class SessionOnBoth : public ::testing::TestWithParam<FakeDevice::Kind> {};

TEST_P(SessionOnBoth, HandshakeIdentityAndStreaming) {
  FakeUrgOptions o;
  FakeUrg urg(o);
  FakeDevice dev(GetParam(), &urg);
  ScipSession s(connect(dev), ticking_clock(), generous());
  SessionStatus st = s.open();
  ASSERT_TRUE(st.ok()) << st.message;
  EXPECT_EQ(s.identity().vv.at("SERI"), "H0000001");
  EXPECT_EQ(s.identity().params.ares, 1440);
  EXPECT_EQ(s.identity().ii.at("LASR"), "OFF");
  EXPECT_TRUE(s.clock().ready());
  st = s.start_streaming();
  ASSERT_TRUE(st.ok()) << st.message;
  double last_sensor = -1;
  for (std::uint64_t i = 0; i < 12; ++i) {
    Scan scan;
    st = s.read_scan(&scan);
    ASSERT_TRUE(st.ok()) << st.message;
    EXPECT_EQ(scan.sequence, i);
    expect_scan_matches(scan, o, i);
    EXPECT_NEAR(scan.angle_min_rad, -135.0 * M_PI / 180, 1e-12);
    if (last_sensor >= 0) {
      EXPECT_NEAR(scan.sensor_stamp_s - last_sensor, 0.025, 1e-9);
    }
    last_sensor = scan.sensor_stamp_s;
    EXPECT_TRUE(std::isfinite(scan.host_stamp_s));
    nav::LidarScan ns;
    to_nav_scan(scan, 0.0, &ns);
    ASSERT_EQ(ns.valid.size(), 1081u);
    EXPECT_EQ(ns.valid[3], 0);
    EXPECT_EQ(ns.ranges_m[3], 0.0f);
    EXPECT_EQ(ns.valid[0], 1);
  }
  st = s.stop_streaming();
  EXPECT_TRUE(st.ok()) << st.message;
  const std::string sent = dev.received();
  EXPECT_EQ(sent.rfind("QT\nSCIP2.0\nVV\nPP\nII\nTM0\nTM1\n", 0), 0u) << sent;
  EXPECT_NE(sent.find("TM2\nMD0000108001000\n"), std::string::npos) << sent;
}

// A sensor still streaming from an earlier connection, met in the middle of a scan: QT and the
// drain bring the session up; the scans after MD are decoded from their first beam.
TEST_P(SessionOnBoth, OpensOnASensorThatIsStillStreaming) {
  FakeUrgOptions o;
  o.streaming_at_start = true;
  FakeUrg urg(o);
  FakeDevice dev(GetParam(), &urg);
  ScipSession s(connect(dev), ticking_clock(), generous());
  SessionStatus st = s.open();
  ASSERT_TRUE(st.ok()) << st.message;
  ASSERT_TRUE(s.start_streaming().ok());
  Scan scan;
  st = s.read_scan(&scan);
  ASSERT_TRUE(st.ok()) << st.message;
  // The fake numbers its scans by its clock: the scan's own timestamp says which one it was.
  const std::uint64_t scan_no = (scan.timestamp_ms24 - o.start_time_ms24) / o.scan_period_ms;
  EXPECT_GE(scan_no, 1u);  // scan 0 was the half one, dropped
  expect_scan_matches(scan, o, scan_no);
  EXPECT_GE(s.bad_blocks(), 1u);  // the half scan
}

// A corrupted scan in the stream is counted and skipped; the next one is decoded.
TEST_P(SessionOnBoth, CorruptScanIsSkippedAndNamed) {
  FakeUrgOptions o;
  o.corrupt_scan = 2;
  FakeUrg urg(o);
  FakeDevice dev(GetParam(), &urg);
  ScipSession s(connect(dev), ticking_clock(), generous());
  ASSERT_TRUE(s.open().ok());
  ASSERT_TRUE(s.start_streaming().ok());
  std::vector<double> stamps;
  for (int i = 0; i < 4; ++i) {
    Scan scan;
    ASSERT_TRUE(s.read_scan(&scan).ok());
    stamps.push_back(scan.sensor_stamp_s);
  }
  EXPECT_EQ(s.bad_blocks(), 1u);
  EXPECT_NE(s.last_error().find("checksum mismatch"), std::string::npos) << s.last_error();
  EXPECT_NEAR(stamps[2] - stamps[1], 0.050, 1e-9);  // scan 2 is missing
}

// Unplugging the sensor (the device end closes while it streams) is reported as a disconnect,
// not a crash. What was still in flight may arrive first (TCP delivers it; a pty hang-up may
// discard it, as an unplugged USB device loses it); then the session says so, every time.
TEST_P(SessionOnBoth, UnplugIsReportedAsDisconnect) {
  FakeUrg urg;
  FakeDevice dev(GetParam(), &urg);
  ScipSession s(connect(dev), ticking_clock(), generous());
  ASSERT_TRUE(s.open().ok());
  ASSERT_TRUE(s.start_streaming().ok());
  Scan scan;
  for (int i = 0; i < 3; ++i) ASSERT_TRUE(s.read_scan(&scan).ok());
  dev.unplug();
  SessionStatus st;
  int in_flight = 0;
  while ((st = s.read_scan(&scan)).ok() && in_flight < 100000) ++in_flight;
  EXPECT_EQ(st.code, SessionStatus::Code::kDisconnected) << st.message;
  EXPECT_EQ(s.read_scan(&scan).code, SessionStatus::Code::kDisconnected);
  EXPECT_EQ(s.bad_blocks(), 0u);  // a half scan at the cut is never complete, never decoded
}

INSTANTIATE_TEST_SUITE_P(PtyAndTcp, SessionOnBoth,
                         ::testing::Values(FakeDevice::Kind::kPty, FakeDevice::Kind::kTcp),
                         [](const ::testing::TestParamInfo<FakeDevice::Kind>& p) {
                           return p.param == FakeDevice::Kind::kPty ? std::string("pty") : std::string("tcp");
                         });

// TCP reconnect while the sensor keeps streaming: the host drops the connection mid-stream and
// connects again; the new session drains and streams on.
TEST(HokuyoSession, ReconnectWhileStreamingOverTcp) {
  FakeUrg urg;
  FakeDevice dev(FakeDevice::Kind::kTcp, &urg);
  ScipSession s(connect(dev), ticking_clock(), generous());
  ASSERT_TRUE(s.open().ok());
  ASSERT_TRUE(s.start_streaming().ok());
  Scan scan;
  ASSERT_TRUE(s.read_scan(&scan).ok());
  SessionStatus st = s.reconnect(connect(dev));
  ASSERT_TRUE(st.ok()) << st.message;
  ASSERT_TRUE(s.start_streaming().ok());
  ASSERT_TRUE(s.read_scan(&scan).ok());
  EXPECT_EQ(scan.ranges_m.size(), 1081u);
}

// An open on a silent line is a timeout that names the command, not a hang.
TEST(HokuyoSession, SilentDeviceTimesOut) {
  struct Silent : test::Behaviour {
    std::string on_input(const std::string&) override { return {}; }
  } silent;
  FakeDevice dev(FakeDevice::Kind::kPty, &silent);
  SessionOptions o;
  o.read_timeout_ms = 50;  // the path under test is the timeout itself
  ScipSession s(connect(dev), ticking_clock(), o);
  const SessionStatus st = s.open();
  EXPECT_EQ(st.code, SessionStatus::Code::kTimeout);
  EXPECT_EQ(st.message.rfind("QT: ", 0), 0u) << st.message;
}

TEST(DeviceUrl, ParsesAndRefuses) {
  io::DeviceUrl u;
  std::string e;
  ASSERT_TRUE(io::parse_device_url("serial:/dev/ttyACM0?baud=115200", &u, &e));
  EXPECT_EQ(u.path, "/dev/ttyACM0");
  EXPECT_EQ(u.baud, 115200);
  ASSERT_TRUE(io::parse_device_url("tcp://192.168.0.10:10940", &u, &e));
  EXPECT_EQ(u.host, "192.168.0.10");
  EXPECT_EQ(u.port, 10940);
  EXPECT_FALSE(io::parse_device_url("serial:/dev/ttyACM0?baud=12345", &u, &e));
  EXPECT_NE(e.find("unsupported baud rate 12345"), std::string::npos);
  EXPECT_FALSE(io::parse_device_url("tcp://host", &u, &e));
  EXPECT_FALSE(io::parse_device_url("/dev/ttyUSB0", &u, &e));
}

}  // namespace
}  // namespace magnav::drivers::hokuyo

// MicroStrain MIP: parser, messages, heading, and the session against a fake device.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <random>
#include <regex>

#include "server/drivers/microstrain/mag_heading.h"
#include "server/drivers/microstrain/mip_messages.h"
#include "server/drivers/microstrain/mip_parser.h"
#include "server/drivers/microstrain/nav_sample.h"
#include "server/drivers/microstrain/session.h"
#include "tests/drivers/fake_mip.h"

namespace magnav::drivers::microstrain {
namespace {

std::vector<std::uint8_t> from_hex(const std::string& h) {
  std::vector<std::uint8_t> b;
  for (std::size_t i = 0; i + 1 < h.size(); i += 2) b.push_back(static_cast<std::uint8_t>(std::stoi(h.substr(i, 2), nullptr, 16)));
  return b;
}

std::vector<MipPacket> parse_all(const std::vector<std::uint8_t>& b, MipParser* parser = nullptr) {
  MipParser local;
  MipParser& p = parser ? *parser : local;
  p.feed(b.data(), b.size());
  std::vector<MipPacket> out;
  MipPacket k;
  while (p.next(k)) out.push_back(k);
  return out;
}

// The MIP SDK's packet example output (MIT; copied with its README into tests/drivers/data).
struct VectorPacket {
  bool valid;
  std::vector<std::uint8_t> bytes;
  std::vector<std::pair<int, std::vector<std::uint8_t>>> fields;  // (descriptor, payload)
  std::string name;
};

std::vector<VectorPacket> load_vectors() {
  std::ifstream in(std::string(MAGNAV_SOURCE_DIR) + "/tests/drivers/data/mip_sdk_packet_vectors/packet_example_cpp_check.txt");
  std::vector<VectorPacket> v;
  const std::regex packet(R"((.*): desc_set=0x([0-9A-F]{2}) tot_len=(\d+) pay_len=(\d+) chk=(valid|invalid) \[([0-9A-F]*)\])");
  const std::regex field(R"(\s+\(([0-9A-F]{2}),([0-9A-F]{2})\): payload=\[([0-9A-F]*)\])");
  std::string line;
  std::smatch m;
  while (std::getline(in, line)) {
    if (std::regex_match(line, m, packet)) {
      v.push_back(VectorPacket{m[5] == "valid", from_hex(m[6]), {}, m[1]});
      EXPECT_EQ(v.back().bytes.size(), std::stoul(m[3])) << line;
    } else if (std::regex_match(line, m, field) && !v.empty()) {
      v.back().fields.emplace_back(std::stoi(m[2], nullptr, 16), from_hex(m[3]));
    }
  }
  return v;
}

TEST(MipVectors, ValidPacketsParseInvalidOnesDoNot) {
  const auto vs = load_vectors();
  ASSERT_EQ(vs.size(), 11u) << "tests/drivers/data/mip_sdk_packet_vectors missing or changed";
  int valid = 0;
  for (const auto& v : vs) {
    SCOPED_TRACE(v.name);
    const auto ps = parse_all(v.bytes);
    if (!v.valid) {
      EXPECT_TRUE(ps.empty());
      continue;
    }
    ++valid;
    ASSERT_EQ(ps.size(), 1u);
    EXPECT_EQ(ps[0].descriptor_set, v.bytes[2]);
    ASSERT_EQ(ps[0].fields.size(), v.fields.size());
    for (std::size_t i = 0; i < v.fields.size(); ++i) {
      EXPECT_EQ(ps[0].fields[i].descriptor, v.fields[i].first);
      EXPECT_EQ(ps[0].fields[i].data, v.fields[i].second);
    }
    // Rebuilt from its fields, the packet is byte for byte the vector (builder and checksum).
    std::vector<MipField> f;
    for (const auto& [d, data] : v.fields) f.push_back(MipField{static_cast<std::uint8_t>(d), data});
    EXPECT_EQ(build_packet(v.bytes[2], f), v.bytes);
  }
  EXPECT_EQ(valid, 7);
}

TEST(MipVectors, SensorPacketDecodesToThePrintedValues) {
  const auto vs = load_vectors();
  ASSERT_FALSE(vs.empty());
  const auto& v = vs[vs.size() - 1];
  ASSERT_EQ(v.bytes[2], 0x80);
  const auto ps = parse_all(v.bytes);
  ASSERT_EQ(ps.size(), 1u);
  ImuData d;
  std::string error;
  ASSERT_TRUE(decode_imu(ps[0], &d, &error)) << error;
  ASSERT_TRUE(d.reference_time_ns);
  EXPECT_EQ(*d.reference_time_ns, 23067000000ull);
  ASSERT_TRUE(d.accel_g && d.gyro_radps);
  EXPECT_NEAR((*d.accel_g)[0], 0.077592, 5e-7);
  EXPECT_NEAR((*d.accel_g)[1], 0.000061, 5e-7);
  EXPECT_NEAR((*d.accel_g)[2], -0.979233, 5e-7);
  EXPECT_NEAR((*d.gyro_radps)[0], -0.002138, 5e-7);
  EXPECT_NEAR((*d.gyro_radps)[1], -0.003283, 5e-7);
  EXPECT_NEAR((*d.gyro_radps)[2], -0.005192, 5e-7);
  EXPECT_FALSE(d.mag_gauss);
  EXPECT_EQ(d.unknown_fields, 3);  // 0xD6, 0x07, 0x08
}

TEST(MipCommands, MessageFormatMatchesTheSdkVector) {
  EXPECT_EQ(cmd_message_format(0x80, {0xD5, 0x04, 0x05}, 10),
            from_hex("75650C0E0E0F018003D5000A04000A05000A91CE"));
  EXPECT_EQ(mip_checksum(from_hex("75650100").data(), 4), (std::array<std::uint8_t, 2>{0xDB, 0x05}));
  EXPECT_EQ(cmd_imu_message_format({0x04, 0x06}, 10).size(), 6u + 2 + 2 + 6);
  const auto ds = cmd_data_stream(0x01, true);
  ASSERT_EQ(parse_all(ds).size(), 1u);
  EXPECT_EQ(parse_all(ds)[0].fields[0].data, (std::vector<std::uint8_t>{0x01, 0x01, 0x01}));
}

std::vector<std::uint8_t> stream_of(int n) {
  std::vector<std::uint8_t> s;
  for (int i = 0; i < n; ++i) {
    const auto p = build_imu_packet(test::fake_mip_sample(static_cast<std::uint64_t>(i)));
    s.insert(s.end(), p.begin(), p.end());
  }
  return s;
}

TEST(MipParser, EverySplitPoint) {
  const auto s = stream_of(3);
  for (std::size_t cut = 0; cut <= s.size(); ++cut) {
    MipParser p;
    p.feed(s.data(), cut);
    p.feed(s.data() + cut, s.size() - cut);
    MipPacket k;
    int n = 0;
    while (p.next(k)) {
      ImuData d;
      std::string error;
      ASSERT_TRUE(decode_imu(k, &d, &error)) << error;
      EXPECT_EQ(*d.internal_ticks, static_cast<std::uint32_t>(625 * n));
      ++n;
    }
    ASSERT_EQ(n, 3) << "cut " << cut;
  }
}

// Garbage with false syncs, truncated packets and flipped bytes between good packets: every
// good packet is found, every damaged one is dropped, nothing else comes out.
TEST(MipParser, ResynchronisesAfterGarbageAndCorruption) {
  std::mt19937_64 rng(11);
  std::vector<std::uint8_t> s;
  int good = 0, damaged = 0;
  for (int i = 0; i < 300; ++i) {
    auto p = build_imu_packet(test::fake_mip_sample(static_cast<std::uint64_t>(i)));
    switch (i % 4) {
      case 0: {  // noise with a sync pair and a plausible header in it
        std::vector<std::uint8_t> g{0x75, 0x65, 0x80, 0x20};
        for (int k = 0; k < 1 + static_cast<int>(rng() % 40); ++k) g.push_back(static_cast<std::uint8_t>(rng()));
        s.insert(s.end(), g.begin(), g.end());
        ++good;
        break;
      }
      case 1:  // a flipped payload byte
        p[6 + rng() % (p.size() - 8)] ^= 0x10;
        ++damaged;
        break;
      case 2:  // truncated: the next packet starts inside it
        p.resize(p.size() - 1 - rng() % 10);
        ++damaged;
        break;
      default:
        ++good;
    }
    s.insert(s.end(), p.begin(), p.end());
  }
  MipParser parser;
  std::size_t pos = 0;
  while (pos < s.size()) {
    const std::size_t n = std::min<std::size_t>(s.size() - pos, 1 + rng() % 64);
    parser.feed(s.data() + pos, n);
    pos += n;
  }
  MipPacket k;
  int got = 0;
  while (parser.next(k)) {
    ImuData d;
    std::string error;
    ASSERT_TRUE(decode_imu(k, &d, &error)) << error;
    const std::uint32_t i = *d.internal_ticks / 625;
    EXPECT_TRUE(i % 4 == 0 || i % 4 == 3) << i;
    ++got;
  }
  EXPECT_EQ(got, good);
  EXPECT_GE(parser.stats().checksum_errors, static_cast<std::uint64_t>(damaged / 2));
}

TEST(MipParser, FuzzedBytesNeverCrash) {
  std::mt19937_64 rng(13);
  MipParser p;
  std::vector<std::uint8_t> b(4096);
  for (int i = 0; i < 300; ++i) {
    for (auto& x : b) {
      const auto r = rng() % 64;
      x = r == 0 ? 0x75 : r == 1 ? 0x65 : static_cast<std::uint8_t>(rng());
    }
    p.feed(b.data(), b.size());
    MipPacket k;
    while (p.next(k)) {
      ImuData d;
      std::string error;
      (void)decode_imu(k, &d, &error);
    }
  }
  SUCCEED() << p.stats().checksum_errors << " checksum errors";
}

TEST(MipParser, LayoutErrorWithAGoodChecksumIsRefused) {
  // Field length 5 in a 4-byte payload, checksum computed right.
  std::vector<std::uint8_t> b{0x75, 0x65, 0x80, 0x04, 0x05, 0x04, 0x00, 0x00};
  const auto ck = mip_checksum(b.data(), b.size());
  b.push_back(ck[0]);
  b.push_back(ck[1]);
  MipParser p;
  EXPECT_TRUE(parse_all(b, &p).empty());
  EXPECT_EQ(p.stats().layout_errors, 1u);
  EXPECT_NE(p.last_error().find("has length 5"), std::string::npos) << p.last_error();
}

TEST(MipDecode, WrongFieldSizeIsAnError) {
  MipPacket k;
  k.descriptor_set = 0x80;
  k.fields.push_back(MipField{0x06, std::vector<std::uint8_t>(8)});
  ImuData d;
  std::string error;
  EXPECT_FALSE(decode_imu(k, &d, &error));
  EXPECT_EQ(error, "scaled mag (0x06): 8 bytes, want 12");
}

// Level: theta_y is the heading counter-clockwise; bz the up component (negative in a field that
// points down, as in the simulator's campus world).
TEST(MagHeading, LevelHeadingIsCounterClockwise) {
  HeadingOptions o;
  for (int k = -17; k <= 17; ++k) {
    const double h = 0.18 * k;
    const ImuData d = test::fake_mip_sample(0);
    const std::array<double, 3> m{0.3 * std::cos(h), 0.3 * std::sin(h), 0.35};
    MagHeading out;
    std::string error;
    ASSERT_TRUE(mag_heading(&*d.accel_g, m, o, &out, &error)) << error;
    EXPECT_NEAR(std::remainder(out.theta_y_rad - h, 2 * M_PI), 0.0, 1e-12) << h;
    EXPECT_NEAR(out.bz_gauss, -0.35, 1e-12);
  }
}

// Pitched and rolled: the tilt-compensated bz and theta_y are the level ones; without the
// compensation (level assumed) they would be off.
TEST(MagHeading, TiltCompensation) {
  const double h = 0.7, pitch = 0.15, roll = -0.1;
  // World (north, east, down) -> device: R = Rx(roll) Ry(pitch) Rz(yaw), yaw clockwise = -h.
  auto rot = [&](std::array<double, 3> v) {
    const double y = -h;
    std::array<double, 3> a{std::cos(y) * v[0] + std::sin(y) * v[1], -std::sin(y) * v[0] + std::cos(y) * v[1], v[2]};
    std::array<double, 3> b{std::cos(pitch) * a[0] - std::sin(pitch) * a[2], a[1], std::sin(pitch) * a[0] + std::cos(pitch) * a[2]};
    return std::array<double, 3>{b[0], std::cos(roll) * b[1] + std::sin(roll) * b[2], -std::sin(roll) * b[1] + std::cos(roll) * b[2]};
  };
  const auto m = rot({0.3, 0.0, 0.35});
  const auto f = rot({0.0, 0.0, -1.0});
  MagHeading out;
  std::string error;
  ASSERT_TRUE(mag_heading(&f, m, HeadingOptions{}, &out, &error)) << error;
  EXPECT_NEAR(out.theta_y_rad, h, 1e-9);
  EXPECT_NEAR(out.bz_gauss, -0.35, 1e-9);
  EXPECT_GT(out.tilt_rad, 0.15);
  HeadingOptions level;
  level.level_without_accel = true;
  ASSERT_TRUE(mag_heading(nullptr, m, level, &out, &error));
  EXPECT_GT(std::fabs(out.bz_gauss + 0.35), 0.02);
  // Accelerating: |f| = 1.3 g is refused, with the figure.
  const std::array<double, 3> hard{0.0, 0.83, -1.0};
  EXPECT_FALSE(mag_heading(&hard, m, HeadingOptions{}, &out, &error));
  EXPECT_NE(error.find("is not gravity alone"), std::string::npos) << error;
}

TEST(MagHeading, NavSampleFromImu) {
  ImuSample s;
  s.data = test::fake_mip_sample(50);
  s.host_arrival_s = 12.5;
  nav::MagnetometerSample m;
  std::string error;
  ASSERT_TRUE(to_nav_sample(s, HeadingOptions{}, &m, &error)) << error;
  EXPECT_DOUBLE_EQ(m.stamp_s, 12.5);
  EXPECT_NEAR(m.theta_y_rad, 0.5, 1e-6);
  EXPECT_NEAR(m.bz_gauss, -0.35, 1e-6);
  s.data.mag_gauss.reset();
  EXPECT_FALSE(to_nav_sample(s, HeadingOptions{}, &m, &error));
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
  const io::IoResult r = io::open_device(url, 5000, &s);
  EXPECT_TRUE(r.ok()) << r.message;
  dev.host_opened();
  return s;
}

struct SessionCase {
  test::FakeDevice::Kind kind;
  bool new_firmware;
  bool streaming_at_start;
};

class MipSessionTest : public ::testing::TestWithParam<SessionCase> {};

TEST_P(MipSessionTest, ConfiguresStreamsAndSurvivesGarbage) {
  test::FakeMipOptions o;
  o.new_firmware = GetParam().new_firmware;
  o.streaming_at_start = GetParam().streaming_at_start;
  o.garbage_every = 5;
  test::FakeMip mip(o);
  test::FakeDevice dev(GetParam().kind, &mip);
  SessionOptions so;
  so.read_timeout_ms = 10000;
  so.rate_hz = 100;
  MipSession s(connect(dev), ticking_clock(), so);
  const SessionStatus st = s.open();
  ASSERT_TRUE(st.ok()) << st.message;
  EXPECT_EQ(s.device_info().model_name, "3DM-GX5-25");
  EXPECT_EQ(s.device_info().serial_number, "6251.12345");
  EXPECT_EQ(s.device_info().firmware_version, 3000);
  EXPECT_EQ(s.base_rate_hz(), 1000);
  EXPECT_EQ(s.decimation(), 10);
  EXPECT_EQ(s.uses_new_message_format(), GetParam().new_firmware);
  std::uint32_t last_ticks = 0;
  for (int i = 0; i < 30; ++i) {
    ImuSample sample;
    const SessionStatus r = s.read_sample(&sample);
    ASSERT_TRUE(r.ok()) << r.message;
    ASSERT_TRUE(sample.data.mag_gauss && sample.data.accel_g && sample.data.internal_ticks);
    const std::uint64_t n = *sample.data.internal_ticks / 625;
    if (i > 0) {
      EXPECT_GT(*sample.data.internal_ticks, last_ticks);
    }
    last_ticks = *sample.data.internal_ticks;
    nav::MagnetometerSample m;
    std::string error;
    ASSERT_TRUE(to_nav_sample(sample, HeadingOptions{}, &m, &error)) << error;
    EXPECT_NEAR(std::remainder(m.theta_y_rad - 0.01 * static_cast<double>(n), 2 * M_PI), 0.0, 1e-5);
  }
  EXPECT_GT(s.parser_stats().checksum_errors + s.parser_stats().skipped_bytes, 0u);
  dev.unplug();
  SessionStatus end;
  ImuSample sample;
  int in_flight = 0;
  while ((end = s.read_sample(&sample)).ok() && in_flight < 1000000) ++in_flight;
  EXPECT_EQ(end.code, SessionStatus::Code::kDisconnected) << end.message;
}

INSTANTIATE_TEST_SUITE_P(
    Cases, MipSessionTest,
    ::testing::Values(SessionCase{test::FakeDevice::Kind::kPty, false, false},
                      SessionCase{test::FakeDevice::Kind::kTcp, false, true},
                      SessionCase{test::FakeDevice::Kind::kPty, true, true},
                      SessionCase{test::FakeDevice::Kind::kTcp, true, false}),
    [](const ::testing::TestParamInfo<SessionCase>& p) {
      return std::string(p.param.kind == test::FakeDevice::Kind::kPty ? "pty" : "tcp") +
             (p.param.new_firmware ? "_new_firmware" : "_gx4") +
             (p.param.streaming_at_start ? "_was_streaming" : "");
    });

}  // namespace
}  // namespace magnav::drivers::microstrain

// SCIP 2.0 parser, messages and encoder: pure tests (no I/O).
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <random>
#include <sstream>

#include "server/drivers/hokuyo/scan.h"
#include "server/drivers/hokuyo/scip_encoder.h"
#include "server/drivers/hokuyo/scip_messages.h"
#include "server/drivers/hokuyo/scip_parser.h"
#include "tests/drivers/fake_urg.h"

namespace magnav::drivers::hokuyo {
namespace {

std::vector<ScipResponse> parse_all(const std::string& bytes) {
  ScipParser p;
  p.feed(bytes);
  std::vector<ScipResponse> out;
  ScipResponse r;
  while (p.next(r)) out.push_back(r);
  return out;
}

std::string unescape_lf(const std::string& s) {
  std::string o;
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (s[i] == '\\' && i + 1 < s.size() && s[i + 1] == 'n') {
      o += '\n';
      ++i;
    } else {
      o += s[i];
    }
  }
  return o;
}

// Every vector of ../shared/data/scip2_test_vectors (Apache-2.0 spec examples and real VV/PP
// lines; not copied here because parts have no licence stated).
TEST(ScipVectors, SharedVectorsDecode) {
  const std::string path = std::string(MAGNAV_SHARED_DATA_DIR) + "/scip2_test_vectors/scip2_vectors.txt";
  std::ifstream in(path);
  if (!in) GTEST_SKIP() << "shared SCIP vectors not found at " << path;
  std::string line;
  int checked = 0;
  ScipParameters pp;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::vector<std::string> f;
    std::stringstream ss(line);
    std::string part;
    while (std::getline(ss, part, '\t')) f.push_back(part);
    ASSERT_GE(f.size(), 3u) << line;
    const std::string& kind = f[0];
    const std::string& input = f[1];
    const std::string& expect = f[2];
    SCOPED_TRACE(line);
    if (kind == "checksum") {
      EXPECT_EQ(std::string(1, scip_checksum(input)), expect);
    } else if (kind.rfind("decode", 0) == 0) {
      ASSERT_TRUE(scip_decode(input));
      EXPECT_EQ(std::to_string(*scip_decode(input)), expect);
    } else if (kind == "paramline" || kind == "vv_line" || kind == "pp_line" || kind == "paramline_bad" ||
               kind == "paramline_malformed") {
      const auto rs = parse_all("VV\n00P\n" + input + "\n\n");
      ASSERT_EQ(rs.size(), 1u);
      const bool good = kind == "paramline" || kind == "vv_line" || kind == "pp_line";
      EXPECT_EQ(rs[0].ok(), good) << rs[0].error;
      if (kind == "paramline") {
        ScipParameters kv;
        std::string error;
        ASSERT_TRUE(parse_parameters(rs[0], &kv, &error)) << error;
        const auto key = expect.substr(4, expect.find(' ') - 4);
        const auto value = expect.substr(expect.find("value=") + 6, expect.rfind(" checksum_ok") - expect.find("value=") - 6);
        EXPECT_EQ(kv.at(key), value);
      }
      if (kind == "pp_line") {
        ScipParameters kv;
        std::string error;
        ASSERT_TRUE(parse_parameters(rs[0], &kv, &error)) << error;
        pp.insert(kv.begin(), kv.end());
      }
    } else if (kind == "status") {
      const auto rs = parse_all("BM\n" + input + "\n\n");
      ASSERT_EQ(rs.size(), 1u);
      EXPECT_TRUE(rs[0].ok()) << rs[0].error;
      EXPECT_EQ(rs[0].status, input.substr(0, 2));
    } else if (kind == "stream") {
      const auto rs = parse_all(unescape_lf(input));
      int good = 0;
      for (const auto& r : rs) good += r.ok() && r.code == "QT" && r.status == "00";
      EXPECT_EQ(good, 2);
    } else {
      ADD_FAILURE() << "unknown vector kind " << kind;
    }
    ++checked;
  }
  EXPECT_EQ(checked, 27);  // every vector of the file
  // The UTM-30LX-EW's real PP: the geometry the driver uses comes from it, not from constants.
  SensorParameters s;
  std::string error;
  ASSERT_TRUE(parse_sensor_parameters(pp, &s, &error)) << error;
  EXPECT_EQ(s.model, "UTM-30LX-EW");
  EXPECT_EQ(s.dmin_mm, 23);
  EXPECT_EQ(s.dmax_mm, 60000);
  EXPECT_EQ(s.ares, 1440);
  EXPECT_EQ(s.amin, 0);
  EXPECT_EQ(s.amax, 1080);
  EXPECT_EQ(s.afrt, 540);
  EXPECT_DOUBLE_EQ(s.scan_rate_hz(), 40.0);
  EXPECT_NEAR(s.step_angle_rad(0), -135.0 * M_PI / 180, 1e-12);
}

TEST(ScipDecode, WidthsAndBadCharacters) {
  std::string s;
  scip_encode(16000000, 4, &s);
  EXPECT_EQ(s, "m2@0");
  EXPECT_EQ(*scip_decode("CB"), 1234u);
  EXPECT_FALSE(scip_decode("C~"));  // 0x7E is outside 0x30..0x6F
  EXPECT_FALSE(scip_decode(""));
  EXPECT_FALSE(scip_decode("00000"));
}

TEST(ScipParser, PpMissingKeyOrInconsistentIsAnError) {
  ScipParameters pp{{"DMIN", "23"}, {"DMAX", "60000"}, {"ARES", "1440"}, {"AMIN", "0"},
                    {"AMAX", "1080"}, {"AFRT", "540"}};
  SensorParameters s;
  std::string error;
  EXPECT_FALSE(parse_sensor_parameters(pp, &s, &error));
  EXPECT_EQ(error, "PP: SCAN is missing");
  pp["SCAN"] = "2400";
  pp["AFRT"] = "2000";
  EXPECT_FALSE(parse_sensor_parameters(pp, &s, &error));
  EXPECT_NE(error.find("AFRT 2000"), std::string::npos) << error;
  pp["AFRT"] = "5x0";
  EXPECT_FALSE(parse_sensor_parameters(pp, &s, &error));
  EXPECT_EQ(error, "PP: AFRT '5x0' is not a whole number");
}

std::string scan_bytes(const std::string& echo, std::uint32_t ts, const std::vector<std::uint32_t>& v) {
  std::string s;
  scip_scan_response(echo, "99", ts, v, 3, &s);
  return s;
}

std::vector<std::uint32_t> ramp(int n, std::uint32_t first) {
  std::vector<std::uint32_t> v;
  for (int i = 0; i < n; ++i) v.push_back(first + static_cast<std::uint32_t>(i) * 37u % 50000u);
  return v;
}

TEST(ScipScan, Md1081BeamsRoundTrip) {
  const auto v = ramp(1081, 20);
  const auto rs = parse_all(scan_bytes("MD0000108001000", 123456, v));
  ASSERT_EQ(rs.size(), 1u);
  ASSERT_TRUE(rs[0].ok()) << rs[0].error;
  EXPECT_EQ(rs[0].lines.size(), 1u + (1081 * 3 + 63) / 64);
  RawScan raw;
  std::string error;
  ASSERT_TRUE(decode_scan(rs[0], &raw, &error)) << error;
  EXPECT_EQ(raw.timestamp_ms24, 123456u);
  EXPECT_EQ(raw.values_mm, v);
  EXPECT_EQ(raw.request.remaining, 0);
}

TEST(ScipScan, InvalidBelowDminAboveDmaxAndAnglesFromPp) {
  // A URG-04LX's PP (AMIN 44, AMAX 725, AFRT 384, ARES 1024, DMIN 20, DMAX 5600), cluster 3.
  SensorParameters pp;
  pp.amin = 44, pp.amax = 725, pp.afrt = 384, pp.ares = 1024, pp.dmin_mm = 20, pp.dmax_mm = 5600;
  pp.scan_rpm = 600;
  std::vector<std::uint32_t> v(static_cast<std::size_t>((725 - 44) / 3 + 1), 1500);
  v[0] = 19;    // below DMIN: an error code
  v[1] = 20;    // DMIN itself is valid
  v[2] = 5601;  // above DMAX
  const auto rs = parse_all(scan_bytes("MD0044072503001", 77, v));
  RawScan raw;
  Scan scan;
  std::string error;
  ASSERT_TRUE(decode_scan(rs.at(0), &raw, &error)) << error;
  ASSERT_TRUE(make_scan(raw, pp, &scan, &error)) << error;
  ASSERT_EQ(scan.ranges_m.size(), v.size());
  EXPECT_TRUE(std::isnan(scan.ranges_m[0]));
  EXPECT_FLOAT_EQ(scan.ranges_m[1], 0.020f);
  EXPECT_TRUE(std::isnan(scan.ranges_m[2]));
  EXPECT_FLOAT_EQ(scan.ranges_m[3], 1.5f);
  const double step = 2 * M_PI / 1024;
  EXPECT_NEAR(scan.angle_min_rad, (44 + 1 - 384) * step, 1e-12);  // the cluster's centre step
  EXPECT_NEAR(scan.angle_increment_rad, 3 * step, 1e-12);
  EXPECT_DOUBLE_EQ(scan.range_max_m, 5.6);
}

TEST(ScipScan, WrongLengthIsAnErrorNotACrash) {
  const auto rs = parse_all(scan_bytes("MD0000108001000", 1, ramp(1080, 30)));  // one beam short
  RawScan raw;
  std::string error;
  EXPECT_FALSE(decode_scan(rs.at(0), &raw, &error));
  EXPECT_NE(error.find("3240 data characters for 1081 beams"), std::string::npos) << error;
}

// Three scans and a VV between them, fed in two pieces split at every byte: the same responses
// come out whatever the split.
TEST(ScipParser, EverySplitPointGivesTheSameResponses) {
  std::string stream = scan_bytes("MD0000108001000", 10, ramp(1081, 25));
  stream += scip_parameter_response("VV", "00", {{"VEND", "Hokuyo"}, {"PROT", "SCIP 2.0"}});
  stream += scan_bytes("MD0000108001000", 35, ramp(1081, 40));
  const auto whole = parse_all(stream);
  ASSERT_EQ(whole.size(), 3u);
  for (const auto& r : whole) ASSERT_TRUE(r.ok()) << r.error;
  for (std::size_t cut = 0; cut <= stream.size(); ++cut) {
    ScipParser p;
    p.feed(stream.data(), cut);
    p.feed(stream.data() + cut, stream.size() - cut);
    ScipResponse r;
    std::size_t n = 0;
    while (p.next(r)) {
      ASSERT_LT(n, whole.size());
      ASSERT_TRUE(r.ok()) << "cut " << cut << ": " << r.error;
      ASSERT_EQ(r.lines, whole[n].lines) << "cut " << cut;
      ++n;
    }
    ASSERT_EQ(n, 3u) << "cut " << cut;
  }
}

// A byte-at-a-time and random-sized feed of many scans with noise between them.
TEST(ScipParser, RandomSplitsWithGarbageBetweenScans) {
  std::mt19937_64 rng(42);
  std::string stream;
  const int kScans = 40;
  for (int i = 0; i < kScans; ++i) {
    stream += scan_bytes("MD0000108001000", static_cast<std::uint32_t>(i * 25), ramp(1081, static_cast<std::uint32_t>(23 + i)));
    if (i % 5 == 2) stream += "\x01\x7f garbage\n\n";  // a malformed block between scans
  }
  ScipParser p;
  std::size_t pos = 0;
  while (pos < stream.size()) {
    const std::size_t n = std::min<std::size_t>(stream.size() - pos, 1 + rng() % 300);
    p.feed(stream.data() + pos, n);
    pos += n;
  }
  ScipResponse r;
  int good = 0, bad = 0;
  while (p.next(r)) {
    if (r.ok()) {
      RawScan raw;
      std::string error;
      ASSERT_TRUE(decode_scan(r, &raw, &error)) << error;
      EXPECT_EQ(raw.timestamp_ms24, static_cast<std::uint32_t>(good * 25));
      ++good;
    } else {
      ++bad;
    }
  }
  EXPECT_EQ(good, kScans);
  EXPECT_EQ(bad, 8);
  EXPECT_EQ(p.stats().errors, 8u);
}

// One corrupted byte anywhere in a scan costs that scan (its line checksum), never the next.
TEST(ScipParser, CorruptByteCostsOnlyItsScan) {
  const std::string one = scan_bytes("MD0000108001000", 5, ramp(1081, 100));
  const std::string two = scan_bytes("MD0000108001000", 30, ramp(1081, 200));
  int changed = 0;
  for (std::size_t i = 0; i < one.size(); i += 7) {
    std::string s = one + two;
    if (s[i] == '\n') continue;  // a lost LF merges blocks; tested below
    s[i] = static_cast<char>(s[i] ^ 0x04);
    const auto rs = parse_all(s);
    ASSERT_EQ(rs.size(), 2u) << i;
    // The echo is not checksummed; a changed echo is caught by the session's echo match.
    if (i >= 16) {
      EXPECT_FALSE(rs[0].ok()) << "byte " << i;
    }
    ASSERT_TRUE(rs[1].ok()) << rs[1].error;
    ++changed;
  }
  EXPECT_GT(changed, 400);
  // A lost empty line merges two scans into one bad block; the third comes through.
  std::string merged = one.substr(0, one.size() - 1) + two + one;
  const auto rs = parse_all(merged);
  ASSERT_EQ(rs.size(), 2u);
  EXPECT_FALSE(rs[0].ok());
  EXPECT_TRUE(rs[1].ok());
}

TEST(ScipParser, FuzzedBytesNeverCrashAndMemoryStaysBounded) {
  std::mt19937_64 rng(7);
  ScipParser p;
  std::string chunk(4096, '\0');
  for (int i = 0; i < 200; ++i) {
    for (char& c : chunk) {
      const auto x = rng() % 100;
      c = x < 2 ? '\n' : static_cast<char>(rng() % 256);
    }
    p.feed(chunk);
    ScipResponse r;
    while (p.next(r)) {
    }
    ASSERT_LE(p.pending_bytes(), ScipParser::kMaxBlockBytes);
  }
  // No LF at all for 1 MB: one oversize error, then a good response parses.
  p.reset();
  p.feed(std::string(1 << 20, 'x'));
  EXPECT_LE(p.pending_bytes(), ScipParser::kMaxBlockBytes);
  p.feed("\n\nQT\n00P\n\n");
  ScipResponse r;
  ASSERT_TRUE(p.next(r));
  EXPECT_NE(r.error.find("longer than"), std::string::npos) << r.error;
  ASSERT_TRUE(p.next(r));
  EXPECT_TRUE(r.ok());
  EXPECT_EQ(r.code, "QT");
}

TEST(ScipParser, EchoOnlyAndBadStatusAreErrorsThatNameTheLine) {
  const auto rs = parse_all("QT\n\nMD0000108001000\n0Z0\n\nVV\n00P\nVEND:x\n\n");
  ASSERT_EQ(rs.size(), 3u);
  EXPECT_EQ(rs[0].error, "echo 'QT' without a status line");
  EXPECT_EQ(rs[1].error, "echo 'MD0000108001000': status line '0Z0' checksum mismatch");
  EXPECT_EQ(rs[2].error, "echo 'VV': line 1 'VEND:x' has no ';' before its checksum");
}

TEST(ScipCommands, MdAndGdStrings) {
  EXPECT_EQ(md_command(0, 1080, 1, 0, 0), "MD0000108001000\n");
  EXPECT_EQ(gd_command(44, 725, 3), "GD0044072503\n");
  ScanRequest q;
  std::string error;
  ASSERT_TRUE(parse_scan_echo("MD0044072503199;tag", &q, &error)) << error;
  EXPECT_EQ(q.start_step, 44);
  EXPECT_EQ(q.end_step, 725);
  EXPECT_EQ(q.cluster, 3);
  EXPECT_EQ(q.remaining, 99);
  EXPECT_EQ(q.beam_count(), 228);
  EXPECT_FALSE(parse_scan_echo("MD00x0108001000", &q, &error));
}

TEST(ScipScan, TwoCharacterMsDecoding) {
  std::vector<std::uint32_t> v{100, 4000, 4095, 23};
  std::string s;
  scip_scan_response("MS0000000300000", "99", 9, v, 2, &s);
  const auto rs = parse_all(s);
  RawScan raw;
  std::string error;
  ASSERT_TRUE(decode_scan(rs.at(0), &raw, &error)) << error;
  EXPECT_EQ(raw.values_mm, v);
}

}  // namespace
}  // namespace magnav::drivers::hokuyo

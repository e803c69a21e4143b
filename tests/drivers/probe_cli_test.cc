// `magnav probe` end to end: the real executable against fake devices on a pty and on TCP.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "tests/drivers/fake_base.h"
#include "tests/drivers/fake_mip.h"
#include "tests/drivers/fake_urg.h"

namespace magnav::test {
namespace {

struct ProbeRun {
  int status = -1;
  std::vector<nlohmann::json> json;
  std::string other;  // non-JSON output (stderr)
};

ProbeRun run_probe(const std::string& args, FakeDevice* /*dev: served meanwhile*/) {
  const std::string cmd = std::string(MAGNAV_BINARY_DIR) + "/magnav probe " + args + " 2>&1";
  FILE* p = popen(cmd.c_str(), "r");
  ProbeRun r;
  if (!p) return r;
  std::string line;
  char buf[65536];
  while (fgets(buf, sizeof buf, p)) {
    line += buf;
    if (line.empty() || line.back() != '\n') continue;
    if (line[0] == '{') {
      r.json.push_back(nlohmann::json::parse(line));
    } else {
      r.other += line;
    }
    line.clear();
  }
  const int st = pclose(p);
  r.status = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  return r;
}

TEST(ProbeCli, LidarOnAPty) {
  FakeUrgOptions o;
  FakeUrg urg(o);
  FakeDevice dev(FakeDevice::Kind::kPty, &urg);
  // The probe opens the path itself; the fake's own slave descriptor stays open meanwhile, which
  // changes nothing for the probe (it only keeps the pty from hanging up before it opens).
  const ProbeRun r = run_probe("'" + dev.url() + "' --kind lidar --samples 3", &dev);
  ASSERT_EQ(r.status, 0) << r.other;
  ASSERT_EQ(r.json.size(), 5u) << r.other;
  EXPECT_EQ(r.json[0]["identity"]["vv"]["SERI"], "H0000001");
  EXPECT_EQ(r.json[0]["identity"]["pp"]["ARES"], "1440");
  EXPECT_DOUBLE_EQ(r.json[0]["identity"]["scan_rate_hz_from_pp"].get<double>(), 40.0);
  for (int i = 0; i < 3; ++i) {
    const auto& s = r.json[static_cast<std::size_t>(1 + i)]["sample"];
    ASSERT_EQ(s["ranges_m"].size(), 1081u);
    ASSERT_EQ(s["angles_rad"].size(), 1081u);
    EXPECT_NEAR(s["angles_rad"][540].get<double>(), 0.0, 1e-12);
    for (int b = 0; b < 1081; b += 17) {
      const std::uint32_t mm = FakeUrg::range_mm(o.seed, static_cast<std::uint64_t>(i), b, o);
      if (mm < 23) {
        EXPECT_TRUE(s["ranges_m"][static_cast<std::size_t>(b)].is_null()) << b;
      } else {
        EXPECT_NEAR(s["ranges_m"][static_cast<std::size_t>(b)].get<double>(), mm * 1e-3, 1e-6) << b;
      }
    }
  }
  // The fake's clock runs at 25 ms per scan: the rate measured on the sensor's stamps is 40 Hz.
  EXPECT_NEAR(r.json[4]["summary"]["sensor_rate_hz"].get<double>(), 40.0, 1e-9);
  EXPECT_EQ(r.json[4]["summary"]["bad_blocks"], 0);
}

TEST(ProbeCli, MagnetometerOverTcp) {
  FakeMip mip;
  FakeDevice dev(FakeDevice::Kind::kTcp, &mip);
  const ProbeRun r = run_probe(dev.url() + " --kind magnetometer --samples 4 --rate-hz 50", &dev);
  ASSERT_EQ(r.status, 0) << r.other;
  ASSERT_EQ(r.json.size(), 6u) << r.other;
  EXPECT_EQ(r.json[0]["identity"]["model_name"], "3DM-GX5-25");
  EXPECT_EQ(r.json[0]["identity"]["decimation"], 20);
  for (int i = 0; i < 4; ++i) {
    const auto& s = r.json[static_cast<std::size_t>(1 + i)]["sample"];
    const double n = s["internal_ticks"].get<double>() / 625;
    EXPECT_NEAR(s["theta_y_rad"].get<double>(), 0.01 * n, 1e-5);
    EXPECT_NEAR(s["bz_gauss"].get<double>(), -0.35, 1e-6);
  }
  EXPECT_TRUE(r.json[5].contains("summary"));
}

TEST(ProbeCli, BaseOnAPty) {
  FakeBase base;
  FakeDevice dev(FakeDevice::Kind::kPty, &base);
  const ProbeRun r = run_probe("'" + dev.url() + "' --kind base --samples 6", &dev);
  ASSERT_EQ(r.status, 0) << r.other;
  ASSERT_EQ(r.json.size(), 8u) << r.other;
  EXPECT_EQ(r.json[0]["identity"]["name"], "fake-base");
  EXPECT_EQ(r.json[0]["identity"]["ticks_per_rev_left"], 4096);
  for (int i = 1; i <= 6; ++i) {
    // The probe never commands motion: the base stays stopped by its watchdog.
    EXPECT_EQ(r.json[static_cast<std::size_t>(i)]["sample"]["watchdog_stopped"], true);
  }
  // The fake's clock: one line per 20 ms of base time, across the 32-bit wrap.
  EXPECT_NEAR(r.json[7]["summary"]["base_rate_hz"].get<double>(), 50.0, 1e-6);
}

TEST(ProbeCli, SilentDeviceIsAnErrorWithTheReason) {
  struct Silent : Behaviour {
    std::string on_input(const std::string&) override { return {}; }
  } silent;
  FakeDevice dev(FakeDevice::Kind::kPty, &silent);
  const ProbeRun r = run_probe("'" + dev.url() + "' --kind lidar --timeout-ms 100", &dev);
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.other.find("QT: sensor silent for 100 ms"), std::string::npos) << r.other;
}

TEST(ProbeCli, NoDeviceAndBadUsage) {
  ProbeRun r = run_probe("serial:/nonexistent/ttyACM9 --kind lidar", nullptr);
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.other.find("/nonexistent/ttyACM9"), std::string::npos) << r.other;
  r = run_probe("tcp://127.0.0.1:1 --kind magnetometer", nullptr);
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.other.find("connect"), std::string::npos) << r.other;
  r = run_probe("serial:/dev/null --kind sonar", nullptr);
  EXPECT_EQ(r.status, 2);
  r = run_probe("ttyACM0 --kind lidar", nullptr);
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.other.find("expected serial:/dev/PATH"), std::string::npos) << r.other;
  r = run_probe("serial:/dev/null --kind lidar", nullptr);
  EXPECT_EQ(r.status, 1);  // not a tty: named
  EXPECT_NE(r.other.find("not a tty"), std::string::npos) << r.other;
}

}  // namespace
}  // namespace magnav::test

// Localizer on real magnetometer data: ../shared/data/routelogs (hand-held iPad magnetometer,
// Kok & Solin 1-D magnetic SLAM data; repeat laps with a 5 % odometry scale error and 2 %
// noise). Lap 1 is taught with TeachRecorder; laps 2-4 are localized against it with the
// default LocalizerOptions. Skips when the data are absent.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "nav/localizer.h"
#include "nav/teach_recorder.h"

namespace magnav::nav {
namespace {

struct LogRow {
  double t_s, odom_m, heading_rad, bz_gauss, theta_y_rad, truth_along_m;
};

double field(const std::string& s) { return s.empty() ? kNaN : std::stod(s); }

std::vector<LogRow> read_log(const std::string& path) {
  std::ifstream in(path);
  std::vector<LogRow> rows;
  std::string line;
  bool header = false;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    if (!header) {
      header = true;  // t_s,odom_m,heading_rad,bz_gauss,theta_y_rad,gl_m,gr_m,truth_along_m
      continue;
    }
    std::vector<std::string> f;
    std::stringstream ss(line);
    std::string item;
    while (std::getline(ss, item, ',')) f.push_back(item);
    while (f.size() < 8) f.emplace_back();
    rows.push_back({field(f[0]), field(f[1]), field(f[2]), field(f[3]), field(f[4]), field(f[7])});
  }
  return rows;
}

const std::string kDir = MAGNAV_SHARED_DATA_DIR "/routelogs";

double percentile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  const std::size_t i = std::min(v.size() - 1, static_cast<std::size_t>(q * (v.size() - 1) + 0.5));
  return v[i];
}

struct LapFigures {
  double median = 0.0, p90 = 0.0;
};

// Teaches lap 1, localizes laps 2-4 with `options`; prints per lap when `verbose`.
LapFigures run_laps(const LocalizerOptions& options, bool verbose) {
  const std::vector<LogRow> teach = read_log(kDir + "/square_lap1_teach.csv");
  EXPECT_GT(teach.size(), 100u);
  TeachRecorder recorder;
  for (const LogRow& r : teach) {
    TeachSample s;
    s.stamp_s = r.t_s;
    s.travel_m = r.odom_m;
    s.theta_rad = r.heading_rad;
    s.bz_gauss = r.bz_gauss;
    s.theta_y_rad = r.theta_y_rad;
    EXPECT_FALSE(recorder.add(s).has_value());
  }
  const RouteMap map = recorder.finish();
  EXPECT_FALSE(map.validate().has_value());

  std::vector<double> all;
  for (const char* lap : {"square_lap2_repeat", "square_lap3_repeat", "square_lap4_repeat"}) {
    const std::vector<LogRow> rows = read_log(kDir + "/" + lap + ".csv");
    EXPECT_GT(rows.size(), 100u);
    if (rows.empty()) continue;
    Localizer loc(options);
    loc.reset(&map, 0.0, rows.front().heading_rad);
    std::vector<double> err, odo_err;
    double prev_odom = rows.front().odom_m, prev_heading = rows.front().heading_rad;
    for (const LogRow& r : rows) {
      loc.predict(r.odom_m - prev_odom, r.heading_rad - prev_heading);
      prev_odom = r.odom_m;
      prev_heading = r.heading_rad;
      loc.update_magnetic(r.bz_gauss, r.theta_y_rad);
      if (std::isfinite(r.truth_along_m)) {
        err.push_back(std::abs(loc.estimate().d_m - r.truth_along_m));
        odo_err.push_back(std::abs(loc.estimate().odometry_d_m - r.truth_along_m));
      }
    }
    all.insert(all.end(), err.begin(), err.end());
    if (verbose) {
      std::printf("[figures] %s: along-track |error| median %.3f m, p90 %.3f m, max %.3f m "
                  "(odometry alone: median %.3f m, max %.3f m); scale %.4f, bz sigma %.4f G, "
                  "bz offset %+.4f G\n",
                  lap, percentile(err, 0.5), percentile(err, 0.9), percentile(err, 1.0),
                  percentile(odo_err, 0.5), percentile(odo_err, 1.0),
                  loc.estimate().odometry_scale, loc.estimate().bz_sigma_gauss,
                  loc.estimate().bz_bias_gauss);
    }
  }
  return {percentile(all, 0.5), percentile(all, 0.9)};
}

bool have_logs() { return std::filesystem::exists(kDir + "/square_lap1_teach.csv"); }

TEST(LocalizerRouteLogs, RepeatLapsAgainstLapOne) {
  if (!have_logs()) GTEST_SKIP() << "no route logs in " << kDir;
  const LapFigures f = run_laps(LocalizerOptions{}, true);
  std::printf("[figures] laps 2-4, default options: along-track |error| median %.3f m, p90 %.3f m\n",
              f.median, f.p90);
  EXPECT_LE(f.median, 0.15);
  EXPECT_LE(f.p90, 0.30);
}

// The measurements behind the localizer's decisions (nav/localizer.h, tests/nav/localizer/
// README.md): each feature switched off in turn.
TEST(LocalizerRouteLogs, AblationOfTheAdaptiveParts) {
  if (!have_logs()) GTEST_SKIP() << "no route logs in " << kDir;
  const LapFigures full = run_laps(LocalizerOptions{}, false);
  LocalizerOptions no_bias;
  no_bias.bz_bias_adaptation_rate = 0.0;
  LocalizerOptions no_noise;
  no_noise.bz_noise_adaptation_rate = 0.0;
  LocalizerOptions neither = no_bias;
  neither.bz_noise_adaptation_rate = 0.0;
  const LapFigures fb = run_laps(no_bias, false), fn = run_laps(no_noise, false),
                   f0 = run_laps(neither, false);
  std::printf("[figures] ablation on laps 2-4 (median / p90 [m]): default %.3f / %.3f; "
              "no bz offset %.3f / %.3f; no adaptive bz sigma %.3f / %.3f; neither %.3f / %.3f\n",
              full.median, full.p90, fb.median, fb.p90, fn.median, fn.p90, f0.median, f0.p90);
  EXPECT_LE(full.p90, fb.p90);
  EXPECT_LE(full.p90, fn.p90);
  EXPECT_LE(full.p90, f0.p90);
}

}  // namespace
}  // namespace magnav::nav

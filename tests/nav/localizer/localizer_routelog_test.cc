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

TEST(LocalizerRouteLogs, RepeatLapsAgainstLapOne) {
  if (!std::filesystem::exists(kDir + "/square_lap1_teach.csv")) {
    GTEST_SKIP() << "no route logs in " << kDir;
  }
  const std::vector<LogRow> teach = read_log(kDir + "/square_lap1_teach.csv");
  ASSERT_GT(teach.size(), 100u);
  TeachRecorder recorder;
  for (const LogRow& r : teach) {
    TeachSample s;
    s.stamp_s = r.t_s;
    s.travel_m = r.odom_m;
    s.theta_rad = r.heading_rad;
    s.bz_gauss = r.bz_gauss;
    s.theta_y_rad = r.theta_y_rad;
    ASSERT_FALSE(recorder.add(s).has_value());
  }
  const RouteMap map = recorder.finish();
  ASSERT_FALSE(map.validate().has_value()) << *map.validate();

  std::vector<double> all;
  for (const char* lap : {"square_lap2_repeat", "square_lap3_repeat", "square_lap4_repeat"}) {
    const std::vector<LogRow> rows = read_log(kDir + "/" + lap + ".csv");
    ASSERT_GT(rows.size(), 100u);
    Localizer loc(LocalizerOptions{});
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
    std::printf("[figures] %s: along-track |error| median %.3f m, p90 %.3f m, max %.3f m "
                "(odometry alone: median %.3f m, max %.3f m); scale %.4f\n",
                lap, percentile(err, 0.5), percentile(err, 0.9), percentile(err, 1.0),
                percentile(odo_err, 0.5), percentile(odo_err, 1.0), loc.estimate().odometry_scale);
  }
  const double median = percentile(all, 0.5), p90 = percentile(all, 0.9);
  std::printf("[figures] laps 2-4: along-track |error| median %.3f m, p90 %.3f m\n", median, p90);
  EXPECT_LE(median, 0.15);
  EXPECT_LE(p90, 0.30);
}

}  // namespace
}  // namespace magnav::nav

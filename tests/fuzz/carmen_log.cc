// libFuzzer target: CARMEN log parsing (server/drivers/replay/carmen_log.h).
// Contract: never throws; a refusal names the source and line ("<fuzz>:"); in a log that parses
// every scan has finite ranges (they are floats: a finite double past FLT_MAX is a bad field, not
// an infinity), a positive angle increment and maximum range, a finite pose when it has one, and
// converts to a LidarScan with one validity flag per beam; line numbers increase.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

#include "server/drivers/replay/carmen_log.h"
#include "tests/fuzz/fuzz_check.h"

using magnav::fuzz::starts_with;
namespace replay = magnav::replay;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  const auto r = replay::parse_carmen_log_text(text, "<fuzz>");
  if (!r) {
    FUZZ_CHECK(starts_with(r.error(), "<fuzz>:"), r.error());
    return 0;
  }
  int last_line = 0;
  for (const auto& s : r->scans) {
    const std::string at = "scan at line " + std::to_string(s.line);
    FUZZ_CHECK(s.line > last_line, at + ": line numbers do not increase");
    last_line = s.line;
    FUZZ_CHECK(std::isfinite(s.angle_increment_rad) && s.angle_increment_rad > 0, at + ": increment");
    FUZZ_CHECK(std::isfinite(s.max_range_m) && s.max_range_m > 0, at + ": max range");
    FUZZ_CHECK(std::isfinite(s.start_angle_rad) && std::isfinite(s.mount_rad), at + ": angles");
    FUZZ_CHECK(std::isfinite(s.stamp_s), at + ": stamp");
    if (s.has_pose)
      FUZZ_CHECK(std::isfinite(s.pose.x_m) && std::isfinite(s.pose.y_m) && std::isfinite(s.pose.theta_rad),
                 at + ": pose");
    for (float x : s.ranges_m) FUZZ_CHECK(std::isfinite(x), at + ": a range is not finite");
    const auto scan = replay::to_lidar_scan(s);
    FUZZ_CHECK(scan.valid.size() == s.ranges_m.size() && scan.ranges_m.size() == s.ranges_m.size(),
               at + ": LidarScan size");
  }
  for (const auto& o : r->odometry)
    FUZZ_CHECK(std::isfinite(o.pose.x_m) && std::isfinite(o.pose.y_m) && std::isfinite(o.stamp_s),
               "odometry at line " + std::to_string(o.line));
  for (const auto& [name, n] : r->skipped) FUZZ_CHECK(n > 0 && !name.empty(), name);
  return 0;
}

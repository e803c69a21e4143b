#pragma once
// CARMEN log files (one message per line, fields separated by spaces). Parsed messages:
//   FLASER n r1..rn x y theta odom_x odom_y odom_theta ipc_timestamp host logger_timestamp
//     (old format: the geometry is implied by n, as CARMEN guesses it for a SICK LMS: start
//     -90 deg, 1 deg per beam for 180/181 beams, 0.5 deg for 360/361, 0.25 deg for 400/401,
//     else 180 deg / (n - 1); maximum range 80 m. x y theta is the pose used: the localized or,
//     in "corrected" logs, the SLAM-corrected one; odom_* is raw odometry in its own frame)
//   RLASER: same layout, the rear laser (laser id 2)
//   ROBOTLASER1 type start_angle fov resolution max_range accuracy remission_mode n r1..rn
//     m e1..em laser_x laser_y laser_theta robot_x robot_y robot_theta tv rv forward_safety
//     side_safety turn_axis ipc_timestamp host logger_timestamp   (ROBOTLASER2: laser id 2)
//   RAWLASER1..4 type start_angle fov resolution max_range accuracy remission_mode n r1..rn
//     m e1..em ipc_timestamp host logger_timestamp   (no pose: the last ODOM pose is used)
//   ODOM x y theta tv rv accel ipc_timestamp host logger_timestamp
//   PARAM name value [host timestamp]
// Lines starting with '#' are comments. Other messages (NEFF, SYNC, TRUEPOS, GPS...) are
// skipped and counted. Strict: a known message with a missing/extra field or a field that is
// not a number, or a line whose first word is not a message name, is an error naming the line.
// Angles in radians, distances in metres. Time is not required to be monotonic (some public
// logs have unusable timestamps); the file order is the order of events.
#include <istream>
#include <map>
#include <string>
#include <string_view>
#include <vector>

#include "nav/types.h"
#include "server/drivers/replay/parse_result.h"

namespace magnav::replay {

struct CarmenScan {
  int line = 0;
  std::string message;          // "FLASER", "RLASER", "ROBOTLASER1", "RAWLASER1", ...
  int laser_id = 1;             // 1 = front (FLASER, ROBOTLASER1, RAWLASER1), 2.. = others
  double stamp_s = 0.0;         // ipc timestamp
  double start_angle_rad = 0.0; // bearing of beam 0 in the laser frame
  double angle_increment_rad = 0.0;
  double max_range_m = 0.0;     // readings >= this are "no return"
  std::vector<float> ranges_m;
  bool has_pose = false;        // false: RAWLASER before any ODOM line
  nav::Pose2 pose;              // the robot's world pose at the scan (see the formats above;
                                // RAWLASER: the last ODOM pose)
  double mount_rad = 0.0;       // laser heading relative to the robot (ROBOTLASER only:
                                // laser_theta - robot_theta; 0 otherwise)
};

struct CarmenOdom {
  int line = 0;
  double stamp_s = 0.0;
  nav::Pose2 pose;
  double tv_mps = 0.0, rv_radps = 0.0, accel_mps2 = 0.0;
};

struct CarmenLog {
  std::string source;
  std::vector<CarmenScan> scans;
  std::vector<CarmenOdom> odometry;
  std::map<std::string, std::string> params;
  std::map<std::string, int> skipped;  // message name -> lines skipped
};

// The SICK geometry CARMEN assumes for old-format lines with n beams.
double carmen_guess_angle_increment(int beams);

ParseResult<CarmenLog> parse_carmen_log(std::istream& in, std::string_view source);
ParseResult<CarmenLog> parse_carmen_log_text(std::string_view text,
                                             std::string_view source = "<text>");
ParseResult<CarmenLog> load_carmen_log(const std::string& path);

// The scan as the core sees it: bearings in the robot frame (start angle + mount_rad), beams
// valid when 0 < r < max_range_m. The laser's position offset is not applied (zero in the logs
// this was written for: PARAM robot_frontlaser_offset 0.0).
nav::LidarScan to_lidar_scan(const CarmenScan& scan);

}  // namespace magnav::replay

#include "server/drivers/replay/carmen_log.h"

#include <cmath>
#include <fstream>
#include <limits>
#include <sstream>

#include "server/drivers/replay/text_fields.h"

namespace magnav::replay {
namespace {

using Tokens = std::vector<std::string_view>;

// Reads numbers from a token list, remembering the first failure.
class Reader {
 public:
  explicit Reader(const Tokens& t) : t_(t) {}
  bool has(std::size_t n) const { return pos_ + n <= t_.size(); }
  std::size_t remaining() const { return t_.size() - pos_; }
  double number(const char* what) {
    if (!error_.empty()) return 0.0;
    if (pos_ >= t_.size()) {
      error_ = std::string("missing field '") + what + "'";
      return 0.0;
    }
    const auto v = detail::parse_finite_double(t_[pos_]);
    if (!v) {
      error_ = std::string("field '") + what + "' is not a number: '" +
               detail::excerpt(t_[pos_]) + "'";
      return 0.0;
    }
    ++pos_;
    return *v;
  }
  int count(const char* what, int limit) {
    if (!error_.empty()) return 0;
    if (pos_ >= t_.size()) {
      error_ = std::string("missing field '") + what + "'";
      return 0;
    }
    const auto v = detail::parse_int(t_[pos_]);
    if (!v || *v < 0 || *v > limit) {
      error_ = std::string("field '") + what + "' is not a count in [0, " +
               std::to_string(limit) + "]: '" + detail::excerpt(t_[pos_]) + "'";
      return 0;
    }
    ++pos_;
    return static_cast<int>(*v);
  }
  void skip_word(const char* what) {
    if (!error_.empty()) return;
    if (pos_ >= t_.size()) {
      error_ = std::string("missing field '") + what + "'";
      return;
    }
    ++pos_;
  }
  // Beams: a count then that many ranges; the count is checked against the tokens left.
  void ranges(const char* what, int n, std::vector<float>* out) {
    if (!error_.empty()) return;
    if (!has(static_cast<std::size_t>(n))) {
      error_ = std::string("expected ") + std::to_string(n) + " " + what + ", line has only " +
               std::to_string(remaining());
      return;
    }
    out->reserve(static_cast<std::size_t>(n));
    for (int i = 0; i < n && error_.empty(); ++i) {
      const std::string_view token = t_[pos_];
      const double v = number(what);
      // Stored as float: a finite double past FLT_MAX would become an infinity.
      if (error_.empty() && std::abs(v) > std::numeric_limits<float>::max()) {
        error_ = std::string(what) + " out of the float range: '" + detail::excerpt(token) + "'";
        return;
      }
      out->push_back(static_cast<float>(v));
    }
  }
  void expect_end() {
    if (error_.empty() && pos_ != t_.size()) {
      error_ = std::to_string(t_.size() - pos_) + " unexpected extra field(s) from '" +
               detail::excerpt(t_[pos_]) + "'";
    }
  }
  const std::string& error() const { return error_; }

 private:
  const Tokens& t_;
  std::size_t pos_ = 1;  // token 0 is the message name
  std::string error_;
};

constexpr int kMaxBeams = 100000;

bool is_message_name(std::string_view word) {
  if (word.size() < 3 || !(word[0] >= 'A' && word[0] <= 'Z')) return false;  // NEFF, SYNC, GPS...
  for (char c : word) {
    if (!((c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_')) return false;
  }
  return true;
}

nav::Pose2 read_pose(Reader& r, const char* x, const char* y, const char* theta) {
  nav::Pose2 p;
  p.x_m = r.number(x);
  p.y_m = r.number(y);
  p.theta_rad = r.number(theta);
  return p;
}

void read_trailer(Reader& r, double* stamp) {
  *stamp = r.number("ipc_timestamp");
  r.skip_word("hostname");
  r.number("logger_timestamp");
  r.expect_end();
}

std::string parse_old_laser(const Tokens& t, CarmenScan* s) {
  Reader r(t);
  const int n = r.count("num_readings", kMaxBeams);
  r.ranges("range readings", n, &s->ranges_m);
  s->pose = read_pose(r, "x", "y", "theta");
  read_pose(r, "odom_x", "odom_y", "odom_theta");  // raw odometry, its own frame: not used
  read_trailer(r, &s->stamp_s);
  s->has_pose = true;
  s->laser_id = t[0] == "RLASER" ? 2 : 1;
  s->start_angle_rad = -M_PI / 2.0;
  s->angle_increment_rad = carmen_guess_angle_increment(n);
  s->max_range_m = 80.0;
  return r.error();
}

std::string parse_new_laser(const Tokens& t, CarmenScan* s, bool robot) {
  Reader r(t);
  r.number("laser_type");
  s->start_angle_rad = r.number("start_angle");
  r.number("fov");
  s->angle_increment_rad = r.number("angular_resolution");
  s->max_range_m = r.number("maximum_range");
  r.number("accuracy");
  r.number("remission_mode");
  const int n = r.count("num_readings", kMaxBeams);
  r.ranges("range readings", n, &s->ranges_m);
  const int m = r.count("num_remissions", kMaxBeams);
  std::vector<float> remissions;
  r.ranges("remissions", m, &remissions);
  if (robot) {
    const nav::Pose2 laser = read_pose(r, "laser_x", "laser_y", "laser_theta");
    s->pose = read_pose(r, "robot_x", "robot_y", "robot_theta");
    s->mount_rad = std::remainder(laser.theta_rad - s->pose.theta_rad, 2.0 * M_PI);
    r.number("tv");
    r.number("rv");
    r.number("forward_safety_dist");
    r.number("side_safety_dist");
    r.number("turn_axis");
    s->has_pose = true;
  }
  read_trailer(r, &s->stamp_s);
  if (r.error().empty() && !(s->angle_increment_rad > 0.0 && s->max_range_m > 0.0)) {
    return "angular_resolution and maximum_range must be positive";
  }
  return r.error();
}

std::string parse_odom(const Tokens& t, CarmenOdom* o) {
  Reader r(t);
  o->pose = read_pose(r, "x", "y", "theta");
  o->tv_mps = r.number("tv");
  o->rv_radps = r.number("rv");
  o->accel_mps2 = r.number("accel");
  read_trailer(r, &o->stamp_s);
  return r.error();
}

}  // namespace

double carmen_guess_angle_increment(int beams) {
  if (beams == 180 || beams == 181) return M_PI / 180.0;
  if (beams == 360 || beams == 361) return M_PI / 360.0;
  if (beams == 400 || beams == 401) return M_PI / 720.0;
  return beams > 1 ? M_PI / static_cast<double>(beams - 1) : M_PI;
}

ParseResult<CarmenLog> parse_carmen_log(std::istream& in, std::string_view source) {
  using Result = ParseResult<CarmenLog>;
  CarmenLog log;
  log.source = std::string(source);
  std::string raw;
  int line_no = 0;
  bool have_odom = false;
  nav::Pose2 last_odom;
  while (std::getline(in, raw)) {
    ++line_no;
    const std::string_view line = detail::strip_cr(raw);
    const Tokens t = detail::split_whitespace(line);
    if (t.empty() || t[0].front() == '#') continue;
    const std::string_view name = t[0];
    const auto fail = [&](const std::string& what) {
      return Result::fail(std::string(source) + ":" + std::to_string(line_no) + ": " +
                          std::string(name) + ": " + what);
    };
    if (name == "FLASER" || name == "RLASER" || name == "ROBOTLASER1" ||
        name == "ROBOTLASER2" || (name.size() == 9 && name.substr(0, 8) == "RAWLASER" &&
                                  name[8] >= '1' && name[8] <= '4')) {
      CarmenScan scan;
      scan.line = line_no;
      scan.message = std::string(name);
      if (name != "FLASER" && name != "RLASER") scan.laser_id = name.back() - '0';
      std::string error;
      if (name == "FLASER" || name == "RLASER") {
        error = parse_old_laser(t, &scan);
      } else {
        error = parse_new_laser(t, &scan, name.substr(0, 5) == "ROBOT");
        if (error.empty() && !scan.has_pose && have_odom) {
          scan.pose = last_odom;
          scan.has_pose = true;
        }
      }
      if (!error.empty()) return fail(error);
      log.scans.push_back(std::move(scan));
    } else if (name == "ODOM") {
      CarmenOdom odom;
      odom.line = line_no;
      if (const std::string error = parse_odom(t, &odom); !error.empty()) return fail(error);
      last_odom = odom.pose;
      have_odom = true;
      log.odometry.push_back(odom);
    } else if (name == "PARAM") {
      if (t.size() < 3) return fail("expected 'PARAM name value'");
      log.params[std::string(t[1])] = std::string(t[2]);
    } else if (is_message_name(name)) {
      ++log.skipped[std::string(name)];
    } else {
      return Result::fail(std::string(source) + ":" + std::to_string(line_no) +
                          ": not a CARMEN message: '" + detail::excerpt(line) + "'");
    }
  }
  if (in.bad()) return Result::fail(std::string(source) + ": read error");
  return Result::ok(std::move(log));
}

ParseResult<CarmenLog> parse_carmen_log_text(std::string_view text, std::string_view source) {
  std::istringstream in{std::string(text)};
  return parse_carmen_log(in, source);
}

ParseResult<CarmenLog> load_carmen_log(const std::string& path) {
  std::ifstream in(path);
  if (!in) return ParseResult<CarmenLog>::fail(path + ": cannot open");
  return parse_carmen_log(in, path);
}

nav::LidarScan to_lidar_scan(const CarmenScan& scan) {
  nav::LidarScan out;
  out.stamp_s = scan.stamp_s;
  out.angle_min_rad = scan.start_angle_rad + scan.mount_rad;
  out.angle_increment_rad = scan.angle_increment_rad;
  out.range_min_m = 0.0;
  out.range_max_m = scan.max_range_m;
  out.ranges_m = scan.ranges_m;
  out.valid.resize(scan.ranges_m.size());
  for (std::size_t i = 0; i < scan.ranges_m.size(); ++i) {
    const float r = scan.ranges_m[i];
    out.valid[i] = (r > 0.0f && r < scan.max_range_m) ? 1 : 0;
  }
  return out;
}

}  // namespace magnav::replay

#include "server/api/foxglove_protocol.h"

#include <charconv>
#include <cmath>

#include <nlohmann/json.hpp>

#include "server/api/foxglove_detail.h"
#include "server/api/state_json.h"

// The messages of the Foxglove channels (foxglove_protocol.h "Single messages"), and what one
// runtime publication gives every channel.
namespace magnav::api::foxglove {

using nlohmann::json;
using detail::dump;

namespace {

std::uint64_t to_ns(double t_s) {
  if (!std::isfinite(t_s) || t_s < 0) return 0;
  return static_cast<std::uint64_t>(std::llround(t_s * 1e9));
}
json stamp(std::uint64_t ns) { return {{"sec", ns / 1000000000ULL}, {"nsec", ns % 1000000000ULL}}; }
json yaw_quaternion(double yaw) {
  return {{"x", 0.0}, {"y", 0.0}, {"z", std::sin(yaw / 2)}, {"w", std::cos(yaw / 2)}};
}

void append_number(std::string& out, double v) {
  char b[32];
  const auto r = std::to_chars(b, b + sizeof b, v);
  out.append(b, static_cast<std::size_t>(r.ptr - b));
}

std::string time_text(std::uint64_t ns) {
  return "{\"sec\":" + std::to_string(ns / 1000000000ULL) + ",\"nsec\":" + std::to_string(ns % 1000000000ULL) + "}";
}

// Written directly: ~1000 beams per scan.
std::optional<std::string> laser_scan(std::uint64_t ns, const nav::LidarScan& scan) {
  const std::size_t n = scan.ranges_m.size();
  if (n == 0 || !std::isfinite(scan.angle_min_rad) || !std::isfinite(scan.angle_increment_rad)) return std::nullopt;
  std::string o;
  o.reserve(160 + 7 * n);
  o += "{\"timestamp\":" + time_text(ns) +
       ",\"frame_id\":\"laser\",\"pose\":{\"position\":{\"x\":0,\"y\":0,\"z\":0},"
       "\"orientation\":{\"x\":0,\"y\":0,\"z\":0,\"w\":1}},\"start_angle\":";
  append_number(o, scan.angle_min_rad);
  o += ",\"end_angle\":";
  append_number(o, scan.angle_min_rad + static_cast<double>(n - 1) * scan.angle_increment_rad);
  o += ",\"ranges\":[";
  for (std::size_t i = 0; i < n; ++i) {
    if (i) o.push_back(',');
    const double r = scan.ranges_m[i];
    const bool ok = i < scan.valid.size() && scan.valid[i] != 0 && std::isfinite(r) && r > 0.0 &&
                    r >= scan.range_min_m && (scan.range_max_m <= 0.0 || r <= scan.range_max_m);
    append_number(o, ok ? std::round(r * 1000.0) / 1000.0 : kInvalidRange);  // mm
  }
  o += "],\"intensities\":[]}";
  return o;
}

json rgba(double r, double g, double b, double a) { return {{"r", r}, {"g", g}, {"b", b}, {"a", a}}; }

json scene_entity(std::uint64_t ns, const char* id, json cubes, json lines) {
  return {{"timestamp", stamp(ns)},
          {"frame_id", "laser"},
          {"id", id},
          {"lifetime", {{"sec", 0}, {"nsec", 0}}},  // until replaced
          {"frame_locked", true},                  // moves with the laser
          {"metadata", json::array()},
          {"arrows", json::array()},
          {"cubes", std::move(cubes)},
          {"spheres", json::array()},
          {"cylinders", json::array()},
          {"lines", std::move(lines)},
          {"triangles", json::array()},
          {"texts", json::array()},
          {"models", json::array()}};
}

// One lateral window as the navigator laid it in the last scan (nav/lateral_windows.cc): a
// sector of radius R between bearings lo and hi in the window's frame, which is the laser frame
// turned by -rot and moved back by `shift` along its x axis.
json window_line(double lo, double hi, double range_m, double rot, double shift, const json& color) {
  const double r = std::isfinite(rot) ? rot : 0.0;
  const double sh = std::isfinite(shift) ? shift : 0.0;
  json points = json::array();
  points.push_back({{"x", 0.0}, {"y", 0.0}, {"z", 0.0}});
  constexpr int kArc = 12;
  for (int k = 0; k <= kArc; ++k) {
    const double b = lo + (hi - lo) * k / kArc;
    points.push_back({{"x", range_m * std::cos(b)}, {"y", range_m * std::sin(b)}, {"z", 0.0}});
  }
  points.push_back({{"x", 0.0}, {"y", 0.0}, {"z", 0.0}});
  return {{"type", 0},  // LINE_STRIP
          {"pose", {{"position", {{"x", -sh * std::cos(r)}, {"y", sh * std::sin(r)}, {"z", 0.0}}},
                    {"orientation", yaw_quaternion(-r)}}},
          {"thickness", 0.03},
          {"scale_invariant", false},
          {"points", std::move(points)},
          {"color", color},
          {"colors", json::array()},
          {"indices", json::array()}};
}

std::string scene(std::uint64_t ns, const runtime::Snapshot& snap, const nav::NavOptions& nav) {
  const auto& ob = nav.obstacle;
  const bool inside = snap.has_telemetry && snap.telemetry.obstacle;
  json box = {{"pose", {{"position", {{"x", ob.box_length_meters / 2}, {"y", 0.0}, {"z", 0.0}}},
                        {"orientation", yaw_quaternion(0)}}},
              {"size", {{"x", ob.box_length_meters}, {"y", ob.box_width_meters}, {"z", 0.05}}},
              {"color", inside ? rgba(1.0, 0.1, 0.1, 0.6) : rgba(1.0, 0.6, 0.1, 0.25)}};
  const double a = nav.lateral.angle_radians, R = nav.lateral.range_meters, half_pi = 0.5 * M_PI;
  const nav::Telemetry& t = snap.telemetry;
  const bool tel = snap.has_telemetry;
  json lines = json::array({window_line(half_pi - a, half_pi, R, tel ? t.evidence.left.rotation_rad : 0.0, tel ? t.evidence.left.shift_m : 0.0,
                                        rgba(0.1, 0.8, 0.3, 0.9)),
                            window_line(-half_pi, -half_pi + a, R, tel ? t.evidence.right.rotation_rad : 0.0,
                                        tel ? t.evidence.right.shift_m : 0.0, rgba(0.9, 0.3, 0.8, 0.9))});
  json entities = json::array({scene_entity(ns, "obstacle_box", json::array({std::move(box)}), json::array()),
                               scene_entity(ns, "lateral_windows", json::array(), std::move(lines))});
  return dump({{"deletions", json::array()}, {"entities", std::move(entities)}});
}

json transform(std::uint64_t ns, const char* parent, const char* child, double x, double y, double yaw) {
  return {{"timestamp", stamp(ns)},
          {"parent_frame_id", parent},
          {"child_frame_id", child},
          {"translation", {{"x", x}, {"y", y}, {"z", 0.0}}},
          {"rotation", yaw_quaternion(std::isfinite(yaw) ? yaw : 0.0)}};
}

std::optional<std::string> pose(std::uint64_t ns, const nav::Pose2& p) {
  if (!std::isfinite(p.x_m) || !std::isfinite(p.y_m)) return std::nullopt;
  return dump({{"timestamp", stamp(ns)},
               {"frame_id", "map"},
               {"pose", {{"position", {{"x", p.x_m}, {"y", p.y_m}, {"z", 0.0}}},
                         {"orientation", yaw_quaternion(std::isfinite(p.theta_rad) ? p.theta_rad : 0.0)}}}});
}

int log_level(const std::string& severity) {
  if (severity == "info") return 2;
  if (severity == "warning") return 3;
  if (severity == "error") return 4;
  if (severity == "critical") return 5;
  return 0;
}
int status_level(const std::string& severity) {
  if (severity == "info") return 0;
  if (severity == "warning") return 1;
  return 2;
}

// /magnav/state: the same form as a stored sample (magnav.Sample), so that one layout draws live
// and recorded runs alike, plus the mission: sent in every state, idle and teaching too (then
// the navigation fields are null; teaching gives the teach pose as x_m, y_m, theta_rad).
std::string live_state(const runtime::Snapshot& snap) {
  db::GroundTruth g;
  if (snap.truth) {
    g.x_m = snap.truth->pose.x_m;
    g.y_m = snap.truth->pose.y_m;
    g.theta_rad = snap.truth->pose.theta_rad;
    g.lateral_error_m = snap.truth->lateral_error_m;
    g.along_m = snap.truth->along_m;
  }
  db::Sample s;
  if (snap.has_telemetry) {
    s = db::make_sample(snap.telemetry, snap.truth ? &g : nullptr);
  } else {
    s.t_s = snap.t_s;
    if (snap.truth) {
      s.true_x_m = g.x_m;
      s.true_y_m = g.y_m;
      s.true_theta_rad = g.theta_rad;
    }
    if (snap.teach_pose) {
      s.x_m = snap.teach_pose->x_m;
      s.y_m = snap.teach_pose->y_m;
      s.theta_rad = snap.teach_pose->theta_rad;
    }
  }
  s.v_mps = snap.command.v_mps;
  s.omega_radps = snap.command.omega_radps;
  s.seq = static_cast<std::int64_t>(snap.seq);
  if (snap.run) s.run_id = snap.run->id;
  std::string text = sample_json_text(s);
  text.pop_back();  // the closing brace
  text += ",\"mission\":\"" + std::string(runtime::to_string(snap.mission)) + "\",\"run_id\":" +
          (snap.run ? std::to_string(snap.run->id) : "null") + ",\"route_id\":" +
          (snap.route ? std::to_string(snap.route->id) : "null") + ",\"route_version\":" +
          (snap.route && snap.route->version > 0 ? std::to_string(snap.route->version) : "null") +
          ",\"teach_nodes\":" + std::to_string(snap.teach_nodes) + ",\"teach_travel_m\":";
  append_number(text, std::isfinite(snap.teach_travel_m) ? snap.teach_travel_m : 0.0);
  text += "}";
  return text;
}

// /magnav/events as foxglove.Log, one per event (the statuses carry the same).
std::string event_log(const runtime::Event& e, std::uint64_t ns) {
  const std::uint64_t t = std::isfinite(e.row.t_s) ? to_ns(e.row.t_s) : ns;
  const json log = {{"timestamp", stamp(t)},
                    {"level", log_level(e.row.severity)},
                    {"message", e.row.text},
                    {"name", e.row.code},
                    {"file", ""},
                    {"line", 0}};
  return dump(log);
}

}  // namespace

std::uint64_t to_nanoseconds(double t_s) { return to_ns(t_s); }
std::optional<std::string> laser_scan_message(std::uint64_t ns, const nav::LidarScan& scan) {
  return laser_scan(ns, scan);
}
std::optional<std::string> pose_message(std::uint64_t ns, const nav::Pose2& p) { return pose(ns, p); }
std::string transforms_message(std::uint64_t ns, const nav::Pose2& estimate, double lidar_forward_offset_m) {
  json tf = json::array();
  if (std::isfinite(estimate.x_m) && std::isfinite(estimate.y_m))
    tf.push_back(transform(ns, "map", "base_link", estimate.x_m, estimate.y_m, estimate.theta_rad));
  tf.push_back(transform(ns, "base_link", "laser", lidar_forward_offset_m, 0.0, 0.0));
  return dump({{"transforms", std::move(tf)}});
}

Publication publication(const runtime::Snapshot& snap, const nav::NavOptions& nav) {
  Publication p;
  p.timestamp_ns = to_ns(snap.t_s);
  const std::uint64_t ns = p.timestamp_ns;
  auto add = [&p](ChannelId c, std::string text) {
    p.messages.emplace_back(c, std::make_shared<const std::string>(std::move(text)));
  };
  add(ChannelId::kState, live_state(snap));
  // /tf: map -> base_link from the pose estimate (runs), base_link -> laser always.
  nav::Pose2 estimate{std::nan(""), std::nan(""), 0.0};
  if (snap.has_telemetry) {
    if (auto m = pose(ns, snap.telemetry.pose_estimate)) {
      add(ChannelId::kPoseEstimate, std::move(*m));
      estimate = snap.telemetry.pose_estimate;
    }
  }
  if (snap.truth && snap.has_telemetry) {  // with the estimate: one clock per run
    if (auto m = pose(ns, snap.truth->pose)) add(ChannelId::kTruePose, std::move(*m));
  }
  add(ChannelId::kTransforms, transforms_message(ns, estimate, nav.lidar_forward_offset_meters));
  if (snap.has_scan) {
    if (auto m = laser_scan(ns, snap.scan)) add(ChannelId::kScan, std::move(*m));
  }
  add(ChannelId::kScene, scene(ns, snap, nav));
  for (const auto& e : snap.events) {
    p.messages.emplace_back(ChannelId::kEvents, std::make_shared<const std::string>(event_log(e, ns)));
    p.statuses.push_back(status(status_level(e.row.severity), e.row.code + ": " + e.row.text));
  }
  return p;
}

}  // namespace magnav::api::foxglove

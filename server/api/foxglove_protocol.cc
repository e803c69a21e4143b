#include "server/api/foxglove_protocol.h"

#include <charconv>
#include <cmath>

#include <nlohmann/json.hpp>

#include "magnav/version.h"
#include "server/api/router.h"
#include "server/api/run_mcap.h"
#include "server/api/state_json.h"

namespace magnav::api::foxglove {

using nlohmann::json;

namespace {

std::string dump(const json& j) { return j.dump(-1, ' ', false, json::error_handler_t::replace); }

void put_u8(std::string& o, std::uint8_t v) { o.push_back(static_cast<char>(v)); }
void put_u32(std::string& o, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) o.push_back(static_cast<char>((v >> (8 * i)) & 0xFF));
}
void put_u64(std::string& o, std::uint64_t v) {
  for (int i = 0; i < 8; ++i) o.push_back(static_cast<char>((v >> (8 * i)) & 0xFF));
}
std::uint32_t get_u32(std::string_view b, std::size_t at) {
  std::uint32_t v = 0;
  for (int i = 3; i >= 0; --i) v = (v << 8) | static_cast<unsigned char>(b[at + static_cast<std::size_t>(i)]);
  return v;
}

std::uint64_t to_ns(double t_s) {
  if (!std::isfinite(t_s) || t_s < 0) return 0;
  return static_cast<std::uint64_t>(std::llround(t_s * 1e9));
}
json stamp(std::uint64_t ns) { return {{"sec", ns / 1000000000ULL}, {"nsec", ns % 1000000000ULL}}; }
json yaw_quaternion(double yaw) {
  return {{"x", 0.0}, {"y", 0.0}, {"z", std::sin(yaw / 2)}, {"w", std::cos(yaw / 2)}};
}

// The JSON-schema pieces Foxglove's schemas share: Vector3, Quaternion, Time.
struct SchemaParts {
  const json num = {{"type", "number"}};
  const json vec = {{"type", "object"},
                    {"properties", {{"x", num}, {"y", num}, {"z", num}}},
                    {"required", {"x", "y", "z"}}};
  const json quat = {{"type", "object"},
                     {"properties", {{"x", num}, {"y", num}, {"z", num}, {"w", num}}},
                     {"required", {"x", "y", "z", "w"}}};
  const json time = {{"type", "object"},
                     {"properties", {{"sec", {{"type", "integer"}, {"minimum", 0}}},
                                     {"nsec", {{"type", "integer"}, {"minimum", 0}, {"maximum", 999999999}}}}},
                     {"required", {"sec", "nsec"}}};
};

std::string frame_transforms_schema() {
  const SchemaParts p;
  const json &vec = p.vec, &quat = p.quat, &time = p.time;
  const json transform = {{"type", "object"},
                          {"properties", {{"timestamp", time},
                                          {"parent_frame_id", {{"type", "string"}}},
                                          {"child_frame_id", {{"type", "string"}}},
                                          {"translation", vec},
                                          {"rotation", quat}}},
                          {"required", {"timestamp", "parent_frame_id", "child_frame_id", "translation", "rotation"}}};
  return dump({{"title", "foxglove.FrameTransforms"},
               {"type", "object"},
               {"properties", {{"transforms", {{"type", "array"}, {"items", transform}}}}},
               {"required", {"transforms"}}});
}

std::string laser_scan_schema() {
  const SchemaParts p;
  const json &num = p.num, &vec = p.vec, &quat = p.quat, &time = p.time;
  return dump({{"title", "foxglove.LaserScan"},
               {"type", "object"},
               {"properties",
                {{"timestamp", time},
                 {"frame_id", {{"type", "string"}}},
                 {"pose", {{"type", "object"},
                           {"properties", {{"position", vec}, {"orientation", quat}}},
                           {"required", {"position", "orientation"}}}},
                 {"start_angle", num},
                 {"end_angle", num},
                 {"ranges", {{"type", "array"}, {"items", num}}},
                 {"intensities", {{"type", "array"}, {"items", num}}}}},
               {"required", {"timestamp", "frame_id", "pose", "start_angle", "end_angle", "ranges", "intensities"}}});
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

// /magnav/state live: the stored sample (magnav.Sample) and what says whether and what runs.
std::string live_state_schema() {
  json j = json::parse(mcap_schema("magnav.Sample"));
  j["title"] = "magnav.LiveState";
  auto& props = j["properties"];
  props["mission"] = {{"type", "string"},
                      {"enum", {"idle", "teaching", "repeating", "paused", "obstacle_stop", "estopped", "done", "failed"}}};
  props["run_id"] = {{"type", json::array({"integer", "null"})}, {"minimum", 1}};
  props["route_id"] = {{"type", json::array({"integer", "null"})}, {"minimum", 1}};
  props["route_version"] = {{"type", json::array({"integer", "null"})}, {"minimum", 1}};
  props["teach_nodes"] = {{"type", "integer"}, {"minimum", 0}};
  props["teach_travel_m"] = {{"type", "number"}};
  for (const char* k : {"mission", "run_id", "route_id", "route_version", "teach_nodes", "teach_travel_m"})
    j["required"].push_back(k);
  return dump(j);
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

std::string empty_request_schema() {
  return dump({{"type", "object"}, {"properties", {{"token", {{"type", "string"}}}}}, {"additionalProperties", false}});
}
std::string response_schema() {
  return dump({{"type", "object"},
               {"properties", {{"ok", {{"type", "boolean"}}}, {"status", {{"type", "integer"}}}, {"detail", {{"type", "string"}}}}},
               {"required", {"ok", "status", "detail"}}});
}

const Service* find_service(std::uint32_t id) {
  for (const auto& s : services())
    if (static_cast<std::uint32_t>(s.id) == id) return &s;
  return nullptr;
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

std::optional<std::string> choose_subprotocol(std::string_view offered) {
  std::size_t pos = 0;
  while (pos <= offered.size()) {
    std::size_t comma = offered.find(',', pos);
    if (comma == std::string_view::npos) comma = offered.size();
    std::string_view item = offered.substr(pos, comma - pos);
    while (!item.empty() && (item.front() == ' ' || item.front() == '\t')) item.remove_prefix(1);
    while (!item.empty() && (item.back() == ' ' || item.back() == '\t')) item.remove_suffix(1);
    if (item == kSubprotocolV1 || item == kSubprotocolSdk) return std::string(item);
    pos = comma + 1;
  }
  return std::nullopt;
}

const std::vector<Channel>& channels() {
  static const std::vector<Channel> all = {
      {ChannelId::kState, "/magnav/state", "magnav.LiveState", live_state_schema()},
      {ChannelId::kPoseEstimate, "/magnav/pose_estimate", "foxglove.PoseInFrame", mcap_schema("foxglove.PoseInFrame")},
      {ChannelId::kTruePose, "/magnav/true_pose", "foxglove.PoseInFrame", mcap_schema("foxglove.PoseInFrame")},
      {ChannelId::kTransforms, "/tf", "foxglove.FrameTransforms", frame_transforms_schema()},
      {ChannelId::kEvents, "/magnav/events", "foxglove.Log", mcap_schema("foxglove.Log")},
      {ChannelId::kScan, "/magnav/scan", "foxglove.LaserScan", laser_scan_schema()},
      {ChannelId::kScene, "/magnav/scene", "foxglove.SceneUpdate", mcap_schema("foxglove.SceneUpdate")},
  };
  return all;
}

const std::vector<Service>& services() {
  static const std::vector<Service> all = {
      {ServiceId::kEstop, "/magnav/estop", false},
      {ServiceId::kPause, "/magnav/pause", true},
      {ServiceId::kResume, "/magnav/resume", true},
      {ServiceId::kStop, "/magnav/stop", true},
  };
  return all;
}

std::string server_info(std::string_view session_id) {
  return dump({{"op", "serverInfo"},
               {"name", std::string("magnav ") + kVersion},
               {"capabilities", {"time", "services", "clientPublish"}},
               {"supportedEncodings", {"json"}},
               {"metadata", {{"clock", "driver time (simulated or real), nanoseconds"}}},
               {"sessionId", std::string(session_id)}});
}

std::string advertise() {
  json list = json::array();
  for (const auto& c : channels())
    list.push_back({{"id", static_cast<std::uint32_t>(c.id)},
                    {"topic", c.topic},
                    {"encoding", "json"},
                    {"schemaName", c.schema_name},
                    {"schema", c.schema},
                    {"schemaEncoding", "jsonschema"}});
  return dump({{"op", "advertise"}, {"channels", std::move(list)}});
}

std::string advertise_services() {
  json list = json::array();
  for (const auto& s : services()) {
    const json request = {{"encoding", "json"}, {"schemaName", "magnav.ServiceRequest"},
                          {"schemaEncoding", "jsonschema"}, {"schema", empty_request_schema()}};
    const json response = {{"encoding", "json"}, {"schemaName", "magnav.ServiceResponse"},
                           {"schemaEncoding", "jsonschema"}, {"schema", response_schema()}};
    list.push_back({{"id", static_cast<std::uint32_t>(s.id)},
                    {"name", s.name},
                    {"type", s.operator_only ? "magnav.OperatorCommand" : "magnav.Estop"},
                    {"request", request},
                    {"response", response},
                    // The first protocol version's form, for clients that read only these.
                    {"requestSchema", empty_request_schema()},
                    {"responseSchema", response_schema()}});
  }
  return dump({{"op", "advertiseServices"}, {"services", std::move(list)}});
}

std::string status(int level, std::string_view message) {
  return dump({{"op", "status"}, {"level", level}, {"message", std::string(message)}});
}

std::string service_call_failure(std::uint32_t service_id, std::uint32_t call_id, std::string_view message) {
  return dump({{"op", "serviceCallFailure"}, {"serviceId", service_id}, {"callId", call_id}, {"message", std::string(message)}});
}

std::string message_data(std::uint32_t subscription_id, std::uint64_t timestamp_ns, std::string_view payload) {
  std::string o;
  o.reserve(13 + payload.size());
  put_u8(o, 0x01);
  put_u32(o, subscription_id);
  put_u64(o, timestamp_ns);
  o.append(payload);
  return o;
}

std::string time_frame(std::uint64_t timestamp_ns) {
  std::string o;
  put_u8(o, 0x02);
  put_u64(o, timestamp_ns);
  return o;
}

std::string service_call_response(std::uint32_t service_id, std::uint32_t call_id, std::string_view encoding,
                                  std::string_view payload) {
  std::string o;
  put_u8(o, 0x03);
  put_u32(o, service_id);
  put_u32(o, call_id);
  put_u32(o, static_cast<std::uint32_t>(encoding.size()));
  o.append(encoding);
  o.append(payload);
  return o;
}

Publication publication(const runtime::Snapshot& snap, const nav::NavOptions& nav) {
  Publication p;
  p.timestamp_ns = to_ns(snap.t_s);
  const std::uint64_t ns = p.timestamp_ns;
  auto add = [&p](ChannelId c, std::string text) {
    p.messages.emplace_back(c, std::make_shared<const std::string>(std::move(text)));
  };
  {
    // The same form as a stored sample (magnav.Sample), so that one layout draws live and
    // recorded runs alike, plus the mission: sent in every state, idle and teaching too (then
    // the navigation fields are null; teaching gives the teach pose as x_m, y_m, theta_rad).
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
    add(ChannelId::kState, std::move(text));
  }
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
    const std::uint64_t t = std::isfinite(e.row.t_s) ? to_ns(e.row.t_s) : ns;
    const json log = {{"timestamp", stamp(t)},
                      {"level", log_level(e.row.severity)},
                      {"message", e.row.text},
                      {"name", e.row.code},
                      {"file", ""},
                      {"line", 0}};
    p.messages.emplace_back(ChannelId::kEvents, std::make_shared<const std::string>(dump(log)));
    p.statuses.push_back(status(status_level(e.row.severity), e.row.code + ": " + e.row.text));
  }
  return p;
}

Session::Session(bool operator_connection, std::function<bool(const std::string&)> token_ok)
    : operator_connection_(operator_connection), token_ok_(std::move(token_ok)) {}

Session::Output Session::open(std::string_view session_id) const {
  Output out;
  out.text = {server_info(session_id), advertise(), advertise_services()};
  return out;
}

Session::Output Session::on_text(std::string_view frame) {
  Output out;
  const json msg = json::parse(frame, nullptr, false);
  if (msg.is_discarded() || !msg.is_object()) {
    out.text.push_back(status(2, "malformed JSON"));
    return out;
  }
  const auto op = msg.find("op");
  if (op == msg.end() || !op->is_string()) {
    out.text.push_back(status(2, "a message needs a string op"));
    return out;
  }
  if (*op == "subscribe") {
    const auto subs = msg.find("subscriptions");
    if (subs == msg.end() || !subs->is_array()) {
      out.text.push_back(status(2, "subscribe needs an array subscriptions"));
      return out;
    }
    for (const auto& s : *subs) {
      if (!s.is_object() || !s.contains("id") || !s.contains("channelId") || !s["id"].is_number_unsigned() ||
          !s["channelId"].is_number_unsigned()) {
        out.text.push_back(status(2, "a subscription needs unsigned integers id and channelId"));
        continue;
      }
      const auto id = s["id"].get<std::uint64_t>();
      const auto channel = s["channelId"].get<std::uint64_t>();
      bool known = false;
      for (const auto& c : channels()) known |= static_cast<std::uint64_t>(c.id) == channel;
      if (id > UINT32_MAX || !known) {
        out.text.push_back(status(2, "no channel " + std::to_string(channel)));
        continue;
      }
      if (subscriptions_.count(static_cast<std::uint32_t>(id))) {
        out.text.push_back(status(2, "subscription id " + std::to_string(id) + " is in use"));
        continue;
      }
      bool twice = false;
      for (const auto& [sid, ch] : subscriptions_) twice |= static_cast<std::uint64_t>(ch) == channel;
      if (twice) {
        out.text.push_back(status(2, "channel " + std::to_string(channel) + " is already subscribed"));
        continue;
      }
      subscriptions_[static_cast<std::uint32_t>(id)] = static_cast<ChannelId>(channel);
    }
    return out;
  }
  if (*op == "unsubscribe") {
    const auto ids = msg.find("subscriptionIds");
    if (ids == msg.end() || !ids->is_array()) {
      out.text.push_back(status(2, "unsubscribe needs an array subscriptionIds"));
      return out;
    }
    for (const auto& id : *ids)
      if (id.is_number_unsigned() && id.get<std::uint64_t>() <= UINT32_MAX)
        subscriptions_.erase(static_cast<std::uint32_t>(id.get<std::uint64_t>()));
    return out;
  }
  if (*op == "advertise") {  // client publish
    const auto list = msg.find("channels");
    if (list == msg.end() || !list->is_array()) {
      out.text.push_back(status(2, "advertise needs an array channels"));
      return out;
    }
    for (const auto& c : *list) {
      if (!c.is_object() || !c.contains("id") || !c["id"].is_number_unsigned() || c["id"].get<std::uint64_t>() > UINT32_MAX ||
          !c.contains("topic") || !c["topic"].is_string() || !c.contains("encoding") || !c["encoding"].is_string()) {
        out.text.push_back(status(2, "a client channel needs an unsigned integer id, a string topic and encoding"));
        continue;
      }
      const auto id = static_cast<std::uint32_t>(c["id"].get<std::uint64_t>());
      const std::string topic = c["topic"];
      if (topic != kTeleopTopic && topic != kCmdVelTopic) {
        out.text.push_back(status(2, "clients may publish only teleop, on " + std::string(kTeleopTopic) + " or " +
                                         std::string(kCmdVelTopic) + ", not '" + topic + "'"));
        continue;
      }
      if (c["encoding"] != "json") {
        out.text.push_back(status(2, "client channel " + std::to_string(id) + ": the encoding must be json"));
        continue;
      }
      if (client_channels_.size() >= 16 && !client_channels_.count(id)) {
        out.text.push_back(status(2, "at most 16 client channels"));
        continue;
      }
      client_channels_[id] = {topic, false};
    }
    return out;
  }
  if (*op == "unadvertise") {
    const auto ids = msg.find("channelIds");
    if (ids == msg.end() || !ids->is_array()) {
      out.text.push_back(status(2, "unadvertise needs an array channelIds"));
      return out;
    }
    for (const auto& id : *ids)
      if (id.is_number_unsigned() && id.get<std::uint64_t>() <= UINT32_MAX)
        client_channels_.erase(static_cast<std::uint32_t>(id.get<std::uint64_t>()));
    return out;
  }
  out.text.push_back(status(1, "unsupported op '" + op->get<std::string>() + "'"));
  return out;
}

Session::Output Session::on_client_message(std::string_view frame) {
  Output out;
  if (frame.size() < 5) {
    out.text.push_back(status(2, "client message shorter than its header"));
    return out;
  }
  const std::uint32_t id = get_u32(frame, 1);
  const auto channel = client_channels_.find(id);
  if (channel == client_channels_.end()) {
    out.text.push_back(status(2, "client channel " + std::to_string(id) + " was not advertised"));
    return out;
  }
  const json m = json::parse(frame.substr(5), nullptr, false);
  if (m.is_discarded() || !m.is_object()) {
    out.text.push_back(status(2, channel->second.topic + ": a message must be a JSON object"));
    return out;
  }
  if (!operator_connection_) {
    const auto t = m.find("token");
    const bool ok = t != m.end() && t->is_string() && token_ok_ && token_ok_(t->get<std::string>());
    if (!ok) {
      if (!channel->second.refusal_reported)
        out.text.push_back(status(2, "teleop needs the operator token (connect with it, or put \"token\" in the message)"));
      channel->second.refusal_reported = true;
      return out;
    }
  }
  const auto number = [](const json& o, const char* a, const char* b, double* v) {
    const auto x = o.find(a);
    if (x == o.end()) return false;
    const json* y = &*x;
    if (b) {
      if (!x->is_object() || !x->contains(b)) return false;
      y = &(*x)[b];
    }
    if (!y->is_number()) return false;
    *v = y->get<double>();
    return true;
  };
  Teleop cmd{id, 0, 0};
  const bool plain = number(m, "v_mps", nullptr, &cmd.v_mps) && number(m, "omega_radps", nullptr, &cmd.omega_radps);
  const bool twist = !plain && number(m, "linear", "x", &cmd.v_mps) && number(m, "angular", "z", &cmd.omega_radps);
  if (!plain && !twist) {
    out.text.push_back(status(2, channel->second.topic +
                                     ": teleop is {\"v_mps\",\"omega_radps\"} or a Twist {\"linear\":{\"x\"},\"angular\":{\"z\"}}"));
    return out;
  }
  out.teleops.push_back(cmd);
  return out;
}

Session::Output Session::on_binary(std::string_view frame) {
  Output out;
  if (!frame.empty() && static_cast<unsigned char>(frame[0]) == 0x01) return on_client_message(frame);
  if (frame.empty() || static_cast<unsigned char>(frame[0]) != 0x02) {
    out.text.push_back(status(2, frame.empty() ? "empty binary message"
                                                : "binary op " + std::to_string(static_cast<unsigned char>(frame[0])) +
                                                      " is not accepted (0x01 client message, 0x02 service call)"));
    return out;
  }
  if (frame.size() < 13) {
    out.text.push_back(status(2, "service call request shorter than its header"));
    return out;
  }
  const std::uint32_t service_id = get_u32(frame, 1);
  const std::uint32_t call_id = get_u32(frame, 5);
  const std::uint32_t encoding_length = get_u32(frame, 9);
  if (encoding_length > frame.size() - 13) {
    out.text.push_back(service_call_failure(service_id, call_id, "encoding length past the end of the message"));
    return out;
  }
  const std::string encoding(frame.substr(13, encoding_length));
  const std::string_view payload = frame.substr(13 + encoding_length);
  const Service* service = find_service(service_id);
  if (!service) {
    out.text.push_back(service_call_failure(service_id, call_id, "no service " + std::to_string(service_id)));
    return out;
  }
  if (encoding != "json") {
    out.text.push_back(service_call_failure(service_id, call_id, "requests are json, not '" + encoding + "'"));
    return out;
  }
  json request = payload.empty() ? json::object() : json::parse(payload, nullptr, false);
  if (request.is_discarded() || !request.is_object()) {
    // An e-stop is obeyed whatever its body says; the others refuse a malformed request.
    if (service->id != ServiceId::kEstop) {
      out.text.push_back(service_call_failure(service_id, call_id, "the request must be a JSON object"));
      return out;
    }
    request = json::object();
  }
  if (service->operator_only && !operator_connection_) {
    const auto t = request.find("token");
    const bool ok = t != request.end() && t->is_string() && token_ok_ && token_ok_(t->get<std::string>());
    if (!ok) {
      out.text.push_back(service_call_failure(service_id, call_id,
                                              service->name + " needs the operator token (e-stop does not)"));
      return out;
    }
  }
  out.calls.push_back({service->id, call_id, encoding});
  return out;
}

std::vector<std::uint32_t> Session::subscribers(ChannelId channel) const {
  std::vector<std::uint32_t> out;
  for (const auto& [id, ch] : subscriptions_)
    if (ch == channel) out.push_back(id);
  return out;
}

std::string Session::service_response(const ServiceCall& call, const runtime::CommandResult& result) {
  return service_call_response(static_cast<std::uint32_t>(call.service), call.call_id, call.encoding,
                               dump({{"ok", result.ok()}, {"status", http_status(result.status)}, {"detail", result.detail}}));
}

}  // namespace magnav::api::foxglove

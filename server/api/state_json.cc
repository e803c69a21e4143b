#include "server/api/state_json.h"

#include <cmath>
#include <bit>
#include <charconv>
#include <cstdio>
#include <cstring>
#include <limits>

namespace magnav::api {

using nlohmann::json;

namespace {

json num(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

json pose_json(const nav::Pose2& p) {
  return {{"x_m", num(p.x_m)}, {"y_m", num(p.y_m)}, {"theta_rad", num(p.theta_rad)}};
}

// While teaching: what was recorded and who drives (the pilot, the operator's teleop, nobody).
json teach_json(const runtime::Snapshot& s) {
  return {{"nodes", s.teach_nodes}, {"travel_m", num(s.teach_travel_m)},
          {"driver", runtime::to_string(s.teach_driver)}};
}

// The sections of the state message, one function each, in the order state_json sets them
// (the keys come out sorted: nlohmann::json is a std::map).
json route_section(const runtime::Snapshot& s) {
  if (!s.route) return nullptr;
  return {{"id", s.route->id}, {"name", s.route->name}, {"version", s.route->version},
          {"length_m", s.route->length_m}};
}

json run_section(const runtime::Snapshot& s) {
  if (!s.run) return nullptr;
  return {{"id", s.run->id}, {"method", s.run->method}};
}

json localization_section(const runtime::Snapshot& s) {
  const nav::Telemetry& t = s.telemetry;
  return {{"node_index", t.node_index},
          {"d_m", num(t.d_m)},
          {"d_sigma_m", num(t.d_sigma_m)},
          {"theta_rad", num(t.theta_rad)},
          {"confidence", num(t.localization_confidence)},
          {"odometry_d_m", num(t.odometry_d_m)},
          {"gate", std::string(nav::to_string(t.localizer_gate))},
          {"grid_d_m", num(t.grid_d_m)},
          {"grid_sigma_m", num(t.grid_sigma_m)},
          {"peak_mass", num(t.peak_mass)},
          {"innovation_sigmas", num(t.innovation_sigmas)},
          {"odometry_first_log_ratio", num(t.odometry_first_log_ratio)},
          {"pose_estimate", pose_json(s.teach_pose ? *s.teach_pose : t.pose_estimate)}};
}

json evidence_section(const nav::Telemetry& t, const nav::NavOptions& o) {
  return {{"bz_t_gauss", num(t.evidence.bz_t_gauss)},
          {"bz_n_gauss", num(t.evidence.bz_n_gauss)},
          {"pm", num(t.pm)},
          {"pm_threshold", o.arbiter.pm_threshold},
          {"theta_y_t_rad", num(t.evidence.theta_y_t_rad)},
          {"theta_y_n_rad", num(t.evidence.theta_y_n_rad)},
          {"gl_t_m", num(t.evidence.left.g_t_m)},
          {"gl_n_m", num(t.evidence.left.g_n_m)},
          {"gr_t_m", num(t.evidence.right.g_t_m)},
          {"gr_n_m", num(t.evidence.right.g_n_m)},
          {"gl_rotation_rad", num(t.evidence.left.rotation_rad)},
          {"gr_rotation_rad", num(t.evidence.right.rotation_rad)},
          {"gl_shift_m", num(t.evidence.left.shift_m)},
          {"gr_shift_m", num(t.evidence.right.shift_m)},
          {"gl_gain", num(t.evidence.left.gain)},
          {"gr_gain", num(t.evidence.right.gain)},
          {"dgl_m", num(t.dgl_m)},
          {"dgr_m", num(t.dgr_m)},
          {"lidar_threshold_m", o.arbiter.lidar_difference_threshold_meters},
          {"ages_s",
           {{"odometry", num(t.evidence.odometry_age_s)},
            {"magnetometer", num(t.evidence.magnetometer_age_s)},
            {"lidar", num(t.evidence.lidar_age_s)}}},
          {"lidar_reliable", t.lidar_reliable},
          {"magnetometer_reliable", t.magnetometer_reliable}};
}

json navigators_section(const nav::Telemetry& t) {
  json navs = json::array();
  for (int i = 0; i < nav::kNavigatorCount; ++i) {
    const auto& n = t.navigators[static_cast<std::size_t>(i)];
    navs.push_back({{"name", std::string(nav::to_string(static_cast<nav::NavigatorId>(i)))},
                    {"omega_radps", num(n.omega_radps)},
                    {"alpha", num(n.alpha)},
                    {"priority", num(n.priority)},
                    {"eligible", n.eligible},
                    {"why_not", std::string(nav::to_string(n.why_not))},
                    {"why_not_value", num(n.why_not_value)},
                    {"why_not_threshold", num(n.why_not_threshold)},
                    {"deflection", {num(n.deflection[0]), num(n.deflection[1]), num(n.deflection[2])}},
                    {"lateral_offset_m", num(n.lateral_offset_m)},
                    {"integral_correction_rad", num(n.integral_correction_rad)}});
  }
  return navs;
}

json compass_bias_section(const nav::CompassBiasTelemetry& b) {
  return {{"state", std::string(nav::to_string(b.state))},
          {"bias_rad", num(b.bias_rad)},
          {"learned_bias_rad", num(b.learned_bias_rad)},
          {"window_bias_rad", num(b.window_bias_rad)},
          {"heading_rad", num(b.heading_rad)},
          {"fit_residual_m", num(b.fit_residual_m)},
          {"samples", b.samples},
          {"window_samples", b.window_samples},
          {"travel_since_learned_m", num(b.travel_since_learned_m)}};
}

json recovery_section(const nav::Telemetry& t) {
  const nav::RecoveryTelemetry& r = t.recovery;
  json recovered = json::array();
  for (int i = 0; i < nav::kNavigatorCount; ++i) {
    if (t.navigators[static_cast<std::size_t>(i)].recovered)
      recovered.push_back(std::string(nav::to_string(static_cast<nav::NavigatorId>(i))));
  }
  return {{"state", std::string(nav::to_string(r.state))},
          {"offset_m", num(r.offset_m)},
          {"left_m", num(r.left_m)},
          {"right_m", num(r.right_m)},
          {"left_spread_m", num(r.left_spread_m)},
          {"right_spread_m", num(r.right_spread_m)},
          {"left_samples", r.left_samples},
          {"right_samples", r.right_samples},
          {"window_samples", r.window_samples},
          {"expected_m", num(r.expected_m)},
          {"allowed_m", num(r.allowed_m)},
          {"lateral_motion_m", num(r.lateral_motion_m)},
          {"recovered", std::move(recovered)}};
}

json winner_section(const nav::Telemetry& t) {
  if (t.winner == nav::kNoWinner || t.winner >= nav::kNavigatorCount) return nullptr;
  return std::string(nav::to_string(static_cast<nav::NavigatorId>(t.winner)));
}

json obstacle_section(const nav::Telemetry& t, const nav::NavOptions& o) {
  return {{"inside", t.obstacle},
          {"distance_m", num(t.obstacle_distance_m)},
          {"points", t.obstacle_points},
          {"box_length_m", o.obstacle.box_length_meters},
          {"box_width_m", o.obstacle.box_width_meters}};
}

json lateral_window_section(const nav::NavOptions& o) {
  return {{"range_m", o.lateral.range_meters},
          {"angle_rad", o.lateral.angle_radians},
          {"frame", std::string(nav::to_string(o.lateral.frame))},
          {"front_edge_correction", o.lateral.front_edge_correction}};
}

// Simulation only: what the robot cannot know.
json truth_section(const drivers::GroundTruth& g) {
  json objects = json::array();
  for (const auto& obj : g.objects)
    objects.push_back({{"kind", obj.kind}, {"x_m", num(obj.x_m)}, {"y_m", num(obj.y_m)},
                       {"radius_m", num(obj.radius_m)}, {"heading_rad", num(obj.heading_rad)},
                       {"length_m", num(obj.length_m)}, {"width_m", num(obj.width_m)}});
  return {{"ground_truth", true},
          {"t_s", num(g.stamp_s)},
          {"pose", pose_json(g.pose)},
          {"lateral_error_m", num(g.lateral_error_m)},
          {"along_m", num(g.along_m)},
          {"min_clearance_m", num(g.min_clearance_m)},
          {"collided", g.collided},
          {"objects", std::move(objects)}};
}

json devices_section(const std::vector<drivers::DeviceState>& list) {
  json devices = json::array();
  for (const auto& d : list)
    devices.push_back({{"name", d.name}, {"url", d.url}, {"identity", d.identity},
                       {"connected", d.connected}, {"stale", d.stale}, {"rate_hz", num(d.rate_hz)},
                       {"age_s", num(d.age_s)}, {"clock_offset_s", num(d.clock_offset_s)},
                       {"samples", d.samples}, {"bad_messages", d.bad_messages},
                       {"reconnects", d.reconnects}, {"last_error", d.last_error},
                       {"fault", d.fault.empty() ? json(nullptr) : json(d.fault)}});
  return devices;
}

}  // namespace

json state_json(const runtime::Snapshot& s, const nav::NavOptions& o) {
  const nav::Telemetry& t = s.telemetry;
  json j;
  j["type"] = "state";
  j["t_s"] = num(s.t_s);
  j["seq"] = s.seq;
  j["published_unix_s"] = s.published_unix_s;
  j["mission"] = std::string(runtime::to_string(s.mission));
  j["driver"] = s.driver;
  j["scenario"] = s.scenario;
  j["route"] = route_section(s);
  j["run"] = run_section(s);
  j["command"] = {{"v_mps", num(s.command.v_mps)}, {"omega_radps", num(s.command.omega_radps)}};
  j["telemetry_live"] = s.has_telemetry;
  j["method"] = std::string(nav::to_string(t.method));
  j["stop"] = std::string(nav::to_string(t.stop));
  j["detail"] = std::string(t.detail.data(), strnlen(t.detail.data(), t.detail.size()));
  j["localization"] = localization_section(s);
  j["evidence"] = evidence_section(t, o);
  j["navigators"] = navigators_section(t);
  j["recovery"] = recovery_section(t);
  j["compass_bias"] = compass_bias_section(t.compass_bias);
  j["dynamic_returns"] = {{"enabled", t.dynamic_returns.enabled},
                          {"reference_travel_m", num(t.dynamic_returns.reference_travel_m)},
                          {"checked", t.dynamic_returns.checked},
                          {"moved_in", t.dynamic_returns.moved_in}};
  j["winner"] = winner_section(t);
  j["obstacle"] = obstacle_section(t, o);
  j["lateral_window"] = lateral_window_section(o);
  if (s.mission == runtime::Mission::kTeaching || s.teach_nodes > 0) j["teach"] = teach_json(s);
  if (s.truth) j["truth"] = truth_section(*s.truth);
  if (!s.devices.empty()) j["devices"] = devices_section(s.devices);
  j["stats"] = stats_json(s.stats);
  return j;
}

namespace {
json flag(std::uint8_t v) { return v == db::kFlagUnknown ? json(nullptr) : json(v != 0); }
}  // namespace

json sample_json(const db::Sample& s) {
  json navs = json::array();
  for (std::size_t i = 0; i < nav::kNavigatorCount; ++i) {
    const db::NavigatorSample& n = s.navigators[i];
    const bool recorded = n.eligible != db::kFlagUnknown;
    navs.push_back({{"name", std::string(nav::to_string(static_cast<nav::NavigatorId>(i)))},
                    {"priority", num(s.priority[i])},
                    {"alpha", num(n.alpha)},
                    {"eligible", flag(n.eligible)},
                    {"why_not", recorded ? json(std::string(nav::to_string(n.why_not))) : json(nullptr)},
                    {"why_not_value", num(n.why_not_value)},
                    {"why_not_threshold", num(n.why_not_threshold)},
                    {"omega_radps", num(n.omega_radps)},
                    {"lateral_offset_m", num(n.lateral_offset_m)},
                    {"integral_correction_rad", num(n.integral_correction_rad)}});
  }
  const auto winner = db::navigator_name(s.winner);
  return {{"seq", s.seq},
          {"t_s", num(s.t_s)},
          {"d_m", num(s.d_m)},
          {"node_index", s.node_index},
          {"x_m", num(s.x_m)},
          {"y_m", num(s.y_m)},
          {"theta_rad", num(s.theta_rad)},
          {"loc_theta_rad", num(s.loc_theta_rad)},
          {"d_sigma_m", num(s.d_sigma_m)},
          {"odometry_d_m", num(s.odometry_d_m)},
          {"confidence", num(s.confidence)},
          {"v_mps", num(s.v_mps)},
          {"omega_radps", num(s.omega_radps)},
          {"winner", winner ? json(std::string(*winner)) : json(nullptr)},
          {"pm", num(s.pm)},
          {"stop", std::string(nav::to_string(s.stop))},
          {"truth_x_m", num(s.true_x_m)},
          {"truth_y_m", num(s.true_y_m)},
          {"truth_theta_rad", num(s.true_theta_rad)},
          {"lateral_error_m", num(s.lateral_error_m)},
          {"truth_along_m", num(s.true_along_m)},
          {"navigators", std::move(navs)},
          {"evidence",
           {{"bz_t_gauss", num(s.bz_t_gauss)},
            {"bz_n_gauss", num(s.bz_n_gauss)},
            {"pm", num(s.pm)},
            {"gl_t_m", num(s.gl_t_m)},
            {"gl_n_m", num(s.gl_n_m)},
            {"gr_t_m", num(s.gr_t_m)},
            {"gr_n_m", num(s.gr_n_m)},
            {"gl_gain", num(s.gl_gain)},
            {"gr_gain", num(s.gr_gain)},
            {"dgl_m", num(s.dgl_m)},
            {"dgr_m", num(s.dgr_m)},
            {"ages_s",
             {{"odometry", num(s.odometry_age_s)},
              {"magnetometer", num(s.magnetometer_age_s)},
              {"lidar", num(s.lidar_age_s)}}},
            {"lidar_reliable", flag(s.lidar_reliable)},
            {"magnetometer_reliable", flag(s.magnetometer_reliable)}}},
          {"obstacle",
           {{"inside", flag(s.obstacle)},
            {"distance_m", num(s.obstacle_distance_m)},
            {"points", s.obstacle_points < 0 ? json(nullptr) : json(s.obstacle_points)}}}};
}

json stats_json(const storage::RunStats& st) {
  return {{"distance_m", num(st.distance_m)},
          {"duration_s", num(st.duration_s)},
          {"mean_abs_lateral_error_m", num(st.mean_abs_lateral_error_m)},
          {"max_abs_lateral_error_m", num(st.max_abs_lateral_error_m)},
          {"switches", st.switches},
          {"obstacle_stops", st.obstacle_stops},
          {"drive_share",
           {{"odometry", st.drive_share[0]}, {"geometric", st.drive_share[1]},
            {"magnetic", st.drive_share[2]}, {"mnpc", st.drive_share[3]}}}};
}

json event_json(const runtime::Event& e) {
  return {{"type", "event"},       {"seq", e.seq},           {"id", e.row.id},
          {"severity", e.row.severity}, {"code", e.row.code}, {"text", e.row.text},
          {"t_s", num(e.row.t_s)}, {"active", e.row.active}};
}

namespace {
template <typename T>
void put(std::string& out, T v) {
  static_assert(std::endian::native == std::endian::little, "scan frames are little-endian");
  char b[sizeof(T)];
  std::memcpy(b, &v, sizeof(T));
  out.append(b, sizeof(T));
}
}  // namespace

namespace {

// A small JSON text builder for sample_json_text: keys are literals, strings are enum names.
class Text {
 public:
  explicit Text(std::string& out) : out_(out) {}
  void key(std::string_view k) {
    if (!first_) out_ += ',';
    first_ = false;
    out_ += '"';
    out_ += k;
    out_ += "\":";
  }
  void open(char c) { out_ += c; first_ = true; }
  void close(char c) { out_ += c; first_ = false; }
  void comma() { if (!first_) out_ += ','; first_ = false; }
  void number(double v) {
    if (!std::isfinite(v)) { out_ += "null"; return; }
    char b[32];
    const auto r = std::to_chars(b, b + sizeof b, v);
    std::string_view t(b, static_cast<std::size_t>(r.ptr - b));
    out_ += t;
    if (t.find_first_of(".eE") == std::string_view::npos) out_ += ".0";  // a double, as nlohmann writes it
  }
  void integer(long long v) {
    char b[24];
    const auto r = std::to_chars(b, b + sizeof b, v);
    out_.append(b, static_cast<std::size_t>(r.ptr - b));
  }
  void flag(std::uint8_t v) { out_ += v == db::kFlagUnknown ? "null" : v ? "true" : "false"; }
  void string(std::string_view v) {
    out_ += '"';
    for (char c : v) {
      if (c == '"' || c == '\\') out_ += '\\';
      if (static_cast<unsigned char>(c) < 0x20) {
        char b[8];
        std::snprintf(b, sizeof b, "\\u%04x", static_cast<unsigned>(static_cast<unsigned char>(c)));
        out_ += b;
        continue;
      }
      out_ += c;
    }
    out_ += '"';
  }
  void null() { out_ += "null"; }

 private:
  std::string& out_;
  bool first_ = true;
};

}  // namespace

std::string sample_json_text(const db::Sample& s) {
  std::string out;
  out.reserve(2200);
  Text j(out);
  auto n = [&](std::string_view k, double v) { j.key(k); j.number(v); };
  j.open('{');
  j.key("seq"); j.integer(s.seq);
  n("t_s", s.t_s);
  n("d_m", s.d_m);
  j.key("node_index"); j.integer(s.node_index);
  n("x_m", s.x_m);
  n("y_m", s.y_m);
  n("theta_rad", s.theta_rad);
  n("loc_theta_rad", s.loc_theta_rad);
  n("d_sigma_m", s.d_sigma_m);
  n("odometry_d_m", s.odometry_d_m);
  n("confidence", s.confidence);
  n("v_mps", s.v_mps);
  n("omega_radps", s.omega_radps);
  j.key("winner");
  if (const auto w = db::navigator_name(s.winner)) j.string(*w); else j.null();
  n("pm", s.pm);
  j.key("stop"); j.string(nav::to_string(s.stop));
  n("truth_x_m", s.true_x_m);
  n("truth_y_m", s.true_y_m);
  n("truth_theta_rad", s.true_theta_rad);
  n("lateral_error_m", s.lateral_error_m);
  n("truth_along_m", s.true_along_m);
  j.key("navigators");
  j.open('[');
  for (std::size_t i = 0; i < nav::kNavigatorCount; ++i) {
    const db::NavigatorSample& v = s.navigators[i];
    j.comma();
    j.open('{');
    j.key("name"); j.string(nav::to_string(static_cast<nav::NavigatorId>(i)));
    n("priority", s.priority[i]);
    n("alpha", v.alpha);
    j.key("eligible"); j.flag(v.eligible);
    j.key("why_not");
    if (v.eligible != db::kFlagUnknown) j.string(nav::to_string(v.why_not)); else j.null();
    n("why_not_value", v.why_not_value);
    n("why_not_threshold", v.why_not_threshold);
    n("omega_radps", v.omega_radps);
    n("lateral_offset_m", v.lateral_offset_m);
    n("integral_correction_rad", v.integral_correction_rad);
    j.close('}');
  }
  j.close(']');
  j.key("evidence");
  j.open('{');
  n("bz_t_gauss", s.bz_t_gauss);
  n("bz_n_gauss", s.bz_n_gauss);
  n("pm", s.pm);
  n("gl_t_m", s.gl_t_m);
  n("gl_n_m", s.gl_n_m);
  n("gr_t_m", s.gr_t_m);
  n("gr_n_m", s.gr_n_m);
  n("gl_gain", s.gl_gain);
  n("gr_gain", s.gr_gain);
  n("dgl_m", s.dgl_m);
  n("dgr_m", s.dgr_m);
  j.key("ages_s");
  j.open('{');
  n("odometry", s.odometry_age_s);
  n("magnetometer", s.magnetometer_age_s);
  n("lidar", s.lidar_age_s);
  j.close('}');
  j.key("lidar_reliable"); j.flag(s.lidar_reliable);
  j.key("magnetometer_reliable"); j.flag(s.magnetometer_reliable);
  j.close('}');
  j.key("obstacle");
  j.open('{');
  j.key("inside"); j.flag(s.obstacle);
  n("distance_m", s.obstacle_distance_m);
  j.key("points");
  if (s.obstacle_points < 0) j.null(); else j.integer(s.obstacle_points);
  j.close('}');
  j.close('}');
  return out;
}

std::string scan_frame(const nav::LidarScan& scan) {
  std::string out;
  out.reserve(kScanHeaderBytes + 4 * scan.ranges_m.size());
  out.append("MNSC", 4);
  put<std::uint32_t>(out, kScanFrameVersion);
  put<double>(out, scan.stamp_s);
  put<double>(out, scan.angle_min_rad);
  put<double>(out, scan.angle_increment_rad);
  put<std::uint32_t>(out, static_cast<std::uint32_t>(scan.ranges_m.size()));
  for (std::size_t i = 0; i < scan.ranges_m.size(); ++i) {
    const bool valid = i < scan.valid.size() ? scan.valid[i] != 0 : true;
    put<float>(out, valid ? scan.ranges_m[i] : std::numeric_limits<float>::quiet_NaN());
  }
  return out;
}

std::shared_ptr<const std::string> StateCache::encode(
    const std::shared_ptr<const runtime::Snapshot>& s) {
  if (!s) return std::make_shared<const std::string>("null");
  {
    std::lock_guard lock(mutex_);
    if (text_ && seq_ == s->seq) return text_;
  }
  auto text = std::make_shared<const std::string>(
      state_json(*s, options_).dump(-1, ' ', false, json::error_handler_t::replace));
  std::lock_guard lock(mutex_);
  if (!text_ || s->seq >= seq_) {
    seq_ = s->seq;
    text_ = text;
  }
  return text;
}

}  // namespace magnav::api

#include "server/api/run_mcap.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <map>
#include <string_view>

#include <nlohmann/json.hpp>

#include "db/route_file.h"
#include "magnav/version.h"
#include "server/api/handlers.h"
#include "server/api/http_types.h"
#include "server/api/state_json.h"
#include "server/mcap/mcap_writer.h"

namespace magnav::api {

using nlohmann::json;

namespace {

std::string dump(const json& j) { return j.dump(-1, ' ', false, json::error_handler_t::replace); }

// Driver time [s] -> MCAP timestamp [ns]; times before 0 or unknown clamp to `fallback`.
std::uint64_t to_ns(double t_s, std::uint64_t fallback) {
  if (!std::isfinite(t_s) || t_s < 0) return fallback;
  return static_cast<std::uint64_t>(std::llround(t_s * 1e9));
}

json stamp(std::uint64_t ns) {
  return {{"sec", ns / 1000000000ULL}, {"nsec", ns % 1000000000ULL}};
}

// --- Schemas (JSON Schema, draft 2020-12 subset that every validator reads). The foxglove.*
// ones are written here from Foxglove's message definitions (the fields and their types); the
// web test validates the messages against @foxglove/schemas as well.
json number() { return {{"type", "number"}}; }
json nullable(const char* type) { return {{"type", json::array({type, "null"})}}; }
json object(json properties) {
  json required = json::array();
  for (const auto& [k, v] : properties.items()) required.push_back(k);
  return {{"type", "object"}, {"properties", std::move(properties)}, {"required", std::move(required)},
          {"additionalProperties", false}};
}
json time_schema() {
  return object({{"sec", {{"type", "integer"}, {"minimum", 0}}},
                 {"nsec", {{"type", "integer"}, {"minimum", 0}, {"maximum", 999999999}}}});
}
json vector3() { return object({{"x", number()}, {"y", number()}, {"z", number()}}); }
json quaternion() { return object({{"x", number()}, {"y", number()}, {"z", number()}, {"w", number()}}); }
json pose_schema() { return object({{"position", vector3()}, {"orientation", quaternion()}}); }
json color() { return object({{"r", number()}, {"g", number()}, {"b", number()}, {"a", number()}}); }
json array_of(json items) { return {{"type", "array"}, {"items", std::move(items)}}; }

json titled(const char* title, json schema) {
  schema["title"] = title;
  return schema;
}

json pose_in_frame_schema() {
  return titled("foxglove.PoseInFrame",
                object({{"timestamp", time_schema()}, {"frame_id", {{"type", "string"}}}, {"pose", pose_schema()}}));
}

json log_schema() {
  return titled("foxglove.Log",
                object({{"timestamp", time_schema()},
                        {"level", {{"type", "integer"}, {"minimum", 0}, {"maximum", 5}}},
                        {"message", {{"type", "string"}}},
                        {"name", {{"type", "string"}}},
                        {"file", {{"type", "string"}}},
                        {"line", {{"type", "integer"}, {"minimum", 0}}}}));
}

json scene_update_schema() {
  json line = object({{"type", {{"type", "integer"}, {"minimum", 0}, {"maximum", 2}}},
                      {"pose", pose_schema()},
                      {"thickness", number()},
                      {"scale_invariant", {{"type", "boolean"}}},
                      {"points", array_of(vector3())},
                      {"color", color()},
                      {"colors", array_of(color())},
                      {"indices", array_of({{"type", "integer"}, {"minimum", 0}})}});
  // The primitive kinds MagNav does not draw are empty arrays of objects.
  json entity = object({{"timestamp", time_schema()},
                        {"frame_id", {{"type", "string"}}},
                        {"id", {{"type", "string"}}},
                        {"lifetime", time_schema()},
                        {"frame_locked", {{"type", "boolean"}}},
                        {"metadata", array_of(object({{"key", {{"type", "string"}}}, {"value", {{"type", "string"}}}}))},
                        {"arrows", array_of({{"type", "object"}})},
                        {"cubes", array_of(object({{"pose", pose_schema()}, {"size", vector3()}, {"color", color()}}))},
                        {"spheres", array_of({{"type", "object"}})},
                        {"cylinders", array_of({{"type", "object"}})},
                        {"lines", array_of(line)},
                        {"triangles", array_of({{"type", "object"}})},
                        {"texts", array_of({{"type", "object"}})},
                        {"models", array_of({{"type", "object"}})}});
  return titled("foxglove.SceneUpdate",
                object({{"deletions", array_of({{"type", "object"}})}, {"entities", array_of(entity)}}));
}

json transition_schema() {
  return titled("magnav.Transition",
                object({{"t_s", nullable("number")},
                        {"d_m", nullable("number")},
                        {"from", {{"type", "string"}}},
                        {"to", {{"type", "string"}}},
                        {"reason", {{"type", "string"}}}}));
}

// The stored sample as api::sample_json writes it (PROTOCOL.md "Stored samples"). null: not
// recorded. Every key is required and no other is allowed, so a field added to sample_json
// without its schema here fails the web test's validation.
json sample_schema() {
  const json n = nullable("number");
  const json b = nullable("boolean");
  json navigator = object({{"name", {{"type", "string"}}},
                           {"priority", n},
                           {"alpha", n},
                           {"eligible", b},
                           {"why_not", nullable("string")},
                           {"why_not_value", n},
                           {"why_not_threshold", n},
                           {"omega_radps", n},
                           {"lateral_offset_m", n},
                           {"integral_correction_rad", n}});
  json navigators = array_of(navigator);
  navigators["minItems"] = 4;
  navigators["maxItems"] = 4;
  json evidence = object({{"bz_t_gauss", n},
                          {"bz_n_gauss", n},
                          {"pm", n},
                          {"gl_t_m", n},
                          {"gl_n_m", n},
                          {"gr_t_m", n},
                          {"gr_n_m", n},
                          {"gl_gain", n},
                          {"gr_gain", n},
                          {"dgl_m", n},
                          {"dgr_m", n},
                          {"ages_s", object({{"odometry", n}, {"magnetometer", n}, {"lidar", n}})},
                          {"lidar_reliable", b},
                          {"magnetometer_reliable", b}});
  json props = {{"seq", {{"type", "integer"}, {"minimum", 0}}},
                {"t_s", n},
                {"d_m", n},
                {"node_index", {{"type", "integer"}, {"minimum", 0}}},
                {"x_m", n},
                {"y_m", n},
                {"theta_rad", n},
                {"loc_theta_rad", n},
                {"d_sigma_m", n},
                {"odometry_d_m", n},
                {"confidence", n},
                {"v_mps", n},
                {"omega_radps", n},
                {"winner", nullable("string")},
                {"pm", n},
                {"stop", {{"type", "string"}}},
                {"truth_x_m", n},
                {"truth_y_m", n},
                {"truth_theta_rad", n},
                {"lateral_error_m", n},
                {"truth_along_m", n},
                {"navigators", navigators},
                {"evidence", evidence},
                {"obstacle", object({{"inside", b}, {"distance_m", n}, {"points", nullable("integer")}})}};
  return titled("magnav.Sample", object(std::move(props)));
}

const std::map<std::string, json>& schemas() {
  static const std::map<std::string, json> all = {
      {"magnav.Sample", sample_schema()},
      {"foxglove.PoseInFrame", pose_in_frame_schema()},
      {"magnav.Transition", transition_schema()},
      {"foxglove.Log", log_schema()},
      {"foxglove.SceneUpdate", scene_update_schema()},
  };
  return all;
}

// --- Messages.
json quaternion_yaw(double yaw) {
  return {{"x", 0.0}, {"y", 0.0}, {"z", std::sin(yaw / 2)}, {"w", std::cos(yaw / 2)}};
}

void append_number(std::string& out, double v) {
  char b[32];
  const auto r = std::to_chars(b, b + sizeof b, v);
  out.append(b, static_cast<std::size_t>(r.ptr - b));
}

// A foxglove.PoseInFrame in frame "map" (written directly: one per sample, twice).
std::optional<std::string> pose_message(std::uint64_t ns, double x, double y, double theta) {
  if (!std::isfinite(x) || !std::isfinite(y)) return std::nullopt;  // nothing to draw
  const double yaw = std::isfinite(theta) ? theta : 0.0;
  std::string o = "{\"timestamp\":{\"sec\":" + std::to_string(ns / 1000000000ULL) +
                  ",\"nsec\":" + std::to_string(ns % 1000000000ULL) +
                  "},\"frame_id\":\"map\",\"pose\":{\"position\":{\"x\":";
  append_number(o, x);
  o += ",\"y\":";
  append_number(o, y);
  o += ",\"z\":0},\"orientation\":{\"x\":0,\"y\":0,\"z\":";
  append_number(o, std::sin(yaw / 2));
  o += ",\"w\":";
  append_number(o, std::cos(yaw / 2));
  o += "}}}";
  return o;
}

int log_level(db::Severity s) {
  switch (s) {
    case db::Severity::kInfo: return 2;
    case db::Severity::kWarning: return 3;
    case db::Severity::kError: return 4;
    case db::Severity::kCritical: return 5;
  }
  return 0;
}

json zero_time() { return {{"sec", 0}, {"nsec", 0}}; }

// A SceneUpdate entity in frame "map" holding one LINE_STRIP through `points` ({x, y, z}).
json line_entity(std::uint64_t ns, const std::string& id, json points, json color, json metadata) {
  json line = {{"type", 0},  // LINE_STRIP
               {"pose", {{"position", {{"x", 0.0}, {"y", 0.0}, {"z", 0.0}}}, {"orientation", quaternion_yaw(0)}}},
               {"thickness", 0.1},
               {"scale_invariant", false},
               {"points", std::move(points)},
               {"color", std::move(color)},
               {"colors", json::array()},
               {"indices", json::array()}};
  return {{"timestamp", stamp(ns)},
          {"frame_id", "map"},
          {"id", id},
          {"lifetime", zero_time()},  // forever
          {"frame_locked", false},
          {"metadata", std::move(metadata)},
          {"arrows", json::array()},
          {"cubes", json::array()},
          {"spheres", json::array()},
          {"cylinders", json::array()},
          {"lines", json::array({std::move(line)})},
          {"triangles", json::array()},
          {"texts", json::array()},
          {"models", json::array()}};
}

std::string route_message(std::uint64_t ns, const nav::RouteMap& map, const std::string& name) {
  json points = json::array();
  for (const auto& node : map.nodes()) points.push_back({{"x", node.x_m}, {"y", node.y_m}, {"z", 0.0}});
  json entity = line_entity(ns, "route", std::move(points), {{"r", 0.2}, {"g", 0.5}, {"b", 1.0}, {"a", 1.0}},
                            json::array({{{"key", "route"}, {"value", name}}}));
  return dump({{"deletions", json::array()}, {"entities", json::array({std::move(entity)})}});
}

// The run's trails for the Fig. 7 view (a 3D panel shows a PoseInFrame topic's latest pose
// only): the estimate's path and, with truth, the true path, each a line through every stored
// sample with a finite position; nullopt when there is none.
std::optional<std::string> trails_message(std::uint64_t ns, const std::vector<db::Sample>& samples, bool truth) {
  json estimate = json::array(), true_path = json::array();
  for (const auto& s : samples) {
    if (std::isfinite(s.x_m) && std::isfinite(s.y_m)) estimate.push_back({{"x", s.x_m}, {"y", s.y_m}, {"z", 0.0}});
    if (truth && std::isfinite(s.true_x_m) && std::isfinite(s.true_y_m))
      true_path.push_back({{"x", s.true_x_m}, {"y", s.true_y_m}, {"z", 0.0}});
  }
  json entities = json::array();
  if (estimate.size() >= 2)
    entities.push_back(line_entity(ns, "trail_estimate", std::move(estimate),
                                   {{"r", 0.08}, {"g", 0.4}, {"b", 0.75}, {"a", 1.0}}, json::array()));
  if (true_path.size() >= 2)
    entities.push_back(line_entity(ns, "trail_true", std::move(true_path),
                                   {{"r", 0.18}, {"g", 0.49}, {"b", 0.2}, {"a", 1.0}}, json::array()));
  if (entities.empty()) return std::nullopt;
  return dump({{"deletions", json::array()}, {"entities", std::move(entities)}});
}

struct Pending {
  std::uint64_t ns;
  std::uint16_t channel;
  std::string data;
};

// The run's-start scenes: the route (when the version is still stored) and the trails.
void add_scenes(std::vector<Pending>& messages, std::uint64_t start, const RunExport& in, bool truth,
                std::uint16_t route, std::uint16_t trails) {
  if (in.route) messages.push_back({start, route, route_message(start, *in.route, in.route_name)});
  if (auto t = trails_message(start, in.samples, truth)) messages.push_back({start, trails, std::move(*t)});
}

std::string seed_text(const storage::RunInfo& r) { return r.scenario.empty() && r.seed == 0 ? "" : std::to_string(r.seed); }

}  // namespace

std::string mcap_schema(const std::string& name) {
  auto it = schemas().find(name);
  return it == schemas().end() ? std::string() : dump(it->second);
}

RunExport gather_run_export(storage::RouteStore& store, std::int64_t run_id) {
  RunExport out;
  auto run = store.get_run(run_id);
  if (!run) throw ApiError(404, "no run " + std::to_string(run_id));
  out.run = *run;
  if (auto route = store.get_route(run->route_id)) out.route_name = route->name;
  out.route = store.load_version(run->route_id, run->version);
  out.samples = store.samples(run_id);
  out.transitions = store.transitions(run_id);
  out.events = store.run_events(run_id);
  return out;
}

namespace {

// The file's channels, added in this order (their ids follow it).
struct Channels {
  std::uint16_t state, estimate, true_pose, transitions, events, route, trails;
};

Channels add_channels(mcap::Writer& writer, bool truth) {
  std::map<std::string, std::uint16_t> schema_ids;
  for (const auto& [name, schema] : schemas()) schema_ids[name] = writer.add_schema(name, "jsonschema", dump(schema));
  auto channel = [&](const char* topic, const char* schema) {
    return writer.add_channel(schema_ids.at(schema), topic, "json");
  };
  Channels c{};
  c.state = channel("/magnav/state", "magnav.Sample");
  c.estimate = channel("/magnav/pose_estimate", "foxglove.PoseInFrame");
  c.true_pose = truth ? channel("/magnav/true_pose", "foxglove.PoseInFrame") : 0;
  c.transitions = channel("/magnav/transitions", "magnav.Transition");
  c.events = channel("/magnav/events", "foxglove.Log");
  c.route = channel("/magnav/route", "foxglove.SceneUpdate");
  c.trails = channel("/magnav/trails", "foxglove.SceneUpdate");
  return c;
}

// The run's first time: where the route is published and where events without a time go.
std::uint64_t first_time(const std::vector<db::Sample>& samples) {
  for (const auto& s : samples) {
    if (std::isfinite(s.t_s) && s.t_s >= 0) return to_ns(s.t_s, 0);
  }
  return 0;
}

// Every sample on /magnav/state with its poses; a sample without a time takes the one before.
void add_samples(std::vector<Pending>& messages, const RunExport& in, const Channels& ch, bool truth,
                 std::uint64_t start) {
  std::uint64_t last = start;
  for (const auto& s : in.samples) {
    const std::uint64_t ns = to_ns(s.t_s, last);
    last = ns;
    messages.push_back({ns, ch.state, sample_json_text(s)});
    if (auto m = pose_message(ns, s.x_m, s.y_m, s.theta_rad)) messages.push_back({ns, ch.estimate, std::move(*m)});
    if (truth) {
      if (auto m = pose_message(ns, s.true_x_m, s.true_y_m, s.true_theta_rad))
        messages.push_back({ns, ch.true_pose, std::move(*m)});
    }
  }
}

// The transitions and the events; those without a time at the run's start.
void add_records(std::vector<Pending>& messages, const RunExport& in, const Channels& ch, std::uint64_t start) {
  for (const auto& t : in.transitions) {
    json j = {{"t_s", std::isfinite(t.t_s) ? json(t.t_s) : json(nullptr)},
              {"d_m", std::isfinite(t.d_m) ? json(t.d_m) : json(nullptr)},
              {"from", t.from},
              {"to", t.to},
              {"reason", t.reason}};
    messages.push_back({to_ns(t.t_s, start), ch.transitions, dump(j)});
  }
  for (const auto& e : in.events) {
    const std::uint64_t ns = to_ns(e.t_s, start);
    messages.push_back({ns, ch.events, dump({{"timestamp", stamp(ns)},
                                             {"level", log_level(e.severity)},
                                             {"message", e.text},
                                             {"name", e.code},
                                             {"file", ""},
                                             {"line", 0}})});
  }
}

// The Metadata record "magnav_run".
mcap::StringMap run_metadata(const RunExport& in) {
  const storage::RunInfo& r = in.run;
  return {{"run_id", std::to_string(r.id)},
          {"route", in.route_name},
          {"route_id", std::to_string(r.route_id)},
          {"route_version", std::to_string(r.version)},
          {"method", r.method},
          {"scenario", r.scenario},
          {"seed", seed_text(r)},
          {"outcome", r.outcome},
          {"started", r.started.empty() ? iso8601_utc(r.started_unix_s) : r.started},
          {"ended", !r.ended.empty() ? r.ended : r.ended_unix_s ? iso8601_utc(*r.ended_unix_s) : ""},
          {"stats", dump(stats_json(r.stats))},
          {"magnav_version", kVersion},
          {"sample_count", std::to_string(in.samples.size())},
          {"transition_count", std::to_string(in.transitions.size())},
          {"event_count", std::to_string(in.events.size())},
          {"time", "log_time = the run's driver clock t_s (simulated or real) in ns"}};
}

}  // namespace

std::string run_to_mcap(const RunExport& in) {
  mcap::Writer writer({"", std::string("magnav ") + kVersion, 1 << 20});
  const bool truth = std::any_of(in.samples.begin(), in.samples.end(),
                                 [](const db::Sample& s) { return std::isfinite(s.true_x_m); });
  const Channels ch = add_channels(writer, truth);
  const std::uint64_t start = first_time(in.samples);

  std::vector<Pending> messages;
  messages.reserve(in.samples.size() * 3 + in.transitions.size() + in.events.size() + 1);
  add_samples(messages, in, ch, truth, start);
  add_records(messages, in, ch, start);
  add_scenes(messages, start, in, truth, ch.route, ch.trails);
  // In time order (a stream reader sees every channel in time order); equal times keep the
  // order above (a sample before its poses).
  std::stable_sort(messages.begin(), messages.end(),
                   [](const Pending& a, const Pending& b) { return a.ns < b.ns; });
  for (const auto& m : messages) writer.add_message(m.channel, m.ns, m.ns, m.data);

  writer.add_metadata("magnav_run", run_metadata(in));
  if (in.route) {
    db::RouteDocument doc;
    doc.name = in.route_name;
    doc.map = *in.route;
    writer.add_attachment(start, 0, "route_v" + std::to_string(in.run.version) + ".json", "application/json",
                          db::export_route(doc, db::RouteFormat::kJson));
  }
  return writer.finish();
}

}  // namespace magnav::api

#include "server/api/foxglove_protocol.h"

#include <nlohmann/json.hpp>

#include "magnav/version.h"
#include "server/api/foxglove_detail.h"
#include "server/api/run_mcap.h"

// The Foxglove protocol's channels and its server frames: serverInfo, advertise, status, the
// binary message/time/service-response frames, the subprotocol choice. Messages on the channels:
// foxglove_messages.cc; the per-connection Session: foxglove_subscriptions.cc,
// foxglove_client_publish.cc, foxglove_services.cc.
namespace magnav::api::foxglove {

using nlohmann::json;
using detail::dump;

namespace {

void put_u8(std::string& o, std::uint8_t v) { o.push_back(static_cast<char>(v)); }
void put_u32(std::string& o, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) o.push_back(static_cast<char>((v >> (8 * i)) & 0xFF));
}
void put_u64(std::string& o, std::uint64_t v) {
  for (int i = 0; i < 8; ++i) o.push_back(static_cast<char>((v >> (8 * i)) & 0xFF));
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

}  // namespace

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

}  // namespace magnav::api::foxglove

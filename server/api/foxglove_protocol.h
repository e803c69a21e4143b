#pragma once
// The Foxglove WebSocket protocol (subprotocols `foxglove.websocket.v1` and `foxglove.sdk.v1`)
// as plain functions and a per-connection state machine, without sockets: the session in
// server/http/foxglove_session.cc only moves the bytes this file makes and parses
// (server/PROTOCOL.md "Foxglove WebSocket /foxglove").
//
// Server -> client: serverInfo (capabilities time, services), advertise (JSON-schema channels),
// advertiseServices, status (MagNav's events), binary messageData (0x01) and time (0x02)
// frames, binary service call responses (0x03) or serviceCallFailure.
// Client -> server: subscribe / unsubscribe (text), service call requests (binary 0x02), client
// publish (capability clientPublish): advertise / unadvertise (text) of /magnav/teleop or
// /cmd_vel (json), then message data (binary 0x01): {"v_mps","omega_radps"} or a Twist
// {"linear":{"x"},"angular":{"z"}}, optionally with "token"; operator only (as services).
// Services: /magnav/estop for anyone; /magnav/pause, /magnav/resume, /magnav/stop for an
// operator: a connection whose upgrade carried the operator token (Authorization: Bearer), or a
// request whose JSON body has "token" (the Foxglove "Service Call" panel can send one), or any
// connection when no token is configured (the same rule as /ws and REST).
//
// Thread rule: a Session belongs to one connection (its strand); the free functions are pure.
// Files: foxglove_protocol.cc (channels, frames), foxglove_messages.cc (channel messages,
// publication), foxglove_subscriptions.cc (on_text, subscribe), foxglove_client_publish.cc
// (client channels, teleop), foxglove_services.cc (services, service calls).
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "nav/options.h"
#include "server/runtime/runtime.h"

namespace magnav::api::foxglove {

inline constexpr std::string_view kSubprotocolV1 = "foxglove.websocket.v1";
inline constexpr std::string_view kSubprotocolSdk = "foxglove.sdk.v1";

// The subprotocol to echo for a Sec-WebSocket-Protocol header ("a, b, c"): the first of the two
// Foxglove ones the client offers, or nullopt (the upgrade is then refused).
std::optional<std::string> choose_subprotocol(std::string_view offered);

enum class ChannelId : std::uint32_t {
  kState = 1,         // magnav.Sample: what a stored sample holds (PROTOCOL.md "Stored samples")
  kPoseEstimate = 2,  // foxglove.PoseInFrame, frame "map"
  kTruePose = 3,      // foxglove.PoseInFrame (simulation only)
  kTransforms = 4,    // foxglove.FrameTransforms: map -> base_link from the pose estimate
  kEvents = 5,        // foxglove.Log
  kScan = 6,          // foxglove.LaserScan, frame "laser"; invalid beams = kInvalidRange
  kScene = 7,         // foxglove.SceneUpdate, frame "laser": the obstacle box, the lateral windows
};

// The range of a beam without a usable return (nav::LidarScan::valid == 0, non-finite, <= 0,
// outside [range_min, range_max]). JSON has no NaN or Infinity; this finite number is beyond
// float32's range, so the Float32Array in which Foxglove's and Lichtblick's 3D panels hold the
// ranges reads it as +Infinity and the point is not drawn (evidence: docs/foxglove/README.md
// "Invalid beams").
inline constexpr double kInvalidRange = 1e39;

struct Channel {
  ChannelId id;
  std::string topic, schema_name, schema;  // schema: JSON Schema text
};
const std::vector<Channel>& channels();

enum class ServiceId : std::uint32_t { kEstop = 1, kPause = 2, kResume = 3, kStop = 4 };
struct Service {
  ServiceId id;
  std::string name;
  bool operator_only;
};
const std::vector<Service>& services();

// Text (JSON) frames.
std::string server_info(std::string_view session_id);
std::string advertise();
std::string advertise_services();
// level: 0 info, 1 warning, 2 error.
std::string status(int level, std::string_view message);
std::string service_call_failure(std::uint32_t service_id, std::uint32_t call_id, std::string_view message);

// Binary frames (little-endian).
std::string message_data(std::uint32_t subscription_id, std::uint64_t timestamp_ns, std::string_view payload);
std::string time_frame(std::uint64_t timestamp_ns);
std::string service_call_response(std::uint32_t service_id, std::uint32_t call_id,
                                  std::string_view encoding, std::string_view payload);

// Single messages of the channels above, as publication() writes them (the scan recording,
// api/scan_recording.h, writes the same): nullopt when the input cannot be drawn (no beams,
// a non-finite pose). Driver-clock times in nanoseconds.
std::uint64_t to_nanoseconds(double t_s);  // 0 for a negative or non-finite time
std::optional<std::string> laser_scan_message(std::uint64_t ns, const nav::LidarScan& scan);
std::optional<std::string> pose_message(std::uint64_t ns, const nav::Pose2& pose);
// /tf: map -> base_link from the estimate (when finite), base_link -> laser.
std::string transforms_message(std::uint64_t ns, const nav::Pose2& estimate, double lidar_forward_offset_m);

// What one runtime publication gives every channel: (channel, payload) pairs, and the status
// frames of its events.
struct Publication {
  std::uint64_t timestamp_ns = 0;  // the snapshot's driver clock
  std::vector<std::pair<ChannelId, std::shared_ptr<const std::string>>> messages;
  std::vector<std::string> statuses;
};
// nav: the laser's place on the robot (base_link -> laser) and the obstacle box and lateral
// windows of the scene.
Publication publication(const runtime::Snapshot& snap, const nav::NavOptions& nav);

// A teleop command a client published (client publish, op 0x01; permission already checked):
// the session gives it to Runtime::teleop (its per-client rate limit and deadman apply).
inline constexpr std::string_view kTeleopTopic = "/magnav/teleop";
inline constexpr std::string_view kCmdVelTopic = "/cmd_vel";  // the Teleop panel's default
struct Teleop {
  std::uint32_t channel = 0;  // the client's channel id
  double v_mps = 0, omega_radps = 0;
};

// A service call the session must run on the runtime (permission already checked).
struct ServiceCall {
  ServiceId service;
  std::uint32_t call_id = 0;
  std::string encoding;
};

// Per-connection protocol state.
class Session {
 public:
  // operator_connection: the upgrade proved the operator (or no token is configured).
  // token_ok: whether a token sent in a service request is the operator token.
  Session(bool operator_connection, std::function<bool(const std::string&)> token_ok);

  struct Output {
    std::vector<std::string> text;    // frames to send, in order
    std::vector<ServiceCall> calls;   // to run, then answer with service_response()
    std::vector<Teleop> teleops;      // to give the runtime, in order
  };
  // The frames a new connection gets first: serverInfo, advertise, advertiseServices.
  Output open(std::string_view session_id) const;
  Output on_text(std::string_view frame);
  Output on_binary(std::string_view frame);
  std::size_t client_channel_count() const { return client_channels_.size(); }

  // Subscription ids of a channel (empty: nobody wants it).
  std::vector<std::uint32_t> subscribers(ChannelId channel) const;
  std::size_t subscription_count() const { return subscriptions_.size(); }

  // The binary response to a call with the runtime's result.
  static std::string service_response(const ServiceCall& call, const runtime::CommandResult& result);

 private:
  // The handlers of on_text's ops (foxglove_subscriptions.cc, foxglove_client_publish.cc).
  void on_subscribe(const nlohmann::json& msg, Output& out);
  void on_unsubscribe(const nlohmann::json& msg, Output& out);
  void on_client_advertise(const nlohmann::json& msg, Output& out);
  void on_client_unadvertise(const nlohmann::json& msg, Output& out);
  Output on_client_message(std::string_view frame);

  bool operator_connection_;
  std::function<bool(const std::string&)> token_ok_;
  std::map<std::uint32_t, ChannelId> subscriptions_;  // subscription id -> channel
  struct ClientChannel {
    std::string topic;
    bool refusal_reported = false;  // one status per channel for messages refused for the token
  };
  std::map<std::uint32_t, ClientChannel> client_channels_;  // advertised by the client
};

}  // namespace magnav::api::foxglove

// The Foxglove WebSocket protocol without sockets (server/api/foxglove_protocol.h): subprotocol
// choice, the opening frames, subscriptions, the binary frames byte for byte, service calls
// and their permissions, and what a runtime publication sends on each channel.
#include "server/api/foxglove_protocol.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include <nlohmann/json.hpp>

namespace magnav::api::foxglove {
namespace {

using nlohmann::json;

TEST(FoxgloveProtocol, EchoesTheFoxgloveSubprotocolTheClientOffers) {
  EXPECT_EQ(choose_subprotocol("foxglove.websocket.v1"), "foxglove.websocket.v1");
  EXPECT_EQ(choose_subprotocol("foxglove.sdk.v1"), "foxglove.sdk.v1");
  EXPECT_EQ(choose_subprotocol("chat, foxglove.sdk.v1 ,foxglove.websocket.v1"), "foxglove.sdk.v1");
  EXPECT_EQ(choose_subprotocol(" foxglove.websocket.v1,foxglove.sdk.v1"), "foxglove.websocket.v1");
  EXPECT_EQ(choose_subprotocol(""), std::nullopt);
  EXPECT_EQ(choose_subprotocol("foxglove.websocket.v2, chat"), std::nullopt);
  EXPECT_EQ(choose_subprotocol("foxglove.websocket.v1x"), std::nullopt);
}

TEST(FoxgloveProtocol, OpenSendsServerInfoChannelsAndServices) {
  Session s(false, nullptr);
  const auto out = s.open("42");
  ASSERT_EQ(out.text.size(), 3u);
  const json info = json::parse(out.text[0]);
  EXPECT_EQ(info["op"], "serverInfo");
  EXPECT_EQ(info["sessionId"], "42");
  EXPECT_EQ(info["capabilities"], json({"time", "services", "clientPublish"}));
  const json adv = json::parse(out.text[1]);
  EXPECT_EQ(adv["op"], "advertise");
  ASSERT_EQ(adv["channels"].size(), channels().size());
  for (const auto& c : adv["channels"]) {
    EXPECT_EQ(c["encoding"], "json");
    EXPECT_EQ(c["schemaEncoding"], "jsonschema");
    const json schema = json::parse(c["schema"].get<std::string>());
    EXPECT_EQ(schema["type"], "object") << c["topic"];
  }
  EXPECT_EQ(adv["channels"][1]["topic"], "/magnav/pose_estimate");
  EXPECT_EQ(adv["channels"][1]["schemaName"], "foxglove.PoseInFrame");
  const json svc = json::parse(out.text[2]);
  EXPECT_EQ(svc["op"], "advertiseServices");
  ASSERT_EQ(svc["services"].size(), 4u);
  EXPECT_EQ(svc["services"][0]["name"], "/magnav/estop");
  EXPECT_EQ(svc["services"][0]["request"]["encoding"], "json");
}

TEST(FoxgloveProtocol, SubscribeAndUnsubscribe) {
  Session s(false, nullptr);
  auto out = s.on_text(R"({"op":"subscribe","subscriptions":[{"id":7,"channelId":1},{"id":8,"channelId":2}]})");
  EXPECT_TRUE(out.text.empty());
  EXPECT_EQ(s.subscribers(ChannelId::kState), std::vector<std::uint32_t>{7});
  EXPECT_EQ(s.subscribers(ChannelId::kPoseEstimate), std::vector<std::uint32_t>{8});
  EXPECT_TRUE(s.subscribers(ChannelId::kEvents).empty());
  // A reused id, a second subscription of a channel and an unknown channel are refused with a
  // status; the others of the same message still count.
  out = s.on_text(R"({"op":"subscribe","subscriptions":[{"id":7,"channelId":5},{"id":9,"channelId":1},{"id":10,"channelId":99},{"id":11,"channelId":5}]})");
  ASSERT_EQ(out.text.size(), 3u);
  for (const auto& t : out.text) EXPECT_EQ(json::parse(t)["level"], 2);
  EXPECT_NE(out.text[0].find("in use"), std::string::npos);
  EXPECT_NE(out.text[1].find("already subscribed"), std::string::npos);
  EXPECT_NE(out.text[2].find("no channel 99"), std::string::npos);
  EXPECT_EQ(s.subscribers(ChannelId::kEvents), std::vector<std::uint32_t>{11});
  EXPECT_EQ(s.subscription_count(), 3u);
  out = s.on_text(R"({"op":"unsubscribe","subscriptionIds":[7,11,1234]})");
  EXPECT_TRUE(out.text.empty());
  EXPECT_TRUE(s.subscribers(ChannelId::kState).empty());
  EXPECT_EQ(s.subscription_count(), 1u);
}

TEST(FoxgloveProtocol, BadClientMessagesGetAStatusNeverACrash) {
  Session s(false, nullptr);
  for (const char* bad : {"", "[]", "{", R"({"op":3})", R"({"op":"subscribe"})", R"({"op":"subscribe","subscriptions":[{"id":-1,"channelId":1}]})",
                          R"({"op":"unsubscribe","subscriptionIds":"x"})"}) {
    const auto out = s.on_text(bad);
    ASSERT_EQ(out.text.size(), 1u) << bad;
    EXPECT_EQ(json::parse(out.text[0])["op"], "status") << bad;
  }
  EXPECT_EQ(json::parse(s.on_text(R"({"op":"getParameters","parameterNames":[]})").text.at(0))["level"], 1);
  EXPECT_EQ(s.subscription_count(), 0u);
  // Binary: client publishing is not offered; truncated service calls are refused.
  EXPECT_EQ(s.on_binary("").text.size(), 1u);
  EXPECT_EQ(s.on_binary(std::string("\x01\0\0\0\0{}", 7)).text.size(), 1u);
  EXPECT_EQ(s.on_binary(std::string("\x02\x01\0\0\0", 5)).text.size(), 1u);
  const auto past = s.on_binary(std::string("\x02\x01\0\0\0\x05\0\0\0\xff\0\0\0json", 17));
  ASSERT_EQ(past.text.size(), 1u);
  EXPECT_EQ(json::parse(past.text[0])["op"], "serviceCallFailure");
  EXPECT_TRUE(past.calls.empty());
}

TEST(FoxgloveProtocol, BinaryFramesByteForByte) {
  EXPECT_EQ(message_data(0x01020304, 0x1112131415161718ULL, "{}"),
            std::string("\x01\x04\x03\x02\x01\x18\x17\x16\x15\x14\x13\x12\x11{}", 15));
  EXPECT_EQ(time_frame(1), std::string("\x02\x01\0\0\0\0\0\0\0", 9));
  EXPECT_EQ(service_call_response(4, 9, "json", "{}"),
            std::string("\x03\x04\0\0\0\x09\0\0\0\x04\0\0\0json{}", 19));
}

std::string call(std::uint32_t service, std::uint32_t call_id, const std::string& payload, const std::string& encoding = "json") {
  std::string o("\x02", 1);
  for (std::uint32_t v : {service, call_id, static_cast<std::uint32_t>(encoding.size())})
    for (int i = 0; i < 4; ++i) o.push_back(static_cast<char>((v >> (8 * i)) & 0xFF));
  return o + encoding + payload;
}

TEST(FoxgloveProtocol, AnyoneMayEstopOnlyAnOperatorMayPauseResumeStop) {
  auto token_ok = [](const std::string& t) { return t == "secret"; };
  Session viewer(false, token_ok);
  // E-stop: anyone, whatever the body.
  for (const std::string body : {"", "{}", "not json", R"({"token":"wrong"})"}) {
    const auto out = viewer.on_binary(call(1, 5, body));
    ASSERT_EQ(out.calls.size(), 1u) << body;
    EXPECT_EQ(out.calls[0].service, ServiceId::kEstop);
    EXPECT_EQ(out.calls[0].call_id, 5u);
  }
  for (std::uint32_t service : {2u, 3u, 4u}) {
    auto out = viewer.on_binary(call(service, 6, "{}"));
    EXPECT_TRUE(out.calls.empty());
    ASSERT_EQ(out.text.size(), 1u);
    const json failure = json::parse(out.text[0]);
    EXPECT_EQ(failure["op"], "serviceCallFailure");
    EXPECT_EQ(failure["callId"], 6);
    EXPECT_NE(failure["message"].get<std::string>().find("operator token"), std::string::npos);
    EXPECT_TRUE(viewer.on_binary(call(service, 7, R"({"token":"wrong"})")).calls.empty());
    out = viewer.on_binary(call(service, 8, R"({"token":"secret"})"));
    ASSERT_EQ(out.calls.size(), 1u);
    EXPECT_EQ(static_cast<std::uint32_t>(out.calls[0].service), service);
  }
  Session op(true, token_ok);
  EXPECT_EQ(op.on_binary(call(4, 1, "{}")).calls.size(), 1u);
  EXPECT_TRUE(op.on_binary(call(4, 1, "[")).calls.empty());  // malformed: refused (not an e-stop)
  EXPECT_TRUE(op.on_binary(call(4, 1, "{}", "cbor")).calls.empty());
  EXPECT_TRUE(op.on_binary(call(99, 1, "{}")).calls.empty());

  const ServiceCall c{ServiceId::kPause, 12, "json"};
  const std::string r = Session::service_response(c, {runtime::CommandStatus::kConflict, "not running", 0, 0});
  ASSERT_GT(r.size(), 17u);
  EXPECT_EQ(r.substr(0, 17), std::string("\x03\x02\0\0\0\x0c\0\0\0\x04\0\0\0json", 17));
  EXPECT_EQ(json::parse(r.substr(17)), json({{"ok", false}, {"status", 409}, {"detail", "not running"}}));
}

std::string client_message(std::uint32_t channel, const std::string& payload) {
  std::string f(1, '\x01');
  for (int i = 0; i < 4; ++i) f.push_back(static_cast<char>((channel >> (8 * i)) & 0xFF));
  return f + payload;
}

TEST(FoxgloveProtocol, ClientPublishIsTeleopForTheOperatorOnly) {
  auto token_ok = [](const std::string& t) { return t == "secret"; };
  Session op(true, token_ok);
  // Only the teleop topics, json only.
  EXPECT_EQ(op.on_text(R"({"op":"advertise","channels":[{"id":1,"topic":"/cmd_vel","encoding":"json","schemaName":"geometry_msgs/Twist"},
                                                  {"id":2,"topic":"/magnav/teleop","encoding":"json","schemaName":"x"},
                                                  {"id":3,"topic":"/other","encoding":"json","schemaName":"x"},
                                                  {"id":4,"topic":"/cmd_vel","encoding":"cbor","schemaName":"x"}]})")
                .text.size(),
            2u);
  EXPECT_EQ(op.client_channel_count(), 2u);
  // A Twist (the Teleop panel) and MagNav's own form.
  auto out = op.on_binary(client_message(1, R"({"linear":{"x":0.3,"y":0,"z":0},"angular":{"x":0,"y":0,"z":-0.2}})"));
  ASSERT_EQ(out.teleops.size(), 1u);
  EXPECT_EQ(out.teleops[0].v_mps, 0.3);
  EXPECT_EQ(out.teleops[0].omega_radps, -0.2);
  out = op.on_binary(client_message(2, R"({"v_mps":-0.1,"omega_radps":0.5})"));
  ASSERT_EQ(out.teleops.size(), 1u);
  EXPECT_EQ(out.teleops[0].v_mps, -0.1);
  // Malformed, unknown channel, too short: a status, no command.
  for (const std::string& f : {client_message(1, R"({"linear":{"x":"fast"}})"), client_message(1, "["),
                               client_message(9, R"({"v_mps":0,"omega_radps":0})"), std::string("\x01\x01", 2)}) {
    out = op.on_binary(f);
    EXPECT_TRUE(out.teleops.empty());
    ASSERT_EQ(out.text.size(), 1u);
    EXPECT_EQ(json::parse(out.text[0])["level"], 2);
  }
  // Unadvertised: gone.
  op.on_text(R"({"op":"unadvertise","channelIds":[1]})");
  EXPECT_TRUE(op.on_binary(client_message(1, R"({"v_mps":0,"omega_radps":0})")).teleops.empty());
  // A viewer: refused (one status per channel), unless the message carries the token.
  Session viewer(false, token_ok);
  viewer.on_text(R"({"op":"advertise","channels":[{"id":5,"topic":"/magnav/teleop","encoding":"json","schemaName":"x"}]})");
  out = viewer.on_binary(client_message(5, R"({"v_mps":0.2,"omega_radps":0})"));
  EXPECT_TRUE(out.teleops.empty());
  ASSERT_EQ(out.text.size(), 1u);
  EXPECT_NE(json::parse(out.text[0])["message"].get<std::string>().find("operator token"), std::string::npos);
  EXPECT_TRUE(viewer.on_binary(client_message(5, R"({"v_mps":0.2,"omega_radps":0,"token":"wrong"})")).text.empty());
  EXPECT_EQ(viewer.on_binary(client_message(5, R"({"v_mps":0.2,"omega_radps":0,"token":"secret"})")).teleops.size(), 1u);
}

// A snapshot of a run with every channel's data: telemetry, truth, a scan, an event.
runtime::Snapshot busy_snapshot() {
  runtime::Snapshot snap;
  snap.t_s = 12.5;
  snap.has_telemetry = true;
  snap.telemetry.pose_estimate = {1.0, 2.0, 0.5};
  drivers::GroundTruth truth;
  truth.pose = {1.1, 2.1, 0.4};
  snap.truth = truth;
  runtime::Event e;
  e.row.severity = "warning";
  e.row.code = "obstacle_stop";
  e.row.text = "obstacle ahead";
  e.row.t_s = 12.0;
  snap.events.push_back(e);
  snap.mission = runtime::Mission::kRepeating;
  snap.run = runtime::RunRef{3, "dcs"};
  snap.has_scan = true;
  snap.scan.angle_min_rad = -1.0;
  snap.scan.angle_increment_rad = 0.5;
  snap.scan.range_min_m = 0.1;
  snap.scan.range_max_m = 30.0;
  snap.scan.ranges_m = {1.23449f, 2.0f, std::nanf(""), 0.05f, 40.0f};
  snap.scan.valid = {1, 0, 1, 1, 1};
  snap.telemetry.obstacle = true;
  snap.telemetry.evidence.left.rotation_rad = 0.2;
  snap.telemetry.evidence.left.shift_m = 0.5;
  return snap;
}

nav::NavOptions scene_options() {
  nav::NavOptions nav;
  nav.lidar_forward_offset_meters = 0.25;
  nav.obstacle.box_length_meters = 1.2;
  nav.obstacle.box_width_meters = 0.6;
  return nav;
}

std::map<ChannelId, json> by_channel(const Publication& p) {
  std::map<ChannelId, json> by;
  for (const auto& [ch, text] : p.messages) by[ch] = json::parse(*text);
  return by;
}

TEST(FoxgloveProtocol, APublicationFillsEveryChannelItHasDataFor) {
  const auto p = publication(busy_snapshot(), scene_options());
  EXPECT_EQ(p.timestamp_ns, 12500000000ULL);
  std::map<ChannelId, json> by = by_channel(p);
  ASSERT_EQ(by.size(), 7u);
  // The scan in frame laser: valid beams in mm, every unusable one (flagged, NaN, below
  // range_min, beyond range_max) the out-of-float32 marker; evenly spaced bearings.
  const json scan = by[ChannelId::kScan];
  EXPECT_EQ(scan["frame_id"], "laser");
  EXPECT_DOUBLE_EQ(scan["start_angle"].get<double>(), -1.0);
  EXPECT_DOUBLE_EQ(scan["end_angle"].get<double>(), 1.0);
  EXPECT_EQ(scan["ranges"], json({1.234, kInvalidRange, kInvalidRange, kInvalidRange, kInvalidRange}));
  EXPECT_GT(kInvalidRange, static_cast<double>(std::numeric_limits<float>::max()));
  // The state channel carries the stored-sample form (magnav.Sample).
  EXPECT_EQ(by[ChannelId::kState]["x_m"], 1.0);
  EXPECT_EQ(by[ChannelId::kState]["truth_x_m"], 1.1);
  EXPECT_EQ(by[ChannelId::kState]["navigators"].size(), 4u);
  EXPECT_EQ(by[ChannelId::kState]["mission"], "repeating");
  EXPECT_EQ(by[ChannelId::kState]["run_id"], 3);
  EXPECT_EQ(by[ChannelId::kPoseEstimate]["pose"]["position"]["x"], 1.0);
  EXPECT_EQ(by[ChannelId::kPoseEstimate]["timestamp"], json({{"sec", 12}, {"nsec", 500000000}}));
  EXPECT_EQ(by[ChannelId::kTruePose]["pose"]["position"]["y"], 2.1);
  EXPECT_EQ(by[ChannelId::kTransforms]["transforms"][0]["child_frame_id"], "base_link");
  EXPECT_EQ(by[ChannelId::kEvents]["level"], 3);
  EXPECT_EQ(by[ChannelId::kEvents]["timestamp"]["sec"], 12);
  ASSERT_EQ(p.statuses.size(), 1u);
  EXPECT_EQ(json::parse(p.statuses[0]), json({{"op", "status"}, {"level", 1}, {"message", "obstacle_stop: obstacle ahead"}}));
}

TEST(FoxgloveProtocol, APublicationPlacesTheLaserAndDrawsTheBoxAndTheWindows) {
  const nav::NavOptions nav = scene_options();
  std::map<ChannelId, json> by = by_channel(publication(busy_snapshot(), nav));
  // The transforms: map -> base_link (estimate), base_link -> laser (the nav offset).
  const json tf = by[ChannelId::kTransforms]["transforms"];
  ASSERT_EQ(tf.size(), 2u);
  EXPECT_EQ(tf[1]["parent_frame_id"], "base_link");
  EXPECT_EQ(tf[1]["child_frame_id"], "laser");
  EXPECT_DOUBLE_EQ(tf[1]["translation"]["x"].get<double>(), 0.25);
  // The scene: the obstacle box (red: an obstacle is inside) and the two windows, in frame laser.
  const json ents = by[ChannelId::kScene]["entities"];
  ASSERT_EQ(ents.size(), 2u);
  EXPECT_EQ(ents[0]["id"], "obstacle_box");
  EXPECT_EQ(ents[0]["frame_id"], "laser");
  EXPECT_DOUBLE_EQ(ents[0]["cubes"][0]["pose"]["position"]["x"].get<double>(), 0.6);
  EXPECT_DOUBLE_EQ(ents[0]["cubes"][0]["size"]["y"].get<double>(), 0.6);
  EXPECT_DOUBLE_EQ(ents[0]["cubes"][0]["color"]["a"].get<double>(), 0.6);
  EXPECT_EQ(ents[1]["id"], "lateral_windows");
  ASSERT_EQ(ents[1]["lines"].size(), 2u);
  // The left window's frame: turned by -rot, moved back by the shift along its own x axis.
  const json lp = ents[1]["lines"][0]["pose"];
  EXPECT_NEAR(lp["position"]["x"].get<double>(), -0.5 * std::cos(0.2), 1e-12);
  EXPECT_NEAR(lp["position"]["y"].get<double>(), 0.5 * std::sin(0.2), 1e-12);
  EXPECT_NEAR(lp["orientation"]["z"].get<double>(), std::sin(-0.1), 1e-12);
  const json lpts = ents[1]["lines"][0]["points"];
  EXPECT_NEAR(lpts[lpts.size() - 2]["y"].get<double>(), nav.lateral.range_meters, 1e-12);  // the 90 deg edge
}

TEST(FoxgloveProtocol, AnIdlePublicationHasTheStateTheLaserTransformAndTheScene) {
  const nav::NavOptions nav = scene_options();
  // No telemetry (idle, teaching), no truth, no scan, no events: the state, the laser's
  // transform and the scene.
  runtime::Snapshot idle;
  std::map<ChannelId, json> idle_by;
  for (const auto& [ch, text] : publication(idle, nav).messages) idle_by[ch] = json::parse(*text);
  ASSERT_EQ(idle_by.size(), 3u);
  // The state while idle: the mission says so, no run, the navigation fields null.
  EXPECT_EQ(idle_by[ChannelId::kState]["mission"], "idle");
  EXPECT_TRUE(idle_by[ChannelId::kState]["run_id"].is_null());
  EXPECT_TRUE(idle_by[ChannelId::kState]["d_m"].is_null());
  EXPECT_EQ(idle_by[ChannelId::kState]["teach_nodes"], 0);
  EXPECT_EQ(idle_by[ChannelId::kTransforms]["transforms"].size(), 1u);
  EXPECT_EQ(idle_by[ChannelId::kScene]["entities"][0]["cubes"][0]["color"]["a"], 0.25);
}

TEST(FoxgloveProtocol, ATeachingPublicationCarriesTheTeachPose) {
  const nav::NavOptions nav = scene_options();
  // Teaching: the teach pose and progress.
  runtime::Snapshot teach;
  teach.mission = runtime::Mission::kTeaching;
  teach.teach_pose = nav::Pose2{3.0, 4.0, 0.1};
  teach.teach_nodes = 17;
  teach.teach_travel_m = 8.5;
  json taught;
  for (const auto& [ch, text] : publication(teach, nav).messages)
    if (ch == ChannelId::kState) taught = json::parse(*text);
  EXPECT_EQ(taught["mission"], "teaching");
  EXPECT_EQ(taught["x_m"], 3.0);
  EXPECT_EQ(taught["teach_nodes"], 17);
  EXPECT_EQ(taught["teach_travel_m"], 8.5);
}

}  // namespace
}  // namespace magnav::api::foxglove

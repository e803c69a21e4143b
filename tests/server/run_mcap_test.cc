// A stored run as MCAP (server/api/run_mcap.h): the channels, what each carries, the metadata
// and the route attachment, read back with the tests' own MCAP reader.
#include "server/api/run_mcap.h"

#include <gtest/gtest.h>

#include <cmath>
#include <map>

#include <nlohmann/json.hpp>

#include "db/route_file.h"
#include "server/api/state_json.h"
#include "tests/server/mcap_test_reader.h"

namespace magnav::api {
namespace {

using nlohmann::json;

nav::RouteMap small_route() {
  std::vector<nav::RouteNode> nodes;
  for (int i = 0; i < 20; ++i) {
    nav::RouteNode n;
    n.d_m = 0.1 * i;
    n.theta_rad = 0.0;
    n.bz_gauss = 0.3 + 0.01 * i;
    n.theta_y_rad = 1.0;
    n.gl_m = 2.0;
    n.gr_m = nav::kNaN;
    n.x_m = 0.1 * i;
    n.y_m = 0.0;
    nodes.push_back(n);
  }
  return nav::RouteMap(nodes);
}

RunExport sample_run(bool truth) {
  RunExport r;
  r.run.id = 7;
  r.run.route_id = 3;
  r.run.version = 2;
  r.run.method = "dcs";
  r.run.scenario = "small";
  r.run.seed = 42;
  r.run.outcome = "done";
  r.run.started = "2026-12-17T20:00:00.000Z";
  r.run.ended = "2026-12-17T20:01:00.000Z";
  r.run.stats.distance_m = 1.9;
  r.route_name = "corridor";
  r.route = small_route();
  for (int i = 0; i < 50; ++i) {
    db::Sample s;
    s.run_id = 7;
    s.seq = i;
    s.t_s = 10.0 + 0.1 * i;
    s.d_m = 0.04 * i;
    s.x_m = 0.04 * i;
    s.y_m = 0.01;
    s.theta_rad = 0.1;
    s.winner = static_cast<std::uint8_t>(i < 25 ? 3 : 1);
    s.priority = {1, 3, 2, 4};
    s.pm = 0.999;
    s.bz_t_gauss = 0.31;
    s.bz_n_gauss = 0.30;
    if (truth) {
      s.true_x_m = 0.04 * i + 0.01;
      s.true_y_m = 0.0;
      s.true_theta_rad = 0.0;
    }
    if (i == 30) s.x_m = nav::kNaN;  // not localized: no pose message for this sample
    r.samples.push_back(s);
  }
  r.transitions.push_back({10.0, 0.0, "none", "mnpc", "mnpc drives"});
  r.transitions.push_back({12.5, 1.0, "mnpc", "geometric", "mnpc ineligible: magnetometer_pm"});
  db::Event late;
  late.t_s = 14.0;
  late.severity = db::Severity::kWarning;
  late.code = "obstacle_stop";
  late.text = "obstacle ahead";
  db::Event untimed;  // no driver time: placed at the run's start
  untimed.severity = db::Severity::kCritical;
  untimed.code = "estop";
  untimed.text = "e-stop";
  r.events = {late, untimed};
  return r;
}

struct Read {
  std::map<std::string, std::uint16_t> channel;  // topic -> id
  std::map<std::uint16_t, std::string> schema_of;  // channel -> schema name
  std::map<std::uint16_t, std::vector<mcap::testing::Message>> messages;
  std::map<std::string, std::string> metadata;
  std::string attachment_name, attachment_type, attachment;
};

Read read(const std::string& file) {
  Read out;
  std::map<std::uint16_t, std::string> schemas;
  for (const auto& r : mcap::testing::file_records(file)) {
    mcap::testing::Cursor c(r.content);
    if (r.op == 0x0F) break;  // the summary repeats schemas and channels
    if (r.op == 0x03) {
      const auto id = c.u16();
      schemas[id] = c.str();
      EXPECT_EQ(c.str(), "jsonschema");
      const std::string data = c.str();
      EXPECT_EQ(data, mcap_schema(schemas[id]));
      EXPECT_TRUE(json::accept(data)) << data;
    } else if (r.op == 0x04) {
      const auto id = c.u16();
      const auto schema = c.u16();
      const std::string topic = c.str();
      EXPECT_EQ(c.str(), "json");
      out.channel[topic] = id;
      out.schema_of[id] = schemas.at(schema);
    } else if (r.op == 0x06) {
      const auto k = mcap::testing::parse_chunk(r.content);
      for (const auto& m : mcap::testing::split_records(k.records)) {
        auto msg = mcap::testing::parse_message(m.content);
        out.messages[msg.channel].push_back(std::move(msg));
      }
    } else if (r.op == 0x0C) {
      EXPECT_EQ(c.str(), "magnav_run");
      out.metadata = c.string_map();
    } else if (r.op == 0x09) {
      c.u64();
      c.u64();
      out.attachment_name = c.str();
      out.attachment_type = c.str();
      out.attachment = std::string(c.take(c.u64()));
    }
  }
  return out;
}

TEST(RunMcap, ChannelsCarryTheStoredRun) {
  const RunExport run = sample_run(true);
  const Read f = read(run_to_mcap(run));
  ASSERT_EQ(f.channel.size(), 7u);  // the trails: TrailsAreLinesThroughTheStoredPoses
  const auto state = f.channel.at("/magnav/state");
  EXPECT_EQ(f.schema_of.at(state), "magnav.Sample");
  EXPECT_EQ(f.schema_of.at(f.channel.at("/magnav/pose_estimate")), "foxglove.PoseInFrame");
  EXPECT_EQ(f.schema_of.at(f.channel.at("/magnav/true_pose")), "foxglove.PoseInFrame");
  EXPECT_EQ(f.schema_of.at(f.channel.at("/magnav/events")), "foxglove.Log");
  EXPECT_EQ(f.schema_of.at(f.channel.at("/magnav/route")), "foxglove.SceneUpdate");
  EXPECT_EQ(f.schema_of.at(f.channel.at("/magnav/transitions")), "magnav.Transition");

  // Every sample, as GET /runs/{id}/samples serves it, at its driver time.
  const auto& samples = f.messages.at(state);
  ASSERT_EQ(samples.size(), 50u);
  for (std::size_t i = 0; i < samples.size(); ++i) {
    EXPECT_EQ(json::parse(samples[i].data), sample_json(run.samples[i]));
    EXPECT_EQ(samples[i].log_time, static_cast<std::uint64_t>(std::llround(run.samples[i].t_s * 1e9)));
    EXPECT_EQ(samples[i].publish_time, samples[i].log_time);
    EXPECT_EQ(samples[i].sequence, i);
  }
  // Poses: one per localized sample; the one without an estimate is left out.
  const auto& poses = f.messages.at(f.channel.at("/magnav/pose_estimate"));
  ASSERT_EQ(poses.size(), 49u);
  const json p0 = json::parse(poses[0].data);
  EXPECT_EQ(p0["frame_id"], "map");
  EXPECT_EQ(p0["timestamp"]["sec"], 10);
  EXPECT_EQ(p0["timestamp"]["nsec"], 0);
  EXPECT_DOUBLE_EQ(p0["pose"]["orientation"]["z"].get<double>(), std::sin(0.05));
  EXPECT_DOUBLE_EQ(p0["pose"]["orientation"]["w"].get<double>(), std::cos(0.05));
  const json p1 = json::parse(poses[1].data);
  EXPECT_DOUBLE_EQ(p1["pose"]["position"]["x"].get<double>(), 0.04);
  EXPECT_EQ(f.messages.at(f.channel.at("/magnav/true_pose")).size(), 50u);

  // Events as logs, the one without a time at the run's start; levels from the severity.
  const auto& logs = f.messages.at(f.channel.at("/magnav/events"));
  ASSERT_EQ(logs.size(), 2u);
  const json first = json::parse(logs[0].data), second = json::parse(logs[1].data);
  EXPECT_EQ(first["name"], "estop");
  EXPECT_EQ(first["level"], 5);
  EXPECT_EQ(logs[0].log_time, 10000000000ULL);
  EXPECT_EQ(second["name"], "obstacle_stop");
  EXPECT_EQ(second["level"], 3);
  EXPECT_EQ(second["message"], "obstacle ahead");
  EXPECT_EQ(logs[1].log_time, 14000000000ULL);

  const auto& transitions = f.messages.at(f.channel.at("/magnav/transitions"));
  ASSERT_EQ(transitions.size(), 2u);
  EXPECT_EQ(json::parse(transitions[1].data)["reason"], "mnpc ineligible: magnetometer_pm");

  // The route: one scene with a line through every node.
  const auto& route = f.messages.at(f.channel.at("/magnav/route"));
  ASSERT_EQ(route.size(), 1u);
  const json scene = json::parse(route[0].data);
  ASSERT_EQ(scene["entities"].size(), 1u);
  EXPECT_EQ(scene["entities"][0]["lines"][0]["points"].size(), 20u);

  // Every channel in time order.
  for (const auto& [ch, list] : f.messages)
    for (std::size_t i = 1; i < list.size(); ++i) EXPECT_LE(list[i - 1].log_time, list[i].log_time) << ch;

  // The run as metadata, the route as an attachment that imports to the same nodes.
  EXPECT_EQ(f.metadata.at("run_id"), "7");
  EXPECT_EQ(f.metadata.at("route"), "corridor");
  EXPECT_EQ(f.metadata.at("route_version"), "2");
  EXPECT_EQ(f.metadata.at("method"), "dcs");
  EXPECT_EQ(f.metadata.at("seed"), "42");
  EXPECT_EQ(f.metadata.at("outcome"), "done");
  EXPECT_EQ(f.metadata.at("sample_count"), "50");
  EXPECT_DOUBLE_EQ(json::parse(f.metadata.at("stats"))["distance_m"].get<double>(), 1.9);
  EXPECT_EQ(f.attachment_name, "route_v2.json");
  EXPECT_EQ(f.attachment_type, "application/json");
  const db::RouteDocument doc = db::import_route(f.attachment, db::RouteFormat::kJson);
  EXPECT_EQ(doc.name, "corridor");
  ASSERT_EQ(doc.map.size(), 20u);
  EXPECT_DOUBLE_EQ(doc.map[19].bz_gauss, run.route->nodes()[19].bz_gauss);
}

// The fast writer of a sample gives what sample_json gives, for every field set, none set, and
// the values in between (negative, integral, huge, tiny).
TEST(RunMcap, SampleTextEqualsSampleJson) {
  std::vector<db::Sample> samples(4);
  samples[1] = sample_run(true).samples[7];
  db::Sample& full = samples[2];
  full.seq = 123456789012LL;
  full.t_s = 1e-300;
  full.d_m = -0.0;
  full.node_index = 4000000000U;
  full.x_m = 1e300;
  full.y_m = -12.0;
  full.theta_rad = 3.141592653589793;
  full.winner = 2;
  full.stop = nav::StopReason::kObstacle;
  for (auto& n : full.navigators) {
    n.eligible = 0;
    n.why_not = nav::IneligibleReason::kMagnetometerPm;
    n.alpha = 0.1 + 0.2;
  }
  full.lidar_reliable = 1;
  full.magnetometer_reliable = 0;
  full.obstacle = 1;
  full.obstacle_points = 17;
  full.obstacle_distance_m = 2.5;
  samples[3] = full;
  samples[3].obstacle_points = 0;
  samples[3].winner = nav::kNoWinner;
  for (const auto& s : samples) {
    const std::string text = sample_json_text(s);
    ASSERT_TRUE(json::accept(text)) << text;
    EXPECT_EQ(json::parse(text), sample_json(s)) << text;
    EXPECT_EQ(json::parse(text).dump(), sample_json(s).dump());  // also integer vs double
  }
}

// The trails (Fig. 7): the estimate's path without the unlocalized sample, the true path whole.
TEST(RunMcap, TrailsAreLinesThroughTheStoredPoses) {
  const Read f = read(run_to_mcap(sample_run(true)));
  const auto& trails = f.messages.at(f.channel.at("/magnav/trails"));
  ASSERT_EQ(trails.size(), 1u);
  EXPECT_EQ(f.schema_of.at(f.channel.at("/magnav/trails")), "foxglove.SceneUpdate");
  const json trail = json::parse(trails[0].data);
  ASSERT_EQ(trail["entities"].size(), 2u);
  EXPECT_EQ(trail["entities"][0]["id"], "trail_estimate");
  EXPECT_EQ(trail["entities"][0]["frame_id"], "map");
  EXPECT_EQ(trail["entities"][0]["lines"][0]["points"].size(), 49u);
  EXPECT_EQ(trail["entities"][1]["id"], "trail_true");
  EXPECT_EQ(trail["entities"][1]["lines"][0]["points"].size(), 50u);
  EXPECT_DOUBLE_EQ(trail["entities"][1]["lines"][0]["points"][2]["x"].get<double>(), 0.04 * 2 + 0.01);
}

TEST(RunMcap, WithoutTruthOrRouteThoseChannelsAreAbsent) {
  RunExport run = sample_run(false);
  run.route.reset();
  const Read f = read(run_to_mcap(run));
  EXPECT_EQ(f.channel.count("/magnav/true_pose"), 0u);
  EXPECT_EQ(f.messages.count(f.channel.at("/magnav/route")), 0u);
  const json trail = json::parse(f.messages.at(f.channel.at("/magnav/trails")).at(0).data);
  ASSERT_EQ(trail["entities"].size(), 1u);  // no truth: the estimate's path only
  EXPECT_EQ(trail["entities"][0]["id"], "trail_estimate");
  EXPECT_TRUE(f.attachment.empty());
  EXPECT_EQ(f.messages.at(f.channel.at("/magnav/state")).size(), 50u);
}

TEST(RunMcap, AnEmptyRunIsAValidFile) {
  RunExport run = sample_run(false);
  run.samples.clear();
  run.transitions.clear();
  run.events.clear();
  const std::string file = run_to_mcap(run);
  const Read f = read(file);
  EXPECT_EQ(f.metadata.at("sample_count"), "0");
  EXPECT_EQ(f.messages.size(), 1u);  // the route only
}

}  // namespace
}  // namespace magnav::api

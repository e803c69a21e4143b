// The run sink of the database (RunWriter as db::RunSink): every column of a sample survives the
// round trip, the table's columns are the list in db/sample_columns.cc, posted jobs run after the
// records before them are committed, and failures reach the failure hook. Deterministic: flush()
// is the only synchronisation.
#include <gtest/gtest.h>

#include <string>
#include <thread>
#include <vector>

#include "db/database.h"
#include "db/run_writer.h"
#include "db/sample_columns.h"
#include "db/sqlite.h"
#include "tests/db/test_util.h"

namespace magnav::db {
namespace {

using testing::make_route;
using testing::TempDir;

struct Fixture {
  explicit Fixture(const std::string& tag) : dir(tag), db(dir.file("m.db"), DbOptions{}) {
    version_id = db.routes().save_by_name("campus", "", make_route(100, 1)).id;
    run_id = db.runs().create_run({version_id, "dcs", "campus", 7});
  }
  TempDir dir;
  Database db;
  std::int64_t version_id = 0;
  std::int64_t run_id = 0;
};

// A telemetry with a distinct value in every field a sample keeps.
nav::Telemetry full_telemetry() {
  nav::Telemetry t;
  t.stamp_s = 12.5;
  t.command = {0.55, -0.02};
  t.stop = nav::StopReason::kObstacle;
  t.node_index = 321;
  t.d_m = 32.1;
  t.d_sigma_m = 0.07;
  t.theta_rad = 1.25;
  t.localization_confidence = 0.875;
  t.pose_estimate = {3.5, -1.25, 1.3};
  t.odometry_d_m = 33.0;
  t.evidence.bz_t_gauss = 0.41;
  t.evidence.bz_n_gauss = 0.42;
  t.pm = 0.9993;
  t.evidence.left.g_t_m = 1.5;
  t.evidence.left.g_n_m = 1.625;
  t.evidence.right.g_t_m = 2.25;
  t.evidence.right.g_n_m = nav::kNaN;  // absent on the map side
  t.evidence.left.gain = 1.0;
  t.evidence.right.gain = 0.5;
  t.dgl_m = 0.125;
  t.dgr_m = nav::kNaN;
  t.evidence.odometry_age_s = 0.001;
  t.evidence.magnetometer_age_s = 0.011;
  t.evidence.lidar_age_s = 0.021;
  t.lidar_reliable = false;
  t.magnetometer_reliable = true;
  for (std::size_t i = 0; i < nav::kNavigatorCount; ++i) {
    auto& n = t.navigators[i];
    n.omega_radps = 0.01 * static_cast<double>(i + 1);
    n.alpha = static_cast<double>(i + 1);
    n.eligible = i % 2 == 0;
    n.priority = n.eligible ? n.alpha : 0.0;
    n.why_not = n.eligible ? nav::IneligibleReason::kNone : nav::IneligibleReason::kLidarRightPresence;
    n.why_not_value = n.eligible ? nav::kNaN : 1.75;
    n.why_not_threshold = n.eligible ? nav::kNaN : 1.0;
    n.lateral_offset_m = i == 0 ? nav::kNaN : 0.1 * static_cast<double>(i);
    n.integral_correction_rad = 0.001 * static_cast<double>(i);
  }
  t.winner = 2;
  t.obstacle = true;
  t.obstacle_distance_m = 0.62;
  t.obstacle_points = 17;
  return t;
}

void expect_same(double a, double b, const char* what) {
  if (std::isnan(a) || std::isnan(b)) {
    EXPECT_TRUE(std::isnan(a) && std::isnan(b)) << what << ": " << a << " vs " << b;
  } else {
    EXPECT_DOUBLE_EQ(a, b) << what;
  }
}

TEST(RunSink, TheTableHasExactlyTheListedColumnsInOrder) {
  Fixture f("sink-columns");
  sql::Connection c(f.dir.file("m.db"), sql::Durability::kNormal, 1.0, false);
  sql::Statement st(c, "SELECT name FROM pragma_table_info('run_samples') ORDER BY cid");
  std::vector<std::string> table;
  while (st.step()) table.push_back(st.column_text(0));
  std::vector<std::string> listed;
  for (const auto& col : sample_columns()) listed.push_back(col.name);
  EXPECT_EQ(table, listed);
  EXPECT_EQ(sample_columns()[kFirstSchema5Column].name, "alpha_odometry");
}

TEST(RunSink, EveryFieldOfTheTelemetryASampleKeepsSurvivesTheDatabase) {
  Fixture f("sink-roundtrip");
  const nav::Telemetry t = full_telemetry();
  GroundTruth truth{4.0, -1.0, 0.05, 32.0, 1.31};
  Sample s = make_sample(t, &truth);
  s.run_id = f.run_id;
  {
    auto writer = f.db.make_writer();
    ASSERT_TRUE(writer->offer_sample(s));
    writer->flush();
    EXPECT_EQ(writer->stats().failed_records, 0u) << writer->stats().last_error;
  }
  const auto back = f.db.runs().samples(f.run_id);
  ASSERT_EQ(back.size(), 1u);
  const Sample& r = back[0];
  EXPECT_EQ(r.node_index, 321u);
  EXPECT_EQ(r.winner, 2);
  EXPECT_EQ(r.stop, nav::StopReason::kObstacle);
  expect_same(r.loc_theta_rad, 1.25, "loc_theta_rad");
  expect_same(r.theta_rad, 1.3, "pose theta");
  expect_same(r.d_sigma_m, 0.07, "d_sigma");
  expect_same(r.odometry_d_m, 33.0, "odometry_d");
  expect_same(r.bz_t_gauss, 0.41, "bz_t");
  expect_same(r.bz_n_gauss, 0.42, "bz_n");
  expect_same(r.gl_t_m, 1.5, "gl_t");
  expect_same(r.gl_n_m, 1.625, "gl_n");
  expect_same(r.gr_t_m, 2.25, "gr_t");
  expect_same(r.gr_n_m, nav::kNaN, "gr_n");
  expect_same(r.gl_gain, 1.0, "gl_gain");
  expect_same(r.gr_gain, 0.5, "gr_gain");
  expect_same(r.dgl_m, 0.125, "dgl");
  expect_same(r.dgr_m, nav::kNaN, "dgr");
  expect_same(r.lidar_age_s, 0.021, "lidar age");
  expect_same(r.magnetometer_age_s, 0.011, "mag age");
  expect_same(r.odometry_age_s, 0.001, "odo age");
  EXPECT_EQ(r.lidar_reliable, 0);
  EXPECT_EQ(r.magnetometer_reliable, 1);
  EXPECT_EQ(r.obstacle, 1);
  expect_same(r.obstacle_distance_m, 0.62, "obstacle distance");
  EXPECT_EQ(r.obstacle_points, 17);
  expect_same(r.true_theta_rad, 1.31, "true theta");
  expect_same(r.true_along_m, 32.0, "true along");
  for (std::size_t i = 0; i < nav::kNavigatorCount; ++i) {
    const auto& n = t.navigators[i];
    const auto& o = r.navigators[i];
    SCOPED_TRACE("navigator " + std::to_string(i));
    expect_same(r.priority[i], n.priority, "priority");
    expect_same(o.alpha, n.alpha, "alpha");
    EXPECT_EQ(o.eligible, n.eligible ? 1 : 0);
    EXPECT_EQ(o.why_not, n.why_not);
    expect_same(o.why_not_value, n.why_not_value, "why_not_value");
    expect_same(o.why_not_threshold, n.why_not_threshold, "why_not_threshold");
    expect_same(o.omega_radps, n.omega_radps, "omega");
    expect_same(o.lateral_offset_m, n.lateral_offset_m, "offset");
    expect_same(o.integral_correction_rad, n.integral_correction_rad, "integral");
  }
  // The CSV names every column but run_id.
  const std::string csv = samples_to_csv(back);
  EXPECT_EQ(csv.substr(0, 8), "seq,t_s,");
  EXPECT_NE(csv.find("why_not_mnpc"), std::string::npos);
  EXPECT_NE(csv.find("lidar_right_presence"), std::string::npos);
}

TEST(RunSink, AJobRunsOnTheWriterAfterTheRecordsBeforeItAreCommitted) {
  Fixture f("sink-job");
  auto writer = f.db.make_writer();
  RunRecorder rec(*writer, f.run_id, 0.0);  // every cycle sampled
  for (int i = 0; i < 50; ++i) {
    nav::Telemetry t = full_telemetry();
    t.stamp_s = 0.025 * i;
    t.winner = i < 25 ? 2 : 0;
    rec.observe(t);
  }
  std::int64_t seen_samples = -1;
  std::size_t seen_transitions = 0;
  std::thread::id job_thread;
  writer->post([&] {
    job_thread = std::this_thread::get_id();
    writer->flush();  // from a job: returns at once, no deadlock
    auto runs = f.db.runs();
    seen_samples = runs.sample_count(f.run_id);
    seen_transitions = runs.transitions(f.run_id).size();
    runs.finish_run(f.run_id, "done", "{}");
  });
  writer->flush();
  EXPECT_EQ(seen_samples, 50);
  EXPECT_EQ(seen_transitions, 2u);  // none -> magnetic, magnetic -> odometry
  EXPECT_NE(job_thread, std::this_thread::get_id());
  EXPECT_NE(job_thread, std::thread::id());
  EXPECT_EQ(f.db.runs().get_run(f.run_id).outcome, "done");
}

TEST(RunSink, AFailingJobOrRecordReachesTheFailureHookAndTheOthersGoOn) {
  Fixture f("sink-fail");
  auto writer = f.db.make_writer();
  std::vector<std::string> failures;  // written on the writer, read after flush()
  writer->set_failure_hook([&](const std::string& what) { failures.push_back(what); });
  bool second_ran = false;
  writer->post([] { throw DbError(DbErrorCode::kIo, "disk on fire"); });
  writer->post([&] { second_ran = true; });
  Sample orphan = make_sample(full_telemetry(), nullptr);
  orphan.run_id = 9999;  // no such run: the foreign key refuses it
  writer->offer_sample(orphan);
  writer->flush();
  EXPECT_TRUE(second_ran);
  ASSERT_EQ(failures.size(), 2u);  // in either order: the job may run in an earlier round
  const std::string both = failures[0] + " | " + failures[1];
  EXPECT_NE(both.find("disk on fire"), std::string::npos) << both;
  EXPECT_NE(both.find("of run 9999 not stored"), std::string::npos) << both;
  EXPECT_EQ(writer->stats().failed_records, 2u);
}

}  // namespace
}  // namespace magnav::db

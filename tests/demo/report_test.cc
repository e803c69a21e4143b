// Statistics, summaries and the report structure on synthetic run results (no simulator).
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <fstream>
#include <string>
#include <vector>

#include "server/demo/batch.h"
#include "server/demo/parallel.h"
#include "server/demo/report.h"
#include "server/demo/suite.h"

namespace magnav::demo {
namespace {

TEST(ErrorStats, DistanceWeightedMeanStdMax) {
  ErrorStats s;
  s.add(0.1, 1.0);
  s.add(0.3, 3.0);
  s.add(0.9, 0.0);  // no travel: counts for the max only
  EXPECT_NEAR(s.mean(), (0.1 + 0.9) / 4.0, 1e-12);
  EXPECT_NEAR(s.stddev(), std::sqrt((0.01 + 3 * 0.09) / 4.0 - 0.25 * 0.25), 1e-12);
  EXPECT_DOUBLE_EQ(s.max, 0.9);
  ErrorStats t;
  t.add(0.5, 4.0);
  s.merge(t);
  EXPECT_NEAR(s.mean(), (0.1 + 0.9 + 2.0) / 8.0, 1e-12);
  EXPECT_TRUE(std::isnan(ErrorStats{}.mean()));
}

RunResult make_run(nav::Method m, Outcome o, double err, int switches) {
  RunResult r;
  r.kind = "repeat";
  r.method = m;
  r.outcome = o;
  r.lateral.add(err, 10.0);
  r.counts.time_by_navigator_s = {1.0, 1.0, 2.0, 4.0};
  r.counts.distance_by_navigator_m = {0.5, 0.5, 1.0, 3.0};
  r.counts.switches = switches;
  r.transitions.push_back({0.0, 0.0, 0.0, nav::kNoWinner, 3});
  return r;
}

TEST(Summary, PoolsRunsAndCountsOutcomes) {
  const RunResult a = make_run(nav::Method::kDcs, Outcome::kCompleted, 0.1, 4);
  const RunResult b = make_run(nav::Method::kDcs, Outcome::kLeftPath, 0.3, 8);
  const RunResult c = make_run(nav::Method::kDcs, Outcome::kNotEvaluated, 9.0, 100);
  const MethodSummary s = summarize(nav::Method::kDcs, false, {&a, &b, &c});
  EXPECT_EQ(s.runs, 3);
  EXPECT_EQ(s.evaluated, 2);
  EXPECT_EQ(s.completed(), 1);
  EXPECT_EQ(s.outcomes[static_cast<int>(Outcome::kLeftPath)], 1);
  EXPECT_NEAR(s.lateral.mean(), 0.2, 1e-12);
  EXPECT_NEAR(s.time_share[3], 0.5, 1e-12);
  EXPECT_NEAR(s.distance_share[3], 0.6, 1e-12);
  EXPECT_DOUBLE_EQ(s.switches_mean, 6.0);
  EXPECT_EQ(s.switches_min, 4);
  EXPECT_EQ(s.switches_max, 8);
}

// A seed whose teach stopped early (its true trajectory well short of the course) is named once,
// whatever the number of methods run on it; a seed that taught the course, or whose runs were not
// evaluated (the errors say why), is not.
TEST(Suite, ShortTeachesNamedOncePerSeed) {
  DemoReport d;
  auto add = [&](std::uint64_t seed, nav::Method m, Outcome o, double taught_m) {
    RunResult r = make_run(m, o, 0.1, 1);
    r.seed = seed;
    r.route_length_m = taught_m;
    d.runs.push_back(r);
  };
  add(1, nav::Method::kDcs, Outcome::kCompleted, 198.0);
  add(1, nav::Method::kDcsRecovery, Outcome::kCompleted, 198.0);
  add(2, nav::Method::kDcs, Outcome::kLeftPath, 668.0);
  add(3, nav::Method::kDcs, Outcome::kNotEvaluated, 0.0);
  const auto s = find_short_teaches(d, 671.0, 0.95);
  ASSERT_EQ(s.size(), 1u);
  EXPECT_EQ(s[0], "seed 1: taught 198 m of the course's 671 m");
  EXPECT_TRUE(find_short_teaches(d, 671.0, 0.25).empty());
}

TEST(Report, DemoJsonAndTableHaveEveryMethod) {
  DemoReport rep;
  rep.scenario = "synthetic";
  rep.seeds = {1};
  const std::vector<nav::Method> methods = {nav::Method::kDcs, nav::Method::kMnpc, nav::Method::kOdometry,
                                            nav::Method::kDcsHysteresis};
  for (nav::Method m : methods) rep.runs.push_back(make_run(m, Outcome::kCompleted, 0.1, 3));
  for (std::size_t i = 0; i < methods.size(); ++i) {
    rep.methods.push_back(summarize(methods[i], methods[i] == nav::Method::kDcsHysteresis, {&rep.runs[i]}));
  }
  const nlohmann::json j = to_json(rep);
  ASSERT_EQ(j["methods"].size(), 4u);
  EXPECT_EQ(j["methods"][0]["method"], "dcs");
  EXPECT_EQ(j["methods"][0]["paper"]["mean_m"], 0.171);
  EXPECT_TRUE(j["methods"][3]["extension"].get<bool>());
  EXPECT_EQ(j["runs"][0]["transitions"][0]["to"], "mnpc");
  EXPECT_EQ(j["runs"][0]["outcome"], "completed");
  EXPECT_TRUE(j["ok"].get<bool>());
  const std::string table = format_demo_table(rep);
  EXPECT_NE(table.find("[paper 0.171"), std::string::npos);
  EXPECT_NE(table.find("dcs_hysteresis"), std::string::npos);
  EXPECT_NE(table.find("extension"), std::string::npos);
  EXPECT_NE(table.find("switches per run"), std::string::npos);
  // Another course: no paper figures beside ours, and the scenario's name in the header.
  rep.paper_course = false;
  rep.scenario = "/tmp/park.json";
  rep.scenario_name = "park";
  const std::string other = format_demo_table(rep);
  EXPECT_EQ(other.find("[paper"), std::string::npos) << other;
  EXPECT_EQ(other.find("0.171"), std::string::npos) << other;
  EXPECT_NE(other.find("Table 2 on 'park' (/tmp/park.json): "), std::string::npos) << other;
  EXPECT_FALSE(to_json(rep)["methods"][0].contains("paper"));
  EXPECT_FALSE(to_json(rep)["compared_with_paper"].get<bool>());
}

// The per-run CSV ends with dcs_recovery's verdict: the state and the candidate offset.
TEST(Report, RunCsvEndsWithTheRecoveryVerdict) {
  DemoReport rep;
  RunResult r = make_run(nav::Method::kDcsRecovery, Outcome::kLeftPath, 0.1, 1);
  r.seed = 7;
  RunSample s;
  s.recovery_state = nav::RecoveryState::kUnreachable;
  s.recovery_offset_m = 1.25;
  r.samples.push_back(s);
  r.samples.push_back(RunSample{});  // every other method: off, no offset
  rep.runs.push_back(r);
  const std::string dir = testing::TempDir() + "/report_run_csv";
  write_demo_csv(rep, dir);
  std::ifstream f(dir + "/run_seed7_dcs_recovery.csv");
  std::string header, first, second;
  ASSERT_TRUE(std::getline(f, header) && std::getline(f, first) && std::getline(f, second));
  const auto ends_with = [](const std::string& line, const std::string& tail) {
    return line.size() >= tail.size() && line.compare(line.size() - tail.size(), tail.size(), tail) == 0;
  };
  EXPECT_TRUE(ends_with(header, ",moved_in_returns,recovery_state,recovery_offset_m")) << header;
  EXPECT_TRUE(ends_with(first, ",unreachable,1.25")) << first;
  EXPECT_TRUE(ends_with(second, ",off,")) << second;
}

TEST(Report, TourSummaryLine) {
  TourReport rep;
  rep.scenario = "synthetic";
  rep.runs.push_back(make_run(nav::Method::kDcs, Outcome::kCompleted, 0.1, 3));
  rep.runs.push_back(make_run(nav::Method::kDcs, Outcome::kTimedOut, 0.2, 3));
  rep.summary = summarize(nav::Method::kDcs, false, {&rep.runs[0], &rep.runs[1]});
  EXPECT_NE(format_tour_table(rep).find("completed 1/2"), std::string::npos);
  EXPECT_EQ(to_json(rep)["completed"], 1);
}

TEST(Parallel, EveryJobOnceWhateverTheThreadCount) {
  for (int threads : {1, 2, 7}) {
    std::vector<int> hits(100, 0);
    std::atomic<int> ticks{0};
    run_jobs(hits.size(), threads, [&](std::size_t i) { hits[i] += static_cast<int>(i); }, [&] { ++ticks; }, 0.001);
    for (std::size_t i = 0; i < hits.size(); ++i) EXPECT_EQ(hits[i], static_cast<int>(i));
  }
  EXPECT_GE(resolve_thread_count(0), 1);
  EXPECT_EQ(resolve_thread_count(3), 3);
}

// The histogram's percentiles are exact to the bin width, weighted, and pool exactly.
TEST(ErrorStats, QuantilesExactToTheBinAndPooled) {
  ErrorStats a, b, all;
  for (int i = 0; i < 1000; ++i) {
    const double e = 0.001 * i + 0.0004;  // 0.0004 .. 0.9994 m, uniform
    (i % 2 ? a : b).add(e, 1.0);
    all.add(e, 1.0);
  }
  EXPECT_NEAR(all.quantile(0.95), 0.95, ErrorStats::kBinWidthMeters);
  EXPECT_GE(all.quantile(0.95), 0.95);  // an upper bin edge: never below the true quantile
  EXPECT_NEAR(all.quantile(0.5), 0.5, ErrorStats::kBinWidthMeters);
  EXPECT_LE(all.quantile(1.0), all.max);
  ErrorStats pooled = a;
  pooled.merge(b);
  EXPECT_EQ(pooled.quantile(0.95), all.quantile(0.95));
  EXPECT_EQ(pooled.histogram, all.histogram);
  // Weighted: one heavy sample dominates.
  ErrorStats w;
  w.add(0.1, 99.0);
  w.add(3.0, 1.0);
  EXPECT_NEAR(w.quantile(0.95), 0.1, ErrorStats::kBinWidthMeters);
  EXPECT_DOUBLE_EQ(w.quantile(1.0), 3.0);
  // Beyond the range: the last bin, reported as the max.
  ErrorStats far;
  far.add(7.5, 1.0);
  EXPECT_DOUBLE_EQ(far.quantile(0.95), 7.5);
  EXPECT_TRUE(std::isnan(ErrorStats{}.quantile(0.95)));
}

}  // namespace
}  // namespace magnav::demo

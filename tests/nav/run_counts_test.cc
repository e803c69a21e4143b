// The rules of nav::RunCounter (nav/run_counts.h): one accumulator for the demo's repeat runs
// and the server's runs, so switches, time shares and obstacle stops mean the same in both.
#include "nav/run_counts.h"

#include <gtest/gtest.h>

#include <vector>

namespace magnav::nav {
namespace {

constexpr std::uint8_t kOdo = 0, kGeo = 1, kMag = 2, kMnpc = 3;

// A cycle: the winner, the stop, the forward speed given.
struct Cycle {
  std::uint8_t winner;
  StopReason stop;
  double v_mps;
};

RunCounts run(const std::vector<Cycle>& cycles, double dt = 0.025, double ds = 0.01) {
  RunCounter counter;
  for (const Cycle& c : cycles) {
    Telemetry tel;
    tel.winner = c.winner;
    tel.stop = c.stop;
    tel.command.v_mps = c.v_mps;
    Command given;
    given.v_mps = c.v_mps;
    counter.add(tel, given, dt, ds);
  }
  return counter.counts();
}

constexpr StopReason kNone = StopReason::kNone;
constexpr StopReason kObstacle = StopReason::kObstacle;

TEST(RunCounts, ASwitchIsAChangeOfTheDrivingNavigator) {
  EXPECT_EQ(run({{kMag, kNone, 0.6}, {kMag, kNone, 0.6}, {kGeo, kNone, 0.6}, {kMag, kNone, 0.6}}).switches, 2);
  // A stop between two cycles of one navigator is no switch; between two navigators it is one.
  EXPECT_EQ(run({{kMag, kNone, 0.6}, {kMag, kObstacle, 0.0}, {kMag, kNone, 0.6}}).switches, 0);
  EXPECT_EQ(run({{kMag, kNone, 0.6}, {kMag, kObstacle, 0.0}, {kGeo, kNone, 0.6}}).switches, 1);
  // No winner in between (nobody eligible) is skipped the same way.
  EXPECT_EQ(run({{kMag, kNone, 0.6}, {kNoWinner, kNone, 0.6}, {kGeo, kNone, 0.6}}).switches, 1);
  // A winner that does not drive (v = 0: paused, or stopped) does not count.
  EXPECT_EQ(run({{kMag, kNone, 0.6}, {kGeo, kNone, 0.0}, {kMag, kNone, 0.6}}).switches, 0);
  // The first driving cycle is no switch.
  EXPECT_EQ(run({{kNoWinner, kNone, 0.0}, {kMnpc, kNone, 0.6}}).switches, 0);
}

TEST(RunCounts, TimeIsCreditedToTheWinnerOfTheCommandThatMoved) {
  // Cycle 1 credits nothing; cycle 2 credits the motion of cycle 1's command (odometry) etc.
  const RunCounts c = run({{kOdo, kNone, 0.6}, {kGeo, kNone, 0.6}, {kGeo, kObstacle, 0.0}, {kGeo, kNone, 0.6}},
                          0.5, 0.2);
  EXPECT_DOUBLE_EQ(c.time_by_navigator_s[kOdo], 0.5);
  EXPECT_DOUBLE_EQ(c.time_by_navigator_s[kGeo], 0.5);
  EXPECT_DOUBLE_EQ(c.distance_by_navigator_m[kOdo], 0.2);
  EXPECT_DOUBLE_EQ(c.distance_by_navigator_m[kGeo], 0.2);
  EXPECT_DOUBLE_EQ(c.time_no_winner_s, 0.5);  // the motion after the obstacle cycle
  EXPECT_DOUBLE_EQ(c.time_by_navigator_s[kMag] + c.time_by_navigator_s[kMnpc], 0.0);
}

TEST(RunCounts, TimeShareIsOverTheDrivingTimeOfAll) {
  const RunCounts c = run({{kMag, kNone, 0.6}, {kMag, kNone, 0.6}, {kMag, kNone, 0.6}, {kGeo, kNone, 0.6},
                           {kGeo, kObstacle, 0.0}, {kGeo, kObstacle, 0.0}});
  // Driving time: magnetic 3 periods, geometric 1; the stopped periods are in no share.
  EXPECT_DOUBLE_EQ(c.time_share(kMag), 0.75);
  EXPECT_DOUBLE_EQ(c.time_share(kGeo), 0.25);
  EXPECT_DOUBLE_EQ(c.time_share(kOdo), 0.0);
  EXPECT_DOUBLE_EQ(run({{kMag, kObstacle, 0.0}, {kMag, kObstacle, 0.0}}).time_share(kMag), 0.0);
  EXPECT_DOUBLE_EQ(c.time_share(99), 0.0);
}

TEST(RunCounts, AnObstacleStopIsAnEntryIntoTheStop) {
  const RunCounts c = run({{kMag, kNone, 0.6}, {kMag, kObstacle, 0.0}, {kMag, kObstacle, 0.0},
                           {kMag, kNone, 0.6}, {kMag, kObstacle, 0.0}},
                          0.1);
  EXPECT_EQ(c.obstacle_stops, 2);
  EXPECT_NEAR(c.obstacle_stop_time_s, 0.3, 1e-12);  // three cycles of 0.1 s
  EXPECT_EQ(run({{kMag, StopReason::kRouteEnd, 0.0}}).obstacle_stops, 0);
}

TEST(RunCounts, TheCommandGivenDecidesWhetherACycleDrives) {
  // The server sends zero while paused although the core's own command moves.
  RunCounter counter;
  Telemetry tel;
  tel.winner = kMag;
  tel.command.v_mps = 0.6;
  Command given;
  given.v_mps = 0.6;
  counter.add(tel, given, 1.0, 0.0);
  tel.winner = kGeo;
  counter.add(tel, Command{}, 1.0, 0.0);  // paused: geometric wins but does not drive
  tel.winner = kMag;
  counter.add(tel, given, 1.0, 0.0);
  counter.add(tel, given, 1.0, 0.0);
  EXPECT_EQ(counter.counts().switches, 0);
  EXPECT_DOUBLE_EQ(counter.counts().time_by_navigator_s[kMag], 2.0);
  EXPECT_DOUBLE_EQ(counter.counts().time_no_winner_s, 1.0);
}

}  // namespace
}  // namespace magnav::nav

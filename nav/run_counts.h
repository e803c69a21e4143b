#pragma once
// The counts of one run over its control cycles: which navigator drove for how long and how
// far, how often the driving navigator changed, how often and how long the core stopped for an
// obstacle. One rule for every loop that runs the core (the demo's repeat runs, the server's
// runs), so "switches", "time share" and "obstacle stops" mean the same everywhere
// (issue 20, item 5). Pure: the caller gives each cycle's period and travelled distance.
//
// The rules (tests/nav/run_counts_test.cc pins them):
// - Driving: a cycle drives when the core does not stop (stop == none) and the command the
//   robot was given moves it forward (v > 0). The command given may differ from the core's
//   (the server sends zero while paused), so it is passed in.
// - Time and distance of a cycle are the motion of the previous cycle's command: they are
//   credited to the previous cycle's winner when that cycle drove with a winner, else to "no
//   winner". The first cycle credits nothing.
// - Time share of a navigator: its driving time over the driving time of all navigators (0
//   when nothing drove).
// - A switch is a driving cycle whose winner differs from the winner of the last driving cycle
//   before it; cycles that do not drive (stops, pauses, no winner) are skipped, so A, stop, A
//   is no switch and A, stop, B is one.
// - An obstacle stop is an entry into stop == obstacle (a cycle with it after one without);
//   its time is the sum of the periods of the cycles with it.
#include <array>
#include <cstdint>

#include "nav/telemetry.h"
#include "nav/types.h"

namespace magnav::nav {

struct RunCounts {
  std::array<double, kNavigatorCount> time_by_navigator_s{};
  std::array<double, kNavigatorCount> distance_by_navigator_m{};
  double time_no_winner_s = 0.0;  // not driving, or driving without a winner
  int switches = 0;
  int obstacle_stops = 0;
  double obstacle_stop_time_s = 0.0;

  // Driving time of navigator i over the driving time of all (0 when nothing drove).
  double time_share(std::size_t navigator) const;
};

class RunCounter {
 public:
  // One control cycle: its telemetry, the command the robot was given, the period that just
  // passed [s] and the distance travelled in it [m] (both the previous command's motion).
  void add(const Telemetry& tel, const Command& given, double dt_s, double ds_m);
  const RunCounts& counts() const { return counts_; }

 private:
  RunCounts counts_;
  bool first_ = true;
  std::uint8_t prev_winner_ = kNoWinner;  // winner of the previous cycle
  bool prev_driving_ = false;             // the previous cycle drove
  std::uint8_t last_driving_winner_ = kNoWinner;
  StopReason prev_stop_ = StopReason::kNone;
};

}  // namespace magnav::nav

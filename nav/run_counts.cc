#include "nav/run_counts.h"

namespace magnav::nav {

double RunCounts::time_share(std::size_t navigator) const {
  double total = 0.0;
  for (double t : time_by_navigator_s) total += t;
  return total > 0.0 && navigator < time_by_navigator_s.size() ? time_by_navigator_s[navigator] / total : 0.0;
}

void RunCounter::add(const Telemetry& tel, const Command& given, double dt_s, double ds_m) {
  if (!first_) {
    if (prev_driving_ && prev_winner_ < kNavigatorCount) {
      counts_.time_by_navigator_s[prev_winner_] += dt_s;
      counts_.distance_by_navigator_m[prev_winner_] += ds_m;
    } else {
      counts_.time_no_winner_s += dt_s;
    }
  }
  const bool driving = tel.stop == StopReason::kNone && given.v_mps > 0.0;
  if (driving && tel.winner < kNavigatorCount) {
    if (last_driving_winner_ != kNoWinner && tel.winner != last_driving_winner_) ++counts_.switches;
    last_driving_winner_ = tel.winner;
  }
  if (tel.stop == StopReason::kObstacle) {
    if (prev_stop_ != StopReason::kObstacle) ++counts_.obstacle_stops;
    counts_.obstacle_stop_time_s += dt_s;
  }
  prev_winner_ = tel.winner;
  prev_driving_ = driving;
  prev_stop_ = tel.stop;
  first_ = false;
}

}  // namespace magnav::nav

#pragma once
// Private to nav/navigation_core*.cc: the state of one NavigationCore::step(), handed from phase
// to phase, and the sample checks the ingest phases share.
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>

#include "nav/navigation_core.h"
#include "nav/navigators.h"

namespace magnav::nav {

// The state of one step(), handed from phase to phase (method.md's order: ingest, lateral
// measurement, obstacle, assessment, navigators, arbitration, stop, slew).
struct NavigationCore::Cycle {
  double stamp_s = kNaN;
  // The first invalid sample of the frame (it stops this cycle; later valid ones still count).
  const char* invalid = nullptr;
  bool backwards = false;  // ... because its stamp went backwards
  const LocalizerEstimate* est = nullptr;
  std::size_t node_index = 0;
  const RouteNode* node = nullptr;
  bool new_scan = false;
  double travel_m = 0.0;  // odometric forward travel of this cycle
  Evidence evidence;      // built once (gather_evidence), read by every later phase
  ArbiterAssessment a;
  std::array<bool, kNavigatorCount> recovered{};  // dcs_recovery made it eligible
  double recovered_offset_m = kNaN;
  std::array<NavigatorOutput, kNavigatorCount> outs;
  std::uint8_t winner = kNoWinner;

  void reject(const char* why, bool time_backwards) {
    if (invalid != nullptr) return;
    invalid = why;
    backwards = time_backwards;
  }
};

namespace core_detail {

inline bool finite_sample(const OdometrySample& o) {
  return std::isfinite(o.stamp_s) && std::isfinite(o.delta_left_m) &&
         std::isfinite(o.delta_right_m);
}

inline bool finite_sample(const MagnetometerSample& m) {
  return std::isfinite(m.stamp_s) && std::isfinite(m.bz_gauss) && std::isfinite(m.theta_y_rad);
}

}  // namespace core_detail
}  // namespace magnav::nav

// The exhaustive table of method.md §6, end to end through NavigationCore::step:
// magnetometer {reliable, unreliable, stale} x left window {matches, off > 1 m, absent in the scan,
// absent on both} x right window {same} x odometry {fresh, stale}, for every method.
// The expected winner is computed here from the rule as stated, independently of nav/arbiter.cc.
#include <gtest/gtest.h>

#include <cmath>
#include <iostream>

#include "nav/arbiter.h"
#include "nav/navigation_core.h"
#include "nav_test_util.h"

namespace magnav::nav {
namespace {

enum class Mag { kReliable, kUnreliable, kStale };
enum class Window { kMatches, kOff, kAbsentInScan, kAbsentOnBoth };
enum class Odo { kFresh, kStale };

const char* name(Mag m) {
  return m == Mag::kReliable ? "reliable" : m == Mag::kUnreliable ? "unreliable" : "stale";
}
const char* name(Window w) {
  switch (w) {
    case Window::kMatches: return "matches";
    case Window::kOff: return "off>1m";
    case Window::kAbsentInScan: return "absent-in-scan";
    case Window::kAbsentOnBoth: return "absent-on-both";
  }
  return "?";
}

constexpr auto kOdometry = static_cast<std::uint8_t>(NavigatorId::kOdometry);
constexpr auto kGeometric = static_cast<std::uint8_t>(NavigatorId::kGeometric);
constexpr auto kMagnetic = static_cast<std::uint8_t>(NavigatorId::kMagnetic);
constexpr auto kMnpc = static_cast<std::uint8_t>(NavigatorId::kMnpc);

struct Expected {
  std::uint8_t winner = kNoWinner;
  StopReason stop = StopReason::kNone;
  std::array<bool, kNavigatorCount> eligible{};
};

// method.md §6, restated: LIDAR reliable iff each window matches (<= 1 m) or is absent on both
// sides; a one-sided absence counts as > 1 m. Magnetometer reliable iff pm >= 0.998 and fresh.
// Odometry always eligible unless stale; stale odometry stops the robot. Alpha order
// MNPC > magnetic > geometric > odometry. A single method drives with its navigator even when
// unreliable, but stops when a sensor it needs is stale.
Expected rule(Method method, Mag mag, Window left, Window right, Odo odo) {
  auto window_ok = [](Window w) { return w == Window::kMatches || w == Window::kAbsentOnBoth; };
  const bool lidar = window_ok(left) && window_ok(right);
  const bool magnet = mag == Mag::kReliable;
  const bool odometry = odo == Odo::kFresh;
  Expected e;
  e.eligible[kOdometry] = odometry;
  e.eligible[kGeometric] = odometry && lidar;
  e.eligible[kMagnetic] = magnet;
  e.eligible[kMnpc] = magnet && lidar;
  switch (method) {
    case Method::kDcs:
    case Method::kDcsHysteresis:  // the table is steady state: the dwell has long passed
    case Method::kDcsRecovery:    // 0.6 m in the case's state: too few samples to re-acquire
      e.winner = e.eligible[kMnpc]        ? kMnpc
                 : e.eligible[kMagnetic]  ? kMagnetic
                 : e.eligible[kGeometric] ? kGeometric
                 : e.eligible[kOdometry]  ? kOdometry
                                          : kNoWinner;
      break;
    case Method::kOdometry: e.winner = odometry ? kOdometry : kNoWinner; break;
    case Method::kGeometric: e.winner = odometry ? kGeometric : kNoWinner; break;
    case Method::kMagnetic: e.winner = mag != Mag::kStale ? kMagnetic : kNoWinner; break;
    case Method::kMnpc: e.winner = mag != Mag::kStale ? kMnpc : kNoWinner; break;
  }
  if (!odometry) {
    e.stop = StopReason::kOdometryStale;
  } else if (e.winner == kNoWinner) {
    e.stop = StopReason::kNoEligibleNavigator;
  }
  return e;
}

constexpr double kMapLeft = 2.0, kMapRight = 3.0;

double map_value(Window w, double taught) { return w == Window::kAbsentOnBoth ? kNaN : taught; }
// Scan wall position; NaN: no wall (absent).
double scan_value(Window w, double taught) {
  switch (w) {
    case Window::kMatches: return taught + 0.3;  // within the 1 m threshold
    case Window::kOff: return taught + 1.5;
    case Window::kAbsentInScan:
    case Window::kAbsentOnBoth: return kNaN;
  }
  return kNaN;
}


Telemetry run_case(Method method, Mag mag, Window left, Window right, Odo odo) {
  NavOptions options;
  auto route = testing::straight_route(60.0, 0.45, 0.3, map_value(left, kMapLeft),
                                       map_value(right, kMapRight));
  NavigationCore core(options);
  EXPECT_FALSE(core.set_route(route));
  core.set_method(method);
  core.start(0.0);
  LidarScan good = testing::empty_scan(0.0);
  testing::add_wall(good, kMapLeft);
  testing::add_wall(good, -kMapRight);
  LidarScan scan = testing::empty_scan(0.0);
  const double l = scan_value(left, kMapLeft);
  const double r = scan_value(right, kMapRight);
  if (std::isfinite(l)) testing::add_wall(scan, l);
  if (std::isfinite(r)) testing::add_wall(scan, -r);
  double t = 0.0;
  OdometrySample o;
  MagnetometerSample m;
  Telemetry last;
  // 1 s of agreement, then 1 s in the case's state (the last 0.2 s without odometry when stale;
  // without magnetometer for the whole second when stale).
  for (int i = 0; i < 80; ++i) {
    t += 0.025;
    const bool in_case = i >= 40;
    o = OdometrySample{t, 0.015, 0.015};
    m = MagnetometerSample{t, 0.45, 0.3};
    if (in_case && mag == Mag::kUnreliable) m.bz_gauss = 0.455;  // pm = 0.995
    LidarScan& s = in_case ? scan : good;
    s.stamp_s = t;
    const bool send_odo = !(in_case && odo == Odo::kStale && i >= 72);
    const bool send_mag = !(in_case && mag == Mag::kStale);
    SensorFrame f{t, send_odo ? &o : nullptr, send_mag ? &m : nullptr, &s};
    last = core.step(f);
  }
  return last;
}

TEST(ArbiterTable, EveryCombinationForEveryMethod) {
  const Mag mags[] = {Mag::kReliable, Mag::kUnreliable, Mag::kStale};
  const Window windows[] = {Window::kMatches, Window::kOff, Window::kAbsentInScan,
                            Window::kAbsentOnBoth};
  const Odo odos[] = {Odo::kFresh, Odo::kStale};
  const Method methods[] = {Method::kDcs,      Method::kOdometry, Method::kGeometric,
                            Method::kMagnetic, Method::kMnpc,     Method::kDcsHysteresis,
                            Method::kDcsRecovery};
  int cases = 0;
  std::array<int, kNavigatorCount + 1> wins{};
  for (Method method : methods) {
    for (Mag mag : mags) {
      for (Window left : windows) {
        for (Window right : windows) {
          for (Odo odo : odos) {
            const Expected e = rule(method, mag, left, right, odo);
            const Telemetry t = run_case(method, mag, left, right, odo);
            const std::string where = std::string(to_string(method)) + " mag=" + name(mag) +
                                      " left=" + name(left) + " right=" + name(right) +
                                      " odometry=" + (odo == Odo::kFresh ? "fresh" : "stale");
            ++cases;
            ASSERT_EQ(t.stop, e.stop) << where << " got " << to_string(t.stop) << " "
                                      << t.detail.data();
            if (e.stop == StopReason::kNone) {
              ASSERT_EQ(t.winner, e.winner) << where;
              ++wins[e.winner];
              EXPECT_GT(t.command.v_mps, 0.0) << where;
            } else {
              ++wins[kNavigatorCount];
              EXPECT_EQ(t.command.v_mps, 0.0) << where;
              EXPECT_EQ(t.command.omega_radps, 0.0) << where;
            }
            for (int i = 0; i < kNavigatorCount; ++i) {
              ASSERT_EQ(t.navigators[i].eligible, e.eligible[i])
                  << where << " navigator " << to_string(static_cast<NavigatorId>(i));
              ASSERT_EQ(t.navigators[i].priority, e.eligible[i] ? t.navigators[i].alpha : 0.0);
              if (!e.eligible[i]) {
                ASSERT_NE(t.navigators[i].why_not, IneligibleReason::kNone);
              }
            }
            ASSERT_TRUE(std::isfinite(t.command.omega_radps)) << where;
          }
        }
      }
    }
  }
  EXPECT_EQ(cases, 7 * 3 * 4 * 4 * 2);
  std::cout << "arbiter table: " << cases << " cases; winners odometry " << wins[0]
            << ", geometric " << wins[1] << ", magnetic " << wins[2] << ", mnpc " << wins[3]
            << ", stopped " << wins[4] << "\n";
}

// The evidence behind a decision is in the telemetry: which threshold, by how much.
TEST(ArbiterTable, WhyNotCarriesTheFigures) {
  const Telemetry t =
      run_case(Method::kDcs, Mag::kUnreliable, Window::kOff, Window::kAbsentInScan, Odo::kFresh);
  const NavigatorTelemetry& mnpc = t.navigators[kMnpc];
  EXPECT_EQ(mnpc.why_not, IneligibleReason::kMagnetometerPm);
  EXPECT_NEAR(mnpc.why_not_value, 0.995, 1e-9);
  EXPECT_EQ(mnpc.why_not_threshold, 0.998);
  const NavigatorTelemetry& geo = t.navigators[kGeometric];
  EXPECT_EQ(geo.why_not, IneligibleReason::kLidarLeftDifference);
  EXPECT_NEAR(geo.why_not_value, 1.5, 1e-5);
  EXPECT_EQ(geo.why_not_threshold, 1.0);
  EXPECT_NEAR(t.dgl_m, 1.5, 1e-5);
  EXPECT_TRUE(std::isnan(t.dgr_m));
  EXPECT_EQ(t.winner, kOdometry);
  EXPECT_FALSE(t.lidar_reliable);
  EXPECT_FALSE(t.magnetometer_reliable);
}

TEST(ArbiterTable, StaleLidarDropsGeometricAndMnpc) {
  NavOptions options;
  NavigationCore core(options);
  ASSERT_FALSE(core.set_route(testing::straight_route(20.0)));
  core.start(0.0);
  LidarScan scan = testing::empty_scan(0.0);
  testing::add_wall(scan, 2.0);
  testing::add_wall(scan, -3.0);
  Telemetry t;
  for (int i = 0; i < 40; ++i) {
    const double s = 0.025 * (i + 1);
    OdometrySample o{s, 0.015, 0.015};
    MagnetometerSample m{s, 0.45, 0.3};
    scan.stamp_s = s;
    SensorFrame f{s, &o, &m, i < 20 ? &scan : nullptr};  // no scan for the last 0.5 s
    t = core.step(f);
  }
  EXPECT_EQ(t.winner, kMagnetic);
  EXPECT_EQ(t.navigators[kMnpc].why_not, IneligibleReason::kLidarStale);
  EXPECT_EQ(t.navigators[kGeometric].why_not, IneligibleReason::kLidarStale);
  EXPECT_GT(t.evidence.lidar_age_s, options.arbiter.lidar_timeout_seconds);
}

// method.md §6 Decision (default): present on one side, absent on the other is unreliable. With
// absent_window_is_beyond_range the absent side is known to be beyond R cos(alpha), and the
// difference is judged by that lower bound.
TEST(ArbiterTable, AbsentWindowRuleAndItsBeyondRangeAlternative) {
  Evidence in;
  const double absent_min_lateral_m = 6.0 * std::cos(30.0 * M_PI / 180.0);  // 5.196 m
  in.odometry_age_s = in.magnetometer_age_s = in.lidar_age_s = 0.0;
  in.bz_n_gauss = in.bz_t_gauss = 0.45;
  in.right.g_n_m = in.right.g_t_m = 3.0;
  ArbiterOptions paper;
  ArbiterOptions beyond;
  beyond.absent_window_is_beyond_range = true;
  const Eligibility& (*geo)(const ArbiterAssessment&) = [](const ArbiterAssessment& a) -> const Eligibility& {
    return a.navigators[static_cast<std::size_t>(NavigatorId::kGeometric)];
  };
  for (int side = 0; side < 2; ++side) {  // absent in the scan, then absent in the map
    Evidence near_edge = in;
    // A return near the window edge.
    (side == 0 ? near_edge.left.g_n_m : near_edge.left.g_t_m) = 5.5;
    ArbiterAssessment a = assess(near_edge, paper, absent_min_lateral_m);
    EXPECT_FALSE(geo(a).eligible);
    EXPECT_EQ(geo(a).why_not, IneligibleReason::kLidarLeftPresence);
    EXPECT_NEAR(geo(a).value, 5.5, 1e-12);
    a = assess(near_edge, beyond, absent_min_lateral_m);
    EXPECT_TRUE(geo(a).eligible) << side;  // the bound 5.196 - 5.5 < 0 cannot exceed 1 m
    EXPECT_TRUE(a.lidar_reliable);

    Evidence close = in;
    (side == 0 ? close.left.g_n_m : close.left.g_t_m) = 3.0;  // a wall at 3 m on one side only
    a = assess(close, beyond, absent_min_lateral_m);
    EXPECT_FALSE(geo(a).eligible) << side;
    EXPECT_EQ(geo(a).why_not, IneligibleReason::kLidarLeftPresence);
    EXPECT_NEAR(geo(a).value, absent_min_lateral_m - 3.0, 1e-12);
    EXPECT_EQ(geo(a).threshold, 1.0);
  }
  // Without the bound (NaN), the alternative falls back to the Decision.
  Evidence no_bound = in;
  no_bound.left.g_n_m = 5.5;
  EXPECT_FALSE(geo(assess(no_bound, beyond, kNaN)).eligible);
}

}  // namespace
}  // namespace magnav::nav

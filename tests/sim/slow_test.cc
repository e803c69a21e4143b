// The slower simulator tests (whole shipped scenarios, teach runs, thousands of scans): labelled
// `sim` only, kept out of the sanitizer pass.
#include <cmath>
#include <cstring>
#include <filesystem>
#include <string>

#include <gtest/gtest.h>

#include "nav/compass_check.h"
#include "nav/options.h"
#include "server/drivers/sim/geometry.h"
#include "tests/sim/test_util.h"

namespace magnav::sim {
namespace {

using testing::parse;
using testing::tiny_scenario;
const char* kWallAhead = R"("walls": [{"points": [[5, -20], [5, 20]]}])";

TEST(Lidar, RangeNoiseSigmaMatchesDatasheet) {
  auto sc = parse(tiny_scenario(kWallAhead));
  Simulator sim(sc, {});
  nav::SensorFrame f;
  const std::size_t centre = 540;  // bearing 0: the wall is exactly 5 m away
  double sum = 0, sum2 = 0;
  int n = 0;
  for (int k = 0; k < 2000; ++k) {
    ASSERT_TRUE(sim.cycle({}, &f));
    for (std::size_t i = centre - 4; i <= centre + 4; ++i) {
      const double a = f.scan->angle_min_rad + static_cast<double>(i) * f.scan->angle_increment_rad;
      const double err = f.scan->ranges_m[i] - 5.0 / std::cos(a);
      sum += err;
      sum2 += err * err;
      ++n;
    }
  }
  const double mean = sum / n;
  const double sigma = std::sqrt(sum2 / n - mean * mean);
  EXPECT_NEAR(mean, 0.0, 0.001);
  EXPECT_NEAR(sigma, 0.010, 0.0005);  // +-30 mm is about 3 sigma
}

// Every scenario file in dir loads, fits the default nav options, runs on each of its days, and
// its desired path is drivable. *count: how many there were.
void check_every_scenario_in(const std::filesystem::path& dir, int* count) {
  *count = 0;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    if (entry.path().extension() != ".json") continue;
    SCOPED_TRACE(entry.path().string());
    std::shared_ptr<const Scenario> sc;
    ASSERT_NO_THROW(sc = load_scenario_file(entry.path().string()));
    const ScenarioInfo info = scenario_info(*sc);
    EXPECT_EQ(check_against_nav(info, nav::NavOptions{}), std::nullopt);
    EXPECT_EQ(info.name, entry.path().stem().string());
    EXPECT_GT(info.desired_path_length_m, 10.0);
    EXPECT_EQ(info.wheel_base_meters, nav::NavOptions{}.wheel_base_meters);
    for (int day : info.days) {
      SimOptions o;
      o.day = day;
      Simulator sim(sc, o);
      nav::SensorFrame f;
      for (int i = 0; i < 3; ++i) ASSERT_TRUE(sim.cycle({0.5, 0.0}, &f));
      ASSERT_NE(f.scan, nullptr);
      EXPECT_EQ(f.scan->ranges_m.size(), 1081u);
      EXPECT_FALSE(sim.truth()->collided);
      const WorldDrawing w = sim.drawing();
      EXPECT_GE(w.desired_path.size(), 2u);
      // The desired path is drivable: the robot placed every 0.5 m along it touches nothing.
      PathLine line(sc->desired_path);
      for (double s = 0; s <= line.length(); s += 0.5) {
        const Vec2 p = line.point(s);
        sim.reset_pose({p.x(), p.y(), line.heading(s)});
        sim.cycle({}, &f);
        ASSERT_FALSE(sim.truth()->collided) << "day " << day << ", along " << s << " m";
      }
    }
    ++*count;
  }
}

TEST(Scenario, EveryShippedScenarioLoadsAndRunsOnEveryDay) {
  int count = 0;
  check_every_scenario_in(std::filesystem::path(MAGNAV_SOURCE_DIR) / "config/scenarios", &count);
  EXPECT_GE(count, 3);  // campus, tour, small
}

// The evaluation courses (tests/sim/courses/README.md) stay usable as the simulator evolves.
TEST(Scenario, EveryEvaluationCourseLoadsAndRunsOnEveryDay) {
  int count = 0;
  check_every_scenario_in(std::filesystem::path(MAGNAV_SOURCE_DIR) / "tests/sim/courses", &count);
  EXPECT_EQ(count, 5);
}

// The generated evaluation suite (tests/sim/courses/suite/README.md): 20 tuning and 20 hold-out
// courses of 500-900 m, every one loads, fits the default nav options and is drivable on each day.
TEST(Scenario, EverySuiteCourseLoadsAndRunsOnEveryDay) {
  const auto suite = std::filesystem::path(MAGNAV_SOURCE_DIR) / "tests/sim/courses/suite";
  for (const char* set : {"tuning", "holdout"}) {
    SCOPED_TRACE(set);
    int count = 0;
    check_every_scenario_in(suite / set, &count);
    EXPECT_EQ(count, 20);
    for (const auto& entry : std::filesystem::directory_iterator(suite / set)) {
      const ScenarioInfo info = scenario_info(*load_scenario_file(entry.path().string()));
      EXPECT_GE(info.desired_path_length_m, 500.0) << entry.path();
      EXPECT_LE(info.desired_path_length_m, 900.0) << entry.path();
      EXPECT_GE(info.days.size(), 2u) << entry.path();  // a teach day and a different repeat day
    }
  }
  // No course is in both sets.
  for (const auto& entry : std::filesystem::directory_iterator(suite / "tuning"))
    EXPECT_FALSE(std::filesystem::exists(suite / "holdout" / entry.path().filename())) << entry.path();
}

// The three generated guided-tour courses (suite/tours/, issue 19's tours target): they load, fit
// the default nav options and their walkway is drivable on the teach and the tour day.
TEST(Scenario, EveryGeneratedTourCourseLoadsAndRunsOnEveryDay) {
  const auto tours = std::filesystem::path(MAGNAV_SOURCE_DIR) / "tests/sim/courses/suite/tours";
  int count = 0;
  check_every_scenario_in(tours, &count);
  EXPECT_EQ(count, 3);
  for (const auto& entry : std::filesystem::directory_iterator(tours)) {
    const ScenarioInfo info = scenario_info(*load_scenario_file(entry.path().string()));
    EXPECT_GE(info.desired_path_length_m, 450.0) << entry.path();
    EXPECT_LE(info.desired_path_length_m, 650.0) << entry.path();
  }
}

std::uint64_t fnv(std::uint64_t h, const void* data, std::size_t n) {
  const auto* p = static_cast<const unsigned char*>(data);
  for (std::size_t i = 0; i < n; ++i) h = (h ^ p[i]) * 1099511628211ull;
  return h;
}

std::uint64_t stream_hash(std::uint64_t seed, int day) {
  auto sc = load_scenario_file(std::string(MAGNAV_SOURCE_DIR) + "/config/scenarios/small.json");
  SimOptions o;
  o.seed = seed;
  o.day = day;
  Simulator sim(sc, o);
  TeachDriver driver(sc, seed);
  nav::SensorFrame f;
  std::uint64_t h = 1469598103934665603ull;
  for (int i = 0; i < 1600; ++i) {
    sim.cycle(driver.command(*sim.truth()), &f);
    h = fnv(h, &f.odometry->delta_left_m, sizeof(double));
    h = fnv(h, &f.odometry->delta_right_m, sizeof(double));
    if (f.magnetometer) {
      h = fnv(h, &f.magnetometer->bz_gauss, sizeof(double));
      h = fnv(h, &f.magnetometer->theta_y_rad, sizeof(double));
    }
    if (f.scan) {
      h = fnv(h, f.scan->ranges_m.data(), f.scan->ranges_m.size() * sizeof(float));
      h = fnv(h, f.scan->valid.data(), f.scan->valid.size());
    }
  }
  return h;
}

TEST(Determinism, SameSeedSameBytes) {
  EXPECT_EQ(stream_hash(7, 1), stream_hash(7, 1));
  EXPECT_NE(stream_hash(7, 1), stream_hash(8, 1));
}

// The simulated compass reads counter-clockwise like the odometric heading (method.md §1): every
// shipped scenario's taught map passes the supervisor's compass check with a slope near +1 (the
// local deviation of the field near manholes and cars scatters it).
TEST(Teach, EveryShippedScenarioTeachesACompassThatTurnsWithTheRobot) {
  for (const char* name : {"small", "campus", "tour"}) {
    auto sc = load_scenario_file(std::string(MAGNAV_SOURCE_DIR) + "/config/scenarios/" + name +
                                 ".json");
    const TeachResult t = run_teach(sc, nav::NavOptions{}, 3);
    ASSERT_EQ(t.error, "") << name;
    const nav::CompassSense s = nav::compass_sense(t.map, nav::CompassCheckOptions{});
    std::printf("%s: d(theta_y)/d(theta) %.3f over %.0f deg of turning\n", name, s.slope,
                s.turned_rad * 180.0 / M_PI);
    EXPECT_TRUE(s.determined) << name;
    EXPECT_NEAR(s.slope, 1.0, 0.2) << name;
    EXPECT_FALSE(nav::check_compass_sense(t.map, nav::CompassCheckOptions{}).has_value()) << name;
  }
}

// The teach operator waits for what is in its way, judged by shape: a long van parked 1.9 m
// beside the path (its centre 2.8 m off: the old circle of half its diagonal, 2.9 m, took it for
// an obstacle and the teach run never ended) is passed; a car on the path is waited for, and the
// timeout says so; a wall across the path ends the teach run at once, naming where.
TEST(Teach, TheOperatorWaitsOnlyForWhatIsInTheWay) {
  const auto beside = parse(tiny_scenario(
      R"("vehicles": [{"name": "van", "center": [10, -2.8], "length_m": 5.5, "width_m": 1.8}])"));
  const TeachResult ok = run_teach(beside, nav::NavOptions{}, 3, 200.0);
  EXPECT_EQ(ok.error, "");
  EXPECT_NEAR(ok.map.length_m(), 20.0, 0.6);

  const auto on_path = parse(tiny_scenario(
      R"("vehicles": [{"name": "car", "center": [10, 0.3], "length_m": 4.5, "width_m": 1.8}])"));
  const TeachResult waiting = run_teach(on_path, nav::NavOptions{}, 3, 60.0);
  EXPECT_NE(waiting.error.find("within 60 s"), std::string::npos) << waiting.error;
  EXPECT_NE(waiting.error.find("waiting for a vehicle at (10.0, 0.3) in the way"), std::string::npos)
      << waiting.error;

  const auto wall = parse(tiny_scenario(R"("walls": [{"points": [[12, -3], [12, 3]]}])"));
  const TeachResult hit = run_teach(wall, nav::NavOptions{}, 3, 200.0);
  // It stops within one cycle's travel (1.5 cm) of touching: its half width 0.3 m from the wall.
  const std::string at = "the robot hit something at (";
  const auto pos = hit.error.find(at);
  ASSERT_NE(pos, std::string::npos) << hit.error;
  const double hit_x = std::stod(hit.error.substr(pos + at.size()));
  EXPECT_GE(hit_x, 12.0 - 0.3 - 0.02) << hit.error;
  EXPECT_LE(hit_x, 12.0 - 0.3 + 0.005) << hit.error;
  EXPECT_LT(hit.duration_s, 40.0) << "ends when it hits, not at the timeout";
  EXPECT_LT(hit.map.length_m(), 12.5) << "no travel recorded against the wall";
}

// A path whose last segment, extended, crosses its first stretch (hold-out course01's shape: its
// teach run once ended at 198 m of 671, where the robot lay on that extension and the projection
// jumped past the end). The teach run drives the whole path.
TEST(Teach, ThePathsLastSegmentExtendedAcrossAnEarlierStretchDoesNotEndTheRun) {
  std::string text = tiny_scenario();
  const std::string straight = R"("desired_path": [[0, 0], [20, 0]])";
  text.replace(text.find(straight), straight.size(),
               R"("desired_path": [[0, 0], [30, 0], [30, -10], [15, -10], [15, -4]])");
  const auto sc = parse(text);
  const TeachResult t = run_teach(sc, nav::NavOptions{}, 3, 400.0);
  EXPECT_EQ(t.error, "");
  EXPECT_NEAR(t.map.length_m(), 61.0, 1.5) << "the teach run ends at the path's end, not at x = 15";

  ASSERT_FALSE(t.true_trajectory.empty());
  EXPECT_NEAR(t.true_trajectory.back().x_m, 15.0, 0.3);
  EXPECT_NEAR(t.true_trajectory.back().y_m, -4.0, 0.3);
}

// A scenario whose robot does not fit the navigation options is refused before anything runs,
// naming both keys.
TEST(Scenario, RobotThatDoesNotFitTheNavOptionsIsRefusedUpFront) {
  const nav::NavOptions nav;
  EXPECT_FALSE(check_against_nav(scenario_info(*parse(tiny_scenario())), nav).has_value());
  auto refused = [&](const std::string& top) {
    return check_against_nav(scenario_info(*parse(tiny_scenario("", "", top))), nav).value_or("");
  };
  EXPECT_NE(refused(R"("sensors": {"lidar": {"beams": 721}})").find("sensors.lidar.beams (721) differs from nav.expected_beam_count (1081)"), std::string::npos);
  EXPECT_NE(refused(R"("robot": {"wheel_base_meters": 0.45})").find("robot.wheel_base_meters (0.450)"), std::string::npos);
  EXPECT_NE(refused(R"("sensors": {"lidar": {"usable_fov_degrees": 90}})").find("sees +-45.0 deg"), std::string::npos);
  EXPECT_NE(refused(R"("sensors": {"lidar": {"fov_degrees": 100}})").find("sensors.lidar.fov_degrees 100.0"), std::string::npos);
  EXPECT_NE(refused(R"("sensors": {"lidar": {"range_max_meters": 4}})").find("nav.lateral_window.range_meters (6.00)"), std::string::npos);
  // run_teach refuses the same way, before driving.
  nav::NavOptions other;
  other.wheel_base_meters = 0.45;
  EXPECT_NE(run_teach(parse(tiny_scenario()), other, 3).error.find("nav.wheel_base_meters (0.450)"), std::string::npos);
}

TEST(Teach, SmallWorldTeachRunBuildsAValidMap) {
  auto sc = load_scenario_file(std::string(MAGNAV_SOURCE_DIR) + "/config/scenarios/small.json");
  const TeachResult t = run_teach(sc, nav::NavOptions{}, 3);
  ASSERT_EQ(t.error, "");
  EXPECT_FALSE(t.map.validate().has_value());
  const double length = scenario_info(*sc).desired_path_length_m;
  EXPECT_NEAR(t.map.length_m(), length, 0.03 * length);  // odometric travel, slightly off
  ASSERT_GT(t.true_trajectory.size(), 100u);
  // The operator stays close to the desired path.
  Simulator sim(sc, {});
  sim.set_reference_trajectory(t.true_trajectory);
  sim.reset_pose(sim.start_pose());
  EXPECT_NEAR(sim.truth()->lateral_error_m, 0.0, 0.05);
  EXPECT_NEAR(sim.truth()->along_m, 0.0, 0.05);
  // Mismatched nominal wheel base between nav and scenario is refused.
  nav::NavOptions wrong;
  wrong.wheel_base_meters = 0.45;
  EXPECT_NE(run_teach(sc, wrong, 3).error, "");
}

}  // namespace
}  // namespace magnav::sim

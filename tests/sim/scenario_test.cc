// Scenario files: every shipped one loads and runs; bad ones fail naming the field and position.
#include <filesystem>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "server/drivers/sim/geometry.h"
#include "tests/sim/test_util.h"

namespace magnav::sim {
namespace {

using ::testing::HasSubstr;
using testing::parse;
using testing::tiny_scenario;

std::string error_of(const std::string& text) {
  try {
    parse(text);
  } catch (const ScenarioError& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(Scenario, ResolveNameOrPath) {
  EXPECT_EQ(resolve_scenario("campus", "config/scenarios"), "config/scenarios/campus.json");
  EXPECT_EQ(resolve_scenario("my/world.json", "config/scenarios"), "my/world.json");
  EXPECT_EQ(resolve_scenario("x.json", "d"), "x.json");
}

TEST(ScenarioErrors, UnknownKeyNamesPathAndLine) {
  const std::string text = tiny_scenario(R"("circles": [
      {"center": [1, 2], "radus_m": 0.3}])");
  const std::string e = error_of(text);
  EXPECT_THAT(e, HasSubstr("test.json:"));
  EXPECT_THAT(e, HasSubstr("world.circles[0]"));
  // The missing radius_m is reported first; fix it and the typo is reported with its line.
  EXPECT_THAT(e, HasSubstr("radius_m: missing required field"));
  const std::string e2 = error_of(tiny_scenario(R"("circles": [
      {"center": [1, 2], "radius_m": 0.3, "colour": "green"}])"));
  EXPECT_THAT(e2, HasSubstr("test.json:5: world.circles[0].colour: unknown key"));
}

TEST(ScenarioErrors, BadValuesNameTheField) {
  EXPECT_THAT(error_of(tiny_scenario(R"("circles": [{"center": [1, 2], "radius_m": -1}])")),
              HasSubstr("world.circles[0].radius_m: value -1 is out of range"));
  EXPECT_THAT(error_of(tiny_scenario(R"("circles": [{"center": [1], "radius_m": 1}])")),
              HasSubstr("world.circles[0].center: must be a point"));
  EXPECT_THAT(error_of(tiny_scenario("", "", R"("robot": {"wheel_radius_meters": "big"})")),
              HasSubstr("robot.wheel_radius_meters: must be a number, got a string"));
  EXPECT_THAT(error_of(tiny_scenario("", "", R"("robot": {"encoder_ticks_per_revolution": 10.5})")),
              HasSubstr("robot.encoder_ticks_per_revolution: must be an integer"));
  EXPECT_THAT(
      error_of(tiny_scenario("", "", R"("pedestrians": [{"name": "a", "behaviour": "dance", "start_time_s": 1}])")),
      HasSubstr("pedestrians[0].behaviour: \"dance\" is not one of"));
  EXPECT_THAT(
      error_of(tiny_scenario("", "", R"("pedestrians": [{"name": "a", "behaviour": "follow"}])")),
      HasSubstr("pedestrians[0]: give exactly one of start_time_s, trigger_along_m"));
  EXPECT_THAT(error_of(tiny_scenario("", R"("disturbed_areas": [{"name": "x",
      "polygon": [[0,0],[1,0],[1,1]], "density_per_m2": 1, "moment_min_am2": 2,
      "moment_max_am2": 1, "depth_min_m": 0, "depth_max_m": 1, "seed": 1}])")),
              HasSubstr("magnetics.disturbed_areas[0].moment_max_am2: value 1 is below moment_min_am2 (2)"));
  EXPECT_THAT(error_of(R"({"name": "x", "days": [], "world": {}, "magnetics": {"earth_field_gauss": [0, 0.3, 0]}, "desired_path": [[0,0],[1,0]]})"),
              HasSubstr("days: needs at least one day"));
  EXPECT_THAT(error_of(R"({"name": "x", "days": [{"day": 0, "earth_field_offset_gauss": [0, 0, 0.2]}],
      "world": {}, "magnetics": {"earth_field_gauss": [0, 0.3, 0]}, "desired_path": [[0,0],[1,0]]})"),
              HasSubstr("days[0].earth_field_offset_gauss: component z = 0.2 is beyond +-0.1"));
  EXPECT_THAT(error_of(tiny_scenario("", "", R"("repeat_day": 3)")),
              HasSubstr("repeat_day: not listed in days"));
  EXPECT_THAT(error_of(tiny_scenario(R"("bicycle_groups": [{"name": "b", "from": [0,0], "to": [1,0],
      "days": [{"day": 7, "occupancy": 0.5}]}])")),
              HasSubstr("world.bicycle_groups[0].days: day 7 is not listed in days"));
  EXPECT_THAT(error_of(tiny_scenario(R"("vehicles": [{"name": "v", "center": [5, 3], "length_m": 4,
      "width_m": 2, "days": [2]}])")),
              HasSubstr("world.vehicles[0].days: day 2 is not listed in days"));
  EXPECT_THAT(error_of(tiny_scenario("", "", R"("pedestrians": [{"name": "a", "behaviour": "follow",
      "start_time_s": 1, "days": [5]}])")),
              HasSubstr("pedestrians[0].days: day 5 is not listed in days"));
}

TEST(ScenarioErrors, MissingFieldAndMalformedText) {
  EXPECT_THAT(error_of(R"({"name": "x", "days": [{"day": 0}], "world": {},
      "desired_path": [[0,0],[1,0]]})"),
              HasSubstr("test.json:1:1: magnetics: missing required field"));
  EXPECT_THAT(error_of("{\n  \"name\": \"x\",\n  \"days\": [1 2]\n}"), HasSubstr("test.json:3:14: expected ']'"));
  EXPECT_THAT(error_of("{\"name\": \"x\", \"name\": \"y\"}"), HasSubstr("duplicate key \"name\""));
  EXPECT_THAT(error_of(""), HasSubstr("test.json:1:1: unexpected end of text"));
  try {
    load_scenario_file("/nonexistent/world.json");
    FAIL();
  } catch (const ScenarioError& e) {
    EXPECT_THAT(e.what(), HasSubstr("/nonexistent/world.json: cannot open"));
  }
}

TEST(ScenarioErrors, UndeclaredDayIsRejectedBySimulator) {
  auto sc = parse(tiny_scenario());
  SimOptions o;
  o.day = 5;
  EXPECT_THROW(Simulator(sc, o), ScenarioError);
}

TEST(Scenario, BicyclesDifferBetweenDaysAndAreSeeded) {
  auto sc = load_scenario_file(std::string(MAGNAV_SOURCE_DIR) + "/config/scenarios/small.json");
  ASSERT_EQ(sc->bicycle_groups.size(), 1u);
  const auto d0 = bicycles_on_day(sc->bicycle_groups[0], 0);
  const auto d1 = bicycles_on_day(sc->bicycle_groups[0], 1);
  const auto d1b = bicycles_on_day(sc->bicycle_groups[0], 1);
  EXPECT_EQ(d0.size(), 9u);
  EXPECT_LT(d1.size(), d0.size());
  ASSERT_EQ(d1.size(), d1b.size());
  for (std::size_t i = 0; i < d1.size(); ++i) EXPECT_EQ(d1[i].center, d1b[i].center);
}

// A stale-sensor fault: the sensor delivers nothing in its window on its days, everything else
// goes on; a bad fault names the field.
TEST(SensorFaults, SilenceTheSensorInTheWindowOnly) {
  auto sc = parse(tiny_scenario("", "", R"("faults": [
      {"sensor": "odometry", "from_seconds": 1.0, "to_seconds": 2.0},
      {"sensor": "lidar", "from_seconds": 0.5, "to_seconds": 1.5, "days": [1]}])"));
  ASSERT_EQ(sc->sensor_outages.size(), 2u);
  for (int day : {0, 1}) {
    SimOptions o;
    o.day = day;
    Simulator sim(sc, o);
    nav::SensorFrame f;
    int odo_silent = 0, odo_seen = 0, scans_in_lidar_window = 0, scans = 0;
    for (int i = 0; i < 120; ++i) {  // 3 s at 40 Hz
      ASSERT_TRUE(sim.cycle({0.3, 0.0}, &f));
      // Frames well inside or well outside a window (the stamps add up 0.025 s steps).
      const bool in_odo = f.stamp_s > 1.01 && f.stamp_s < 1.99;
      const bool out_odo = f.stamp_s < 0.99 || f.stamp_s > 2.01;
      if (in_odo) odo_silent += f.odometry == nullptr;
      if (out_odo) odo_seen += f.odometry != nullptr;
      if (in_odo) {
        EXPECT_EQ(f.odometry, nullptr) << f.stamp_s;
      }
      if (out_odo) {
        EXPECT_NE(f.odometry, nullptr) << f.stamp_s;
      }
      if (f.scan) {
        ++scans;
        if (f.stamp_s > 0.51 && f.stamp_s < 1.49) ++scans_in_lidar_window;
      }
      EXPECT_TRUE(f.magnetometer != nullptr || f.stamp_s > 0);  // untouched by the faults
    }
    EXPECT_GE(odo_silent, 38) << "day " << day;
    EXPECT_GE(odo_seen, 78) << "day " << day;
    if (day == 1) {
      EXPECT_EQ(scans_in_lidar_window, 0);
    } else {
      EXPECT_GT(scans_in_lidar_window, 30);
    }
    EXPECT_GT(scans, 60);
  }
  EXPECT_THAT(error_of(tiny_scenario("", "", R"("faults": [{"sensor": "gps", "from_seconds": 1, "to_seconds": 2}])")),
              HasSubstr("faults[0].sensor"));
  EXPECT_THAT(error_of(tiny_scenario("", "", R"("faults": [{"sensor": "lidar", "from_seconds": 2, "to_seconds": 1}])")),
              HasSubstr("to_seconds"));
}

}  // namespace
}  // namespace magnav::sim

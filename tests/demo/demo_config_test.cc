// The experiment config: shipped file loads strictly and equals the compiled defaults; unknown
// keys and bad values are errors naming the key.
#include <gtest/gtest.h>

#include "server/demo/demo_config.h"

namespace magnav::demo {
namespace {

std::string error_of(const std::string& text) {
  try {
    parse_experiment_config(config::parse_json_text(text, "d.json"), "d.json");
  } catch (const config::ConfigError& e) {
    return e.what();
  }
  return "";
}

TEST(DemoConfig, ShippedFileLoadsAndEqualsDefaults) {
  const ExperimentConfig c = load_experiment_config(MAGNAV_SOURCE_DIR "/config/demo/demo.json");
  const ExperimentConfig d;
  EXPECT_EQ(c.threads, d.threads);
  EXPECT_EQ(c.demo.scenario, d.demo.scenario);
  EXPECT_EQ(c.demo.repeat_day, d.demo.repeat_day);
  EXPECT_EQ(c.demo.seeds, d.demo.seeds);
  EXPECT_EQ(c.demo.first_seed, d.demo.first_seed);
  EXPECT_EQ(c.demo.methods, d.demo.methods);
  EXPECT_EQ(c.demo.extension_methods, d.demo.extension_methods);
  EXPECT_DOUBLE_EQ(c.demo.evaluation.left_path_limit_meters, d.demo.evaluation.left_path_limit_meters);
  EXPECT_DOUBLE_EQ(c.demo.evaluation.timeout_factor, d.demo.evaluation.timeout_factor);
  EXPECT_DOUBLE_EQ(c.demo.evaluation.sample_rate_hz, d.demo.evaluation.sample_rate_hz);
  EXPECT_DOUBLE_EQ(c.demo.evaluation.min_taught_fraction, d.demo.evaluation.min_taught_fraction);
  EXPECT_EQ(c.tour.runs, 27);
  EXPECT_EQ(c.tour.scenario, "tour");
  EXPECT_EQ(c.tour.method, d.tour.method);
  EXPECT_EQ(c.tour.method, "dcs_recovery");  // the best on the hold-out suite (issue 19 item 5)
  EXPECT_EQ(c.tour.day, d.tour.day);
}

TEST(DemoConfig, EmptyObjectGivesDefaults) {
  const ExperimentConfig c = parse_experiment_config(config::parse_json_text("{}", "d.json"), "d.json");
  EXPECT_EQ(c.demo.repeat_day, -1);
  EXPECT_EQ(c.tour.runs, 27);
}

TEST(DemoConfig, UnknownKeyNamesTheKey) {
  const std::string e = error_of(R"({"demo": {"evaluation": {"left_path_limit_meter": 2}}})");
  EXPECT_NE(e.find("left_path_limit_meter"), std::string::npos) << e;
  EXPECT_NE(e.find("d.json"), std::string::npos) << e;
}

TEST(DemoConfig, OutOfRangeAndUnknownMethodAreErrors) {
  EXPECT_NE(error_of(R"({"demo": {"seeds": 0}})").find("seeds"), std::string::npos);
  EXPECT_NE(error_of(R"({"tour": {"runs": -3}})").find("runs"), std::string::npos);
  EXPECT_NE(error_of(R"({"demo": {"methods": ["dcs", "fuzzy"]}})").find("fuzzy"), std::string::npos);
  EXPECT_NE(error_of(R"({"tour": {"method": "nope"}})").find("nope"), std::string::npos);
  EXPECT_NE(error_of(R"({"demo": {"evaluation": {"timeout_factor": 0.5}}})").find("timeout_factor"),
            std::string::npos);
  const std::string key = "min_taught_fraction";
  EXPECT_NE(error_of(R"({"demo": {"evaluation": {"min_taught_fraction": 1.5}}})").find(key),
            std::string::npos);
  // The suite's short-teach check has no meaning for the tour: its key is refused there.
  EXPECT_NE(error_of(R"({"tour": {"evaluation": {"min_taught_fraction": 0.9}}})").find(key),
            std::string::npos);
}

}  // namespace
}  // namespace magnav::demo

#pragma once
// Strict loading of config/demo/demo.json into ExperimentConfig (unknown key, wrong type or value
// out of range: config::ConfigError naming the key and the file). Implemented in
// server/cli/demo.cc, which is part of magnav_server (where server/config's strict reader lives).
#include <string>

#include "server/config/strict_json.h"
#include "server/demo/demo_options.h"

namespace magnav::demo {

void read_evaluation_options(config::StrictObject obj, EvaluationOptions& out, bool suite);
void read_demo_options(config::StrictObject obj, DemoOptions& out);
void read_tour_options(config::StrictObject obj, TourOptions& out);
ExperimentConfig parse_experiment_config(const nlohmann::json& root, const std::string& source);
ExperimentConfig load_experiment_config(const std::string& path);

// Default location, relative to the project root (the working directory of `magnav`).
inline constexpr const char* kDefaultDemoConfigPath = "config/demo/demo.json";

}  // namespace magnav::demo

#include "nav/options.h"

namespace magnav::demo {

// What both subcommands load: the navigation options (config/magnav.json, shared by every
// method), the scenarios directory and the experiment config. A default path that does not exist
// falls back to the compiled defaults (with a note on stderr); an explicit one must exist.
struct LoadedConfigs {
  nav::NavOptions nav;
  std::string scenarios_dir = "config/scenarios";
  ExperimentConfig experiment;
  std::string magnav_config_path;  // empty: compiled defaults
  std::string demo_config_path;    // empty: compiled defaults
};
LoadedConfigs load_configs(const std::string& magnav_config_path, bool magnav_explicit,
                           const std::string& demo_config_path, bool demo_explicit);

}  // namespace magnav::demo

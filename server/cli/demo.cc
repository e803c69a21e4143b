// magnav demo: the paper's Table 2 from the command line. Teach on day 0, repeat on the repeat
// day with every method on the same maps, gains and seeds, evaluate from ground truth.
// Also holds the strict reader of config/demo/demo.json (server/demo/demo_config.h).
#include <cstdio>
#include <exception>
#include <filesystem>
#include <functional>
#include <optional>
#include <stdexcept>
#include <string>

#include "server/cli/commands.h"
#include "server/config/config.h"
#include "server/demo/batch.h"
#include "server/demo/demo_config.h"
#include "server/demo/progress.h"
#include "server/demo/report.h"
#include "server/demo/run_store.h"
#include "server/demo/suite.h"
#include "server/drivers/sim/simulator.h"

namespace magnav::demo {

void read_evaluation_options(config::StrictObject o, EvaluationOptions& e, bool suite) {
  o.number("left_path_limit_meters", e.left_path_limit_meters, 0.01, 1000.0);
  o.number("timeout_factor", e.timeout_factor, 1.0, 1000.0);
  o.number("timeout_margin_seconds", e.timeout_margin_seconds, 0.0, 1e6);
  o.number("completion_tolerance_meters", e.completion_tolerance_meters, 0.0, 1000.0);
  o.number("stall_timeout_seconds", e.stall_timeout_seconds, 1.0, 1e6);
  o.number("stall_distance_meters", e.stall_distance_meters, 0.0, 100.0);
  o.number("sample_rate_hz", e.sample_rate_hz, 0.0, 1000.0);
  if (suite) o.number("min_taught_fraction", e.min_taught_fraction, 0.0, 1.0);  // demo --suite only
  o.finish();
}

namespace {
void read_seed(config::StrictObject& o, const char* key, std::uint64_t& out) {
  int v = static_cast<int>(out);
  o.integer(key, v, 0, 1000000000);
  out = static_cast<std::uint64_t>(v);
}
void check_methods(config::StrictObject& o, const char* key, const std::vector<std::string>& names) {
  for (const auto& n : names) {
    nav::Method m;
    if (!nav::parse_method(n, &m)) o.fail(key, "unknown method '" + n + "'");
  }
}
}  // namespace

void read_demo_options(config::StrictObject o, DemoOptions& d) {
  o.string("scenario", d.scenario);
  o.integer("repeat_day", d.repeat_day, -1, 10000);
  o.integer("seeds", d.seeds, 1, 100000);
  read_seed(o, "first_seed", d.first_seed);
  o.strings("methods", d.methods);
  check_methods(o, "methods", d.methods);
  o.strings("extension_methods", d.extension_methods);
  check_methods(o, "extension_methods", d.extension_methods);
  o.number("teach_max_duration_seconds", d.teach_max_duration_seconds, 1.0, 1e6);
  read_evaluation_options(o.child("evaluation"), d.evaluation, true);
  o.finish();
}

void read_tour_options(config::StrictObject o, TourOptions& t) {
  o.string("scenario", t.scenario);
  o.integer("runs", t.runs, 1, 100000);
  read_seed(o, "first_seed", t.first_seed);
  o.integer("day", t.day, -1, 10000);
  o.string("method", t.method);
  check_methods(o, "method", {t.method});
  o.number("teach_max_duration_seconds", t.teach_max_duration_seconds, 1.0, 1e6);
  read_evaluation_options(o.child("evaluation"), t.evaluation, false);
  o.finish();
}

ExperimentConfig parse_experiment_config(const nlohmann::json& root, const std::string& source) {
  ExperimentConfig c;
  config::StrictObject o(root, "", source);
  o.integer("threads", c.threads, 0, 4096);
  read_demo_options(o.child("demo"), c.demo);
  read_tour_options(o.child("tour"), c.tour);
  o.finish();
  return c;
}

ExperimentConfig load_experiment_config(const std::string& path) {
  return parse_experiment_config(config::parse_json_file(path), path);
}

LoadedConfigs load_configs(const std::string& magnav_path, bool magnav_explicit,
                           const std::string& demo_path, bool demo_explicit) {
  LoadedConfigs out;
  if (magnav_explicit || std::filesystem::exists(magnav_path)) {
    const config::Config c = config::load_config_file(magnav_path);
    out.nav = c.nav;
    out.scenarios_dir = c.server.scenarios_dir;
    out.magnav_config_path = magnav_path;
  } else {
    std::fprintf(stderr, "note: %s not found, using the compiled defaults\n", magnav_path.c_str());
  }
  if (demo_explicit || std::filesystem::exists(demo_path)) {
    out.experiment = load_experiment_config(demo_path);
    out.demo_config_path = demo_path;
  } else {
    std::fprintf(stderr, "note: %s not found, using the compiled defaults\n", demo_path.c_str());
  }
  return out;
}

}  // namespace magnav::demo

namespace magnav::cli {

namespace {

constexpr const char* kDemoUsage =
    "usage: magnav demo [--scenario NAME|FILE] [--seeds N] [--first-seed S] [--json FILE]\n"
    "                   [--csv-dir DIR] [--db FILE] [--threads N] [--methods a,b,...]\n"
    "                   [--config FILE] [--demo-config FILE] [--quiet]\n"
    "       magnav demo --suite DIR [--courses a,b,...] [--seeds N] [--methods ...] [--json FILE]\n\n"
    "Teach on day 0, then repeat on the repeat day (config demo.repeat_day; -1 = the scenario's, campus: 3) with every method\n"
    "(dcs, mnpc, magnetic, geometric, odometry; extensions dcs_hysteresis, dcs_recovery reported\n"
    "separately) on "
    "the same maps, gains and seeds. Prints the paper's Table 2 from ground truth.\n"
    "  --scenario   a name in the scenarios dir (campus) or a path to a scenario file\n"
    "  --seeds N    experiments (each: teach + one repeat per method), seeds S..S+N-1\n"
    "  --first-seed S  the first seed (default from the demo config; 1)\n"
    "  --methods a,b   the methods to repeat with (default: the paper's five, then the extensions)\n"
    "  --json FILE  the whole report; --csv-dir DIR per-run time series and maps\n"
    "  --db FILE    store runs, samples and transitions in the SQLite database\n"
    "  --threads N  worker threads, 0 = all cores (results do not depend on it)\n"
    "  --suite DIR  instead of --scenario: every course DIR/*.json in turn (sorted), a line per\n"
    "               course on stderr, then per course and per method over the set: completion,\n"
    "               mean and p95 lateral error of completed runs (tests/sim/courses/suite/)\n"
    "  --courses a,b  with --suite: only these courses (file stems)\n"
    "  --config FILE       navigation options (default config/magnav.json)\n"
    "  --demo-config FILE  experiment options (default config/demo/demo.json)\n"
    "  --quiet      no progress lines or bar, only the tables\n"
    "On a terminal a progress bar with the ETA is redrawn in place; otherwise a line per run.\n"
    "exit status: 0 all runs evaluated, 1 some run could not be evaluated, 2 bad usage/config\n";

std::vector<std::string> split_commas(const std::string& s) {
  std::vector<std::string> out;
  std::size_t start = 0;
  while (start <= s.size()) {
    const std::size_t comma = s.find(',', start);
    const std::string part = s.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
    if (!part.empty()) out.push_back(part);
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  return out;
}


}  // namespace

namespace {

// `demo --suite DIR`: every course is loaded and checked before any runs.
int run_suite_command(const std::string& dir, const std::string& courses, const std::string& json_path,
                      const demo::LoadedConfigs& cfg, const demo::DemoOptions& options, bool quiet) {
  std::vector<std::string> files;
  std::vector<std::shared_ptr<const sim::Scenario>> worlds;
  try {
    files = demo::suite_course_files(dir, split_commas(courses));
    for (const auto& f : files) {
      auto w = sim::load_scenario_file(f);
      if (auto err = sim::check_against_nav(sim::scenario_info(*w), cfg.nav)) throw std::runtime_error(f + ": " + *err);
      worlds.push_back(std::move(w));
    }
    demo::prepare_output_file(json_path);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "magnav demo: %s\n", e.what());
    return 2;
  }
  demo::BatchControl control;
  control.threads = cfg.experiment.threads;
  demo::SuiteReport report;
  try {
    report = demo::run_suite(dir, files, worlds, cfg.nav, options, control,
                             [&](const demo::SuiteReport& r, const demo::SuiteCourse& c) {
                               if (quiet) return;
                               std::fprintf(stderr, "%zu/%zu %s", r.courses.size(), files.size(),
                                            demo::format_suite_course_line(r, c).c_str());
                             });
  } catch (const std::exception& e) {
    std::fprintf(stderr, "magnav demo: %s\n", e.what());
    return 1;
  }
  std::printf("%s", demo::format_suite_table(report).c_str());
  std::fflush(stdout);
  std::vector<std::function<void()>> outputs;
  if (!json_path.empty()) outputs.emplace_back([&] { demo::write_text_file(json_path, demo::to_json(report).dump(1) + "\n"); });
  const bool written = write_outputs("demo", outputs);
  return report.errors.empty() && written ? 0 : 1;
}

}  // namespace

namespace {

// The command line of `magnav demo`.
struct DemoArgs {
  std::string scenario, json_path, csv_dir, db_path, methods, suite, courses;
  std::string config_path = "config/magnav.json", demo_config_path = demo::kDefaultDemoConfigPath;
  bool config_explicit = false, demo_config_explicit = false, quiet = false;
  long long seeds = -1, first_seed = -1, threads = -1;
};

// The arguments into *out; the exit status to stop with, or nullopt.
std::optional<int> parse_demo_args(const Args& args, DemoArgs* out) {
  DemoArgs& d = *out;
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    auto value = [&](std::string* into) {
      if (i + 1 >= args.size()) return false;
      *into = args[++i];
      return true;
    };
    std::string v;
    if (a == "--help" || a == "-h") {
      std::printf("%s", kDemoUsage);
      return 0;
    } else if (a == "--scenario" && value(&d.scenario)) {
    } else if (a == "--suite" && value(&d.suite)) {
    } else if (a == "--courses" && value(&d.courses)) {
    } else if (a == "--json" && value(&d.json_path)) {
    } else if (a == "--csv-dir" && value(&d.csv_dir)) {
    } else if (a == "--db" && value(&d.db_path)) {
    } else if (a == "--methods" && value(&d.methods)) {
    } else if (a == "--config" && value(&d.config_path)) {
      d.config_explicit = true;
    } else if (a == "--demo-config" && value(&d.demo_config_path)) {
      d.demo_config_explicit = true;
    } else if (a == "--quiet") {
      d.quiet = true;
    } else if (a == "--seeds" && value(&v) && parse_int_argument(v, 1, 100000, &d.seeds)) {
    } else if (a == "--first-seed" && value(&v) && parse_int_argument(v, 0, 1000000000, &d.first_seed)) {
    } else if (a == "--threads" && value(&v) && parse_int_argument(v, 0, 4096, &d.threads)) {
    } else {
      std::fprintf(stderr, "magnav demo: bad or incomplete argument '%s'\n%s", a.c_str(), kDemoUsage);
      return 2;
    }
  }
  return std::nullopt;
}

// The configs with the command line's overrides (throws on a bad value or combination).
demo::DemoOptions demo_options(const DemoArgs& d, demo::LoadedConfigs* cfg) {
  demo::DemoOptions options = cfg->experiment.demo;
  if (!d.scenario.empty()) options.scenario = d.scenario;
  if (d.seeds > 0) options.seeds = static_cast<int>(d.seeds);
  if (d.first_seed >= 0) options.first_seed = static_cast<std::uint64_t>(d.first_seed);
  if (!d.methods.empty()) {
    options.methods.clear();
    options.extension_methods.clear();
    for (const auto& m : split_commas(d.methods)) {
      const bool extension = m == "dcs_hysteresis" || m == "dcs_recovery";
      (extension ? options.extension_methods : options.methods).push_back(m);
    }
  }
  demo::parse_methods(options.methods);
  demo::parse_methods(options.extension_methods);
  if (d.threads >= 0) cfg->experiment.threads = static_cast<int>(d.threads);
  if (!d.suite.empty() || !d.courses.empty()) {
    if (d.suite.empty()) throw std::invalid_argument("--courses needs --suite");
    if (!d.scenario.empty() || !d.csv_dir.empty() || !d.db_path.empty())
      throw std::invalid_argument("--suite does not combine with --scenario, --csv-dir or --db");
  }
  return options;
}

// The table printed; then the JSON report, the CSV files and the database, each on its own.
int print_and_write(const DemoArgs& d, const demo::DemoReport& report, demo::RunStore* store) {
  std::printf("%s", demo::format_demo_table(report).c_str());
  std::fflush(stdout);
  std::vector<std::function<void()>> outputs;
  if (!d.json_path.empty()) outputs.emplace_back([&] { demo::write_text_file(d.json_path, demo::to_json(report).dump(2) + "\n"); });
  if (!d.csv_dir.empty()) outputs.emplace_back([&] { demo::write_demo_csv(report, d.csv_dir); });
  if (store) outputs.emplace_back([&] { std::printf("%s\n", store->store_demo(report).c_str()); });
  const bool written = write_outputs("demo", outputs);
  return report.errors.empty() && written ? 0 : 1;
}

}  // namespace

int run_demo(const Args& args) {
  DemoArgs d;
  if (auto rc = parse_demo_args(args, &d)) return *rc;
  demo::LoadedConfigs cfg;
  demo::DemoOptions options;
  std::shared_ptr<const sim::Scenario> world;
  std::string scenario_path;
  std::unique_ptr<demo::RunStore> store;
  try {
    cfg = demo::load_configs(d.config_path, d.config_explicit, d.demo_config_path, d.demo_config_explicit);
    options = demo_options(d, &cfg);
    if (!d.suite.empty()) return run_suite_command(d.suite, d.courses, d.json_path, cfg, options, d.quiet);
    scenario_path = sim::resolve_scenario(options.scenario, cfg.scenarios_dir);
    world = sim::load_scenario_file(scenario_path);
    if (auto err = sim::check_against_nav(sim::scenario_info(*world), cfg.nav))
      throw std::runtime_error(scenario_path + ": " + *err);
    demo::prepare_output_file(d.json_path);
    demo::prepare_output_dir(d.csv_dir);
    if (!d.db_path.empty()) store = demo::open_run_store(d.db_path);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "magnav demo: %s\n", e.what());
    return 2;
  }
  demo::BatchControl control;
  control.threads = cfg.experiment.threads;
  control.keep_samples = !d.csv_dir.empty() || store != nullptr;
  control.progress_tty = demo::stdout_is_tty();
  control.quiet = d.quiet;
  demo::DemoReport report;
  try {
    report = demo::run_demo_batch(world, options.scenario, scenario_path, cfg.nav, options, control);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "magnav demo: %s\n", e.what());
    return 1;
  }
  return print_and_write(d, report, store.get());
}

}  // namespace magnav::cli

// magnav tour: guided tours among pedestrians (the paper's ROBOMEC2013 demonstration): one map
// taught on day 0, then `runs` tours with one method (dcs), each with its own seed.
#include <cstdio>
#include <exception>
#include <functional>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "server/cli/commands.h"
#include "server/demo/batch.h"
#include "server/demo/demo_config.h"
#include "server/demo/progress.h"
#include "server/demo/report.h"
#include "server/demo/run_store.h"
#include "server/drivers/sim/simulator.h"

namespace magnav::cli {

namespace {

constexpr const char* kTourUsage =
    "usage: magnav tour [--runs N] [--seed S] [--scenario NAME|FILE] [--json FILE]\n"
    "                   [--csv-dir DIR] [--db FILE] [--threads N] [--method M]\n"
    "                   [--config FILE] [--demo-config FILE] [--quiet]\n\n"
    "Teaches the tour route once (seed S, day 0), then makes N guided tours among pedestrians\n"
    "(seeds S+1..S+N) with tour.method (dcs_recovery, the best on the hold-out suite; --method dcs\n"
    "for the paper's). Per run: outcome, mean/max lateral error, obstacle stops, minimum\n"
    "clearance to any pedestrian; then 'completed K/N'. Defaults from config/demo/demo.json (tour).\n"
    "  --runs N      guided tours after the teach run (default from the demo config)\n"
    "  --seed S      the teach run's seed; tour k uses S+k\n"
    "  --scenario S  a name in the scenarios dir (tour) or a path to a scenario file\n"
    "  --method M    the method the tours drive with (dcs, mnpc, ... as in demo)\n"
    "  --json FILE   the whole report; --csv-dir DIR per-run time series and maps\n"
    "  --db FILE     store runs, samples and transitions in the SQLite database\n"
    "  --threads N   worker threads, 0 = all cores (results do not depend on it)\n"
    "  --config FILE       navigation options (default config/magnav.json)\n"
    "  --demo-config FILE  experiment options (default config/demo/demo.json)\n"
    "  --quiet       no progress lines or bar, only the tables\n"
    "On a terminal a progress bar with the ETA is redrawn in place; otherwise a line per run.\n"
    "exit status: 0 all runs evaluated, 1 some run could not be evaluated, 2 bad usage/config\n";


}  // namespace

namespace {

// The command line of `magnav tour`.
struct TourArgs {
  std::string scenario, json_path, csv_dir, db_path, method;
  std::string config_path = "config/magnav.json", demo_config_path = demo::kDefaultDemoConfigPath;
  bool config_explicit = false, demo_config_explicit = false, quiet = false;
  long long runs = -1, seed = -1, threads = -1;
};

// The arguments into *out; the exit status to stop with, or nullopt.
std::optional<int> parse_tour_args(const Args& args, TourArgs* out) {
  TourArgs& d = *out;
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    auto value = [&](std::string* into) {
      if (i + 1 >= args.size()) return false;
      *into = args[++i];
      return true;
    };
    std::string v;
    if (a == "--help" || a == "-h") {
      std::printf("%s", kTourUsage);
      return 0;
    } else if (a == "--scenario" && value(&d.scenario)) {
    } else if (a == "--json" && value(&d.json_path)) {
    } else if (a == "--csv-dir" && value(&d.csv_dir)) {
    } else if (a == "--db" && value(&d.db_path)) {
    } else if (a == "--method" && value(&d.method)) {
    } else if (a == "--config" && value(&d.config_path)) {
      d.config_explicit = true;
    } else if (a == "--demo-config" && value(&d.demo_config_path)) {
      d.demo_config_explicit = true;
    } else if (a == "--quiet") {
      d.quiet = true;
    } else if (a == "--runs" && value(&v) && parse_int_argument(v, 1, 100000, &d.runs)) {
    } else if (a == "--seed" && value(&v) && parse_int_argument(v, 0, 1000000000, &d.seed)) {
    } else if (a == "--threads" && value(&v) && parse_int_argument(v, 0, 4096, &d.threads)) {
    } else {
      std::fprintf(stderr, "magnav tour: bad or incomplete argument '%s'\n%s", a.c_str(), kTourUsage);
      return 2;
    }
  }
  return std::nullopt;
}

// The table printed; then the JSON report, the CSV files and the database, each on its own.
int print_and_write(const TourArgs& d, const demo::TourReport& report, demo::RunStore* store) {
  std::printf("%s", demo::format_tour_table(report).c_str());
  std::fflush(stdout);
  std::vector<std::function<void()>> outputs;
  if (!d.json_path.empty()) outputs.emplace_back([&] { demo::write_text_file(d.json_path, demo::to_json(report).dump(2) + "\n"); });
  if (!d.csv_dir.empty()) outputs.emplace_back([&] { demo::write_tour_csv(report, d.csv_dir); });
  if (store) outputs.emplace_back([&] { std::printf("%s\n", store->store_tour(report).c_str()); });
  const bool written = write_outputs("tour", outputs);
  return report.errors.empty() && written ? 0 : 1;
}

}  // namespace

int run_tour(const Args& args) {
  TourArgs d;
  if (auto rc = parse_tour_args(args, &d)) return *rc;
  demo::LoadedConfigs cfg;
  demo::TourOptions options;
  std::shared_ptr<const sim::Scenario> world;
  std::string scenario_path;
  std::unique_ptr<demo::RunStore> store;
  try {
    cfg = demo::load_configs(d.config_path, d.config_explicit, d.demo_config_path, d.demo_config_explicit);
    options = cfg.experiment.tour;
    if (!d.scenario.empty()) options.scenario = d.scenario;
    if (d.runs > 0) options.runs = static_cast<int>(d.runs);
    if (d.seed >= 0) options.first_seed = static_cast<std::uint64_t>(d.seed);
    if (!d.method.empty()) options.method = d.method;
    demo::parse_methods({options.method});
    if (d.threads >= 0) cfg.experiment.threads = static_cast<int>(d.threads);
    scenario_path = sim::resolve_scenario(options.scenario, cfg.scenarios_dir);
    world = sim::load_scenario_file(scenario_path);
    if (auto err = sim::check_against_nav(sim::scenario_info(*world), cfg.nav))
      throw std::runtime_error(scenario_path + ": " + *err);
    demo::prepare_output_file(d.json_path);
    demo::prepare_output_dir(d.csv_dir);
    if (!d.db_path.empty()) store = demo::open_run_store(d.db_path);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "magnav tour: %s\n", e.what());
    return 2;
  }
  demo::BatchControl control;
  control.threads = cfg.experiment.threads;
  control.keep_samples = !d.csv_dir.empty() || store != nullptr;
  control.progress_tty = demo::stdout_is_tty();
  control.quiet = d.quiet;
  demo::TourReport report;
  try {
    report = demo::run_tour_batch(world, options.scenario, scenario_path, cfg.nav, options, control);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "magnav tour: %s\n", e.what());
    return 1;
  }
  return print_and_write(d, report, store.get());
}

}  // namespace magnav::cli

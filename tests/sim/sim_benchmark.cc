// Real-time factor of simulator + navigation core (tour, dcs, 40 Hz LIDAR) on one core, and the
// cost of one 1081-beam scan; both with every error source on (the default), in the clean world
// and with one source at a time. After the runs a table gives each source's cost: its CPU
// microseconds per 40 Hz cycle above the clean world's. Run: build/bench/sim_benchmark
// (pin it: taskset -c 0; `--benchmark_filter=TourSimPlusCore/` for the table alone).
#include <benchmark/benchmark.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <string>
#include <vector>

#include "server/drivers/sim/geometry.h"
#include "server/drivers/sim/scenario.h"
#include "tests/sim/repeat_run.h"

namespace magnav::sim {
namespace {

std::shared_ptr<const Scenario> tour() {
  static auto sc = load_scenario_file(std::string(MAGNAV_SOURCE_DIR) + "/config/scenarios/tour.json");
  return sc;
}

const TeachResult& tour_teach() {
  static TeachResult t = run_teach(tour(), nav::NavOptions{}, 1);
  return t;
}

// The error sources of server/drivers/sim/README.md ("Realism"), to switch on one at a time.
enum Sources {
  kAll,        // the default: every source at its justified value
  kClean,      // realism "clean": none
  kFootprint,  // beam divergence + mixed pixels (two more fans per scan)
  kIncidence,  // incidence-dependent range noise (with the footprint it is computed from)
  kSkew,       // motion skew over the sweep
  kSurfaces,   // hedge / glass / dark surfaces
  kBicycles,   // magnetic moments of parked bicycles
  kOwnField,   // motor currents and temperature drift at the magnetometer
  kSlip,       // traction slip
  kTerrain,    // terrain: roughness and features tilt the robot, magnetometer tilt, ground strikes
  kActuation,  // command latency + the wheels' first-order velocity lag
  kFacades,    // columns on every building edge (more segments to cast)
  kSourceCount
};
const char* const kSourceNames[kSourceCount] = {
    "every source", "clean", "footprint (divergence + mixed pixels)", "footprint + incidence",
    "motion skew", "surfaces (hedge, glass, dark)", "bicycles' magnetics",
    "motor current + temperature", "traction slip", "terrain", "actuation (latency + lag)",
    "facade columns"};

std::shared_ptr<const Scenario> with_sources(const std::shared_ptr<const Scenario>& base, int which) {
  if (which == kAll) return base;
  auto s = std::make_shared<Scenario>(*base);
  apply_clean_defaults(*s);
  for (auto& g : s->bicycle_groups) g.induced_moment_am2 = g.permanent_moment_am2 = 0;
  const Scenario& b = *base;
  switch (which) {
    case kFootprint:
      s->lidar.beam_divergence_rad = b.lidar.beam_divergence_rad;
      s->lidar.mixed_pixel_max_separation_m = b.lidar.mixed_pixel_max_separation_m;
      break;
    case kIncidence:  // needs the footprint's size: the footprint's cost plus its own
      s->lidar.incidence_noise = b.lidar.incidence_noise;
      s->lidar.beam_divergence_rad = b.lidar.beam_divergence_rad;
      s->lidar.mixed_pixel_max_separation_m = b.lidar.mixed_pixel_max_separation_m;
      break;
    case kSkew: s->lidar.sweep_period_s = b.lidar.sweep_period_s; break;
    case kSurfaces: s->lidar.surface_effects = b.lidar.surface_effects; break;
    case kBicycles: s->bicycle_groups = b.bicycle_groups; break;
    case kOwnField:
      s->magnetometer.motor_coupling_gauss_per_ampere = b.magnetometer.motor_coupling_gauss_per_ampere;
      s->magnetometer.bz_temperature_coefficient_gauss_per_kelvin =
          b.magnetometer.bz_temperature_coefficient_gauss_per_kelvin;
      break;
    case kSlip: s->robot.slip_stiffness = b.robot.slip_stiffness; break;
    case kTerrain:
      s->terrain = b.terrain;
      s->magnetometer.tilt_effects = b.magnetometer.tilt_effects;
      s->lidar.ground_strikes = b.lidar.ground_strikes;
      break;
    case kActuation:
      s->robot.command_latency_s = b.robot.command_latency_s;
      s->robot.velocity_time_constant_s = b.robot.velocity_time_constant_s;
      break;
    case kFacades: s->facades = b.facades; break;
    default: break;
  }
  return s;
}

// The repeat day on `tour` (pedestrians, truck): the simulator at the start of the taught route
// and a navigation core on the taught map (taught in the default world).
struct TourRepeat {
  explicit TourRepeat(int sources = kAll)
      : sim(with_sources(tour(), sources), repeat_day()), core(nav::NavOptions{}) {
    sim.set_reference_trajectory(tour_teach().true_trajectory);
    sim.reset_pose(sim.start_pose());
    core.set_route(std::make_shared<nav::RouteMap>(tour_teach().map));
  }
  static SimOptions repeat_day() {
    SimOptions so;
    so.day = scenario_info(*tour()).repeat_day;
    return so;
  }
  Simulator sim;
  nav::NavigationCore core;
};

// Sim + core for 60 simulated seconds per iteration, repeat day (pedestrians, truck); the
// argument selects the error sources (Sources).
void sim_plus_core(benchmark::State& state, int sources, nav::Method method) {
  TourRepeat run(sources);
  run.core.set_method(method);
  Simulator& sim = run.sim;
  nav::NavigationCore& core = run.core;
  nav::SensorFrame frame;
  nav::Command cmd;
  double simulated = 0;
  for (auto _ : state) {
    for (int i = 0; i < 2400; ++i) {
      sim.cycle(cmd, &frame);
      cmd = core.step(frame).command;
    }
    simulated += 2400 * sim.period_s();
    if (core.step(frame).done) {
      sim.reset_pose(sim.start_pose());
      core.start(sim.time_s());
    }
  }
  state.counters["real_time_factor"] =
      benchmark::Counter(simulated, benchmark::Counter::kIsRate);
}
void BM_TourSimPlusCore(benchmark::State& state) {
  sim_plus_core(state, static_cast<int>(state.range(0)), nav::Method::kDcs);
}
// The same with the extension `dcs_recovery` driving (the default of `serve` and `tour`): its
// moving-returns filter and compass bias run every scan.
void BM_TourSimPlusCoreDcsRecovery(benchmark::State& state) {
  sim_plus_core(state, kAll, nav::Method::kDcsRecovery);
}
BENCHMARK(BM_TourSimPlusCoreDcsRecovery)->Unit(benchmark::kMillisecond)->MinTime(3.0);
BENCHMARK(BM_TourSimPlusCore)
    ->ArgName("sources")
    ->Arg(kAll)
    ->Arg(kClean)
    ->Arg(kFootprint)
    ->Arg(kIncidence)
    ->Arg(kSkew)
    ->Arg(kSurfaces)
    ->Arg(kBicycles)
    ->Arg(kOwnField)
    ->Arg(kSlip)
    ->Arg(kTerrain)
    ->Arg(kActuation)
    ->Arg(kFacades)
    ->Unit(benchmark::kMillisecond)
    ->MinTime(3.0);

// The same loop with the navigation core's steps timed separately (steady_clock around each
// step): its share of the time and its cost per 40 Hz cycle.
void BM_TourSimPlusCoreSplit(benchmark::State& state) {
  TourRepeat run;
  Simulator& sim = run.sim;
  nav::NavigationCore& core = run.core;
  nav::SensorFrame frame;
  nav::Command cmd;
  double simulated = 0, core_s = 0, total_s = 0;
  std::int64_t cycles = 0;
  using Clock = std::chrono::steady_clock;
  for (auto _ : state) {
    const auto t0 = Clock::now();
    for (int i = 0; i < 2400; ++i) {
      sim.cycle(cmd, &frame);
      const auto c0 = Clock::now();
      cmd = core.step(frame).command;
      core_s += std::chrono::duration<double>(Clock::now() - c0).count();
    }
    total_s += std::chrono::duration<double>(Clock::now() - t0).count();
    cycles += 2400;
    simulated += 2400 * sim.period_s();
    if (core.step(frame).done) {
      sim.reset_pose(sim.start_pose());
      core.start(sim.time_s());
    }
  }
  state.counters["real_time_factor"] = benchmark::Counter(simulated, benchmark::Counter::kIsRate);
  state.counters["core_share"] = total_s > 0 ? core_s / total_s : 0.0;
  state.counters["core_us_per_cycle"] = cycles > 0 ? 1e6 * core_s / static_cast<double>(cycles) : 0.0;
  state.counters["sim_us_per_cycle"] =
      cycles > 0 ? 1e6 * (total_s - core_s) / static_cast<double>(cycles) : 0.0;
}
BENCHMARK(BM_TourSimPlusCoreSplit)->Unit(benchmark::kMillisecond)->MinTime(3.0);

// The simulator alone (what the teach driver loop costs).
void BM_TourSimOnly(benchmark::State& state) {
  const auto sc = tour();
  SimOptions so;
  so.day = scenario_info(*sc).repeat_day;
  Simulator sim(sc, so);
  TeachDriver driver(sc, 1);
  nav::SensorFrame frame;
  double simulated = 0;
  for (auto _ : state) {
    for (int i = 0; i < 2400; ++i) sim.cycle(driver.command(*sim.truth()), &frame);
    simulated += 2400 * sim.period_s();
  }
  state.counters["real_time_factor"] = benchmark::Counter(simulated, benchmark::Counter::kIsRate);
}
BENCHMARK(BM_TourSimOnly)->Unit(benchmark::kMillisecond)->MinTime(2.0);

// One cycle = one 1081-beam scan (721 usable beams, one angular sweep of the static geometry)
// + odometry + magnetometer, at a fixed place on each scenario: the sweep and the per-beam range
// noise are about half each.
void BM_ScanCycle(benchmark::State& state, const char* name, double along) {
  auto sc = with_sources(
      load_scenario_file(std::string(MAGNAV_SOURCE_DIR) + "/config/scenarios/" + name + ".json"),
      static_cast<int>(state.range(0)));
  Simulator sim(sc, {});
  PathLine line(sc->desired_path);
  const Vec2 p = line.point(along);
  sim.reset_pose({p.x(), p.y(), line.heading(along)});
  nav::SensorFrame frame;
  for (auto _ : state) {
    sim.cycle({}, &frame);
    benchmark::DoNotOptimize(frame.scan->ranges_m.data());
  }
}
// Standing still: the motion skew costs nothing here (see BM_TourSimPlusCore for it).
BENCHMARK_CAPTURE(BM_ScanCycle, campus_buildings, "campus", 100.0)
    ->ArgName("sources")
    ->Arg(kAll)
    ->Arg(kClean)
    ->Arg(kFootprint)
    ->Arg(kIncidence)
    ->Arg(kSurfaces)
    ->Arg(kTerrain)
    ->Arg(kFacades)
    ->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_ScanCycle, campus_plaza, "campus", 250.0)
    ->ArgName("sources")->Arg(kAll)->Arg(kClean)->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_ScanCycle, tour_square, "tour", 465.0)
    ->ArgName("sources")->Arg(kAll)->Arg(kClean)->Unit(benchmark::kMicrosecond);

// The console output, then a table of the sources' costs from the runs of BM_TourSimPlusCore
// and BM_ScanCycle/campus_buildings: per source its real-time factor, its CPU microseconds per
// cycle and how many of them it adds to the clean world's (sources:1) of the same run.
class SourceCostReporter : public benchmark::ConsoleReporter {
 public:
  SourceCostReporter() : ConsoleReporter(OO_None) {}
  void ReportRuns(const std::vector<Run>& runs) override {
    ConsoleReporter::ReportRuns(runs);
    for (const Run& r : runs) {
      if (r.error_occurred || r.run_type != Run::RT_Iteration) continue;
      const std::string name = r.benchmark_name();
      const int source = source_of(name);
      if (source < 0) continue;
      if (name.rfind("BM_TourSimPlusCore/", 0) == 0) {
        // The rate is per CPU second: CPU microseconds per control cycle = period / factor.
        const auto rtf = r.counters.find("real_time_factor");
        const double period_us = 1e6 / SimOptions{}.control_rate_hz;
        if (rtf != r.counters.end() && rtf->second.value > 0)
          loop_[source] = {rtf->second.value, period_us / rtf->second.value};
      } else if (name.rfind("BM_ScanCycle/campus_buildings/", 0) == 0) {
        scan_us_[source] = r.GetAdjustedCPUTime();  // the benchmark's unit: microseconds
      }
    }
  }
  void Finalize() override {
    ConsoleReporter::Finalize();
    if (loop_.empty() && scan_us_.empty()) return;
    const auto clean = loop_.find(kClean);
    const auto clean_scan = scan_us_.find(kClean);
    std::printf("\nCost of each error source (CPU time; + = above the clean world, sources:1):\n");
    std::printf("%-2s %-38s %10s %12s %12s %12s %12s\n", "#", "sources", "RTF", "us/cycle", "+us/cycle",
                "scan us", "+scan us");
    for (int k = 0; k < kSourceCount; ++k) {
      const auto l = loop_.find(k);
      const auto sc = scan_us_.find(k);
      if (l == loop_.end() && sc == scan_us_.end()) continue;
      std::printf("%-2d %-38s", k, kSourceNames[k]);
      if (l != loop_.end()) {
        std::printf(" %9.0fx %12.2f", l->second.rtf, l->second.us);
        if (clean != loop_.end()) std::printf(" %+12.2f", l->second.us - clean->second.us);
        else std::printf(" %12s", "-");
      } else {
        std::printf(" %10s %12s %12s", "-", "-", "-");
      }
      if (sc != scan_us_.end()) {
        std::printf(" %12.2f", sc->second);
        if (clean_scan != scan_us_.end()) std::printf(" %+12.2f", sc->second - clean_scan->second);
        else std::printf(" %12s", "-");
      }
      std::printf("\n");
    }
    std::fflush(stdout);
  }

 private:
  // N of ".../sources:N[/...]", -1 without one.
  static int source_of(const std::string& name) {
    const auto at = name.find("/sources:");
    if (at == std::string::npos) return -1;
    const int k = std::atoi(name.c_str() + at + 9);
    return k >= 0 && k < kSourceCount ? k : -1;
  }
  struct Loop {
    double rtf = 0, us = 0;
  };
  std::map<int, Loop> loop_;
  std::map<int, double> scan_us_;
};

}  // namespace
}  // namespace magnav::sim

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  magnav::sim::SourceCostReporter reporter;
  benchmark::RunSpecifiedBenchmarks(&reporter);
  benchmark::Shutdown();
  return 0;
}

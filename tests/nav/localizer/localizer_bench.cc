// Cost of the localizer per control cycle on a 10 km map: predict alone (most cycles) and
// predict + magnetic update (every min_motion_for_update_meters of travel).
#include <benchmark/benchmark.h>

#include <random>
#include <vector>

#include "nav/localizer.h"
#include "tests/nav/localizer/synthetic_route.h"

namespace magnav::nav {
namespace {

// The readings are precomputed (every 5 mm from 5 km to 10 km) so that only the localizer is
// timed.
struct Fixture {
  Fixture() : rng(3), field(testing::make_field(10000.0, rng)),
              map(testing::make_map(field, 10000.0, 1.0, 0.001, rng)) {
    for (double s = 0.0; s < 5000.0; s += 0.005) bz.push_back(field.bz(5000.0 + s));
  }
  double reading(double s) const {
    return bz[static_cast<std::size_t>((s - 5000.0) / 0.005) % bz.size()];
  }
  std::mt19937_64 rng;
  testing::SyntheticField field;
  RouteMap map;
  std::vector<double> bz;
};

const Fixture& fixture() {
  static const Fixture f;
  return f;
}

// One 40 Hz cycle at 0.6 m/s: predict + update_magnetic (the update runs every ~7th cycle).
void BM_LocalizerCycle(benchmark::State& state) {
  const Fixture& f = fixture();
  Localizer loc(LocalizerOptions{});
  loc.reset(&f.map, 5000.0, 0.0);
  double s = 5000.0;
  for (auto _ : state) {
    s += 0.015;
    if (s > 9900.0) {
      s = 5000.0;
      loc.reset(&f.map, s, 0.0);
    }
    loc.predict(0.015, 0.0);
    loc.update_magnetic(f.reading(s), 0.0);
    benchmark::DoNotOptimize(loc.estimate().d_m);
  }
}
BENCHMARK(BM_LocalizerCycle)->Repetitions(5)->ReportAggregatesOnly(true);

// The worst cycle: a magnetic update every call.
void BM_LocalizerUpdateEveryCycle(benchmark::State& state) {
  const Fixture& f = fixture();
  Localizer loc(LocalizerOptions{});
  loc.reset(&f.map, 5000.0, 0.0);
  double s = 5000.0;
  for (auto _ : state) {
    s += 0.1;
    if (s > 9900.0) {
      s = 5000.0;
      loc.reset(&f.map, s, 0.0);
    }
    loc.predict(0.1, 0.0);
    loc.update_magnetic(f.reading(s), 0.0);
    benchmark::DoNotOptimize(loc.estimate().d_m);
  }
}
BENCHMARK(BM_LocalizerUpdateEveryCycle)->Repetitions(5)->ReportAggregatesOnly(true);

}  // namespace
}  // namespace magnav::nav

BENCHMARK_MAIN();

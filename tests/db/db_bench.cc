// Storage benchmarks: save and load of a 10,000-node route version (targets: save <= 20 ms,
// load <= 5 ms) and sample throughput through the writer thread (target >= 200,000 rows/s).
#include <benchmark/benchmark.h>
#include <unistd.h>

#include <filesystem>

#include "db/database.h"
#include "tests/db/test_util.h"

namespace magnav::db {
namespace {

std::string bench_file(const std::string& tag) {
  const auto dir = std::filesystem::temp_directory_path() /
                   ("magnav-db-bench-" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const auto path = dir / (tag + ".db");
  for (const char* suffix : {"", "-wal", "-shm"}) std::filesystem::remove(path.string() + suffix);
  return path.string();
}

void BM_SaveRoute10k(benchmark::State& state) {
  Database db(bench_file("save"));
  auto routes = db.routes();
  const nav::RouteMap map = testing::make_route(10000, 1);
  for (auto _ : state) {
    benchmark::DoNotOptimize(routes.save_by_name("campus", "", map));
  }
  state.SetItemsProcessed(state.iterations() * 10000);
}
BENCHMARK(BM_SaveRoute10k)->Unit(benchmark::kMillisecond)->MinTime(2.0);

void BM_LoadRoute10k(benchmark::State& state) {
  Database db(bench_file("load"));
  auto routes = db.routes();
  const VersionInfo v = routes.save_by_name("campus", "", testing::make_route(10000, 1));
  for (auto _ : state) {
    benchmark::DoNotOptimize(routes.load_version(v.route_id, v.version));
  }
  state.SetItemsProcessed(state.iterations() * 10000);
}
BENCHMARK(BM_LoadRoute10k)->Unit(benchmark::kMillisecond)->MinTime(2.0);

// Rows per second from the first offer to the commit of the last row (flush).
void BM_SampleThroughput(benchmark::State& state) {
  constexpr int kRows = 200000;
  DbOptions options;
  options.writer_queue_capacity = kRows;
  Database db(bench_file("samples"), options);
  const VersionInfo v = db.routes().save_by_name("campus", "", testing::make_route(100, 1));
  const std::int64_t run = db.runs().create_run({v.id, "dcs", "bench", 1});
  auto writer = db.make_writer();
  nav::Telemetry tel;
  GroundTruth truth{1.0, 2.0, 0.05};
  std::int64_t seq = 0;
  for (auto _ : state) {
    for (int i = 0; i < kRows; ++i) {
      tel.stamp_s = static_cast<double>(seq) * 0.1;
      tel.d_m = static_cast<double>(seq) * 0.05;
      Sample s = make_sample(tel, &truth);
      s.run_id = run;
      s.seq = seq++;
      writer->offer_sample(s);
    }
    writer->flush();
  }
  const auto st = writer->stats();
  state.counters["dropped"] = static_cast<double>(st.samples_dropped);
  state.counters["batches"] = static_cast<double>(st.batches);
  // Throughput per CPU second of the writer thread: meaningful on a loaded machine too.
  state.counters["rows_per_writer_cpu_s"] =
      static_cast<double>(st.samples_written) / st.writer_cpu_seconds;
  state.counters["rows_per_wall_s"] = benchmark::Counter(
      static_cast<double>(state.iterations()) * kRows, benchmark::Counter::kIsRate);
  state.SetItemsProcessed(state.iterations() * kRows);
}
BENCHMARK(BM_SampleThroughput)->Unit(benchmark::kMillisecond)->Iterations(5)->UseRealTime();

}  // namespace
}  // namespace magnav::db

BENCHMARK_MAIN();

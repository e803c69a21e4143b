// Parse throughput of the device parsers on one core (figures printed, never asserted).
//   SCIP: a 1081-beam MD scan (UTM-30LX, 40 scans/s): bytes -> ScipParser -> decode_scan ->
//         make_scan (metres, NaN). Target >= 50x real time (2 000 scans/s).
//   MIP:  a 0x80 packet with accel, gyro, mag and timestamp (100 Hz): bytes -> MipParser ->
//         decode_imu -> mag_heading. Target >= 100x real time (10 000 packets/s).
#include <benchmark/benchmark.h>

#include <string>
#include <vector>

#include "server/drivers/hokuyo/scan.h"
#include "server/drivers/hokuyo/scip_encoder.h"
#include "server/drivers/hokuyo/scip_messages.h"
#include "server/drivers/hokuyo/scip_parser.h"
#include "server/drivers/microstrain/mag_heading.h"
#include "server/drivers/microstrain/mip_messages.h"
#include "server/drivers/microstrain/mip_parser.h"

namespace {
using namespace magnav::drivers;

void BM_ScipMdScan1081(benchmark::State& state) {
  std::vector<std::uint32_t> v(1081);
  for (std::size_t i = 0; i < v.size(); ++i) v[i] = static_cast<std::uint32_t>(i % 7 == 3 ? 5 : 500 + (i * 37) % 29000);
  std::string bytes;
  for (int k = 0; k < 16; ++k) hokuyo::scip_scan_response("MD0000108001000", "99", static_cast<std::uint32_t>(25 * k), v, 3, &bytes);
  hokuyo::SensorParameters pp;
  pp.amin = 0, pp.amax = 1080, pp.afrt = 540, pp.ares = 1440, pp.dmin_mm = 23, pp.dmax_mm = 60000, pp.scan_rpm = 2400;
  hokuyo::ScipParser parser;
  hokuyo::ScipResponse r;
  hokuyo::RawScan raw;
  hokuyo::Scan scan;
  std::string error;
  std::int64_t scans = 0;
  const std::size_t chunk = 512;  // a USB read's worth
  for (auto _ : state) {
    for (std::size_t pos = 0; pos < bytes.size(); pos += chunk) {
      parser.feed(bytes.data() + pos, std::min(chunk, bytes.size() - pos));
      while (parser.next(r)) {
        if (!hokuyo::decode_scan(r, &raw, &error) || !hokuyo::make_scan(raw, pp, &scan, &error)) {
          state.SkipWithError(error.c_str());
          return;
        }
        benchmark::DoNotOptimize(scan.ranges_m.data());
        ++scans;
      }
    }
  }
  state.SetItemsProcessed(scans);
  state.SetBytesProcessed(static_cast<std::int64_t>(state.iterations() * bytes.size()));
  state.counters["scans_per_s"] = benchmark::Counter(static_cast<double>(scans), benchmark::Counter::kIsRate);
  state.counters["x_40Hz"] = benchmark::Counter(static_cast<double>(scans) / 40.0, benchmark::Counter::kIsRate);
}
BENCHMARK(BM_ScipMdScan1081);

void BM_MipImuPacket(benchmark::State& state) {
  std::vector<std::uint8_t> bytes;
  for (int k = 0; k < 64; ++k) {
    microstrain::ImuData d;
    d.accel_g = std::array<double, 3>{0.01, -0.02, -0.99};
    d.gyro_radps = std::array<double, 3>{0.001, 0.002, 0.1};
    d.mag_gauss = std::array<double, 3>{0.3, 0.01 * k, 0.35};
    d.internal_ticks = static_cast<std::uint32_t>(k * 625);
    const auto p = microstrain::build_imu_packet(d);
    bytes.insert(bytes.end(), p.begin(), p.end());
  }
  microstrain::MipParser parser;
  microstrain::MipPacket pkt;
  microstrain::ImuData d;
  microstrain::MagHeading h;
  const microstrain::HeadingOptions o;
  std::string error;
  std::int64_t packets = 0;
  const std::size_t chunk = 256;
  for (auto _ : state) {
    for (std::size_t pos = 0; pos < bytes.size(); pos += chunk) {
      parser.feed(bytes.data() + pos, std::min(chunk, bytes.size() - pos));
      while (parser.next(pkt)) {
        if (!microstrain::decode_imu(pkt, &d, &error) ||
            !microstrain::mag_heading(&*d.accel_g, *d.mag_gauss, o, &h, &error)) {
          state.SkipWithError(error.c_str());
          return;
        }
        benchmark::DoNotOptimize(h.theta_y_rad);
        ++packets;
      }
    }
  }
  state.SetItemsProcessed(packets);
  state.counters["packets_per_s"] = benchmark::Counter(static_cast<double>(packets), benchmark::Counter::kIsRate);
  state.counters["x_100Hz"] = benchmark::Counter(static_cast<double>(packets) / 100.0, benchmark::Counter::kIsRate);
}
BENCHMARK(BM_MipImuPacket);

}  // namespace

BENCHMARK_MAIN();

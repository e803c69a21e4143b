// The 24-bit SCIP clock unwrapped, and the sensor-to-host clock mapping, on synthetic times.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "server/drivers/hokuyo/sensor_clock.h"

namespace magnav::drivers::hokuyo {
namespace {

TEST(TimestampUnwrapper, WrapsOfThe24BitCounter) {
  TimestampUnwrapper u;
  const std::uint32_t start = (1u << 24) - 60;  // 60 ms before the wrap
  EXPECT_EQ(u.unwrap(start), start);
  std::int64_t last = start;
  for (int i = 1; i <= 10; ++i) {
    const std::uint32_t raw = (start + static_cast<std::uint32_t>(25 * i)) & 0xFFFFFF;
    const std::int64_t t = u.unwrap(raw);
    EXPECT_EQ(t, last + 25) << i;
    last = t;
  }
  EXPECT_EQ(u.wraps(), 1u);
  // Two more full periods of scans at 40 Hz (each wrap ~ 4.66 h), and a little.
  const std::int64_t n = 2 * (1 << 24) / 25 + 100;
  const std::int64_t expect_end = last + 25 * n;
  for (std::int64_t k = 0; k < n; ++k) last = u.unwrap(static_cast<std::uint32_t>((last + 25) & 0xFFFFFF));
  EXPECT_EQ(last, expect_end);
  EXPECT_EQ(u.wraps(), 3u);
  // A small step back is a step back, not a wrap forward.
  const std::int64_t back = u.unwrap(static_cast<std::uint32_t>((last - 3) & 0xFFFFFF));
  EXPECT_EQ(back, last - 3);
  EXPECT_EQ(u.backward_steps(), 1u);
}

struct Truth {
  double offset_s;
  double drift;  // host seconds gained per sensor second
  double host(double sensor_s) const { return sensor_s + offset_s + drift * sensor_s; }
};

// Arrivals = true host time + a latency of 2 ms plus exponential jitter (mean 3 ms): the mapper
// tracks a drift of 80 ppm to within a few ppm and the offset to about a millisecond.
TEST(ClockMapper, ArrivalsGiveDriftAndTheLowerEnvelope) {
  const Truth truth{1000.0, 80e-6};
  std::mt19937_64 rng(3);
  std::exponential_distribution<double> jitter(1.0 / 0.003);
  ClockMapper m;
  for (int i = 0; i < 40 * 300; ++i) {
    const double s = i * 0.025;
    m.add_arrival(s, truth.host(s) + 0.002 + jitter(rng));
  }
  EXPECT_NEAR(m.drift_ppm(), 80.0, 3.0);
  const double s = 300.0;
  // Without TM the envelope includes the smallest latency (2 ms) and a little jitter.
  EXPECT_NEAR(m.to_host(s) - truth.host(s), 0.002, 0.001);
}

// With TM syncs the offset is anchored to their midpoint (symmetric 1 ms link), and the arrivals
// (with a 20 ms transfer latency) only add the drift.
TEST(ClockMapper, SyncAnchorsTheOffsetArrivalsTheDrift) {
  const Truth truth{-52.5, -40e-6};
  std::mt19937_64 rng(5);
  std::exponential_distribution<double> jitter(1.0 / 0.002);
  ClockMapper m;
  for (int k = 0; k < 5; ++k) {
    const double s = 0.01 * k;
    const double rtt = 0.002 + 0.001 * k;
    const double t0 = truth.host(s) - rtt / 2;
    m.add_sync(t0, t0 + rtt, s);
  }
  EXPECT_NEAR(m.sync_round_trip_s(), 0.002, 1e-12);
  // Before any arrivals: the best sync's offset, no drift yet (40 ppm x 0.5 s = 20 us).
  EXPECT_NEAR(m.to_host(0.5) - truth.host(0.5), 0.0, 3e-5);
  for (int i = 0; i < 40 * 600; ++i) {
    const double s = 1.0 + i * 0.025;
    m.add_arrival(s, truth.host(s) + 0.020 + jitter(rng));
  }
  EXPECT_NEAR(m.drift_ppm(), -40.0, 3.0);
  for (double s : {100.0, 400.0, 600.0}) {
    EXPECT_NEAR(m.to_host(s) - truth.host(s), 0.0, 0.0015) << s;
  }
}

TEST(ClockMapper, NotReadyWithoutInputAndIgnoresNonFinite) {
  ClockMapper m;
  EXPECT_FALSE(m.ready());
  EXPECT_TRUE(std::isnan(m.to_host(1.0)));
  m.add_arrival(NAN, 1.0);
  m.add_sync(2.0, 1.0, 0.0);  // receive before send: refused
  EXPECT_FALSE(m.ready());
}

}  // namespace
}  // namespace magnav::drivers::hokuyo

// Zero heap allocations per predict/update after reset(): this binary replaces the global
// operator new and counts.
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <new>
#include <random>

#include "nav/localizer.h"
#include "tests/nav/localizer/synthetic_route.h"

namespace {
std::atomic<long> g_allocations{0};
}  // namespace

void* operator new(std::size_t size) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(size == 0 ? 1 : size)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t size) { return operator new(size); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }

namespace magnav::nav {
namespace {

TEST(LocalizerAllocations, NoneAfterReset) {
  std::mt19937_64 rng(5);
  const testing::SyntheticField field = testing::make_field(300.0, rng);
  const RouteMap map = testing::make_map(field, 300.0, 1.0, 0.001, rng);
  Localizer loc(LocalizerOptions{});
  loc.reset(&map, 0.0, 0.0);
  std::normal_distribution<double> noise(0.0, 0.001);
  double s = 0.0;
  // Warm-up, then count over 10000 cycles of predict + update (250 m at 40 Hz, 0.6 m/s).
  for (int i = 0; i < 100; ++i) {
    s += 0.015;
    loc.predict(0.015 * 1.03, 0.0);
    loc.update_magnetic(field.bz(s) + noise(rng), 0.0);
  }
  const long before = g_allocations.load();
  for (int i = 0; i < 10000; ++i) {
    s += 0.015;
    loc.predict(0.015 * 1.03, 0.0);
    loc.update_magnetic(field.bz(s) + noise(rng), 0.0);
  }
  const long allocations = g_allocations.load() - before;
  std::printf("[figures] localizer: %ld heap allocations in 10000 predict+update cycles "
              "(%u magnetic updates)\n", allocations, loc.estimate().magnetic_updates);
  EXPECT_EQ(allocations, 0);
  EXPECT_GT(loc.estimate().magnetic_updates, 1000u);
  // The counter works: the first reset of a localizer allocates its grid.
  const long before_reset = g_allocations.load();
  Localizer fresh(LocalizerOptions{});
  fresh.reset(&map, 0.0, 0.0);
  EXPECT_GT(g_allocations.load(), before_reset);
}

}  // namespace
}  // namespace magnav::nav

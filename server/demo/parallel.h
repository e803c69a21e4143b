#pragma once
// A fixed pool of worker threads over independent jobs. Each job writes only its own result
// slot, so the results are the same whatever the thread count or the order of execution.
#include <cstddef>
#include <functional>

namespace magnav::demo {

// Worker count for `requested` (0 = all cores, at least 1).
int resolve_thread_count(int requested);

// Runs job(i) for i in [0, n) on `threads` workers and returns when all are done. While waiting,
// tick() is called on the calling thread about every tick_period_s (for progress output).
// job must not throw (wrap failures into its result).
void run_jobs(std::size_t n, int threads, const std::function<void(std::size_t)>& job,
              const std::function<void()>& tick = {}, double tick_period_s = 0.25);

}  // namespace magnav::demo

#include "server/demo/parallel.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <mutex>
#include <thread>
#include <vector>

namespace magnav::demo {

int resolve_thread_count(int requested) {
  if (requested > 0) return requested;
  const unsigned hw = std::thread::hardware_concurrency();
  return hw == 0 ? 1 : static_cast<int>(hw);
}

void run_jobs(std::size_t n, int threads, const std::function<void(std::size_t)>& job,
              const std::function<void()>& tick, double tick_period_s) {
  if (n == 0) return;
  const std::size_t workers = std::min<std::size_t>(n, static_cast<std::size_t>(std::max(1, threads)));
  std::atomic<std::size_t> next{0};
  std::size_t finished = 0;
  std::mutex mu;
  std::condition_variable cv;
  std::vector<std::thread> pool;
  pool.reserve(workers);
  for (std::size_t w = 0; w < workers; ++w) {
    pool.emplace_back([&] {
      for (;;) {
        const std::size_t i = next.fetch_add(1);
        if (i >= n) break;
        job(i);
        {
          std::lock_guard<std::mutex> lock(mu);
          ++finished;
        }
        cv.notify_all();
      }
    });
  }
  {
    std::unique_lock<std::mutex> lock(mu);
    const auto period = std::chrono::duration<double>(tick_period_s);
    while (finished < n) {
      cv.wait_for(lock, period, [&] { return finished >= n; });
      if (tick) {
        lock.unlock();
        tick();
        lock.lock();
      }
    }
  }
  for (auto& t : pool) t.join();
}

}  // namespace magnav::demo

#pragma once
// The server's notion of wall time, injected so that tests run the control loop deterministically
// (architecture.md: "Clock in the server (a fake for tests)"). Seconds on a monotonic clock.
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <functional>
#include <mutex>

namespace magnav::runtime {

class Clock {
 public:
  virtual ~Clock() = default;
  virtual double now_s() const = 0;
  // Waits until deadline_s or until wake() makes pred true. Returns pred(). Any thread.
  virtual bool wait_until(std::unique_lock<std::mutex>& lock, std::condition_variable& cv,
                          double deadline_s, const std::function<bool()>& pred) = 0;
};

class SteadyClock final : public Clock {
 public:
  double now_s() const override {
    return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch())
        .count();
  }
  bool wait_until(std::unique_lock<std::mutex>& lock, std::condition_variable& cv,
                  double deadline_s, const std::function<bool()>& pred) override {
    const auto deadline = std::chrono::steady_clock::time_point(
        std::chrono::duration_cast<std::chrono::steady_clock::duration>(
            std::chrono::duration<double>(deadline_s)));
    return cv.wait_until(lock, deadline, pred);
  }
};

// Time moves only when someone waits for it: a wait jumps straight to its deadline. The control
// loop on a FakeClock therefore runs as fast as the CPU allows, in the same order every time.
class FakeClock final : public Clock {
 public:
  explicit FakeClock(double start_s = 1000.0) : now_us_(to_us(start_s)) {}
  double now_s() const override { return static_cast<double>(now_us_.load()) * 1e-6; }
  void advance(double seconds) { now_us_ += to_us(seconds); }
  bool wait_until(std::unique_lock<std::mutex>&, std::condition_variable&, double deadline_s,
                  const std::function<bool()>& pred) override {
    if (pred()) return true;
    const long long d = to_us(deadline_s);
    long long cur = now_us_.load();
    while (cur < d && !now_us_.compare_exchange_weak(cur, d)) {
    }
    return pred();
  }

 private:
  static long long to_us(double s) { return static_cast<long long>(s * 1e6 + 0.5); }
  std::atomic<long long> now_us_;
};

}  // namespace magnav::runtime

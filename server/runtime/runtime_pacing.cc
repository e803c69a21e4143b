// The loop thread's pacing: the period (or an input-paced driver's next input), the command
// queue drained before each cycle, the loop period and busy-time figures, and the command sent
// to an input-paced driver at once (issue 22).
#include <pthread.h>
#include <sched.h>
#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>

#include "server/runtime/runtime.h"

namespace magnav::runtime {

void Runtime::loop() {
  apply_loop_nice();
  double next = clock_.now_s();
  double last_start = -1;
  bool input_ready = true;  // the previous cycle ran on its input (or there was none yet)
  for (;;) {
    {
      std::lock_guard lock(mutex_);
      if (stopping_) break;
    }
    if (process_commands()) send_paced_command();
    {
      std::lock_guard lock(mutex_);
      if (stopping_) break;
    }
    const double period = driver_ ? driver_->period_s() : 0.025;
    const double period_wall = options_.speed_factor > 0 ? period / options_.speed_factor : 0.0;
    const bool paced = driver_ && driver_ok_ && period_wall > 0 && driver_->input_paced();
    if (!wait_for_cycle(next, period_wall, paced, &input_ready)) continue;
    const double now = clock_.now_s();
    timed_cycle(now, period_wall, &last_start);
    if (paced) {
      // The next cycle on the next input, or late by the timeout (a silent LIDAR: the period).
      next = now + period_wall * (input_ready ? options_.paced_timeout_periods : 1.0);
    } else {
      next += period_wall;
      // More than one period behind (a stall, a debugger): resynchronise instead of bursting.
      if (period_wall > 0 && clock_.now_s() > next + period_wall) next = clock_.now_s();
    }
  }
}

void Runtime::apply_loop_nice() {
  bool ok = true;
  if (options_.loop_nice_increment != 0) {
    const auto tid = static_cast<id_t>(::syscall(SYS_gettid));
    errno = 0;
    const int now = ::getpriority(PRIO_PROCESS, tid);
    ok = errno == 0 && ::setpriority(PRIO_PROCESS, tid, std::clamp(now + options_.loop_nice_increment, -20, 19)) == 0;
  }
  // Real time or slower only (a real robot, the live demo): faster than real time the loop may
  // run back to back, and a SCHED_FIFO thread doing that would starve a core.
  if (options_.loop_realtime_priority > 0 && options_.speed_factor > 0 && options_.speed_factor <= 1.0) {
    sched_param p{};
    p.sched_priority = std::clamp(options_.loop_realtime_priority, 1, 99);
    ok = ::pthread_setschedparam(::pthread_self(), SCHED_FIFO, &p) == 0 && ok;
  }
  std::lock_guard lock(mutex_);
  metrics_.loop_nice_applied = ok;
}

bool Runtime::wait_for_cycle(double next, double period_wall, bool paced, bool* input_ready) {
  if (period_wall <= 0) return true;  // as fast as possible
  if (paced) {
    const double now = clock_.now_s();
    if (now < next) {
      const bool ready = driver_->wait_input(next - now, wake_fd_.fd());
      wake_fd_.drain();
      if (ready) {
        *input_ready = true;
        return true;
      }
    }
    *input_ready = false;
  }
  // The period (or the paced timeout) runs out here, or a command wakes the loop first. On a
  // FakeClock the wait moves time to the deadline.
  std::unique_lock lock(mutex_);
  if (clock_.wait_until(lock, wake_, next, [this] { return stopping_ || !commands_.empty(); })) return false;
  return clock_.now_s() >= next;
}

void Runtime::timed_cycle(double start, double period_wall, double* last_start) {
  cycle();
  const double end = clock_.now_s();
  std::lock_guard lock(mutex_);
  ++metrics_.cycles;
  metrics_.target_period_s = period_wall;
  if (*last_start >= 0) {
    const double p = start - *last_start;
    if (periods_.size() < options_.period_window) {
      periods_.push_back(p);
      busy_.push_back(end - start);
    } else {
      periods_[period_next_] = p;
      busy_[period_next_] = end - start;
      period_next_ = (period_next_ + 1) % options_.period_window;
    }
    metrics_.period_max_s = std::max(metrics_.period_max_s, p);
  }
  if (period_wall > 0 && end - start > period_wall) ++metrics_.overruns;
  *last_start = start;
}

bool Runtime::process_commands() {
  bool ran = false;
  for (;;) {
    std::function<void()> fn;
    {
      std::lock_guard lock(mutex_);
      metrics_.command_queue_depth = commands_.size();
      if (commands_.empty()) return ran;
      fn = std::move(commands_.front());
      commands_.pop_front();
    }
    fn();
    ran = true;
  }
}

void Runtime::send_paced_command() {
  if (!driver_ || !driver_ok_ || !driver_->input_paced()) return;
  // The guards of cycle(): whatever the commands changed (an e-stop, a pause), nothing moves
  // unless the mission allows it, and the base hears it now rather than at the next scan.
  if (!mission_.robot_may_move() && mission_.state() != Mission::kIdle) command_ = {};
  if (mission_.state() == Mission::kEstopped) command_ = {};
  if (command_.v_mps == sent_command_.v_mps && command_.omega_radps == sent_command_.omega_radps) return;
  driver_->send_command(command_);
  sent_command_ = command_;
}

void Runtime::send_cycle_command() {
  if (!driver_->input_paced()) return;
  // Decided from this frame: out to the base now, not at the next cycle's start. Every cycle
  // sends (the base's watchdog wants a command per period).
  driver_->send_command(command_);
  sent_command_ = command_;
}

}  // namespace magnav::runtime

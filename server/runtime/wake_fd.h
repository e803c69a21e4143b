#pragma once
// An eventfd that wakes the control loop while it waits in a driver's poll (an input-paced real
// robot, RobotDriver::wait_input): the runtime signals it wherever it notifies its condition
// variable, so that a command (an e-stop above all) never waits for the next scan. Linux only.
#include <sys/eventfd.h>
#include <unistd.h>

#include <cstdint>
#include <stdexcept>

namespace magnav::runtime {

class WakeFd {
 public:
  WakeFd() : fd_(::eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC)) {
    if (fd_ < 0) throw std::runtime_error("eventfd failed: the control loop cannot be woken");
  }
  ~WakeFd() { ::close(fd_); }
  WakeFd(const WakeFd&) = delete;
  WakeFd& operator=(const WakeFd&) = delete;

  int fd() const { return fd_; }
  // Any thread. Never blocks (a counter that is already high stays readable).
  void signal() const {
    const std::uint64_t one = 1;
    [[maybe_unused]] const ssize_t n = ::write(fd_, &one, sizeof one);
  }
  // The loop thread, after a wait.
  void drain() const {
    std::uint64_t v = 0;
    [[maybe_unused]] const ssize_t n = ::read(fd_, &v, sizeof v);
  }

 private:
  int fd_;
};

}  // namespace magnav::runtime

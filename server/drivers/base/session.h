#pragma once
// A base-link session over one byte stream (server/drivers/device_io): identify (Q -> I), send
// velocity commands with increasing sequence numbers, read telemetry. Thin; the protocol is in
// base_link.h. Time injected (HostClock). One thread per session.
#include <cstdint>
#include <functional>
#include <optional>
#include <string>

#include "server/drivers/base/base_link.h"
#include "server/drivers/device_io/device_io.h"

namespace magnav::drivers::base {

using HostClock = std::function<double()>;

struct SessionOptions {
  int read_timeout_ms = 500;  // the supervisor's watchdog on the line: no telemetry -> kTimeout
  int max_skipped_lines = 4000;  // a backlog in the OS buffers (a pty holds ~64 KB, 1600 lines)
};

struct SessionStatus {
  enum class Code { kOk, kTimeout, kDisconnected, kProtocol };
  Code code = Code::kOk;
  std::string message;
  bool ok() const { return code == Code::kOk; }
};

class BaseSession {
 public:
  BaseSession(io::FdStream stream, HostClock clock, SessionOptions o = {});

  SessionStatus identify(Identity* out);
  SessionStatus send_velocity(double v_mps, double omega_radps);
  SessionStatus send_stop();
  // The next telemetry line; base errors (E lines) and invalid lines are counted and skipped,
  // battery lines (B) kept for battery().
  SessionStatus read_telemetry(Telemetry* out, double* host_arrival_s);
  // The base's last valid B line on this session; nullopt when it has sent none.
  const std::optional<BatteryReport>& battery() const { return battery_; }

  std::uint32_t last_seq() const { return seq_; }
  std::uint64_t base_errors() const { return base_errors_; }
  std::uint64_t invalid_lines() const { return parser_.invalid_lines(); }
  const std::string& last_error() const { return last_error_; }
  // After the handshake: 0 makes every read a poll (a partial message stays in the parser).
  void set_read_timeout_ms(int ms) { opt_.read_timeout_ms = ms; }

 private:
  SessionStatus read_message(BaseMessage* out);
  SessionStatus write(const std::string& line);

  io::FdStream stream_;
  HostClock clock_;
  SessionOptions opt_;
  BaseLineParser parser_;
  std::uint32_t seq_ = 0;
  std::uint64_t base_errors_ = 0;
  std::string last_error_;
  std::optional<BatteryReport> battery_;
  double last_read_s_ = 0;
};

}  // namespace magnav::drivers::base

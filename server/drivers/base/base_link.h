#pragma once
// MagNav base link v1, the supervisor's side (PROTOCOL.md in this folder). Pure: line framing,
// message parsing, command lines, odometry from ticks, and the supervisor's watchdog, all with
// time as an argument. The base's side is reference/magnav_base.c.
#include <cstdint>
#include <deque>
#include <optional>
#include <string>
#include <string_view>

namespace magnav::drivers::base {

inline constexpr std::size_t kMaxLine = 96;
inline constexpr unsigned kFlagWatchdog = 1u;  // the base stopped its wheels: commands stopped
inline constexpr unsigned kFlagRefused = 2u;   // the base refused the last command line

// XOR of the payload's bytes (the two hex digits after '*').
unsigned line_checksum(std::string_view payload);
// payload + "*XX\n".
std::string frame_line(std::string_view payload);

// Command lines. v and omega are rounded to mm/s and mrad/s.
std::string velocity_line(std::uint32_t seq, double v_mps, double omega_radps);
std::string stop_line(std::uint32_t seq);
std::string query_line(std::uint32_t seq);

struct Telemetry {
  std::uint32_t base_time_us = 0;  // the base's clock (wraps at 2^32 us, 71.6 min)
  std::int32_t left_ticks = 0;     // cumulative, wrapping
  std::int32_t right_ticks = 0;
  std::uint32_t ack_seq = 0;       // the last command the base accepted
  unsigned flags = 0;
};

struct Identity {
  int protocol_version = 0;
  std::string name;
  long ticks_per_rev_left = 0, ticks_per_rev_right = 0, track_mm = 0;
};

// The optional B line: what the base measures of its battery; -1 where it measures nothing.
struct BatteryReport {
  long voltage_mv = -1;  // 0..1000000, -1: not measured
  int charge_pct = -1;   // 0..100, -1: not known
};

struct BaseMessage {
  enum class Kind { kTelemetry, kIdentity, kBattery, kError, kInvalid };
  Kind kind = Kind::kInvalid;
  Telemetry telemetry;
  Identity identity;
  BatteryReport battery;
  std::string text;  // kError: the base's reason; kInvalid: ours
};

// Parses one line (without LF): checksum first, then the fields.
BaseMessage parse_line(std::string_view line);

// Framing by stream: feed any split, complete lines out. A line longer than kMaxLine is dropped
// (reported as kInvalid) up to its LF.
class BaseLineParser {
 public:
  void feed(const char* data, std::size_t n);
  bool next(BaseMessage& out);
  void reset();
  std::uint64_t invalid_lines() const { return invalid_; }

 private:
  std::string line_;
  bool overflow_ = false;
  std::deque<BaseMessage> ready_;
  std::uint64_t invalid_ = 0;
};

// Wheel geometry from config [m]; ticks per wheel revolution.
struct WheelGeometry {
  double wheel_radius_left_m = 0;
  double wheel_radius_right_m = 0;
  double ticks_per_rev_left = 0;
  double ticks_per_rev_right = 0;
};

struct OdometryDelta {
  double base_dt_s = 0;       // base time since the previous telemetry
  double delta_left_m = 0;
  double delta_right_m = 0;
};

// Differences of consecutive telemetry lines: tick counters and base time unwrap modulo 2^32.
class OdometryTracker {
 public:
  explicit OdometryTracker(WheelGeometry g) : g_(g) {}
  // false for the first telemetry (a reference only) and after reset().
  bool update(const Telemetry& t, OdometryDelta* out);
  void reset() { have_ = false; }

 private:
  WheelGeometry g_;
  bool have_ = false;
  Telemetry last_;
};

// The supervisor's watchdog: stale when no telemetry arrived for timeout_s (host time).
class TelemetryWatchdog {
 public:
  explicit TelemetryWatchdog(double timeout_s) : timeout_s_(timeout_s) {}
  void heard(double host_s) { last_s_ = host_s; heard_ = true; }
  bool stale(double now_s) const { return !heard_ || now_s - last_s_ > timeout_s_; }

 private:
  double timeout_s_;
  double last_s_ = 0;
  bool heard_ = false;
};

}  // namespace magnav::drivers::base

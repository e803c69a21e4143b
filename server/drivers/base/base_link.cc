#include "server/drivers/base/base_link.h"

#include <charconv>
#include <cmath>
#include <cstdio>
#include <vector>

namespace magnav::drivers::base {
namespace {

std::vector<std::string_view> split(std::string_view s) {
  std::vector<std::string_view> f;
  std::size_t start = 0;
  for (;;) {
    const auto c = s.find(',', start);
    f.push_back(s.substr(start, c == std::string_view::npos ? std::string_view::npos : c - start));
    if (c == std::string_view::npos) return f;
    start = c + 1;
  }
}

template <typename T>
bool number(std::string_view s, T* out) {
  if (s.empty()) return false;
  const auto r = std::from_chars(s.data(), s.data() + s.size(), *out);
  return r.ec == std::errc() && r.ptr == s.data() + s.size();
}

BaseMessage invalid(std::string why) {
  BaseMessage m;
  m.kind = BaseMessage::Kind::kInvalid;
  m.text = std::move(why);
  return m;
}

long rounded(double x) { return std::lround(x); }

}  // namespace

unsigned line_checksum(std::string_view p) {
  unsigned x = 0;
  for (char c : p) x ^= static_cast<unsigned char>(c);
  return x;
}

std::string frame_line(std::string_view payload) {
  char tail[8];
  std::snprintf(tail, sizeof tail, "*%02X\n", line_checksum(payload));
  return std::string(payload) + tail;
}

std::string velocity_line(std::uint32_t seq, double v_mps, double omega_radps) {
  return frame_line("V," + std::to_string(seq) + "," + std::to_string(rounded(v_mps * 1000)) + "," +
                    std::to_string(rounded(omega_radps * 1000)));
}
std::string stop_line(std::uint32_t seq) { return frame_line("S," + std::to_string(seq)); }
std::string query_line(std::uint32_t seq) { return frame_line("Q," + std::to_string(seq)); }

BaseMessage parse_line(std::string_view line) {
  if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
  if (line.size() < 4 || line[line.size() - 3] != '*') return invalid("line without '*XX' checksum");
  const std::string_view payload = line.substr(0, line.size() - 3);
  unsigned sum = 0;
  const auto r = std::from_chars(line.data() + line.size() - 2, line.data() + line.size(), sum, 16);
  if (r.ec != std::errc() || r.ptr != line.data() + line.size()) return invalid("checksum is not hex");
  if (sum != line_checksum(payload)) return invalid("checksum mismatch in '" + std::string(payload.substr(0, 40)) + "'");
  const auto f = split(payload);
  BaseMessage m;
  if (f[0] == "T") {
    Telemetry t;
    std::uint32_t flags = 0;
    if (f.size() != 6 || !number(f[1], &t.base_time_us) || !number(f[2], &t.left_ticks) ||
        !number(f[3], &t.right_ticks) || !number(f[4], &t.ack_seq) || !number(f[5], &flags)) {
      return invalid("T: want T,time_us,left,right,ack_seq,flags");
    }
    t.flags = flags;
    m.kind = BaseMessage::Kind::kTelemetry;
    m.telemetry = t;
    return m;
  }
  if (f[0] == "I") {
    Identity i;
    if (f.size() != 6 || !number(f[1], &i.protocol_version) || !number(f[3], &i.ticks_per_rev_left) ||
        !number(f[4], &i.ticks_per_rev_right) || !number(f[5], &i.track_mm)) {
      return invalid("I: want I,version,name,ticks_left,ticks_right,track_mm");
    }
    i.name = std::string(f[2]);
    m.kind = BaseMessage::Kind::kIdentity;
    m.identity = i;
    return m;
  }
  if (f[0] == "B") {
    BatteryReport b;
    if (f.size() != 3 || !number(f[1], &b.voltage_mv) || !number(f[2], &b.charge_pct))
      return invalid("B: want B,voltage_mv,charge_pct");
    if (b.voltage_mv < -1 || b.voltage_mv > 1000000) return invalid("B: voltage_mv must be 0..1000000 or -1");
    if (b.charge_pct < -1 || b.charge_pct > 100) return invalid("B: charge_pct must be 0..100 or -1");
    if (b.voltage_mv == -1 && b.charge_pct == -1) return invalid("B: reports neither voltage_mv nor charge_pct");
    m.kind = BaseMessage::Kind::kBattery;
    m.battery = b;
    return m;
  }
  if (f[0] == "E" && f.size() >= 2) {
    m.kind = BaseMessage::Kind::kError;
    m.text = std::string(payload.substr(2));
    return m;
  }
  return invalid("unknown message '" + std::string(f[0].substr(0, 8)) + "'");
}

void BaseLineParser::feed(const char* data, std::size_t n) {
  for (std::size_t i = 0; i < n; ++i) {
    const char c = data[i];
    if (c == '\n') {
      if (overflow_) {
        ready_.push_back(invalid("line longer than " + std::to_string(kMaxLine) + " bytes"));
        ++invalid_;
      } else if (!line_.empty()) {
        BaseMessage m = parse_line(line_);
        if (m.kind == BaseMessage::Kind::kInvalid) ++invalid_;
        ready_.push_back(std::move(m));
      }
      line_.clear();
      overflow_ = false;
    } else if (line_.size() < kMaxLine) {
      line_.push_back(c);
    } else {
      overflow_ = true;
    }
  }
}

bool BaseLineParser::next(BaseMessage& out) {
  if (ready_.empty()) return false;
  out = std::move(ready_.front());
  ready_.pop_front();
  return true;
}

void BaseLineParser::reset() {
  line_.clear();
  overflow_ = false;
  ready_.clear();
}

bool OdometryTracker::update(const Telemetry& t, OdometryDelta* out) {
  if (!have_) {
    have_ = true;
    last_ = t;
    return false;
  }
  // Differences modulo 2^32, read as signed: a counter that wraps steps forward by the difference.
  const auto dl = static_cast<std::int32_t>(static_cast<std::uint32_t>(t.left_ticks) -
                                            static_cast<std::uint32_t>(last_.left_ticks));
  const auto dr = static_cast<std::int32_t>(static_cast<std::uint32_t>(t.right_ticks) -
                                            static_cast<std::uint32_t>(last_.right_ticks));
  out->base_dt_s = static_cast<double>(t.base_time_us - last_.base_time_us) * 1e-6;
  // In double before the factor 2: a difference past 2^30 ticks (a corrupt line with a valid
  // checksum) must not overflow int (found by the base_line fuzz target).
  out->delta_left_m = static_cast<double>(dl) * 2 * M_PI * g_.wheel_radius_left_m / g_.ticks_per_rev_left;
  out->delta_right_m = static_cast<double>(dr) * 2 * M_PI * g_.wheel_radius_right_m / g_.ticks_per_rev_right;
  last_ = t;
  return true;
}

}  // namespace magnav::drivers::base

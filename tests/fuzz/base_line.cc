// libFuzzer target: the base link's line framing and parsing (server/drivers/base/base_link.*:
// BaseLineParser, parse_line, OdometryTracker; what BaseSession does with the bytes it reads).
// Contract: any bytes, fed whole or in up to four data-derived reads, give the same messages;
// one message per non-empty LF-terminated line, the same one parse_line gives for that line (a
// line past kMaxLine is one kInvalid); invalid_lines() counts the kInvalid ones, each with a
// reason; an accepted T, B or I line re-framed with frame_line parses to the same values;
// battery values inside their documented ranges; odometry deltas finite.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "server/drivers/base/base_link.h"
#include "tests/fuzz/fuzz_check.h"
#include "tests/fuzz/stream_split.h"

namespace base = magnav::drivers::base;
using Kind = base::BaseMessage::Kind;

namespace {

bool same(const base::BaseMessage& a, const base::BaseMessage& b) {
  const auto& t = a.telemetry;
  const auto& u = b.telemetry;
  return a.kind == b.kind && a.text == b.text && t.base_time_us == u.base_time_us &&
         t.left_ticks == u.left_ticks && t.right_ticks == u.right_ticks && t.ack_seq == u.ack_seq &&
         t.flags == u.flags && a.identity.protocol_version == b.identity.protocol_version &&
         a.identity.name == b.identity.name && a.identity.ticks_per_rev_left == b.identity.ticks_per_rev_left &&
         a.identity.ticks_per_rev_right == b.identity.ticks_per_rev_right &&
         a.identity.track_mm == b.identity.track_mm && a.battery.voltage_mv == b.battery.voltage_mv &&
         a.battery.charge_pct == b.battery.charge_pct;
}

std::vector<base::BaseMessage> drain(base::BaseLineParser& p) {
  std::vector<base::BaseMessage> out;
  base::BaseMessage m;
  while (p.next(m)) out.push_back(m);
  return out;
}

// The payload the base would have sent for an accepted message.
std::string payload_of(const base::BaseMessage& m) {
  switch (m.kind) {
    case Kind::kTelemetry: {
      const auto& t = m.telemetry;
      return "T," + std::to_string(t.base_time_us) + "," + std::to_string(t.left_ticks) + "," +
             std::to_string(t.right_ticks) + "," + std::to_string(t.ack_seq) + "," + std::to_string(t.flags);
    }
    case Kind::kIdentity: {
      const auto& i = m.identity;
      return "I," + std::to_string(i.protocol_version) + "," + i.name + "," + std::to_string(i.ticks_per_rev_left) +
             "," + std::to_string(i.ticks_per_rev_right) + "," + std::to_string(i.track_mm);
    }
    case Kind::kBattery:
      return "B," + std::to_string(m.battery.voltage_mv) + "," + std::to_string(m.battery.charge_pct);
    case Kind::kError: return "E," + m.text;
    case Kind::kInvalid: break;
  }
  return {};
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const char* text = reinterpret_cast<const char*>(data);
  base::BaseLineParser whole;
  whole.feed(text, size);
  const auto msgs = drain(whole);

  base::BaseLineParser split;
  std::vector<base::BaseMessage> msgs2;
  std::size_t at = 0;
  for (std::size_t cut : magnav::fuzz::split_points(data, size)) {
    split.feed(text + at, cut - at);
    for (auto& m : drain(split)) msgs2.push_back(std::move(m));
    at = cut;
  }
  split.feed(text + at, size - at);
  for (auto& m : drain(split)) msgs2.push_back(std::move(m));
  FUZZ_CHECK(msgs.size() == msgs2.size() && whole.invalid_lines() == split.invalid_lines(),
             "messages depend on the cut");

  // The lines by hand: one message per non-empty LF-terminated line.
  std::vector<std::string_view> lines;
  const std::string_view all(text, size);
  for (std::size_t pos = 0;;) {
    const std::size_t lf = all.find('\n', pos);
    if (lf == std::string_view::npos) break;
    if (lf > pos) lines.push_back(all.substr(pos, lf - pos));
    pos = lf + 1;
  }
  FUZZ_CHECK(msgs.size() == lines.size(),
             std::to_string(msgs.size()) + " messages for " + std::to_string(lines.size()) + " lines");

  std::uint64_t invalid = 0;
  base::OdometryTracker odo(base::WheelGeometry{0.05, 0.051, 1024, 1000});
  for (std::size_t i = 0; i < msgs.size(); ++i) {
    const base::BaseMessage& m = msgs[i];
    const std::string at_line = "line " + std::to_string(i);
    FUZZ_CHECK(same(m, msgs2[i]), at_line + ": depends on the cut");
    if (lines[i].size() > base::kMaxLine) {
      FUZZ_CHECK(m.kind == Kind::kInvalid, at_line + ": a line past kMaxLine was accepted");
    } else {
      FUZZ_CHECK(same(m, base::parse_line(lines[i])), at_line + ": stream and parse_line disagree");
    }
    if (m.kind == Kind::kInvalid) {
      ++invalid;
      FUZZ_CHECK(!m.text.empty(), at_line + ": invalid without a reason");
      continue;
    }
    if (m.kind == Kind::kBattery) {
      const auto& b = m.battery;
      FUZZ_CHECK(b.voltage_mv >= -1 && b.voltage_mv <= 1000000 && b.charge_pct >= -1 && b.charge_pct <= 100 &&
                     !(b.voltage_mv == -1 && b.charge_pct == -1),
                 at_line + ": battery out of range");
    }
    if (m.kind == Kind::kTelemetry) {
      base::OdometryDelta d;
      if (odo.update(m.telemetry, &d)) {
        FUZZ_CHECK(std::isfinite(d.delta_left_m) && std::isfinite(d.delta_right_m) && d.base_dt_s >= 0 &&
                       d.base_dt_s < 4295.0,
                   at_line + ": odometry delta");
      }
    }
    // Accepted T/B/I re-framed parse to the same values (E keeps its text).
    std::string framed = base::frame_line(payload_of(m));
    if (!framed.empty() && framed.back() == '\n') framed.pop_back();
    FUZZ_CHECK(same(m, base::parse_line(framed)), at_line + ": re-framed '" + framed + "' parses differently");
  }
  FUZZ_CHECK(invalid == whole.invalid_lines(), "invalid_lines() != kInvalid messages");
  return 0;
}

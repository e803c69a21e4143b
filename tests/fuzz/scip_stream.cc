// libFuzzer target: the Hokuyo SCIP 2.0 stream (server/drivers/hokuyo/: ScipParser framing and
// line checksums, parameter lists, PP sensor parameters, MD/GD/MS/GS decode, make_scan,
// to_nav_scan, TM1 and the timestamp unwrapper: what ScipSession does with the bytes it reads).
// Contract: any bytes, fed whole or in up to four data-derived reads, give the same responses
// and counters (good + bad = responses out, bytes counted, pending block bounded); a response
// is ok exactly when it has no error, and an ok one has a 2-character status; a decoded scan has
// the echo's beam count, re-encodes (scip_scan_response) to a block that decodes to the same
// values, and with the sensor's parameters (UTM-30LX-EW, or a PP in the stream that parses)
// becomes a Scan with one range per beam, each NaN or inside DMIN..DMAX, finite geometry, and a
// nav::LidarScan with one validity flag per beam and no NaN; TM1 times are 24-bit; the unwrapped
// sensor time is the raw time modulo 2^24 and moves less than half the range per step.
#include <cmath>
#include <cstdlib>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "server/drivers/hokuyo/nav_scan.h"
#include "server/drivers/hokuyo/scan.h"
#include "server/drivers/hokuyo/scip_encoder.h"
#include "server/drivers/hokuyo/scip_messages.h"
#include "server/drivers/hokuyo/scip_parser.h"
#include "server/drivers/hokuyo/sensor_clock.h"
#include "tests/fuzz/fuzz_check.h"
#include "tests/fuzz/stream_split.h"

namespace hk = magnav::drivers::hokuyo;

namespace {

hk::SensorParameters utm30lx() {
  hk::SensorParameters p;
  p.model = "UTM-30LX-EW";
  p.dmin_mm = 23;
  p.dmax_mm = 60000;
  p.ares = 1440;
  p.amin = 0;
  p.amax = 1080;
  p.afrt = 540;
  p.scan_rpm = 2400;
  return p;
}

bool same(const hk::ScipResponse& a, const hk::ScipResponse& b) {
  return a.echo == b.echo && a.code == b.code && a.status == b.status && a.lines == b.lines &&
         a.error == b.error;
}

std::vector<hk::ScipResponse> drain(hk::ScipParser& p) {
  std::vector<hk::ScipResponse> out;
  hk::ScipResponse r;
  while (p.next(r)) out.push_back(r);
  return out;
}

struct Session {
  hk::SensorParameters params = utm30lx();
  hk::TimestampUnwrapper unwrap;
  std::int64_t last_ms = 0;
  bool started = false;
};

void check_time(Session& s, std::uint32_t raw) {
  FUZZ_CHECK(raw < hk::TimestampUnwrapper::kRange, "time past 24 bits: " + std::to_string(raw));
  const std::int64_t t = s.unwrap.unwrap(raw);
  // A step of less than half the range either way, landing on the raw value modulo 2^24.
  const std::int64_t range = hk::TimestampUnwrapper::kRange;
  FUZZ_CHECK(((t % range) + range) % range == raw, "unwrapped time is not the raw value mod 2^24");
  FUZZ_CHECK(!s.started || std::llabs(t - s.last_ms) <= range / 2,
             "unwrapped step too large: " + std::to_string(s.last_ms) + " -> " + std::to_string(t));
  s.started = true;
  s.last_ms = t;
}

void check_scan(Session& s, const hk::ScipResponse& r) {
  hk::RawScan raw;
  std::string error;
  if (!hk::decode_scan(r, &raw, &error)) {
    FUZZ_CHECK(!error.empty(), "decode_scan refused without a reason");
    return;
  }
  const hk::ScanRequest& q = raw.request;
  FUZZ_CHECK(q.cluster >= 1 && q.end_step >= q.start_step && q.start_step >= 0, "request " + r.echo);
  const auto beams = static_cast<std::size_t>(q.beam_count());
  FUZZ_CHECK(raw.values_mm.size() == beams, "values != beam count for " + r.echo);
  const std::uint32_t top = q.chars_per_value() == 2 ? (1u << 12) : (1u << 18);
  for (std::uint32_t v : raw.values_mm) FUZZ_CHECK(v < top, "value wider than its characters");
  check_time(s, raw.timestamp_ms24);

  // Re-encoded as the sensor would send it, the block decodes to the same values.
  std::string bytes;
  hk::scip_scan_response(r.echo, r.status, raw.timestamp_ms24, raw.values_mm, q.chars_per_value(), &bytes);
  hk::ScipParser again;
  again.feed(bytes);
  hk::ScipResponse back;
  FUZZ_CHECK(again.next(back) && back.ok(), "re-encoded scan does not frame: " + back.error);
  hk::RawScan raw2;
  FUZZ_CHECK(hk::decode_scan(back, &raw2, &error), "re-encoded scan does not decode: " + error);
  FUZZ_CHECK(raw2.values_mm == raw.values_mm && raw2.timestamp_ms24 == raw.timestamp_ms24,
             "scan changed through scip_scan_response");

  hk::Scan scan;
  if (!hk::make_scan(raw, s.params, &scan, &error)) {
    FUZZ_CHECK(!error.empty() && (q.start_step < s.params.amin || q.end_step > s.params.amax),
               "make_scan refused a request inside AMIN..AMAX: " + error);
    return;
  }
  FUZZ_CHECK(scan.ranges_m.size() == beams, "Scan size != beam count");
  FUZZ_CHECK(std::isfinite(scan.angle_min_rad) && std::isfinite(scan.angle_increment_rad) &&
                 scan.angle_increment_rad > 0,
             "Scan geometry");
  for (float x : scan.ranges_m) {
    FUZZ_CHECK(std::isnan(x) || (x >= scan.range_min_m - 1e-6 && x <= scan.range_max_m + 1e-6),
               "range outside DMIN..DMAX: " + std::to_string(x));
  }
  magnav::nav::LidarScan nav;
  hk::to_nav_scan(scan, 0.25, &nav);
  FUZZ_CHECK(nav.ranges_m.size() == beams && nav.valid.size() == beams, "LidarScan size");
  for (std::size_t i = 0; i < beams; ++i) {
    FUZZ_CHECK(std::isfinite(nav.ranges_m[i]) && nav.valid[i] <= 1, "LidarScan beam");
    FUZZ_CHECK((nav.valid[i] == 1) == std::isfinite(scan.ranges_m[i]), "validity flag");
  }
}

void check_response(Session& s, const hk::ScipResponse& r) {
  FUZZ_CHECK(r.ok() == r.error.empty(), "ok() and error disagree");
  if (!r.ok()) return;
  FUZZ_CHECK(r.status.size() == 2 && !r.echo.empty(), "ok response without echo or status: " + r.echo);
  std::string error;
  if (r.code == "PP" || r.code == "VV" || r.code == "II") {
    hk::ScipParameters kv;
    if (!hk::parse_parameters(r, &kv, &error)) {
      FUZZ_CHECK(!error.empty(), "parse_parameters refused without a reason");
      return;
    }
    hk::SensorParameters p;
    if (r.code == "PP" && hk::parse_sensor_parameters(kv, &p, &error)) {
      FUZZ_CHECK(0 <= p.amin && p.amin <= p.afrt && p.afrt <= p.amax && p.amax < p.ares &&
                     0 < p.dmin_mm && p.dmin_mm < p.dmax_mm && p.scan_rpm > 0,
                 "PP accepted inconsistent parameters");
      s.params = p;  // as the session does: later scans use the sensor's own geometry
    }
    return;
  }
  if (r.code == "TM") {
    std::uint32_t t = 0;
    if (hk::decode_tm1(r, &t, &error)) check_time(s, t);
    return;
  }
  if (hk::is_scan_response(r)) check_scan(s, r);
  (void)hk::describe_status(r.code, r.status);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const char* text = reinterpret_cast<const char*>(data);
  hk::ScipParser whole;
  whole.feed(text, size);
  const auto responses = drain(whole);

  hk::ScipParser split;
  const auto cuts = magnav::fuzz::split_points(data, size);
  std::vector<hk::ScipResponse> responses2;
  std::size_t at = 0;
  for (std::size_t cut : cuts) {
    split.feed(text + at, cut - at);
    for (auto& r : drain(split)) responses2.push_back(std::move(r));
    FUZZ_CHECK(split.pending_bytes() <= hk::ScipParser::kMaxBlockBytes, "pending block unbounded");
    at = cut;
  }
  split.feed(text + at, size - at);
  for (auto& r : drain(split)) responses2.push_back(std::move(r));

  const hk::ScipParserStats& a = whole.stats();
  const hk::ScipParserStats& b = split.stats();
  FUZZ_CHECK(a.bytes == size && b.bytes == size, "byte counter");
  FUZZ_CHECK(a.responses == b.responses && a.errors == b.errors, "counters depend on the cut");
  FUZZ_CHECK(whole.pending_bytes() == split.pending_bytes() &&
                 whole.pending_bytes() <= hk::ScipParser::kMaxBlockBytes,
             "pending bytes");
  FUZZ_CHECK(responses.size() == a.responses + a.errors && responses2.size() == responses.size(),
             "responses out != good + bad (" + std::to_string(responses.size()) + ", " +
                 std::to_string(responses2.size()) + ")");
  std::uint64_t good = 0;
  Session session;
  for (std::size_t i = 0; i < responses.size(); ++i) {
    FUZZ_CHECK(same(responses[i], responses2[i]), "response " + std::to_string(i) + " depends on the cut");
    good += responses[i].ok() ? 1 : 0;
    check_response(session, responses[i]);
  }
  FUZZ_CHECK(good == a.responses, "good responses != counter");
  return 0;
}

#pragma once
// A fake Hokuyo (UTM-30LX-like by default) speaking SCIP 2.0, as a FakeDevice behaviour. Its
// scans are a deterministic function of (seed, scan number, beam); beams every `invalid_every`
// carry an error code below DMIN. Built only from the driver's encoder (the sensor side).
#include <cstdint>
#include <string>
#include <vector>

#include "server/drivers/hokuyo/scip_encoder.h"
#include "server/drivers/hokuyo/scip_messages.h"
#include "tests/drivers/fake_device.h"

namespace magnav::test {
namespace hokuyo = magnav::drivers::hokuyo;

struct FakeUrgOptions {
  int amin = 0, amax = 1080, afrt = 540, ares = 1440, dmin = 23, dmax = 60000, scan_rpm = 2400;
  std::uint32_t start_time_ms24 = 1000;  // the sensor clock at its first scan
  int scan_period_ms = 25;
  int invalid_every = 7;
  std::uint64_t seed = 1;
  bool streaming_at_start = false;  // a sensor left streaming MD by an earlier connection
  int corrupt_scan = -1;            // this scan number goes out with one byte changed
};

class FakeUrg : public Behaviour {
 public:
  explicit FakeUrg(FakeUrgOptions o = {}) : o_(o) {
    streaming_ = o.streaming_at_start;
    if (streaming_) {
      md_echo_ = "MD0000108001000";
      start_ = o.amin, end_ = o.amax, cluster_ = 1;
    }
  }

  static std::uint32_t range_mm(std::uint64_t seed, std::uint64_t scan, int beam, const FakeUrgOptions& o) {
    if (o.invalid_every > 0 && beam % o.invalid_every == 3) return static_cast<std::uint32_t>(beam % 20);
    std::uint64_t h = seed * 0x9E3779B97F4A7C15ull ^ (scan * 0xBF58476D1CE4E5B9ull) ^ (static_cast<std::uint64_t>(beam) * 0x94D049BB133111EBull);
    h ^= h >> 31;
    h *= 0xD6E8FEB86659FD93ull;
    h ^= h >> 32;
    return static_cast<std::uint32_t>(o.dmin + h % static_cast<std::uint64_t>(30000));
  }

  std::vector<std::uint32_t> values(std::uint64_t scan, int start, int end, int cluster) const {
    std::vector<std::uint32_t> v;
    for (int s = start; s <= end; s += cluster) v.push_back(range_mm(o_.seed, scan, s, o_));
    return v;
  }

  std::string on_input(const std::string& bytes) override {
    std::string out;
    pending_ += bytes;
    for (;;) {
      const auto lf = pending_.find('\n');
      if (lf == std::string::npos) break;
      const std::string cmd = pending_.substr(0, lf);
      pending_.erase(0, lf + 1);
      out += handle(cmd);
    }
    return out;
  }
  bool streaming() const override { return streaming_; }
  // Still streaming from an earlier connection: the host meets the second half of one scan and
  // a whole one before its QT lands.
  std::string on_connect() override {
    if (!streaming_) return {};
    half_scan_pending_ = true;
    std::string s = produce();
    return s + produce();
  }
  std::string produce() override {
    std::string s;
    const std::uint32_t t = now_ms24();
    hokuyo::scip_scan_response(md_echo_, "99", t, values(scans_sent_, start_, end_, cluster_), 3, &s);
    if (static_cast<int>(scans_sent_) == o_.corrupt_scan) s[s.size() / 2] ^= 0x01;
    ++scans_sent_;
    if (half_scan_pending_) {  // the connection opens in the middle of a scan
      half_scan_pending_ = false;
      s = s.substr(s.size() / 2);
    }
    return s;
  }

  std::uint64_t scans_sent() const { return scans_sent_; }
  std::uint32_t now_ms24() const {
    return static_cast<std::uint32_t>(o_.start_time_ms24 + scans_sent_ * static_cast<std::uint64_t>(o_.scan_period_ms)) & 0xFFFFFF;
  }
  const FakeUrgOptions& options() const { return o_; }

 private:
  std::string handle(const std::string& cmd) {
    using hokuyo::scip_parameter_response;
    using hokuyo::scip_simple_response;
    if (cmd == "QT") {
      streaming_ = false;
      half_scan_pending_ = false;
      return scip_simple_response(cmd, "00");
    }
    if (cmd == "SCIP2.0") return scip_simple_response(cmd, "0E");
    if (cmd == "BM") return scip_simple_response(cmd, "00");
    if (cmd == "VV") {
      return scip_parameter_response(cmd, "00", {{"VEND", "Hokuyo Automatic Co.,Ltd."},
                                                 {"PROD", "SOKUIKI Sensor TOP-URG UTM-30LX"},
                                                 {"FIRM", "1.2.3(fake)"},
                                                 {"PROT", "SCIP 2.0"},
                                                 {"SERI", "H0000001"}});
    }
    if (cmd == "PP") {
      return scip_parameter_response(cmd, "00", {{"MODL", "UTM-30LX"},
                                                 {"DMIN", std::to_string(o_.dmin)},
                                                 {"DMAX", std::to_string(o_.dmax)},
                                                 {"ARES", std::to_string(o_.ares)},
                                                 {"AMIN", std::to_string(o_.amin)},
                                                 {"AMAX", std::to_string(o_.amax)},
                                                 {"AFRT", std::to_string(o_.afrt)},
                                                 {"SCAN", std::to_string(o_.scan_rpm)}});
    }
    if (cmd == "II") {
      return scip_parameter_response(cmd, "00", {{"MODL", "UTM-30LX"}, {"LASR", "OFF"},
                                                 {"SCSP", "2400"}, {"MESM", "Idle"},
                                                 {"SBPS", "Full Speed"}, {"STAT", "Stable 000 no error."}});
    }
    if (cmd == "TM0" || cmd == "TM2") return scip_simple_response(cmd, "00");
    if (cmd == "TM1") {
      std::string s = cmd + "\n" + hokuyo::scip_status_line("00");
      std::string t;
      hokuyo::scip_encode(now_ms24(), 4, &t);
      s += t + hokuyo::scip_checksum(t) + "\n\n";
      return s;
    }
    hokuyo::ScanRequest q;
    std::string error;
    if (cmd.rfind("MD", 0) == 0 && hokuyo::parse_scan_echo(cmd, &q, &error)) {
      md_echo_ = cmd;
      start_ = q.start_step, end_ = q.end_step, cluster_ = q.cluster;
      streaming_ = true;
      return scip_simple_response(cmd, "00");
    }
    if (cmd.rfind("GD", 0) == 0 && hokuyo::parse_scan_echo(cmd, &q, &error)) {
      std::string s;
      hokuyo::scip_scan_response(cmd, "00", now_ms24(), values(scans_sent_++, q.start_step, q.end_step, q.cluster), 3, &s);
      return s;
    }
    return scip_simple_response(cmd, "0E");
  }

  FakeUrgOptions o_;
  std::string pending_;
  bool streaming_ = false;
  bool half_scan_pending_ = false;
  std::string md_echo_;
  int start_ = 0, end_ = 0, cluster_ = 1;
  std::uint64_t scans_sent_ = 0;
};

}  // namespace magnav::test

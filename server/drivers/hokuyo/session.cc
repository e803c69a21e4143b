#include "server/drivers/hokuyo/session.h"

namespace magnav::drivers::hokuyo {
namespace {

using Code = SessionStatus::Code;

SessionStatus protocol(std::string m) { return SessionStatus{Code::kProtocol, std::move(m)}; }

std::string strip_lf(const std::string& command) {
  std::string e = command;
  while (!e.empty() && (e.back() == '\n' || e.back() == '\r')) e.pop_back();
  return e;
}

}  // namespace

ScipSession::ScipSession(io::FdStream stream, HostClock clock, SessionOptions options)
    : stream_(std::move(stream)), clock_(std::move(clock)), opt_(options), clock_map_(options.clock) {}

SessionStatus ScipSession::from_io(const io::IoResult& r) {
  switch (r.status) {
    case io::IoStatus::kOk: return {};
    case io::IoStatus::kTimeout: return SessionStatus{Code::kTimeout, r.message};
    case io::IoStatus::kDisconnected: return SessionStatus{Code::kDisconnected, r.message};
    case io::IoStatus::kError: return SessionStatus{Code::kDisconnected, r.message};
  }
  return protocol("?");
}

SessionStatus ScipSession::read_response(ScipResponse* out) {
  std::uint8_t buf[4096];
  for (;;) {
    if (parser_.next(*out)) return {};
    const io::IoResult r = stream_.read_some(buf, sizeof buf, opt_.read_timeout_ms);
    if (!r.ok()) {
      SessionStatus s = from_io(r);
      if (s.code == Code::kTimeout) s.message = "sensor silent for " + std::to_string(opt_.read_timeout_ms) + " ms";
      return s;
    }
    last_read_s_ = clock_();
    parser_.feed(reinterpret_cast<const char*>(buf), r.bytes);
  }
}

SessionStatus ScipSession::request(const std::string& command, ScipResponse* out) {
  const std::string echo = strip_lf(command);
  const io::IoResult w = stream_.write_all(command, opt_.read_timeout_ms);
  if (!w.ok()) return from_io(w);
  for (int skipped = 0; skipped <= opt_.max_skipped_responses; ++skipped) {
    if (SessionStatus s = read_response(out); !s.ok()) {
      s.message = echo + ": " + s.message;
      return s;
    }
    if (out->echo == echo) {
      if (!out->ok()) return protocol(out->error);
      return {};
    }
    // A leftover of an earlier stream (MD scans until our QT lands, a half block): dropped.
    if (!out->ok()) {
      ++bad_blocks_;
      last_error_ = out->error;
    }
  }
  return protocol(echo + ": no response with this echo among " +
                  std::to_string(opt_.max_skipped_responses) + " responses");
}

SessionStatus ScipSession::expect_ok(const std::string& command, const char* ok2, ScipResponse* out) {
  if (SessionStatus s = request(command, out); !s.ok()) return s;
  if (out->status != "00" && !(ok2 && out->status == ok2)) {
    return protocol(describe_status(out->code, out->status));
  }
  return {};
}

SessionStatus ScipSession::open() {
  ScipResponse r;
  // QT first: it stops a sensor still streaming from an earlier connection; the drain happens
  // in request(), which skips everything until QT's own echo.
  if (SessionStatus s = expect_ok("QT\n", nullptr, &r); !s.ok()) return s;
  if (SessionStatus s = expect_ok("SCIP2.0\n", "0E", &r); !s.ok()) return s;
  std::string error;
  if (SessionStatus s = expect_ok("VV\n", nullptr, &r); !s.ok()) return s;
  if (!parse_parameters(r, &identity_.vv, &error)) return protocol(error);
  if (SessionStatus s = expect_ok("PP\n", nullptr, &r); !s.ok()) return s;
  if (!parse_parameters(r, &identity_.pp, &error) ||
      !parse_sensor_parameters(identity_.pp, &identity_.params, &error)) {
    return protocol(error);
  }
  if (SessionStatus s = expect_ok("II\n", nullptr, &r); !s.ok()) return s;
  if (!parse_parameters(r, &identity_.ii, &error)) return protocol(error);
  return sync_clock();
}

SessionStatus ScipSession::sync_clock() {
  clock_map_.reset();
  unwrap_.reset();
  if (opt_.tm_syncs <= 0) return {};
  ScipResponse r;
  if (SessionStatus s = expect_ok("TM0\n", nullptr, &r); !s.ok()) return s;
  for (int i = 0; i < opt_.tm_syncs; ++i) {
    const double t0 = clock_();
    if (SessionStatus s = expect_ok("TM1\n", nullptr, &r); !s.ok()) return s;
    const double t1 = last_read_s_;
    std::uint32_t ts = 0;
    std::string error;
    if (!decode_tm1(r, &ts, &error)) return protocol(error);
    // The first TM1 fixes the unwrapper's epoch, so scans continue on the same time line.
    const double sensor_s = static_cast<double>(unwrap_.unwrap(ts)) * 1e-3;
    clock_map_.add_sync(t0, t1, sensor_s);
  }
  return expect_ok("TM2\n", nullptr, &r);
}

SessionStatus ScipSession::start_streaming() {
  const SensorParameters& p = identity_.params;
  const int start = opt_.start_step < 0 ? p.amin : opt_.start_step;
  const int end = opt_.end_step < 0 ? p.amax : opt_.end_step;
  if (start < p.amin || end > p.amax || end < start || opt_.cluster < 1 || opt_.cluster > 99) {
    return protocol("MD: steps " + std::to_string(start) + ".." + std::to_string(end) +
                    " cluster " + std::to_string(opt_.cluster) + " do not fit AMIN..AMAX " +
                    std::to_string(p.amin) + ".." + std::to_string(p.amax));
  }
  const std::string cmd = md_command(start, end, opt_.cluster, 0, 0);
  md_echo_ = strip_lf(cmd);
  ScipResponse r;
  return expect_ok(cmd, nullptr, &r);
}

SessionStatus ScipSession::read_scan(Scan* out) {
  ScipResponse r;
  for (;;) {
    if (SessionStatus s = read_response(&r); !s.ok()) return s;
    std::string error;
    if (!r.ok()) {
      ++bad_blocks_;
      last_error_ = r.error;
      continue;
    }
    if (r.echo != md_echo_ || r.status != "99") {
      if (r.code == "MD" && r.status != "99" && r.status != "00") {
        return protocol(describe_status(r.code, r.status));
      }
      continue;  // not ours (a late ack, another command's reply)
    }
    if (!decode_scan(r, &raw_, &error) || !make_scan(raw_, identity_.params, out, &error)) {
      ++bad_blocks_;
      last_error_ = error;
      continue;
    }
    out->sequence = scans_++;
    out->sensor_stamp_s = static_cast<double>(unwrap_.unwrap(raw_.timestamp_ms24)) * 1e-3;
    out->host_arrival_s = last_read_s_;
    clock_map_.add_arrival(out->sensor_stamp_s, out->host_arrival_s);
    out->host_stamp_s = clock_map_.to_host(out->sensor_stamp_s);
    return {};
  }
}

SessionStatus ScipSession::stop_streaming() {
  ScipResponse r;
  return expect_ok("QT\n", nullptr, &r);
}

SessionStatus ScipSession::reconnect(io::FdStream stream) {
  stream_ = std::move(stream);
  parser_.reset();
  md_echo_.clear();
  return open();
}

}  // namespace magnav::drivers::hokuyo

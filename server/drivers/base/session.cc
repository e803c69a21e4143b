#include "server/drivers/base/session.h"

namespace magnav::drivers::base {
namespace {
using Code = SessionStatus::Code;
SessionStatus from_io(const io::IoResult& r, int timeout_ms) {
  if (r.status == io::IoStatus::kTimeout) {
    return {Code::kTimeout, "no telemetry for " + std::to_string(timeout_ms) + " ms"};
  }
  return {Code::kDisconnected, r.message};
}
}  // namespace

BaseSession::BaseSession(io::FdStream stream, HostClock clock, SessionOptions o)
    : stream_(std::move(stream)), clock_(std::move(clock)), opt_(o) {}

SessionStatus BaseSession::write(const std::string& line) {
  const io::IoResult w = stream_.write_all(line, opt_.read_timeout_ms);
  return w.ok() ? SessionStatus{} : from_io(w, opt_.read_timeout_ms);
}

SessionStatus BaseSession::read_message(BaseMessage* out) {
  char buf[1024];
  for (;;) {
    if (parser_.next(*out)) {
      if (out->kind == BaseMessage::Kind::kError) {
        ++base_errors_;
        last_error_ = "base: " + out->text;
      } else if (out->kind == BaseMessage::Kind::kInvalid) {
        last_error_ = out->text;
      } else if (out->kind == BaseMessage::Kind::kBattery) {
        battery_ = out->battery;
      }
      return {};
    }
    const io::IoResult r = stream_.read_some(reinterpret_cast<std::uint8_t*>(buf), sizeof buf, opt_.read_timeout_ms);
    if (!r.ok()) return from_io(r, opt_.read_timeout_ms);
    last_read_s_ = clock_();
    parser_.feed(buf, r.bytes);
  }
}

SessionStatus BaseSession::identify(Identity* out) {
  if (SessionStatus s = write(query_line(++seq_)); !s.ok()) return s;
  BaseMessage m;
  for (int i = 0; i <= opt_.max_skipped_lines; ++i) {
    if (SessionStatus s = read_message(&m); !s.ok()) {
      s.message = "Q: " + s.message;
      return s;
    }
    if (m.kind == BaseMessage::Kind::kIdentity) {
      *out = m.identity;
      return {};
    }
  }
  return {Code::kProtocol, "Q: no identity line among " + std::to_string(opt_.max_skipped_lines) + " lines"};
}

SessionStatus BaseSession::send_velocity(double v_mps, double omega_radps) {
  return write(velocity_line(++seq_, v_mps, omega_radps));
}

SessionStatus BaseSession::send_stop() { return write(stop_line(++seq_)); }

SessionStatus BaseSession::read_telemetry(Telemetry* out, double* host_arrival_s) {
  BaseMessage m;
  for (int i = 0; i <= opt_.max_skipped_lines; ++i) {
    if (SessionStatus s = read_message(&m); !s.ok()) return s;
    if (m.kind == BaseMessage::Kind::kTelemetry) {
      *out = m.telemetry;
      if (host_arrival_s) *host_arrival_s = last_read_s_;
      return {};
    }
  }
  return {Code::kProtocol, "no telemetry line among " + std::to_string(opt_.max_skipped_lines) + " lines"};
}

}  // namespace magnav::drivers::base

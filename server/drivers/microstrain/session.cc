#include "server/drivers/microstrain/session.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace magnav::drivers::microstrain {
namespace {
using Code = SessionStatus::Code;
SessionStatus protocol(std::string m) { return SessionStatus{Code::kProtocol, std::move(m)}; }
}  // namespace

MipSession::MipSession(io::FdStream stream, HostClock clock, SessionOptions options)
    : stream_(std::move(stream)), clock_(std::move(clock)), opt_(options) {}

SessionStatus MipSession::from_io(const io::IoResult& r) const {
  if (r.status == io::IoStatus::kTimeout) {
    return SessionStatus{Code::kTimeout, "device silent for " + std::to_string(opt_.read_timeout_ms) + " ms"};
  }
  return SessionStatus{Code::kDisconnected, r.message};
}

SessionStatus MipSession::read_packet(MipPacket* out) {
  std::uint8_t buf[2048];
  for (;;) {
    if (parser_.next(*out)) return {};
    const io::IoResult r = stream_.read_some(buf, sizeof buf, opt_.read_timeout_ms);
    if (!r.ok()) return from_io(r);
    last_read_s_ = clock_();
    parser_.feed(buf, r.bytes);
  }
}

SessionStatus MipSession::command(const std::vector<std::uint8_t>& packet, MipPacket* reply) {
  if (packet.size() < 6) return protocol("command packet too short");
  const std::uint8_t set = packet[2], cmd = packet[5];
  const io::IoResult w = stream_.write_all(
      std::string_view(reinterpret_cast<const char*>(packet.data()), packet.size()), opt_.read_timeout_ms);
  if (!w.ok()) return from_io(w);
  char what[32];
  std::snprintf(what, sizeof what, "command 0x%02X 0x%02X", set, cmd);
  for (int skipped = 0; skipped <= opt_.max_skipped_packets; ++skipped) {
    if (SessionStatus s = read_packet(reply); !s.ok()) {
      s.message = std::string(what) + ": " + s.message;
      return s;
    }
    if (const auto ack = find_ack(*reply, set, cmd)) {
      if (*ack != 0) return protocol(std::string(what) + ": " + describe_nack(*ack));
      return {};
    }
  }
  return protocol(std::string(what) + ": no ACK among " + std::to_string(opt_.max_skipped_packets) + " packets");
}

SessionStatus MipSession::open() {
  parser_.reset();
  MipPacket r;
  if (SessionStatus s = command(cmd_set_idle(), &r); !s.ok()) return s;
  if (SessionStatus s = command(cmd_get_device_info(), &r); !s.ok()) return s;
  std::string error;
  if (!decode_device_info(r, &info_, &error)) return protocol(error);
  if (SessionStatus s = command(cmd_get_imu_base_rate(), &r); !s.ok()) return s;
  base_rate_hz_ = 0;
  for (const MipField& f : r.fields) {
    if (f.descriptor == desc::kImuBaseRateReply && f.data.size() == 2) {
      base_rate_hz_ = (f.data[0] << 8) | f.data[1];
    }
  }
  if (base_rate_hz_ <= 0) return protocol("IMU base rate: no reply field 0x83");
  if (!(opt_.rate_hz > 0 && opt_.rate_hz <= base_rate_hz_)) {
    return protocol("rate " + std::to_string(opt_.rate_hz) + " Hz outside (0, base rate " +
                    std::to_string(base_rate_hz_) + " Hz]");
  }
  decimation_ = std::max(1, static_cast<int>(std::lround(base_rate_hz_ / opt_.rate_hz)));
  const std::vector<std::uint8_t> fields{desc::kScaledAccel, desc::kScaledGyro, desc::kScaledMag,
                                         desc::kInternalTimestamp};
  const auto dec = static_cast<std::uint16_t>(decimation_);
  SessionStatus s = command(cmd_imu_message_format(fields, dec), &r);
  new_format_ = false;
  if (!s.ok() && s.message.find("unknown command") != std::string::npos) {
    new_format_ = true;
    s = command(cmd_message_format(desc::kSensorDataSet, fields, dec), &r);
  }
  if (!s.ok()) return s;
  if (SessionStatus e = command(cmd_data_stream(new_format_ ? desc::kSensorDataSet : 0x01, true), &r);
      !e.ok()) {
    return e;
  }
  return command(cmd_resume(), &r);
}

SessionStatus MipSession::read_sample(ImuSample* out) {
  MipPacket p;
  for (;;) {
    if (SessionStatus s = read_packet(&p); !s.ok()) return s;
    if (p.descriptor_set != desc::kSensorDataSet) continue;
    std::string error;
    if (!decode_imu(p, &out->data, &error)) {  // a field of the wrong size: counted, skipped
      ++bad_samples_;
      last_error_ = error;
      continue;
    }
    out->host_arrival_s = last_read_s_;
    out->sequence = samples_++;
    return {};
  }
}

}  // namespace magnav::drivers::microstrain

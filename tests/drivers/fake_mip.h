#pragma once
// A fake MicroStrain GX4/GX5-class device speaking MIP, as a FakeDevice behaviour: it ACKs the
// commands the session sends, answers device info and the IMU base rate, and once resumed with
// the IMU stream enabled streams 0x80 packets whose field is a function of the sample number.
// `new_firmware`: NACKs 0x0C 0x08 as unknown (as newer firmware does) and takes 0x0C 0x0F.
// `garbage_every`: bytes of noise (with a false sync) before every n-th packet.
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "server/drivers/microstrain/mip_messages.h"
#include "server/drivers/microstrain/mip_parser.h"
#include "tests/drivers/fake_device.h"

namespace magnav::test {
namespace ms = magnav::drivers::microstrain;

struct FakeMipOptions {
  bool new_firmware = false;
  int garbage_every = 0;
  bool streaming_at_start = false;
  std::uint16_t base_rate_hz = 1000;
};

// The fake's field: a level sensor turning at 0.01 rad per sample under a field with
// horizontal 0.3 G and vertical 0.35 G down (device z is down).
inline ms::ImuData fake_mip_sample(std::uint64_t i) {
  ms::ImuData d;
  const double heading = 0.01 * static_cast<double>(i);  // counter-clockwise from north
  d.accel_g = std::array<double, 3>{0.0, 0.0, -1.0};
  d.gyro_radps = std::array<double, 3>{0.0, 0.0, -0.4};
  // North (horizontal 0.3 G) in the device frame (x fwd, y right) for a CCW heading h:
  // m_x = 0.3 cos h, m_y = 0.3 sin h; m_z = +0.35 (down).
  d.mag_gauss = std::array<double, 3>{0.3 * std::cos(heading), 0.3 * std::sin(heading), 0.35};
  d.internal_ticks = static_cast<std::uint32_t>(i * 625);
  return d;
}

class FakeMip : public Behaviour {
 public:
  explicit FakeMip(FakeMipOptions o = {}) : o_(o) { streaming_ = o.streaming_at_start; }

  std::string on_input(const std::string& bytes) override {
    parser_.feed(reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size());
    std::string out;
    ms::MipPacket p;
    while (parser_.next(p)) out += handle(p);
    return out;
  }
  bool streaming() const override { return streaming_; }
  std::string produce() override {
    std::string s;
    if (o_.garbage_every > 0 && sent_ % static_cast<std::uint64_t>(o_.garbage_every) == 1) {
      s += std::string("\x75\x65\x80\x10garbage\x75", 12);
    }
    const auto pkt = ms::build_imu_packet(fake_mip_sample(sent_++));
    s.append(reinterpret_cast<const char*>(pkt.data()), pkt.size());
    return s;
  }

 private:
  static std::string bytes(const std::vector<std::uint8_t>& v) {
    return std::string(reinterpret_cast<const char*>(v.data()), v.size());
  }
  static std::string ack(std::uint8_t set, std::uint8_t cmd, std::uint8_t code,
                         std::vector<ms::MipField> extra = {}) {
    std::vector<ms::MipField> f{ms::MipField{ms::desc::kAckNack, {cmd, code}}};
    for (auto& e : extra) f.push_back(std::move(e));
    return bytes(ms::build_packet(set, f));
  }
  std::string handle(const ms::MipPacket& p) {
    if (p.fields.empty()) return {};
    const std::uint8_t set = p.descriptor_set, cmd = p.fields[0].descriptor;
    if (set == ms::desc::kBaseCommandSet) {
      if (cmd == ms::desc::kSetIdle) {
        streaming_ = false;
        return ack(set, cmd, 0);
      }
      if (cmd == ms::desc::kGetDeviceInfo) {
        std::vector<std::uint8_t> info{0x0B, 0xB8};  // firmware 3000
        auto str = [&](const std::string& s) {
          std::string t = s;
          t.resize(16, ' ');
          info.insert(info.end(), t.begin(), t.end());
        };
        str("3DM-GX5-25");
        str("6251-4220");
        str("6251.12345");
        str("I042Y");
        str("5g, 300dps");
        return ack(set, cmd, 0, {ms::MipField{ms::desc::kDeviceInfoReply, info}});
      }
      if (cmd == ms::desc::kResume) {
        streaming_ = stream_enabled_;
        return ack(set, cmd, 0);
      }
      return ack(set, cmd, 0x01);
    }
    if (set == ms::desc::k3dmCommandSet) {
      if (cmd == ms::desc::kGetImuBaseRate) {
        return ack(set, cmd, 0,
                   {ms::MipField{ms::desc::kImuBaseRateReply,
                                 {static_cast<std::uint8_t>(o_.base_rate_hz >> 8),
                                  static_cast<std::uint8_t>(o_.base_rate_hz)}}});
      }
      if (cmd == ms::desc::kImuMessageFormat) return ack(set, cmd, o_.new_firmware ? 0x01 : 0x00);
      if (cmd == ms::desc::kMessageFormat) return ack(set, cmd, o_.new_firmware ? 0x00 : 0x01);
      if (cmd == ms::desc::kDataStreamControl) {
        const auto& d = p.fields[0].data;
        const std::uint8_t want = o_.new_firmware ? ms::desc::kSensorDataSet : 0x01;
        if (d.size() != 3 || d[1] != want) return ack(set, cmd, 0x03);
        stream_enabled_ = d[2] != 0;
        return ack(set, cmd, 0);
      }
      return ack(set, cmd, 0x01);
    }
    return {};
  }

  FakeMipOptions o_;
  ms::MipParser parser_;
  bool streaming_ = false;
  bool stream_enabled_ = false;
  std::uint64_t sent_ = 0;
};

}  // namespace magnav::test

#include "server/drivers/microstrain/mip_messages.h"

#include <cstring>

namespace magnav::drivers::microstrain {
namespace {

std::uint32_t be32(const std::uint8_t* p) {
  return (std::uint32_t{p[0]} << 24) | (std::uint32_t{p[1]} << 16) | (std::uint32_t{p[2]} << 8) | p[3];
}
std::uint64_t be64(const std::uint8_t* p) { return (std::uint64_t{be32(p)} << 32) | be32(p + 4); }
float be_float(const std::uint8_t* p) {
  const std::uint32_t u = be32(p);
  float f;
  std::memcpy(&f, &u, 4);
  return f;
}
double be_double(const std::uint8_t* p) {
  const std::uint64_t u = be64(p);
  double d;
  std::memcpy(&d, &u, 8);
  return d;
}
void put32(std::uint32_t v, std::vector<std::uint8_t>* o) {
  for (int k = 3; k >= 0; --k) o->push_back(static_cast<std::uint8_t>(v >> (8 * k)));
}
void put64(std::uint64_t v, std::vector<std::uint8_t>* o) {
  put32(static_cast<std::uint32_t>(v >> 32), o);
  put32(static_cast<std::uint32_t>(v), o);
}
void put_float(double v, std::vector<std::uint8_t>* o) {
  const float f = static_cast<float>(v);
  std::uint32_t u;
  std::memcpy(&u, &f, 4);
  put32(u, o);
}
void put_double(double v, std::vector<std::uint8_t>* o) {
  std::uint64_t u;
  std::memcpy(&u, &v, 8);
  put64(u, o);
}

std::string fixed_string(const std::uint8_t* p, std::size_t n) {
  std::string s(reinterpret_cast<const char*>(p), n);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\0')) s.pop_back();
  std::size_t b = 0;
  while (b < s.size() && s[b] == ' ') ++b;
  for (char& c : s) {
    if (c < 0x20 || c > 0x7E) c = '?';
  }
  return s.substr(b);
}

std::vector<std::uint8_t> command(std::uint8_t set, std::uint8_t d, std::vector<std::uint8_t> data) {
  return build_packet(set, {MipField{d, std::move(data)}});
}

}  // namespace

bool decode_imu(const MipPacket& p, ImuData* out, std::string* error) {
  if (p.descriptor_set != desc::kSensorDataSet) {
    *error = "descriptor set " + std::to_string(p.descriptor_set) + " is not sensor data (0x80)";
    return false;
  }
  ImuData d;
  auto vec3 = [&](const MipField& f, const char* what, std::optional<std::array<double, 3>>* v) {
    if (f.data.size() != 12) {
      *error = std::string(what) + ": " + std::to_string(f.data.size()) + " bytes, want 12";
      return false;
    }
    *v = std::array<double, 3>{be_float(&f.data[0]), be_float(&f.data[4]), be_float(&f.data[8])};
    return true;
  };
  for (const MipField& f : p.fields) {
    switch (f.descriptor) {
      case desc::kScaledAccel:
        if (!vec3(f, "scaled accel (0x04)", &d.accel_g)) return false;
        break;
      case desc::kScaledGyro:
        if (!vec3(f, "scaled gyro (0x05)", &d.gyro_radps)) return false;
        break;
      case desc::kScaledMag:
        if (!vec3(f, "scaled mag (0x06)", &d.mag_gauss)) return false;
        break;
      case desc::kInternalTimestamp:
        if (f.data.size() != 4) {
          *error = "internal timestamp (0x0E): want 4 bytes";
          return false;
        }
        d.internal_ticks = be32(f.data.data());
        break;
      case desc::kGpsTimestamp:
        if (f.data.size() != 12) {
          *error = "GPS timestamp (0x12): want 12 bytes";
          return false;
        }
        d.gps_time_of_week_s = be_double(f.data.data());
        break;
      case desc::kReferenceTime:
        if (f.data.size() != 8) {
          *error = "reference time (0xD5): want 8 bytes";
          return false;
        }
        d.reference_time_ns = be64(f.data.data());
        break;
      default:
        ++d.unknown_fields;
    }
  }
  *out = d;
  return true;
}

bool decode_device_info(const MipPacket& p, DeviceInfo* out, std::string* error) {
  if (p.descriptor_set != desc::kBaseCommandSet) {
    *error = "not a base command set reply";
    return false;
  }
  for (const MipField& f : p.fields) {
    if (f.descriptor != desc::kDeviceInfoReply) continue;
    if (f.data.size() != 2 + 5 * 16) {
      *error = "device info (0x81): " + std::to_string(f.data.size()) + " bytes, want 82";
      return false;
    }
    DeviceInfo i;
    i.firmware_version = static_cast<std::uint16_t>((f.data[0] << 8) | f.data[1]);
    i.model_name = fixed_string(&f.data[2], 16);
    i.model_number = fixed_string(&f.data[18], 16);
    i.serial_number = fixed_string(&f.data[34], 16);
    i.lot_number = fixed_string(&f.data[50], 16);
    i.options = fixed_string(&f.data[66], 16);
    *out = i;
    return true;
  }
  *error = "no device info field (0x81) in the reply";
  return false;
}

std::optional<std::uint8_t> find_ack(const MipPacket& p, std::uint8_t set, std::uint8_t cmd) {
  if (p.descriptor_set != set) return std::nullopt;
  for (const MipField& f : p.fields) {
    if (f.descriptor == desc::kAckNack && f.data.size() == 2 && f.data[0] == cmd) return f.data[1];
  }
  return std::nullopt;
}

std::string describe_nack(std::uint8_t code) {
  switch (code) {
    case 0x00: return "ACK";
    case 0x01: return "NACK: unknown command";
    case 0x02: return "NACK: invalid checksum";
    case 0x03: return "NACK: invalid parameter";
    case 0x04: return "NACK: command failed";
    case 0x05: return "NACK: command timed out";
    default: return "NACK: error code " + std::to_string(code);
  }
}

std::vector<std::uint8_t> cmd_set_idle() { return command(desc::kBaseCommandSet, desc::kSetIdle, {}); }
std::vector<std::uint8_t> cmd_get_device_info() {
  return command(desc::kBaseCommandSet, desc::kGetDeviceInfo, {});
}
std::vector<std::uint8_t> cmd_resume() { return command(desc::kBaseCommandSet, desc::kResume, {}); }
std::vector<std::uint8_t> cmd_get_imu_base_rate() {
  return command(desc::k3dmCommandSet, desc::kGetImuBaseRate, {});
}

std::vector<std::uint8_t> cmd_imu_message_format(const std::vector<std::uint8_t>& descriptors,
                                                 std::uint16_t decimation) {
  std::vector<std::uint8_t> d{0x01, static_cast<std::uint8_t>(descriptors.size())};
  for (std::uint8_t x : descriptors) {
    d.push_back(x);
    d.push_back(static_cast<std::uint8_t>(decimation >> 8));
    d.push_back(static_cast<std::uint8_t>(decimation));
  }
  return command(desc::k3dmCommandSet, desc::kImuMessageFormat, std::move(d));
}

std::vector<std::uint8_t> cmd_message_format(std::uint8_t set, const std::vector<std::uint8_t>& descriptors,
                                             std::uint16_t decimation) {
  std::vector<std::uint8_t> d{0x01, set, static_cast<std::uint8_t>(descriptors.size())};
  for (std::uint8_t x : descriptors) {
    d.push_back(x);
    d.push_back(static_cast<std::uint8_t>(decimation >> 8));
    d.push_back(static_cast<std::uint8_t>(decimation));
  }
  return command(desc::k3dmCommandSet, desc::kMessageFormat, std::move(d));
}

std::vector<std::uint8_t> cmd_data_stream(std::uint8_t selector, bool enable) {
  return command(desc::k3dmCommandSet, desc::kDataStreamControl,
                 {0x01, selector, static_cast<std::uint8_t>(enable ? 1 : 0)});
}

std::vector<std::uint8_t> build_imu_packet(const ImuData& d) {
  std::vector<MipField> fields;
  auto add3 = [&](std::uint8_t id, const std::array<double, 3>& v) {
    MipField f{id, {}};
    for (double x : v) put_float(x, &f.data);
    fields.push_back(std::move(f));
  };
  if (d.reference_time_ns) {
    MipField f{desc::kReferenceTime, {}};
    put64(*d.reference_time_ns, &f.data);
    fields.push_back(std::move(f));
  }
  if (d.internal_ticks) {
    MipField f{desc::kInternalTimestamp, {}};
    put32(*d.internal_ticks, &f.data);
    fields.push_back(std::move(f));
  }
  if (d.gps_time_of_week_s) {
    MipField f{desc::kGpsTimestamp, {}};
    put_double(*d.gps_time_of_week_s, &f.data);
    f.data.insert(f.data.end(), {0, 0, 0, 0});  // week, flags
    fields.push_back(std::move(f));
  }
  if (d.accel_g) add3(desc::kScaledAccel, *d.accel_g);
  if (d.gyro_radps) add3(desc::kScaledGyro, *d.gyro_radps);
  if (d.mag_gauss) add3(desc::kScaledMag, *d.mag_gauss);
  return build_packet(desc::kSensorDataSet, fields);
}

}  // namespace magnav::drivers::microstrain

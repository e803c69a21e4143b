#pragma once
// MIP messages: the 0x80 sensor data set, the base command set (0x01) and the 3DM command set
// (0x0C) that configure streaming on GX4/GX5-class devices. Pure.
#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "server/drivers/microstrain/mip_parser.h"

namespace magnav::drivers::microstrain {

namespace desc {
inline constexpr std::uint8_t kBaseCommandSet = 0x01;
inline constexpr std::uint8_t kPing = 0x01, kSetIdle = 0x02, kGetDeviceInfo = 0x03, kResume = 0x06;
inline constexpr std::uint8_t kDeviceInfoReply = 0x81;
inline constexpr std::uint8_t k3dmCommandSet = 0x0C;
inline constexpr std::uint8_t kGetImuBaseRate = 0x06, kImuMessageFormat = 0x08,
                              kMessageFormat = 0x0F, kDataStreamControl = 0x11;
inline constexpr std::uint8_t kImuBaseRateReply = 0x83;
inline constexpr std::uint8_t kAckNack = 0xF1;
inline constexpr std::uint8_t kSensorDataSet = 0x80;
inline constexpr std::uint8_t kScaledAccel = 0x04, kScaledGyro = 0x05, kScaledMag = 0x06,
                              kInternalTimestamp = 0x0E, kGpsTimestamp = 0x12,
                              kReferenceTime = 0xD5;
}  // namespace desc

// One 0x80 packet's sensor values (frame: the device's x, y, z axes; z down when the label is up).
struct ImuData {
  std::optional<std::array<double, 3>> accel_g;      // 0x04 scaled accelerometer [g]
  std::optional<std::array<double, 3>> gyro_radps;   // 0x05 scaled gyro [rad/s]
  std::optional<std::array<double, 3>> mag_gauss;    // 0x06 scaled magnetometer [G]
  std::optional<std::uint32_t> internal_ticks;       // 0x0E device-specific ticks
  std::optional<double> gps_time_of_week_s;          // 0x12 GPS time of week [s]
  std::optional<std::uint64_t> reference_time_ns;    // 0xD5 reference time [ns]
  int unknown_fields = 0;                            // other descriptors (ignored)
};

// Decodes a 0x80 packet; false and *error for another set or a field of the wrong size.
bool decode_imu(const MipPacket& p, ImuData* out, std::string* error);

struct DeviceInfo {
  std::uint16_t firmware_version = 0;
  std::string model_name, model_number, serial_number, lot_number, options;
};
// Finds the 0x81 reply in a base-set packet; false when it is absent or malformed.
bool decode_device_info(const MipPacket& p, DeviceInfo* out, std::string* error);

// The ACK/NACK (field 0xF1) for `command` in a reply packet of `set`: nullopt when absent,
// else the error code (0 = ACK).
std::optional<std::uint8_t> find_ack(const MipPacket& p, std::uint8_t set, std::uint8_t command);
std::string describe_nack(std::uint8_t code);

// Commands (whole packets ready to write).
std::vector<std::uint8_t> cmd_set_idle();
std::vector<std::uint8_t> cmd_get_device_info();
std::vector<std::uint8_t> cmd_resume();
std::vector<std::uint8_t> cmd_get_imu_base_rate();
// GX4 / GX5 (and GX3-35/45): 0x0C 0x08 IMU message format, function 1 (use new settings).
std::vector<std::uint8_t> cmd_imu_message_format(const std::vector<std::uint8_t>& descriptors,
                                                 std::uint16_t decimation);
// Newer firmware (GX5 with MIP SDK v2 firmware, CV5, GQ7): 0x0C 0x0F with the descriptor set.
std::vector<std::uint8_t> cmd_message_format(std::uint8_t set, const std::vector<std::uint8_t>& descriptors,
                                             std::uint16_t decimation);
// 0x0C 0x11: enable (or disable) the stream of device `selector` (0x01 IMU on GX4/GX5).
std::vector<std::uint8_t> cmd_data_stream(std::uint8_t selector, bool enable);

// Builds a 0x80 packet (for fakes and benchmarks).
std::vector<std::uint8_t> build_imu_packet(const ImuData& d);

}  // namespace magnav::drivers::microstrain

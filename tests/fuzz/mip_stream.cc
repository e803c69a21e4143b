// libFuzzer target: the MicroStrain MIP stream (server/drivers/microstrain/: MipParser framing,
// Fletcher-16, resync; decode_imu of 0x80 packets; to_nav_sample, what MipSession does with the
// bytes it reads). Contract: any bytes, fed whole or in up to four data-derived reads, give the
// same packets and the same counters; every byte is accounted for (skipped + packets + at most
// one partial packet); a packet rebuilt with build_packet re-parses to itself; a decoded 0x80
// sample re-encoded with build_imu_packet decodes to the same values; a sample accepted by
// to_nav_sample has finite bz and theta_y in [-pi, pi].
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "server/drivers/microstrain/mip_messages.h"
#include "server/drivers/microstrain/mip_parser.h"
#include "server/drivers/microstrain/nav_sample.h"
#include "tests/fuzz/fuzz_check.h"
#include "tests/fuzz/stream_split.h"

namespace ms = magnav::drivers::microstrain;

namespace {

bool same_fields(const ms::MipPacket& a, const ms::MipPacket& b) {
  if (a.descriptor_set != b.descriptor_set || a.fields.size() != b.fields.size()) return false;
  for (std::size_t i = 0; i < a.fields.size(); ++i) {
    if (a.fields[i].descriptor != b.fields[i].descriptor || a.fields[i].data != b.fields[i].data) return false;
  }
  return true;
}

// Float fields go through float -> double -> float: equal, or both NaN.
bool same_value(double a, double b) { return (std::isnan(a) && std::isnan(b)) || a == b; }
bool same_vec(const std::optional<std::array<double, 3>>& a, const std::optional<std::array<double, 3>>& b) {
  if (a.has_value() != b.has_value()) return false;
  if (!a) return true;
  for (int k = 0; k < 3; ++k)
    if (!same_value((*a)[k], (*b)[k])) return false;
  return true;
}

std::vector<ms::MipPacket> drain(ms::MipParser& p) {
  std::vector<ms::MipPacket> out;
  ms::MipPacket pkt;
  while (p.next(pkt)) out.push_back(pkt);
  return out;
}

void check_sample(const ms::MipPacket& pkt, std::uint64_t seq) {
  ms::ImuData d;
  std::string error;
  if (!ms::decode_imu(pkt, &d, &error)) {
    FUZZ_CHECK(!error.empty(), "decode_imu refused without a reason");
    return;
  }
  FUZZ_CHECK(pkt.descriptor_set == ms::desc::kSensorDataSet, "decoded a packet of another set");
  // Re-encoded, the sample decodes to the same values.
  ms::MipParser again;
  const auto bytes = ms::build_imu_packet(d);
  again.feed(bytes.data(), bytes.size());
  ms::MipPacket back;
  FUZZ_CHECK(again.next(back), "build_imu_packet output does not parse: " + again.last_error());
  ms::ImuData d2;
  FUZZ_CHECK(ms::decode_imu(back, &d2, &error), "build_imu_packet output does not decode: " + error);
  FUZZ_CHECK(same_vec(d.accel_g, d2.accel_g) && same_vec(d.gyro_radps, d2.gyro_radps) &&
                 same_vec(d.mag_gauss, d2.mag_gauss),
             "vectors changed through build_imu_packet");
  FUZZ_CHECK(d.internal_ticks == d2.internal_ticks && d.reference_time_ns == d2.reference_time_ns,
             "timestamps changed through build_imu_packet");
  FUZZ_CHECK(d.gps_time_of_week_s.has_value() == d2.gps_time_of_week_s.has_value() &&
                 (!d.gps_time_of_week_s || same_value(*d.gps_time_of_week_s, *d2.gps_time_of_week_s)),
             "GPS time changed through build_imu_packet");
  // The navigation sample, with and without the level fallback.
  ms::ImuSample s{d, 12.5, seq};
  for (const bool level : {false, true}) {
    ms::HeadingOptions o;
    o.level_without_accel = level;
    magnav::nav::MagnetometerSample n;
    std::string why;
    if (!ms::to_nav_sample(s, o, &n, &why)) {
      FUZZ_CHECK(!why.empty(), "to_nav_sample refused without a reason");
      continue;
    }
    FUZZ_CHECK(d.mag_gauss.has_value(), "a nav sample without a magnetometer field");
    FUZZ_CHECK(std::isfinite(n.bz_gauss), "bz is not finite: " + std::to_string(n.bz_gauss));
    FUZZ_CHECK(std::isfinite(n.theta_y_rad) && std::fabs(n.theta_y_rad) <= M_PI,
               "theta_y outside [-pi, pi]: " + std::to_string(n.theta_y_rad));
    FUZZ_CHECK(n.stamp_s == 12.5, "stamp is not the arrival time");
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  ms::MipParser whole;
  whole.feed(data, size);
  const auto packets = drain(whole);

  ms::MipParser split;
  const auto cuts = magnav::fuzz::split_points(data, size);
  std::size_t at = 0;
  std::vector<ms::MipPacket> packets2;
  for (std::size_t cut : cuts) {
    split.feed(data + at, cut - at);
    for (auto& p : drain(split)) packets2.push_back(std::move(p));
    at = cut;
  }
  split.feed(data + at, size - at);
  for (auto& p : drain(split)) packets2.push_back(std::move(p));

  const ms::MipParserStats& a = whole.stats();
  const ms::MipParserStats& b = split.stats();
  FUZZ_CHECK(a.bytes == size && b.bytes == size, "byte counter");
  FUZZ_CHECK(a.packets == b.packets && a.checksum_errors == b.checksum_errors &&
                 a.layout_errors == b.layout_errors && a.skipped_bytes == b.skipped_bytes,
             "counters depend on how the stream was cut");
  FUZZ_CHECK(packets.size() == a.packets && packets2.size() == packets.size(),
             "packets out != packets counted (" + std::to_string(packets.size()) + ", " +
                 std::to_string(packets2.size()) + ", " + std::to_string(a.packets) + ")");

  std::uint64_t packet_bytes = 0;
  for (std::size_t i = 0; i < packets.size(); ++i) {
    const ms::MipPacket& p = packets[i];
    FUZZ_CHECK(same_fields(p, packets2[i]), "packet " + std::to_string(i) + " depends on the cut");
    std::size_t payload = 0;
    for (const auto& f : p.fields) payload += f.data.size() + 2;
    FUZZ_CHECK(payload <= 255, "payload longer than its length byte");
    packet_bytes += 6 + payload;
    // Rebuilt, the packet is the same bytes' worth and parses to itself.
    const auto rebuilt = ms::build_packet(p.descriptor_set, p.fields);
    FUZZ_CHECK(rebuilt.size() == 6 + payload, "build_packet size");
    ms::MipParser again;
    again.feed(rebuilt.data(), rebuilt.size());
    ms::MipPacket back;
    FUZZ_CHECK(again.next(back) && same_fields(p, back) && again.stats().skipped_bytes == 0,
               "a parsed packet does not survive build_packet");
    check_sample(p, i);
    std::string error;
    ms::DeviceInfo info;
    if (!ms::decode_device_info(p, &info, &error)) FUZZ_CHECK(!error.empty(), "device info refused silently");
    (void)ms::find_ack(p, p.descriptor_set, 0x01);
  }
  // Every byte is skipped, in a packet, or in the one partial packet still buffered (< 261 bytes).
  FUZZ_CHECK(a.skipped_bytes + packet_bytes <= size && size - a.skipped_bytes - packet_bytes <= 260,
             "bytes unaccounted: " + std::to_string(size) + " in, " + std::to_string(a.skipped_bytes) +
                 " skipped, " + std::to_string(packet_bytes) + " in packets");
  return 0;
}

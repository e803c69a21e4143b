#pragma once
// MicroStrain MIP framing. Pure: no I/O, no clock; any bytes in, never a crash, bounded memory.
//
// Packet: 0x75 0x65 | descriptor set (1) | payload length N (1) | N payload bytes | ck1 ck2
// Payload: fields, each | field length L (1, incl. itself and the descriptor) | descriptor (1) |
// L-2 data bytes |; the field lengths must add up to N exactly. Checksum: Fletcher-16 over the
// header and payload, ck1 = sum of bytes mod 256, ck2 = sum of the running ck1 values mod 256.
// Multi-byte values are big-endian (floats IEEE-754).
//
// Resynchronisation: the parser searches for 0x75 0x65; when the packet there fails its checksum
// or its field layout, it drops the first sync byte only and searches again, so a sync pattern
// inside garbage or a packet cut short never costs the packet that follows.
#include <array>
#include <cstddef>
#include <cstdint>
#include <deque>
#include <string>
#include <vector>

namespace magnav::drivers::microstrain {

inline constexpr std::uint8_t kSync1 = 0x75;
inline constexpr std::uint8_t kSync2 = 0x65;

// Fletcher-16 as MIP defines it: {ck1, ck2}.
std::array<std::uint8_t, 2> mip_checksum(const std::uint8_t* data, std::size_t size);

struct MipField {
  std::uint8_t descriptor = 0;
  std::vector<std::uint8_t> data;  // without length and descriptor bytes
};

struct MipPacket {
  std::uint8_t descriptor_set = 0;
  std::vector<MipField> fields;
};

// Splits a checked payload into fields; false (and *error) when the lengths do not add up.
bool split_fields(const std::uint8_t* payload, std::size_t size, std::vector<MipField>* out,
                  std::string* error);

// A whole packet (with sync and checksum) from fields: the builder for commands and fakes.
std::vector<std::uint8_t> build_packet(std::uint8_t descriptor_set, const std::vector<MipField>& fields);

struct MipParserStats {
  std::uint64_t bytes = 0;
  std::uint64_t packets = 0;          // good packets
  std::uint64_t checksum_errors = 0;  // a sync pattern whose packet failed the checksum
  std::uint64_t layout_errors = 0;    // checksum right, fields wrong
  std::uint64_t skipped_bytes = 0;    // bytes dropped while searching for the sync
};

class MipParser {
 public:
  void feed(const std::uint8_t* data, std::size_t size);
  bool next(MipPacket& out);
  void reset();
  const MipParserStats& stats() const { return stats_; }
  const std::string& last_error() const { return last_error_; }

 private:
  void scan();
  std::vector<std::uint8_t> buf_;
  std::size_t start_ = 0;  // first unconsumed byte in buf_
  std::deque<MipPacket> ready_;
  MipParserStats stats_;
  std::string last_error_;
};

}  // namespace magnav::drivers::microstrain

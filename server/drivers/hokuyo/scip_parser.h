#pragma once
// SCIP 2.0 (Hokuyo URG/UTM) framing and line checks. Pure: no I/O, no clock, no allocation per
// byte; fuzzable (any bytes in, never a crash, never unbounded memory).
//
// A response is a block of LF-terminated lines ending with an empty line:
//   echo            the command as the host sent it (not checksummed)
//   SSc             two status characters and their checksum
//   body lines...   payload + one checksum character (see below)
//   (empty line)
// The checksum of a line is chr(((sum of its payload bytes) & 0x3F) + 0x30). Parameter lines
// (VV/PP/II) are "KEY:VALUE;c" with the checksum over "KEY:VALUE"; data lines (MD/GD/MS/GS,
// the TM1 time) carry the checksum as their last character over everything before it.
//
// Framing is by stream, not by read: feed() takes bytes in any split and complete responses come
// out of next() in order. A block that fails a check still comes out, with `error` saying which
// line is wrong; the caller counts and drops it.
#include <cstddef>
#include <cstdint>
#include <deque>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace magnav::drivers::hokuyo {

// The SCIP 2.0 checksum character of a payload.
char scip_checksum(std::string_view payload);

// Decodes a 2-, 3- or 4-character SCIP value (6 bits per character, offset 0x30). nullopt when
// a character is outside 0x30..0x6F or the width is not 1..4.
std::optional<std::uint32_t> scip_decode(std::string_view chars);

// One framed response.
struct ScipResponse {
  std::string echo;    // the echo line as received (e.g. "MD0044072501000")
  std::string code;    // the command name: the first 2 echo characters, or "SCIP2.0"
  std::string status;  // the two status characters ("00", "99", "0E", ...); empty if missing
  // Body lines with their checksum (and, for parameter lines, the ';') removed.
  std::vector<std::string> lines;
  std::string error;  // empty when every check passed; otherwise what is wrong

  bool ok() const { return error.empty(); }
};

struct ScipParserStats {
  std::uint64_t bytes = 0;
  std::uint64_t responses = 0;  // good ones
  std::uint64_t errors = 0;     // blocks that failed a check (incl. oversize)
};

class ScipParser {
 public:
  // A block longer than this is dropped (error) and the parser skips to the next empty line.
  // 1081 beams of 3 characters are about 3.3 kB; ME (range+intensity) of 1440 steps about 9 kB.
  static constexpr std::size_t kMaxBlockBytes = 64 * 1024;

  void feed(const char* data, std::size_t size);
  void feed(std::string_view s) { feed(s.data(), s.size()); }
  // Pops the oldest complete response; false when none is complete yet.
  bool next(ScipResponse& out);
  // Drops buffered bytes and queued responses (after a reconnect).
  void reset();

  std::size_t pending_bytes() const { return block_.size(); }
  const ScipParserStats& stats() const { return stats_; }

 private:
  void finish_block();

  std::string block_;  // the current block's bytes so far (lines with their LFs)
  bool last_was_lf_ = true;  // so that LFs between blocks are skipped
  bool overflow_ = false;
  std::deque<ScipResponse> ready_;
  ScipParserStats stats_;
};

// Parses one framed block (lines without the final empty line, LF separated) into a response.
// Exposed for tests and the fuzz corpus.
ScipResponse parse_scip_block(std::string_view block);

}  // namespace magnav::drivers::hokuyo

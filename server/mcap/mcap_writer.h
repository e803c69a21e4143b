#pragma once
// An MCAP file writer (MCAP format version 0, the "MCAP0" magic), written from the format's
// specification: header, schemas, channels, messages in uncompressed chunks, one message index
// record per channel after each chunk, attachments, metadata, data end, and a summary section
// (schemas, channels, statistics, chunk/attachment/metadata indexes) with its summary offsets
// and the footer. Every CRC the format has is filled in (CRC-32, ISO-HDLC: reflected polynomial
// 0xEDB88320, initial value and final XOR 0xFFFFFFFF): chunks (of the uncompressed records),
// attachments, the data section (every byte from the leading magic up to the Data End record)
// and the summary (from the summary's first byte through the footer's summary_offset_start).
//
// Chunks are not compressed (compression ""): the format allows it, readers need no codec, and
// a run's JSON messages are small. Pure: std only, no files, no clocks; the file is built in
// memory and returned by finish(), or streamed: take_bytes() hands over what is complete so far
// (the caller appends it to its file), finish() then returns the rest. One thread at a time.
#include <cstdint>
#include <map>
#include <string>
#include <string_view>
#include <vector>

namespace magnav::mcap {

// CRC-32 (ISO-HDLC) of bytes, continuing from a previous result `crc` (0 to start):
// crc32(b, crc32(a)) == crc32(a + b).
std::uint32_t crc32(std::string_view bytes, std::uint32_t crc = 0);

// The record opcodes of the specification.
enum class Opcode : std::uint8_t {
  kHeader = 0x01,
  kFooter = 0x02,
  kSchema = 0x03,
  kChannel = 0x04,
  kMessage = 0x05,
  kChunk = 0x06,
  kMessageIndex = 0x07,
  kChunkIndex = 0x08,
  kAttachment = 0x09,
  kAttachmentIndex = 0x0A,
  kStatistics = 0x0B,
  kMetadata = 0x0C,
  kMetadataIndex = 0x0D,
  kSummaryOffset = 0x0E,
  kDataEnd = 0x0F,
};

inline constexpr std::string_view kMagic{"\x89MCAP0\r\n", 8};

struct WriterOptions {
  std::string profile;             // the header's profile ("" or an "x-" custom profile)
  std::string library;             // the header's library, e.g. "magnav 0.1.0"
  std::size_t chunk_bytes = 1 << 20;  // a chunk is closed once its records reach this size
};

using StringMap = std::map<std::string, std::string>;

class Writer {
 public:
  explicit Writer(WriterOptions options);

  // Returns the schema id (1, 2, ...). encoding: e.g. "jsonschema"; data: the schema text.
  std::uint16_t add_schema(std::string_view name, std::string_view encoding, std::string_view data);
  // Returns the channel id (0, 1, ...). schema_id 0: no schema. Throws std::invalid_argument
  // for an unknown schema id.
  std::uint16_t add_channel(std::uint16_t schema_id, std::string_view topic,
                            std::string_view message_encoding, const StringMap& metadata = {});
  // A message on a channel; times in nanoseconds since the file's epoch. The sequence number is
  // the channel's message count so far. Throws std::invalid_argument for an unknown channel.
  void add_message(std::uint16_t channel_id, std::uint64_t log_time_ns,
                   std::uint64_t publish_time_ns, std::string_view data);
  void add_attachment(std::uint64_t log_time_ns, std::uint64_t create_time_ns,
                      std::string_view name, std::string_view content_type,
                      std::string_view data);
  void add_metadata(std::string_view name, const StringMap& metadata);

  // Streaming: the bytes written since the last call (the leading magic, records, closed chunks
  // with their message indexes; never the open chunk), released from memory. Their
  // concatenation with finish()'s result is the file.
  std::string take_bytes();
  // Bytes of the file so far (taken or not), the open chunk excluded.
  std::uint64_t bytes_written() const { return taken_ + out_.size(); }

  // Closes the open chunk, writes data end, summary, summary offsets, footer and magic, and
  // returns the file, or what of it take_bytes() has not handed over yet. The writer is spent
  // afterwards (std::logic_error on further use).
  std::string finish();

 private:
  struct ChunkIndexEntry {
    std::uint64_t start_time = 0, end_time = 0;
    std::uint64_t offset = 0, length = 0;
    std::map<std::uint16_t, std::uint64_t> message_index_offsets;
    std::uint64_t message_index_length = 0;
    std::uint64_t records_size = 0;
  };
  struct IndexEntry {  // attachment or metadata index
    std::uint64_t offset = 0, length = 0;
    std::uint64_t log_time = 0, create_time = 0, data_size = 0;
    std::string name, content_type;
  };

  void check_open() const;
  void close_chunk();
  // The summary section's records (finish).
  void write_statistics();
  void write_chunk_indexes();
  void write_attachment_indexes();
  void write_metadata_indexes();

  WriterOptions options_;
  bool finished_ = false;
  std::string out_;                    // the file so far, after what take_bytes() handed over
  std::uint64_t taken_ = 0;            // bytes handed over by take_bytes()
  std::uint32_t taken_crc_ = 0;        // their CRC (the data section's CRC continues from it)
  std::vector<std::string> schemas_;   // serialized schema records, by id - 1
  std::vector<std::string> channels_;  // serialized channel records, by id
  std::vector<std::uint64_t> channel_counts_;
  // The open chunk: its records, and per channel the (log time, offset in records) pairs.
  std::string chunk_;
  std::map<std::uint16_t, std::vector<std::pair<std::uint64_t, std::uint64_t>>> chunk_index_;
  std::uint64_t chunk_start_ = 0, chunk_end_ = 0;
  bool chunk_has_messages_ = false;
  std::vector<ChunkIndexEntry> chunks_;
  std::vector<IndexEntry> attachments_, metadata_;
  std::uint64_t message_count_ = 0;
  std::uint64_t first_time_ = 0, last_time_ = 0;
};

}  // namespace magnav::mcap

#include "server/mcap/mcap_writer.h"

#include <array>
#include <limits>
#include <stdexcept>

namespace magnav::mcap {

namespace {

constexpr std::array<std::uint32_t, 256> make_crc_table() {
  std::array<std::uint32_t, 256> table{};
  for (std::uint32_t i = 0; i < 256; ++i) {
    std::uint32_t c = i;
    for (int k = 0; k < 8; ++k) c = (c & 1U) ? 0xEDB88320U ^ (c >> 1) : c >> 1;
    table[i] = c;
  }
  return table;
}
constexpr std::array<std::uint32_t, 256> kCrcTable = make_crc_table();

// Little-endian serialization of the specification's types into a byte string.
void put_u8(std::string& o, std::uint8_t v) { o.push_back(static_cast<char>(v)); }
void put_u16(std::string& o, std::uint16_t v) {
  for (int i = 0; i < 2; ++i) o.push_back(static_cast<char>((v >> (8 * i)) & 0xFF));
}
void put_u32(std::string& o, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) o.push_back(static_cast<char>((v >> (8 * i)) & 0xFF));
}
void put_u64(std::string& o, std::uint64_t v) {
  for (int i = 0; i < 8; ++i) o.push_back(static_cast<char>((v >> (8 * i)) & 0xFF));
}
std::uint32_t length32(std::size_t n, const char* what) {
  if (n > std::numeric_limits<std::uint32_t>::max())
    throw std::length_error(std::string("mcap: ") + what + " longer than 4 GiB");
  return static_cast<std::uint32_t>(n);
}
void put_string(std::string& o, std::string_view s) {
  put_u32(o, length32(s.size(), "string"));
  o.append(s);
}
void put_string_map(std::string& o, const StringMap& m) {
  std::string body;
  for (const auto& [k, v] : m) {
    put_string(body, k);
    put_string(body, v);
  }
  put_u32(o, length32(body.size(), "map"));
  o += body;
}
// <opcode><uint64 content length><content>
void put_record(std::string& o, Opcode op, std::string_view content) {
  put_u8(o, static_cast<std::uint8_t>(op));
  put_u64(o, content.size());
  o.append(content);
}

}  // namespace

std::uint32_t crc32(std::string_view bytes, std::uint32_t crc) {
  std::uint32_t c = crc ^ 0xFFFFFFFFU;
  for (unsigned char b : bytes) c = kCrcTable[(c ^ b) & 0xFFU] ^ (c >> 8);
  return c ^ 0xFFFFFFFFU;
}

Writer::Writer(WriterOptions options) : options_(std::move(options)) {
  out_.append(kMagic);
  std::string header;
  put_string(header, options_.profile);
  put_string(header, options_.library);
  put_record(out_, Opcode::kHeader, header);
}

void Writer::check_open() const {
  if (finished_) throw std::logic_error("mcap: the writer has finished");
}

std::uint16_t Writer::add_schema(std::string_view name, std::string_view encoding,
                                 std::string_view data) {
  check_open();
  if (schemas_.size() >= std::numeric_limits<std::uint16_t>::max())
    throw std::length_error("mcap: too many schemas");
  const auto id = static_cast<std::uint16_t>(schemas_.size() + 1);
  std::string content;
  put_u16(content, id);
  put_string(content, name);
  put_string(content, encoding);
  put_string(content, data);  // uint32 length-prefixed bytes
  std::string record;
  put_record(record, Opcode::kSchema, content);
  out_ += record;  // in the data section, before any channel or chunk that refers to it
  schemas_.push_back(std::move(record));
  return id;
}

std::uint16_t Writer::add_channel(std::uint16_t schema_id, std::string_view topic,
                                  std::string_view message_encoding, const StringMap& metadata) {
  check_open();
  if (schema_id > schemas_.size())
    throw std::invalid_argument("mcap: channel '" + std::string(topic) + "' refers to schema " +
                                std::to_string(schema_id) + ", which was not added");
  if (channels_.size() >= std::numeric_limits<std::uint16_t>::max())
    throw std::length_error("mcap: too many channels");
  const auto id = static_cast<std::uint16_t>(channels_.size());
  std::string content;
  put_u16(content, id);
  put_u16(content, schema_id);
  put_string(content, topic);
  put_string(content, message_encoding);
  put_string_map(content, metadata);
  std::string record;
  put_record(record, Opcode::kChannel, content);
  out_ += record;
  channels_.push_back(std::move(record));
  channel_counts_.push_back(0);
  return id;
}

void Writer::add_message(std::uint16_t channel_id, std::uint64_t log_time_ns,
                         std::uint64_t publish_time_ns, std::string_view data) {
  check_open();
  if (channel_id >= channels_.size())
    throw std::invalid_argument("mcap: message on channel " + std::to_string(channel_id) +
                                ", which was not added");
  const std::uint64_t offset = chunk_.size();
  // <0x05><length><channel><sequence><log time><publish time><data>, straight into the chunk.
  put_u8(chunk_, static_cast<std::uint8_t>(Opcode::kMessage));
  put_u64(chunk_, 2 + 4 + 8 + 8 + data.size());
  put_u16(chunk_, channel_id);
  put_u32(chunk_, static_cast<std::uint32_t>(channel_counts_[channel_id]));
  put_u64(chunk_, log_time_ns);
  put_u64(chunk_, publish_time_ns);
  chunk_.append(data);
  chunk_index_[channel_id].emplace_back(log_time_ns, offset);
  if (!chunk_has_messages_ || log_time_ns < chunk_start_) chunk_start_ = log_time_ns;
  if (!chunk_has_messages_ || log_time_ns > chunk_end_) chunk_end_ = log_time_ns;
  if (message_count_ == 0 || log_time_ns < first_time_) first_time_ = log_time_ns;
  if (message_count_ == 0 || log_time_ns > last_time_) last_time_ = log_time_ns;
  chunk_has_messages_ = true;
  ++channel_counts_[channel_id];
  ++message_count_;
  if (chunk_.size() >= options_.chunk_bytes) close_chunk();
}

void Writer::close_chunk() {
  if (chunk_.empty()) return;
  ChunkIndexEntry entry;
  entry.start_time = chunk_start_;
  entry.end_time = chunk_end_;
  entry.offset = bytes_written();
  entry.records_size = chunk_.size();
  std::string content;
  content.reserve(chunk_.size() + 40);
  put_u64(content, chunk_start_);
  put_u64(content, chunk_end_);
  put_u64(content, chunk_.size());  // uncompressed size
  put_u32(content, crc32(chunk_));
  put_string(content, "");          // compression: none
  put_u64(content, chunk_.size());  // records: uint64 length-prefixed
  content += chunk_;
  put_record(out_, Opcode::kChunk, content);
  entry.length = bytes_written() - entry.offset;
  // One message index record per channel with messages in the chunk, in channel order.
  const std::uint64_t index_start = bytes_written();
  for (const auto& [channel, entries] : chunk_index_) {
    entry.message_index_offsets[channel] = bytes_written();
    std::string index;
    put_u16(index, channel);
    put_u32(index, length32(entries.size() * 16, "message index"));
    for (const auto& [time, offset] : entries) {
      put_u64(index, time);
      put_u64(index, offset);
    }
    put_record(out_, Opcode::kMessageIndex, index);
  }
  entry.message_index_length = bytes_written() - index_start;
  chunks_.push_back(std::move(entry));
  chunk_.clear();
  chunk_index_.clear();
  chunk_has_messages_ = false;
  chunk_start_ = chunk_end_ = 0;
}

void Writer::add_attachment(std::uint64_t log_time_ns, std::uint64_t create_time_ns,
                            std::string_view name, std::string_view content_type,
                            std::string_view data) {
  check_open();
  IndexEntry entry;
  entry.offset = bytes_written();
  entry.log_time = log_time_ns;
  entry.create_time = create_time_ns;
  entry.data_size = data.size();
  entry.name = std::string(name);
  entry.content_type = std::string(content_type);
  std::string content;
  put_u64(content, log_time_ns);
  put_u64(content, create_time_ns);
  put_string(content, name);
  put_string(content, content_type);
  put_u64(content, data.size());
  content.append(data);
  put_u32(content, crc32(content));  // of every preceding field of the record
  put_record(out_, Opcode::kAttachment, content);  // never inside a chunk
  entry.length = bytes_written() - entry.offset;
  attachments_.push_back(std::move(entry));
}

void Writer::add_metadata(std::string_view name, const StringMap& metadata) {
  check_open();
  IndexEntry entry;
  entry.offset = bytes_written();
  entry.name = std::string(name);
  std::string content;
  put_string(content, name);
  put_string_map(content, metadata);
  put_record(out_, Opcode::kMetadata, content);
  entry.length = bytes_written() - entry.offset;
  metadata_.push_back(std::move(entry));
}

std::string Writer::take_bytes() {
  check_open();
  std::string bytes;
  bytes.swap(out_);
  taken_crc_ = crc32(bytes, taken_crc_);
  taken_ += bytes.size();
  return bytes;
}

// The Statistics record.
void Writer::write_statistics() {
  std::string s;
  put_u64(s, message_count_);
  put_u16(s, static_cast<std::uint16_t>(schemas_.size()));
  put_u32(s, static_cast<std::uint32_t>(channels_.size()));
  put_u32(s, static_cast<std::uint32_t>(attachments_.size()));
  put_u32(s, static_cast<std::uint32_t>(metadata_.size()));
  put_u32(s, static_cast<std::uint32_t>(chunks_.size()));
  put_u64(s, message_count_ ? first_time_ : 0);
  put_u64(s, message_count_ ? last_time_ : 0);
  std::string counts;
  for (std::size_t c = 0; c < channel_counts_.size(); ++c) {
    put_u16(counts, static_cast<std::uint16_t>(c));
    put_u64(counts, channel_counts_[c]);
  }
  put_u32(s, length32(counts.size(), "channel message counts"));
  s += counts;
  put_record(out_, Opcode::kStatistics, s);
}

// A Chunk Index record per chunk.
void Writer::write_chunk_indexes() {
  for (const auto& c : chunks_) {
    std::string s;
    put_u64(s, c.start_time);
    put_u64(s, c.end_time);
    put_u64(s, c.offset);
    put_u64(s, c.length);
    std::string offsets;
    for (const auto& [channel, offset] : c.message_index_offsets) {
      put_u16(offsets, channel);
      put_u64(offsets, offset);
    }
    put_u32(s, length32(offsets.size(), "message index offsets"));
    s += offsets;
    put_u64(s, c.message_index_length);
    put_string(s, "");
    put_u64(s, c.records_size);  // compressed size (no compression)
    put_u64(s, c.records_size);  // uncompressed size
    put_record(out_, Opcode::kChunkIndex, s);
  }
}

// An Attachment Index record per attachment.
void Writer::write_attachment_indexes() {
  for (const auto& a : attachments_) {
    std::string s;
    put_u64(s, a.offset);
    put_u64(s, a.length);
    put_u64(s, a.log_time);
    put_u64(s, a.create_time);
    put_u64(s, a.data_size);
    put_string(s, a.name);
    put_string(s, a.content_type);
    put_record(out_, Opcode::kAttachmentIndex, s);
  }
}

// A Metadata Index record per metadata record.
void Writer::write_metadata_indexes() {
  for (const auto& m : metadata_) {
    std::string s;
    put_u64(s, m.offset);
    put_u64(s, m.length);
    put_string(s, m.name);
    put_record(out_, Opcode::kMetadataIndex, s);
  }
}

std::string Writer::finish() {
  check_open();
  close_chunk();
  finished_ = true;

  // Data End: the CRC of every byte before it, from the leading magic on.
  std::string data_end;
  put_u32(data_end, crc32(out_, taken_crc_));
  put_record(out_, Opcode::kDataEnd, data_end);

  // Summary: records grouped by opcode; a Summary Offset record per group. Offsets are in the
  // file (taken bytes included); out_ holds the file from taken_ on.
  const std::uint64_t summary_start = bytes_written();
  struct Group {
    Opcode op;
    std::uint64_t start, length;
  };
  std::vector<Group> groups;
  auto group = [&](Opcode op, auto&& write_all) {
    const std::uint64_t start = bytes_written();
    write_all();
    if (bytes_written() > start) groups.push_back({op, start, bytes_written() - start});
  };
  group(Opcode::kSchema, [&] {
    for (const auto& r : schemas_) out_ += r;
  });
  group(Opcode::kChannel, [&] {
    for (const auto& r : channels_) out_ += r;
  });
  group(Opcode::kStatistics, [&] { write_statistics(); });
  group(Opcode::kChunkIndex, [&] { write_chunk_indexes(); });
  group(Opcode::kAttachmentIndex, [&] { write_attachment_indexes(); });
  group(Opcode::kMetadataIndex, [&] { write_metadata_indexes(); });

  const std::uint64_t summary_offset_start = bytes_written();
  for (const auto& g : groups) {
    std::string s;
    put_u8(s, static_cast<std::uint8_t>(g.op));
    put_u64(s, g.start);
    put_u64(s, g.length);
    put_record(out_, Opcode::kSummaryOffset, s);
  }

  // Footer: the summary CRC covers the summary, the summary offsets and the footer up to and
  // including summary_offset_start.
  put_u8(out_, static_cast<std::uint8_t>(Opcode::kFooter));
  put_u64(out_, 20);
  put_u64(out_, summary_start);
  put_u64(out_, summary_offset_start);
  put_u32(out_, crc32(std::string_view(out_).substr(summary_start - taken_)));
  out_.append(kMagic);
  return std::move(out_);
}

}  // namespace magnav::mcap

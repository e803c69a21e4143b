// The MCAP writer against the specification: CRC-32 of known vectors, the exact bytes of small
// records, and a round trip through an independent reader (tests/server/mcap_test_reader.h)
// that checks every offset, length, index and CRC the file declares.
#include "server/mcap/mcap_writer.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <functional>
#include <map>
#include <stdexcept>

#include "tests/server/mcap_test_reader.h"

namespace magnav::mcap {
namespace {

using testing::Cursor;
using testing::Record;

TEST(McapCrc, KnownVectors) {
  // The CRC-32/ISO-HDLC check value, and zlib's crc32 of the empty string and of "a".
  EXPECT_EQ(crc32("123456789"), 0xCBF43926U);
  EXPECT_EQ(crc32(""), 0U);
  EXPECT_EQ(crc32("a"), 0xE8B7BE43U);
  EXPECT_EQ(crc32("The quick brown fox jumps over the lazy dog"), 0x414FA339U);
  // Continued in pieces gives the CRC of the whole.
  EXPECT_EQ(crc32("6789", crc32("12345")), 0xCBF43926U);
}

TEST(McapWriter, EmptyFileIsMagicHeaderDataEndSummaryFooterMagic) {
  Writer w({"x-test", "lib", 1024});
  const std::string file = w.finish();
  ASSERT_GE(file.size(), 16U);
  EXPECT_EQ(file.substr(0, 8), std::string(kMagic));
  EXPECT_EQ(file.substr(file.size() - 8), std::string(kMagic));
  // Header: op 1, length 4+6+4+3 = 17, "x-test", "lib".
  const std::string header_bytes("\x01\x11\0\0\0\0\0\0\0\x06\0\0\0x-test\x03\0\0\0lib", 26);
  EXPECT_EQ(file.substr(8, header_bytes.size()), header_bytes);

  const auto records = testing::file_records(file);
  std::vector<std::uint8_t> ops;
  for (const auto& r : records) ops.push_back(r.op);
  // header, data end, statistics, summary offset (statistics), footer
  EXPECT_EQ(ops, (std::vector<std::uint8_t>{0x01, 0x0F, 0x0B, 0x0E, 0x02}));
  // Data End's CRC covers everything before it, the leading magic included.
  Cursor de(records[1].content);
  EXPECT_EQ(de.u32(), crc32(std::string_view(file).substr(0, records[1].offset)));
  // The statistics of an empty file: all zero, an empty channel map.
  Cursor st(records[2].content);
  EXPECT_EQ(st.u64(), 0U);
  EXPECT_EQ(st.u16(), 0U);
  EXPECT_EQ(st.u32(), 0U);
  EXPECT_EQ(st.u32(), 0U);
  EXPECT_EQ(st.u32(), 0U);
  EXPECT_EQ(st.u32(), 0U);
  EXPECT_EQ(st.u64(), 0U);
  EXPECT_EQ(st.u64(), 0U);
  EXPECT_EQ(st.u32(), 0U);
  EXPECT_TRUE(st.done());
}

TEST(McapWriter, MessageRecordBytes) {
  Writer w({"", "", 1 << 20});
  const auto s = w.add_schema("S", "jsonschema", "{}");
  const auto c = w.add_channel(s, "/t", "json");
  w.add_message(c, 0x0102030405060708ULL, 9, "{}");
  const std::string file = w.finish();
  const auto records = testing::file_records(file);
  const Record* chunk = nullptr;
  for (const auto& r : records)
    if (r.op == 0x06) chunk = &r;
  ASSERT_NE(chunk, nullptr);
  const auto k = testing::parse_chunk(chunk->content);
  EXPECT_EQ(k.compression, "");
  EXPECT_EQ(k.start, 0x0102030405060708ULL);
  EXPECT_EQ(k.end, 0x0102030405060708ULL);
  // Message: op 5, length 2+4+8+8+2 = 24, channel 0, sequence 0, log time, publish time, data.
  const std::string expected(
      "\x05\x18\0\0\0\0\0\0\0"
      "\0\0"
      "\0\0\0\0"
      "\x08\x07\x06\x05\x04\x03\x02\x01"
      "\x09\0\0\0\0\0\0\0"
      "{}",
      33);
  EXPECT_EQ(std::string(k.records), expected);
  EXPECT_EQ(k.uncompressed_size, expected.size());
  EXPECT_EQ(k.crc, crc32(expected));
}

// Everything a file declares about itself, checked against its bytes.
struct Checked {
  std::map<std::uint16_t, std::vector<testing::Message>> messages;  // by channel, file order
  std::map<std::uint16_t, std::string> topics;
  std::uint64_t message_count = 0;
  std::map<std::uint16_t, std::uint64_t> channel_counts;
  std::uint32_t chunk_count = 0, attachment_count = 0, metadata_count = 0;
  std::vector<std::map<std::string, std::string>> metadata;
  std::vector<std::string> attachment_data;
};

// A file's records, where each starts, and what its footer says.
struct FileView {
  const std::string& file;
  std::vector<Record> records;
  std::map<std::uint64_t, const Record*> at;  // offset -> record
  std::uint64_t summary_start = 0, summary_offset_start = 0;
  const Record* data_end = nullptr;
  std::map<std::uint64_t, std::uint64_t> chunk_at;  // chunk offset -> length
};

// Header first, footer last, the summary CRC, Data End's place and CRC; false without Data End.
bool check_frame(FileView& v) {
  const auto& records = v.records;
  EXPECT_EQ(records.front().op, 0x01);
  EXPECT_EQ(records.back().op, 0x02);
  Cursor f(records.back().content);
  v.summary_start = f.u64();
  v.summary_offset_start = f.u64();
  const auto summary_crc = f.u32();
  EXPECT_EQ(summary_crc, crc32(std::string_view(v.file).substr(
                             v.summary_start, records.back().offset + 1 + 8 + 16 - v.summary_start)));
  for (const auto& r : records) v.at[r.offset] = &r;
  for (const auto& r : records) {
    if (r.op == 0x0F) {
      v.data_end = &r;
      break;
    }
  }
  EXPECT_NE(v.data_end, nullptr);
  if (!v.data_end) return false;
  EXPECT_EQ(v.data_end->offset + v.data_end->length, v.summary_start);
  Cursor de(v.data_end->content);
  EXPECT_EQ(de.u32(), crc32(std::string_view(v.file).substr(0, v.data_end->offset)));
  return true;
}

// Data section: chunks with their message indexes, attachments, metadata.
void check_data_section(FileView& v, Checked& out) {
  const Record* data_end = v.data_end;
  auto& chunk_at = v.chunk_at;
  const auto& records = v.records;
  for (const auto& r : records) {
    if (r.offset >= data_end->offset) break;
    if (r.op == 0x06) {
      ++out.chunk_count;
      chunk_at[r.offset] = r.length;
      const auto k = testing::parse_chunk(r.content);
      EXPECT_EQ(k.crc, crc32(k.records));
      EXPECT_EQ(k.uncompressed_size, k.records.size());
      for (const auto& m : testing::split_records(k.records)) {
        EXPECT_EQ(m.op, 0x05);
        auto msg = testing::parse_message(m.content);
        EXPECT_GE(msg.log_time, k.start);
        EXPECT_LE(msg.log_time, k.end);
        out.messages[msg.channel].push_back(std::move(msg));
      }
    } else if (r.op == 0x09) {
      ++out.attachment_count;
      Cursor a(r.content);
      a.u64();
      a.u64();
      a.str();
      a.str();
      out.attachment_data.emplace_back(a.take(a.u64()));
      const std::size_t crc_at = a.pos();
      EXPECT_EQ(a.u32(), crc32(r.content.substr(0, crc_at)));
    } else if (r.op == 0x0C) {
      ++out.metadata_count;
      Cursor m(r.content);
      m.str();
      out.metadata.push_back(m.string_map());
    } else if (r.op == 0x04) {
      Cursor c(r.content);
      const auto id = c.u16();
      c.u16();
      out.topics[id] = c.str();
    }
  }
}

// Summary offsets point at groups of records of one opcode that tile the summary.
void check_summary_offsets(const FileView& v) {
  const auto& records = v.records;
  const auto& at = v.at;
  const auto summary_start = v.summary_start, summary_offset_start = v.summary_offset_start;
  std::uint64_t expect_start = summary_start;
  for (const auto& r : records) {
    if (r.offset < summary_offset_start || r.op != 0x0E) continue;
    Cursor so(r.content);
    const auto op = so.u8();
    const auto start = so.u64();
    const auto length = so.u64();
    EXPECT_EQ(start, expect_start);
    expect_start = start + length;
    for (std::uint64_t pos = start; pos < start + length;) {
      auto it = at.find(pos);
      EXPECT_NE(it, at.end()) << "no record at " << pos;
      if (it == at.end()) break;
      EXPECT_EQ(it->second->op, op);
      pos += it->second->length;
    }
  }
  EXPECT_EQ(expect_start, summary_offset_start);
}

// The statistics record: its counts match the data section's.
void read_statistics(Cursor& c, Checked& out) {
  out.message_count = c.u64();
  c.u16();
  c.u32();
  EXPECT_EQ(c.u32(), out.attachment_count);
  EXPECT_EQ(c.u32(), out.metadata_count);
  EXPECT_EQ(c.u32(), out.chunk_count);
  c.u64();
  c.u64();
  Cursor m(c.take(c.u32()));
  while (!m.done()) {
    const auto ch = m.u16();
    out.channel_counts[ch] = m.u64();
  }
}

// A chunk index: the chunk it names, its time range, and every message index entry pointing at
// a message of that channel and time.
void check_chunk_index(FileView& v, Cursor& c) {
  auto& chunk_at = v.chunk_at;
  const auto& at = v.at;
  const auto start = c.u64();
  const auto end = c.u64();
  const auto offset = c.u64();
  const auto length = c.u64();
  EXPECT_EQ(chunk_at.count(offset), 1U);
  EXPECT_EQ(chunk_at[offset], length);
  const auto k = testing::parse_chunk(at.at(offset)->content);
  EXPECT_EQ(k.start, start);
  EXPECT_EQ(k.end, end);
  Cursor offsets(c.take(c.u32()));
  const auto index_length = c.u64();
  EXPECT_EQ(c.str(), "");
  EXPECT_EQ(c.u64(), k.records.size());
  EXPECT_EQ(c.u64(), k.records.size());
  std::uint64_t index_bytes = 0;
  std::uint64_t first_index = UINT64_MAX;
  while (!offsets.done()) {
    const auto ch = offsets.u16();
    const auto index_offset = offsets.u64();
    first_index = std::min(first_index, index_offset);
    const Record* mi = at.at(index_offset);
    EXPECT_EQ(mi->op, 0x07);
    index_bytes += mi->length;
    Cursor ix(mi->content);
    EXPECT_EQ(ix.u16(), ch);
    Cursor entries(ix.take(ix.u32()));
    while (!entries.done()) {
      const auto t = entries.u64();
      const auto in_chunk = entries.u64();
      // The offset points at a message record of this channel and time in the chunk.
      Cursor rec(k.records.substr(in_chunk));
      EXPECT_EQ(rec.u8(), 0x05);
      const auto n = rec.u64();
      const auto msg = testing::parse_message(rec.take(n));
      EXPECT_EQ(msg.channel, ch);
      EXPECT_EQ(msg.log_time, t);
    }
  }
  EXPECT_EQ(index_bytes, index_length);
  // The message indexes follow the chunk directly.
  EXPECT_EQ(first_index, offset + length);
}

// Summary records: statistics and chunk indexes (one per chunk).
void check_summary_records(FileView& v, Checked& out) {
  std::uint32_t chunk_indexes = 0;
  for (const auto& r : v.records) {
    if (r.offset < v.summary_start || r.offset >= v.summary_offset_start) continue;
    Cursor c(r.content);
    if (r.op == 0x0B) {
      read_statistics(c, out);
    } else if (r.op == 0x08) {
      ++chunk_indexes;
      check_chunk_index(v, c);
    }
  }
  EXPECT_EQ(chunk_indexes, out.chunk_count);
}

Checked check_file(const std::string& file) {
  Checked out;
  FileView v{file, testing::file_records(file), {}, 0, 0, nullptr, {}};
  if (!check_frame(v)) return out;
  check_data_section(v, out);
  check_summary_offsets(v);
  check_summary_records(v, out);
  return out;
}

TEST(McapWriter, RoundTripThroughAnIndependentReader) {
  Writer w({"", "magnav test", 300});  // small chunks: many of them
  const auto s1 = w.add_schema("a.A", "jsonschema", R"({"type":"object"})");
  const auto s2 = w.add_schema("b.B", "jsonschema", R"({"type":"object"})");
  const auto a = w.add_channel(s1, "/a", "json", {{"k", "v"}});
  const auto b = w.add_channel(s2, "/b", "json");
  const auto unused = w.add_channel(s2, "/unused", "json");
  w.add_metadata("run", {{"route", "campus"}, {"seed", "7"}});
  for (int i = 0; i < 100; ++i) {
    w.add_message(a, 1000ULL * i, 1000ULL * i, "{\"i\":" + std::to_string(i) + "}");
    if (i % 3 == 0) w.add_message(b, 1000ULL * i + 1, 1000ULL * i + 1, "{}");
    if (i == 50) w.add_attachment(5, 0, "route.json", "application/json", "{\"nodes\":[]}");
  }
  const std::string file = w.finish();
  const Checked c = check_file(file);
  EXPECT_GT(c.chunk_count, 5U);
  EXPECT_EQ(c.message_count, 134U);
  EXPECT_EQ(c.channel_counts.at(a), 100U);
  EXPECT_EQ(c.channel_counts.at(b), 34U);
  EXPECT_EQ(c.channel_counts.at(unused), 0U);
  ASSERT_EQ(c.messages.at(a).size(), 100U);
  ASSERT_EQ(c.messages.at(b).size(), 34U);
  for (std::size_t i = 0; i < 100; ++i) {
    EXPECT_EQ(c.messages.at(a)[i].sequence, i);
    EXPECT_EQ(c.messages.at(a)[i].log_time, 1000U * i);
    EXPECT_EQ(c.messages.at(a)[i].data, "{\"i\":" + std::to_string(i) + "}");
  }
  EXPECT_EQ(c.topics.at(a), "/a");
  EXPECT_EQ(c.topics.at(unused), "/unused");
  ASSERT_EQ(c.metadata.size(), 1U);
  EXPECT_EQ(c.metadata[0].at("route"), "campus");
  ASSERT_EQ(c.attachment_data.size(), 1U);
  EXPECT_EQ(c.attachment_data[0], "{\"nodes\":[]}");
}

// The same calls, streamed (take_bytes after every call, as a live recording appends to its file)
// and built in memory: the same bytes, and the streamed writer never holds more than a chunk.
TEST(McapWriter, StreamedFileEqualsTheFileBuiltInMemory) {
  auto fill = [](Writer& w, const std::function<void()>& after_each_call) {
    const auto s1 = w.add_schema("a.A", "jsonschema", R"({"type":"object"})");
    after_each_call();
    const auto a = w.add_channel(s1, "/a", "json");
    const auto b = w.add_channel(0, "/b", "json");
    after_each_call();
    w.add_metadata("run", {{"route", "campus"}});
    for (int i = 0; i < 200; ++i) {
      w.add_message(a, 1000ULL * i, 1000ULL * i, std::string(40 + i % 7, 'x'));
      if (i % 4 == 0) w.add_message(b, 1000ULL * i + 3, 0, "{}");
      if (i == 120) w.add_attachment(5, 0, "route.json", "application/json", "{}");
      after_each_call();
    }
  };
  Writer memory({"", "magnav test", 256});
  fill(memory, [] {});
  const std::string whole = memory.finish();

  Writer streamed({"", "magnav test", 256});
  std::string file;
  std::size_t most_held = 0;
  fill(streamed, [&] {
    most_held = std::max<std::size_t>(most_held, streamed.bytes_written() - file.size());
    file += streamed.take_bytes();
    EXPECT_EQ(streamed.bytes_written(), file.size());
  });
  file += streamed.finish();
  EXPECT_EQ(file, whole);
  EXPECT_LT(most_held, 2048U);  // a chunk (256 B of records) with its index, never the file
  const Checked c = check_file(file);
  EXPECT_EQ(c.message_count, 250U);
}

TEST(McapWriter, OneFlippedByteBreaksACrc) {
  Writer w({"", "", 1 << 20});
  const auto c = w.add_channel(0, "/a", "json");
  for (int i = 0; i < 10; ++i) w.add_message(c, i, i, "{\"v\":1}");
  std::string file = w.finish();
  const auto records = testing::file_records(file);
  for (const auto& r : records) {
    if (r.op != 0x06) continue;
    const auto k = testing::parse_chunk(r.content);
    ASSERT_EQ(k.crc, crc32(k.records));
    std::string corrupted(k.records);
    corrupted[corrupted.size() - 2] ^= 0x01;
    EXPECT_NE(k.crc, crc32(corrupted));
  }
}

TEST(McapWriter, RefusesUnknownIdsAndUseAfterFinish) {
  Writer w({"", "", 1024});
  EXPECT_THROW(w.add_channel(3, "/a", "json"), std::invalid_argument);
  EXPECT_THROW(w.add_message(0, 0, 0, "x"), std::invalid_argument);
  (void)w.finish();
  EXPECT_THROW(w.add_schema("a", "jsonschema", "{}"), std::logic_error);
  EXPECT_THROW((void)w.finish(), std::logic_error);
}

}  // namespace
}  // namespace magnav::mcap

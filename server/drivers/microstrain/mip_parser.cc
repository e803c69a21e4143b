#include "server/drivers/microstrain/mip_parser.h"

#include <cstdio>

namespace magnav::drivers::microstrain {

std::array<std::uint8_t, 2> mip_checksum(const std::uint8_t* data, std::size_t size) {
  std::uint8_t a = 0, b = 0;
  for (std::size_t i = 0; i < size; ++i) {
    a = static_cast<std::uint8_t>(a + data[i]);
    b = static_cast<std::uint8_t>(b + a);
  }
  return {a, b};
}

bool split_fields(const std::uint8_t* p, std::size_t size, std::vector<MipField>* out,
                  std::string* error) {
  out->clear();
  std::size_t i = 0;
  while (i < size) {
    const std::size_t len = p[i];
    if (len < 2 || i + len > size) {
      *error = "field at payload byte " + std::to_string(i) + " has length " + std::to_string(len) +
               " (payload " + std::to_string(size) + " bytes)";
      return false;
    }
    MipField f;
    f.descriptor = p[i + 1];
    f.data.assign(p + i + 2, p + i + len);
    out->push_back(std::move(f));
    i += len;
  }
  return true;
}

std::vector<std::uint8_t> build_packet(std::uint8_t set, const std::vector<MipField>& fields) {
  std::vector<std::uint8_t> b{kSync1, kSync2, set, 0};
  for (const MipField& f : fields) {
    b.push_back(static_cast<std::uint8_t>(f.data.size() + 2));
    b.push_back(f.descriptor);
    b.insert(b.end(), f.data.begin(), f.data.end());
  }
  b[3] = static_cast<std::uint8_t>(b.size() - 4);
  const auto ck = mip_checksum(b.data(), b.size());
  b.push_back(ck[0]);
  b.push_back(ck[1]);
  return b;
}

void MipParser::feed(const std::uint8_t* data, std::size_t size) {
  stats_.bytes += size;
  buf_.insert(buf_.end(), data, data + size);
  scan();
  // Compact: keep only the unconsumed tail (at most one partial packet, < 262 bytes).
  if (start_ > 0) {
    buf_.erase(buf_.begin(), buf_.begin() + static_cast<std::ptrdiff_t>(start_));
    start_ = 0;
  }
}

void MipParser::scan() {
  for (;;) {
    const std::size_t avail = buf_.size() - start_;
    const std::uint8_t* p = buf_.data() + start_;
    // Find the sync pair.
    std::size_t k = 0;
    while (k + 1 < avail && !(p[k] == kSync1 && p[k + 1] == kSync2)) ++k;
    if (k + 1 >= avail) {
      // Keep a trailing 0x75: it may be the first half of a sync split across reads.
      const std::size_t keep = (avail > 0 && p[avail - 1] == kSync1) ? 1 : 0;
      stats_.skipped_bytes += avail - keep;
      start_ += avail - keep;
      return;
    }
    stats_.skipped_bytes += k;
    start_ += k;
    p += k;
    const std::size_t left = avail - k;
    if (left < 4) return;
    const std::size_t total = 4 + static_cast<std::size_t>(p[3]) + 2;
    if (left < total) return;  // wait for the rest
    const auto ck = mip_checksum(p, total - 2);
    if (ck[0] != p[total - 2] || ck[1] != p[total - 1]) {
      ++stats_.checksum_errors;
      char msg[96];
      std::snprintf(msg, sizeof msg, "checksum mismatch (set 0x%02X, %zu bytes)", p[2], total);
      last_error_ = msg;
      start_ += 1;  // drop the sync byte only and search again
      stats_.skipped_bytes += 1;
      continue;
    }
    MipPacket pkt;
    pkt.descriptor_set = p[2];
    std::string error;
    if (!split_fields(p + 4, p[3], &pkt.fields, &error)) {
      ++stats_.layout_errors;
      last_error_ = "packet set " + std::to_string(p[2]) + ": " + error;
      start_ += 1;
      stats_.skipped_bytes += 1;
      continue;
    }
    ++stats_.packets;
    ready_.push_back(std::move(pkt));
    start_ += total;
  }
}

bool MipParser::next(MipPacket& out) {
  if (ready_.empty()) return false;
  out = std::move(ready_.front());
  ready_.pop_front();
  return true;
}

void MipParser::reset() {
  buf_.clear();
  start_ = 0;
  ready_.clear();
}

}  // namespace magnav::drivers::microstrain

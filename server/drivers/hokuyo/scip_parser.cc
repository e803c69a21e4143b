#include "server/drivers/hokuyo/scip_parser.h"

#include <cstring>

namespace magnav::drivers::hokuyo {
namespace {

enum class BodyKind { kNone, kParameters, kData };

// Which kind of body lines follow the status, by command and status.
BodyKind body_kind(std::string_view code, std::string_view status) {
  if (code == "VV" || code == "PP" || code == "II") return BodyKind::kParameters;
  if (code == "MD" || code == "MS" || code == "ME" || code == "GD" || code == "GS" ||
      code == "GE" || code == "TM") {
    return BodyKind::kData;
  }
  (void)status;
  return BodyKind::kNone;
}

std::string shown(std::string_view line) {
  std::string s;
  for (char c : line.substr(0, 40)) s += (c >= 0x20 && c < 0x7F) ? c : '?';
  if (line.size() > 40) s += "...";
  return s;
}

}  // namespace

char scip_checksum(std::string_view payload) {
  unsigned sum = 0;
  for (char c : payload) sum += static_cast<unsigned char>(c);
  return static_cast<char>((sum & 0x3F) + 0x30);
}

std::optional<std::uint32_t> scip_decode(std::string_view chars) {
  if (chars.empty() || chars.size() > 4) return std::nullopt;
  std::uint32_t v = 0;
  for (char c : chars) {
    const int d = static_cast<unsigned char>(c) - 0x30;
    if (d < 0 || d > 0x3F) return std::nullopt;
    v = (v << 6) | static_cast<std::uint32_t>(d);
  }
  return v;
}

ScipResponse parse_scip_block(std::string_view block) {
  ScipResponse r;
  std::size_t pos = 0;
  auto next_line = [&](std::string_view* line) {
    if (pos >= block.size()) return false;
    const std::size_t lf = block.find('\n', pos);
    const std::size_t end = lf == std::string_view::npos ? block.size() : lf;
    *line = block.substr(pos, end - pos);
    pos = end + 1;
    return true;
  };
  std::string_view line;
  if (!next_line(&line) || line.empty()) {
    r.error = "empty response";
    return r;
  }
  r.echo = std::string(line);
  r.code = line.substr(0, 7) == "SCIP2.0" ? "SCIP2.0" : std::string(line.substr(0, 2));
  if (!next_line(&line)) {
    r.error = "echo '" + shown(r.echo) + "' without a status line";
    return r;
  }
  if (line.size() != 3) {
    r.error = "echo '" + shown(r.echo) + "': status line '" + shown(line) +
              "' is not 2 characters and a checksum";
    return r;
  }
  if (scip_checksum(line.substr(0, 2)) != line[2]) {
    r.error = "echo '" + shown(r.echo) + "': status line '" + shown(line) + "' checksum mismatch";
    return r;
  }
  r.status = std::string(line.substr(0, 2));
  const BodyKind kind = body_kind(r.code, r.status);
  int index = 0;
  while (next_line(&line)) {
    ++index;
    if (line.empty()) {
      r.error = "echo '" + shown(r.echo) + "': empty body line " + std::to_string(index);
      return r;
    }
    std::string_view payload;
    char sum = 0;
    if (kind == BodyKind::kParameters) {
      if (line.size() < 3 || line[line.size() - 2] != ';') {
        r.error = "echo '" + shown(r.echo) + "': line " + std::to_string(index) + " '" +
                  shown(line) + "' has no ';' before its checksum";
        return r;
      }
      payload = line.substr(0, line.size() - 2);
    } else {
      if (line.size() < 2) {
        r.error = "echo '" + shown(r.echo) + "': line " + std::to_string(index) + " '" +
                  shown(line) + "' is too short for a checksum";
        return r;
      }
      payload = line.substr(0, line.size() - 1);
    }
    sum = line.back();
    if (scip_checksum(payload) != sum) {
      r.error = "echo '" + shown(r.echo) + "': line " + std::to_string(index) + " '" +
                shown(line) + "' checksum mismatch";
      return r;
    }
    r.lines.emplace_back(payload);
  }
  return r;
}

void ScipParser::feed(const char* data, std::size_t size) {
  stats_.bytes += size;
  const char* p = data;
  const char* const end = data + size;
  while (p < end) {
    if (last_was_lf_ && *p == '\n') {
      // An empty line: it ends the block if there is one; otherwise it is filler between blocks.
      if (!block_.empty() || overflow_) finish_block();
      ++p;
      continue;
    }
    const char* lf = static_cast<const char*>(std::memchr(p, '\n', static_cast<std::size_t>(end - p)));
    const char* stop = lf ? lf + 1 : end;
    const std::size_t n = static_cast<std::size_t>(stop - p);
    if (!overflow_) {
      if (block_.size() + n > kMaxBlockBytes) {
        overflow_ = true;
        block_.clear();
      } else {
        block_.append(p, n);
      }
    }
    last_was_lf_ = lf != nullptr;
    p = stop;
  }
}

void ScipParser::finish_block() {
  if (overflow_) {
    ScipResponse r;
    r.error = "response longer than " + std::to_string(kMaxBlockBytes) + " bytes (dropped)";
    ready_.push_back(std::move(r));
    ++stats_.errors;
    overflow_ = false;
    block_.clear();
    return;
  }
  // block_ ends with the LF of its last line; drop it so lines split cleanly.
  std::string_view b(block_);
  if (!b.empty() && b.back() == '\n') b.remove_suffix(1);
  ScipResponse r = parse_scip_block(b);
  if (r.ok()) {
    ++stats_.responses;
  } else {
    ++stats_.errors;
  }
  ready_.push_back(std::move(r));
  block_.clear();
}

bool ScipParser::next(ScipResponse& out) {
  if (ready_.empty()) return false;
  out = std::move(ready_.front());
  ready_.pop_front();
  return true;
}

void ScipParser::reset() {
  block_.clear();
  ready_.clear();
  last_was_lf_ = true;
  overflow_ = false;
}

}  // namespace magnav::drivers::hokuyo

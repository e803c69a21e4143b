#include "server/drivers/hokuyo/scip_encoder.h"

#include "server/drivers/hokuyo/scip_parser.h"

namespace magnav::drivers::hokuyo {

void scip_encode(std::uint32_t value, int width, std::string* out) {
  for (int k = width - 1; k >= 0; --k) {
    out->push_back(static_cast<char>(((value >> (6 * k)) & 0x3F) + 0x30));
  }
}

std::string scip_status_line(std::string_view status) {
  std::string s(status);
  s += scip_checksum(status);
  s += '\n';
  return s;
}

std::string scip_simple_response(std::string_view echo, std::string_view status) {
  std::string s(echo);
  s += '\n';
  s += scip_status_line(status);
  s += '\n';
  return s;
}

std::string scip_parameter_response(std::string_view echo, std::string_view status,
                                    const std::vector<std::pair<std::string, std::string>>& kv) {
  std::string s(echo);
  s += '\n';
  s += scip_status_line(status);
  for (const auto& [k, v] : kv) {
    const std::string payload = k + ":" + v;
    s += payload;
    s += ';';
    s += scip_checksum(payload);
    s += '\n';
  }
  s += '\n';
  return s;
}

void scip_scan_response(std::string_view echo, std::string_view status, std::uint32_t ts,
                        const std::vector<std::uint32_t>& values, int width, std::string* out) {
  out->append(echo);
  out->push_back('\n');
  out->append(scip_status_line(status));
  const std::size_t ts_at = out->size();
  scip_encode(ts & 0xFFFFFF, 4, out);
  out->push_back(scip_checksum(std::string_view(*out).substr(ts_at, 4)));
  out->push_back('\n');
  std::size_t line_start = out->size();
  for (std::uint32_t v : values) {
    scip_encode(v, width, out);
    // Cut whenever 64 data characters are complete (a value may straddle two lines).
    while (out->size() - line_start >= 64) {
      const std::string rest = out->substr(line_start + 64);
      out->resize(line_start + 64);
      out->push_back(scip_checksum(std::string_view(*out).substr(line_start, 64)));
      out->push_back('\n');
      line_start = out->size();
      out->append(rest);
    }
  }
  if (out->size() > line_start) {
    out->push_back(scip_checksum(std::string_view(*out).substr(line_start)));
    out->push_back('\n');
  }
  out->push_back('\n');
}

}  // namespace magnav::drivers::hokuyo

// libFuzzer target: the HTTP request target split into path and query (api::parse_target).
// Contract: never throws; when it accepts, the decoded path is never longer than the raw path,
// holds a NUL only if the raw path had "%00" or a NUL itself (Beast refuses raw control bytes in
// a target before it gets here), holds no '?' unless the raw path had "%3F"; and
// percent-encoding every byte of the result and parsing that again gives the same path and
// query (decoding is exact). Every '%' must start a valid escape: a target whose path part has
// a '%' not followed by two hex digits is refused.
#include <cctype>
#include <cstddef>
#include <cstdint>
#include <map>
#include <string>

#include "server/api/http_types.h"
#include "tests/fuzz/fuzz_check.h"

namespace {

std::string encode(const std::string& in) {
  static const char* hex = "0123456789ABCDEF";
  std::string out;
  for (unsigned char c : in) {
    if (std::isalnum(c) || c == '-' || c == '_' || c == '.' || c == '~' || c == '/') {
      out.push_back(static_cast<char>(c));
    } else {
      out.push_back('%');
      out.push_back(hex[c >> 4]);
      out.push_back(hex[c & 15]);
    }
  }
  return out;
}

bool has_ci(const std::string& s, const std::string& needle) {
  for (std::size_t i = 0; i + needle.size() <= s.size(); ++i) {
    bool eq = true;
    for (std::size_t j = 0; j < needle.size() && eq; ++j)
      eq = std::tolower(static_cast<unsigned char>(s[i + j])) == std::tolower(static_cast<unsigned char>(needle[j]));
    if (eq) return true;
  }
  return false;
}

bool valid_escapes(const std::string& s) {
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (s[i] != '%') continue;
    if (i + 2 >= s.size()) return false;
    if (!std::isxdigit(static_cast<unsigned char>(s[i + 1])) ||
        !std::isxdigit(static_cast<unsigned char>(s[i + 2])))
      return false;
    i += 2;
  }
  return true;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string target(reinterpret_cast<const char*>(data), size);
  std::string path;
  std::map<std::string, std::string> query;
  const bool ok = magnav::api::parse_target(target, &path, &query);
  const std::string raw_path = target.substr(0, target.find('?'));
  if (!ok) return 0;
  FUZZ_CHECK(valid_escapes(raw_path), "accepted a bad escape in " + raw_path);
  FUZZ_CHECK(path.size() <= raw_path.size(), "decoded path longer than the raw one");
  FUZZ_CHECK(path.find('\0') == std::string::npos || raw_path.find("%00") != std::string::npos ||
                 raw_path.find('\0') != std::string::npos,
             "NUL in the path without %00");
  FUZZ_CHECK(path.find('?') == std::string::npos || has_ci(raw_path, "%3f"), "'?' in the path without %3F");
  // Re-encode and parse again: the same path and query.
  std::string again_target = encode(path);
  if (target.find('?') != std::string::npos) {
    again_target += '?';
    bool first = true;
    for (const auto& [k, v] : query) {
      if (!first) again_target += '&';
      first = false;
      again_target += encode(k) + "=" + encode(v);
    }
  }
  std::string path2;
  std::map<std::string, std::string> query2;
  FUZZ_CHECK(magnav::api::parse_target(again_target, &path2, &query2), "re-encoded target refused: " + again_target);
  FUZZ_CHECK(path2 == path, "path changed after re-encoding");
  FUZZ_CHECK(query2 == query, "query changed after re-encoding");
  return 0;
}

#include <string>

#include "server/cli/commands.h"

namespace magnav::cli {

bool parse_int_argument(const std::string& text, long long min, long long max, long long* out) {
  try {
    std::size_t used = 0;
    const long long v = std::stoll(text, &used);
    if (used != text.size() || v < min || v > max) return false;
    *out = v;
    return true;
  } catch (...) {
    return false;
  }
}

}  // namespace magnav::cli

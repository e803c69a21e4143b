// libFuzzer target: the supervisor's config from text (server/config: parse_json_text then
// parse_config, as load_config_file does). Contract: the only refusal is ConfigError naming the
// source ("<fuzz>"); a config that loads keeps its values in the documented ranges (spot checks
// of the server and storage sections).
#include <cstddef>
#include <cstdint>
#include <string>

#include "server/config/config.h"
#include "tests/fuzz/fuzz_check.h"

using magnav::fuzz::starts_with;
namespace config = magnav::config;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  config::Config c;
  try {
    c = config::parse_config(config::parse_json_text(text, "<fuzz>"), "<fuzz>");
  } catch (const config::ConfigError& e) {
    FUZZ_CHECK(starts_with(e.what(), "<fuzz>"), e.what());
    return 0;
  }
  const auto& s = c.server;
  FUZZ_CHECK(s.listen_port >= 0 && s.listen_port <= 65535, std::to_string(s.listen_port));
  FUZZ_CHECK(s.http_threads >= 1 && s.http_threads <= 64, std::to_string(s.http_threads));
  FUZZ_CHECK(s.body_limit_bytes >= 1024, std::to_string(s.body_limit_bytes));
  FUZZ_CHECK(s.control_rate_hz >= 1.0 && s.control_rate_hz <= 1000.0, std::to_string(s.control_rate_hz));
  FUZZ_CHECK(c.storage.writer_batch_rows >= 1, std::to_string(c.storage.writer_batch_rows));
  return 0;
}

#pragma once
// What the files of the Foxglove protocol share (foxglove_protocol.cc: channels and frames;
// foxglove_messages.cc: channel messages; foxglove_subscriptions.cc, foxglove_client_publish.cc,
// foxglove_services.cc: the Session). Internal to server/api.
#include <cstdint>
#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

namespace magnav::api::foxglove::detail {

inline std::string dump(const nlohmann::json& j) {
  return j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
}

// A little-endian u32 at `at` (the caller checked the length).
inline std::uint32_t get_u32(std::string_view b, std::size_t at) {
  std::uint32_t v = 0;
  for (int i = 3; i >= 0; --i) v = (v << 8) | static_cast<unsigned char>(b[at + static_cast<std::size_t>(i)]);
  return v;
}

}  // namespace magnav::api::foxglove::detail

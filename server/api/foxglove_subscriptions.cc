#include "server/api/foxglove_protocol.h"

#include <nlohmann/json.hpp>

#include "server/api/foxglove_detail.h"

// The Session's text frames: on_text dispatches each op to its handler; subscribe and
// unsubscribe are here (advertise/unadvertise: foxglove_client_publish.cc; service calls:
// foxglove_services.cc).
namespace magnav::api::foxglove {

using nlohmann::json;

Session::Session(bool operator_connection, std::function<bool(const std::string&)> token_ok)
    : operator_connection_(operator_connection), token_ok_(std::move(token_ok)) {}

Session::Output Session::open(std::string_view session_id) const {
  Output out;
  out.text = {server_info(session_id), advertise(), advertise_services()};
  return out;
}

Session::Output Session::on_text(std::string_view frame) {
  Output out;
  const json msg = json::parse(frame, nullptr, false);
  if (msg.is_discarded() || !msg.is_object()) {
    out.text.push_back(status(2, "malformed JSON"));
    return out;
  }
  const auto op = msg.find("op");
  if (op == msg.end() || !op->is_string()) {
    out.text.push_back(status(2, "a message needs a string op"));
    return out;
  }
  const std::string& name = op->get_ref<const std::string&>();
  if (name == "subscribe") {
    on_subscribe(msg, out);
  } else if (name == "unsubscribe") {
    on_unsubscribe(msg, out);
  } else if (name == "advertise") {  // client publish
    on_client_advertise(msg, out);
  } else if (name == "unadvertise") {
    on_client_unadvertise(msg, out);
  } else {
    out.text.push_back(status(1, "unsupported op '" + name + "'"));
  }
  return out;
}

void Session::on_subscribe(const json& msg, Output& out) {
  const auto subs = msg.find("subscriptions");
  if (subs == msg.end() || !subs->is_array()) {
    out.text.push_back(status(2, "subscribe needs an array subscriptions"));
    return;
  }
  for (const auto& s : *subs) {
    if (!s.is_object() || !s.contains("id") || !s.contains("channelId") || !s["id"].is_number_unsigned() ||
        !s["channelId"].is_number_unsigned()) {
      out.text.push_back(status(2, "a subscription needs unsigned integers id and channelId"));
      continue;
    }
    const auto id = s["id"].get<std::uint64_t>();
    const auto channel = s["channelId"].get<std::uint64_t>();
    bool known = false;
    for (const auto& c : channels()) known |= static_cast<std::uint64_t>(c.id) == channel;
    if (id > UINT32_MAX || !known) {
      out.text.push_back(status(2, "no channel " + std::to_string(channel)));
      continue;
    }
    if (subscriptions_.count(static_cast<std::uint32_t>(id))) {
      out.text.push_back(status(2, "subscription id " + std::to_string(id) + " is in use"));
      continue;
    }
    bool twice = false;
    for (const auto& [sid, ch] : subscriptions_) twice |= static_cast<std::uint64_t>(ch) == channel;
    if (twice) {
      out.text.push_back(status(2, "channel " + std::to_string(channel) + " is already subscribed"));
      continue;
    }
    subscriptions_[static_cast<std::uint32_t>(id)] = static_cast<ChannelId>(channel);
  }
}

void Session::on_unsubscribe(const json& msg, Output& out) {
  const auto ids = msg.find("subscriptionIds");
  if (ids == msg.end() || !ids->is_array()) {
    out.text.push_back(status(2, "unsubscribe needs an array subscriptionIds"));
    return;
  }
  for (const auto& id : *ids)
    if (id.is_number_unsigned() && id.get<std::uint64_t>() <= UINT32_MAX)
      subscriptions_.erase(static_cast<std::uint32_t>(id.get<std::uint64_t>()));
}

std::vector<std::uint32_t> Session::subscribers(ChannelId channel) const {
  std::vector<std::uint32_t> out;
  for (const auto& [id, ch] : subscriptions_)
    if (ch == channel) out.push_back(id);
  return out;
}

}  // namespace magnav::api::foxglove

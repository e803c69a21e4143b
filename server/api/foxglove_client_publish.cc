#include "server/api/foxglove_protocol.h"

#include <nlohmann/json.hpp>

#include "server/api/foxglove_detail.h"

// Client publish (capability clientPublish): a client advertises a teleop channel, then sends
// binary 0x01 messages on it; each accepted one becomes a Teleop for the runtime.
namespace magnav::api::foxglove {

using nlohmann::json;
using detail::get_u32;

void Session::on_client_advertise(const json& msg, Output& out) {
  const auto list = msg.find("channels");
  if (list == msg.end() || !list->is_array()) {
    out.text.push_back(status(2, "advertise needs an array channels"));
    return;
  }
  for (const auto& c : *list) {
    if (!c.is_object() || !c.contains("id") || !c["id"].is_number_unsigned() || c["id"].get<std::uint64_t>() > UINT32_MAX ||
        !c.contains("topic") || !c["topic"].is_string() || !c.contains("encoding") || !c["encoding"].is_string()) {
      out.text.push_back(status(2, "a client channel needs an unsigned integer id, a string topic and encoding"));
      continue;
    }
    const auto id = static_cast<std::uint32_t>(c["id"].get<std::uint64_t>());
    const std::string topic = c["topic"];
    if (topic != kTeleopTopic && topic != kCmdVelTopic) {
      out.text.push_back(status(2, "clients may publish only teleop, on " + std::string(kTeleopTopic) + " or " +
                                       std::string(kCmdVelTopic) + ", not '" + topic + "'"));
      continue;
    }
    if (c["encoding"] != "json") {
      out.text.push_back(status(2, "client channel " + std::to_string(id) + ": the encoding must be json"));
      continue;
    }
    if (client_channels_.size() >= 16 && !client_channels_.count(id)) {
      out.text.push_back(status(2, "at most 16 client channels"));
      continue;
    }
    client_channels_[id] = {topic, false};
  }
}

void Session::on_client_unadvertise(const json& msg, Output& out) {
  const auto ids = msg.find("channelIds");
  if (ids == msg.end() || !ids->is_array()) {
    out.text.push_back(status(2, "unadvertise needs an array channelIds"));
    return;
  }
  for (const auto& id : *ids)
    if (id.is_number_unsigned() && id.get<std::uint64_t>() <= UINT32_MAX)
      client_channels_.erase(static_cast<std::uint32_t>(id.get<std::uint64_t>()));
}

Session::Output Session::on_client_message(std::string_view frame) {
  Output out;
  if (frame.size() < 5) {
    out.text.push_back(status(2, "client message shorter than its header"));
    return out;
  }
  const std::uint32_t id = get_u32(frame, 1);
  const auto channel = client_channels_.find(id);
  if (channel == client_channels_.end()) {
    out.text.push_back(status(2, "client channel " + std::to_string(id) + " was not advertised"));
    return out;
  }
  const json m = json::parse(frame.substr(5), nullptr, false);
  if (m.is_discarded() || !m.is_object()) {
    out.text.push_back(status(2, channel->second.topic + ": a message must be a JSON object"));
    return out;
  }
  if (!operator_connection_) {
    const auto t = m.find("token");
    const bool ok = t != m.end() && t->is_string() && token_ok_ && token_ok_(t->get<std::string>());
    if (!ok) {
      if (!channel->second.refusal_reported)
        out.text.push_back(status(2, "teleop needs the operator token (connect with it, or put \"token\" in the message)"));
      channel->second.refusal_reported = true;
      return out;
    }
  }
  const auto number = [](const json& o, const char* a, const char* b, double* v) {
    const auto x = o.find(a);
    if (x == o.end()) return false;
    const json* y = &*x;
    if (b) {
      if (!x->is_object() || !x->contains(b)) return false;
      y = &(*x)[b];
    }
    if (!y->is_number()) return false;
    *v = y->get<double>();
    return true;
  };
  Teleop cmd{id, 0, 0};
  const bool plain = number(m, "v_mps", nullptr, &cmd.v_mps) && number(m, "omega_radps", nullptr, &cmd.omega_radps);
  const bool twist = !plain && number(m, "linear", "x", &cmd.v_mps) && number(m, "angular", "z", &cmd.omega_radps);
  if (!plain && !twist) {
    out.text.push_back(status(2, channel->second.topic +
                                     ": teleop is {\"v_mps\",\"omega_radps\"} or a Twist {\"linear\":{\"x\"},\"angular\":{\"z\"}}"));
    return out;
  }
  out.teleops.push_back(cmd);
  return out;
}

}  // namespace magnav::api::foxglove

#include "server/api/foxglove_protocol.h"

#include <nlohmann/json.hpp>

#include "server/api/foxglove_detail.h"
#include "server/api/router.h"

// Services (capability services): the list, advertiseServices, and the Session's binary frames
// (0x02 service call requests; 0x01 client messages go to foxglove_client_publish.cc).
namespace magnav::api::foxglove {

using nlohmann::json;
using detail::dump;
using detail::get_u32;

namespace {

std::string empty_request_schema() {
  return dump({{"type", "object"}, {"properties", {{"token", {{"type", "string"}}}}}, {"additionalProperties", false}});
}
std::string response_schema() {
  return dump({{"type", "object"},
               {"properties", {{"ok", {{"type", "boolean"}}}, {"status", {{"type", "integer"}}}, {"detail", {{"type", "string"}}}}},
               {"required", {"ok", "status", "detail"}}});
}

const Service* find_service(std::uint32_t id) {
  for (const auto& s : services())
    if (static_cast<std::uint32_t>(s.id) == id) return &s;
  return nullptr;
}

}  // namespace

const std::vector<Service>& services() {
  static const std::vector<Service> all = {
      {ServiceId::kEstop, "/magnav/estop", false},
      {ServiceId::kPause, "/magnav/pause", true},
      {ServiceId::kResume, "/magnav/resume", true},
      {ServiceId::kStop, "/magnav/stop", true},
  };
  return all;
}

std::string advertise_services() {
  json list = json::array();
  for (const auto& s : services()) {
    const json request = {{"encoding", "json"}, {"schemaName", "magnav.ServiceRequest"},
                          {"schemaEncoding", "jsonschema"}, {"schema", empty_request_schema()}};
    const json response = {{"encoding", "json"}, {"schemaName", "magnav.ServiceResponse"},
                           {"schemaEncoding", "jsonschema"}, {"schema", response_schema()}};
    list.push_back({{"id", static_cast<std::uint32_t>(s.id)},
                    {"name", s.name},
                    {"type", s.operator_only ? "magnav.OperatorCommand" : "magnav.Estop"},
                    {"request", request},
                    {"response", response},
                    // The first protocol version's form, for clients that read only these.
                    {"requestSchema", empty_request_schema()},
                    {"responseSchema", response_schema()}});
  }
  return dump({{"op", "advertiseServices"}, {"services", std::move(list)}});
}

Session::Output Session::on_binary(std::string_view frame) {
  Output out;
  if (!frame.empty() && static_cast<unsigned char>(frame[0]) == 0x01) return on_client_message(frame);
  if (frame.empty() || static_cast<unsigned char>(frame[0]) != 0x02) {
    out.text.push_back(status(2, frame.empty() ? "empty binary message"
                                                : "binary op " + std::to_string(static_cast<unsigned char>(frame[0])) +
                                                      " is not accepted (0x01 client message, 0x02 service call)"));
    return out;
  }
  if (frame.size() < 13) {
    out.text.push_back(status(2, "service call request shorter than its header"));
    return out;
  }
  const std::uint32_t service_id = get_u32(frame, 1);
  const std::uint32_t call_id = get_u32(frame, 5);
  const std::uint32_t encoding_length = get_u32(frame, 9);
  if (encoding_length > frame.size() - 13) {
    out.text.push_back(service_call_failure(service_id, call_id, "encoding length past the end of the message"));
    return out;
  }
  const std::string encoding(frame.substr(13, encoding_length));
  const std::string_view payload = frame.substr(13 + encoding_length);
  const Service* service = find_service(service_id);
  if (!service) {
    out.text.push_back(service_call_failure(service_id, call_id, "no service " + std::to_string(service_id)));
    return out;
  }
  if (encoding != "json") {
    out.text.push_back(service_call_failure(service_id, call_id, "requests are json, not '" + encoding + "'"));
    return out;
  }
  json request = payload.empty() ? json::object() : json::parse(payload, nullptr, false);
  if (request.is_discarded() || !request.is_object()) {
    // An e-stop is obeyed whatever its body says; the others refuse a malformed request.
    if (service->id != ServiceId::kEstop) {
      out.text.push_back(service_call_failure(service_id, call_id, "the request must be a JSON object"));
      return out;
    }
    request = json::object();
  }
  if (service->operator_only && !operator_connection_) {
    const auto t = request.find("token");
    const bool ok = t != request.end() && t->is_string() && token_ok_ && token_ok_(t->get<std::string>());
    if (!ok) {
      out.text.push_back(service_call_failure(service_id, call_id,
                                              service->name + " needs the operator token (e-stop does not)"));
      return out;
    }
  }
  out.calls.push_back({service->id, call_id, encoding});
  return out;
}

std::string Session::service_response(const ServiceCall& call, const runtime::CommandResult& result) {
  return service_call_response(static_cast<std::uint32_t>(call.service), call.call_id, call.encoding,
                               dump({{"ok", result.ok()}, {"status", http_status(result.status)}, {"detail", result.detail}}));
}

}  // namespace magnav::api::foxglove

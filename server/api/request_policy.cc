#include "server/api/request_policy.h"

#include <algorithm>
#include <arpa/inet.h>
#include <cctype>

namespace magnav::api {

namespace {

std::string lower(std::string_view s) {
  std::string out(s);
  std::transform(out.begin(), out.end(), out.begin(), [](unsigned char c) { return std::tolower(c); });
  return out;
}

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t')) s.remove_suffix(1);
  return s;
}

bool printable(std::string_view s) {
  return std::all_of(s.begin(), s.end(), [](unsigned char c) { return c > 0x20 && c < 0x7f; });
}

}  // namespace

std::string media_type(std::string_view content_type) {
  const auto semi = content_type.find(';');
  return lower(trim(content_type.substr(0, semi)));
}

std::string host_name(std::string_view host) {
  host = trim(host);
  if (!host.empty() && host.front() == '[') {
    const auto close = host.find(']');
    return lower(close == std::string_view::npos ? host : host.substr(0, close + 1));
  }
  const auto colon = host.rfind(':');
  return lower(colon == std::string_view::npos ? host : host.substr(0, colon));
}

bool is_ip_literal(std::string_view name) {
  unsigned char buf[16];
  if (name.size() >= 2 && name.front() == '[' && name.back() == ']') {
    const std::string inner(name.substr(1, name.size() - 2));
    return inet_pton(AF_INET6, inner.c_str(), buf) == 1;
  }
  const std::string s(name);
  return inet_pton(AF_INET, s.c_str(), buf) == 1;
}

std::optional<std::string> host_refusal(const RequestPolicy& policy, std::string_view host) {
  if (trim(host).empty()) return std::nullopt;
  if (!printable(trim(host))) return "the Host header holds characters a host name cannot have";
  const std::string name = host_name(host);
  if (name.empty()) return "the Host header names no host";
  if (is_ip_literal(name) || name == "localhost") return std::nullopt;
  for (const auto& allowed : policy.allowed_hosts)
    if (lower(allowed) == name) return std::nullopt;
  return "host '" + name + "' is not served here (DNS rebinding guard): add it to server.allowed_hosts";
}

std::optional<std::string> origin_refusal(const RequestPolicy& policy, std::string_view origin,
                                          std::string_view host) {
  origin = trim(origin);
  if (origin.empty()) return std::nullopt;
  const std::string o = lower(origin);
  if (o == "null") return "requests from an opaque origin ('null') may not change anything";
  for (const auto& allowed : policy.allowed_origins)
    if (allowed == "*" || lower(allowed) == o) return std::nullopt;
  const std::string h = lower(trim(host));
  if (!h.empty() && (o == "http://" + h || o == "https://" + h)) return std::nullopt;
  return "origin '" + std::string(origin) +
         "' may not change anything here (cross-site request): serve the dashboard from this "
         "server or add the origin to server.allowed_origins";
}

std::optional<std::string> content_type_refusal(std::string_view content_type,
                                                const std::vector<std::string>& accepted) {
  const std::string type = media_type(content_type);
  std::string list;
  for (const auto& a : accepted) list += (list.empty() ? "" : ", ") + a;
  if (type.empty()) return "a request that changes state needs Content-Type: " + list;
  if (std::find(accepted.begin(), accepted.end(), type) != accepted.end()) return std::nullopt;
  return "Content-Type '" + type + "' is not accepted here; send " + list;
}

}  // namespace magnav::api

#pragma once
// Who may talk to the supervisor from a browser: the checks against cross-site control (CSRF,
// cross-site WebSocket hijacking) and DNS rebinding, as pure functions of the request headers
// (OWASP CSRF and CSWSH guidance). The router applies them to REST, the HTTP layer to the
// WebSocket upgrade, with the same policy, so that both doors have the same lock.
//
// - Host: an IP literal (v4 or [v6]), `localhost`, or a name in `allowed_hosts`, with any port.
//   A rebinding attack always arrives with the attacker's DNS name in Host; an IP literal is the
//   server itself. An absent Host (HTTP/1.0, not a browser) passes.
// - Origin (mutations and upgrades): absent (not a browser: the token protects), or the
//   request's own http(s)://Host, or listed in `allowed_origins` ("*": any, for a lab that
//   serves the dashboard from elsewhere; Host is still checked). "null" is refused.
// - Content-Type (POST/PUT/PATCH): a type a browser cannot send cross-site without a CORS
//   preflight, which the server never grants. text/plain, application/x-www-form-urlencoded and
//   multipart/form-data (and no type at all) are refused with 415.
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace magnav::api {

struct RequestPolicy {
  std::vector<std::string> allowed_hosts;    // host names besides IP literals and localhost
  std::vector<std::string> allowed_origins;  // scheme://host[:port] besides the same host
};

// The reason a header is refused, or nullopt when it passes.
std::optional<std::string> host_refusal(const RequestPolicy& policy, std::string_view host);
std::optional<std::string> origin_refusal(const RequestPolicy& policy, std::string_view origin,
                                          std::string_view host);
// `accepted`: media types (lower case, no parameters) this resource takes.
std::optional<std::string> content_type_refusal(std::string_view content_type,
                                                const std::vector<std::string>& accepted);

// "application/json; charset=utf-8" -> "application/json" (lower case, trimmed).
std::string media_type(std::string_view content_type);
// Host header without its port, lower case: "[::1]:8080" -> "[::1]", "Lab.Local:80" -> "lab.local".
std::string host_name(std::string_view host);
bool is_ip_literal(std::string_view name);

}  // namespace magnav::api

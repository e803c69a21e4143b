// libFuzzer target: Router::dispatch against the real REST handlers (rest_fixture.h) with a
// request built from the bytes, laid out like HTTP/1.1 text:
//   METHOD SP TARGET LF (Header: value LF)* LF body
// Headers read: Content-Type, Authorization, Host, Origin, and X-Fuzz-Router: token (dispatch to the router
// that has an operator token; otherwise the open one). A target the server would refuse before
// routing (not starting with '/', or a bad escape) is skipped, as server.cc does.
// Contract: dispatch never throws; the status is one the API documents and never 500 (a
// handler that throws anything but ApiError/DbError/JSON errors is a bug); every error is
// application/problem+json whose body is an object with the same status and a string detail;
// every application/json body parses; and with the token router, a state-changing request
// that succeeds carried the operator token (the e-stop excepted: anyone may stop the robot).
#include <cstddef>
#include <cstdint>
#include <set>
#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

#include "tests/fuzz/fuzz_check.h"
#include "tests/fuzz/rest_fixture.h"

namespace {

std::string lower(std::string_view s) {
  std::string out(s);
  for (auto& c : out) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return out;
}

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r')) s.remove_suffix(1);
  return s;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using magnav::api::Request;
  using magnav::api::Response;
  std::string_view in(reinterpret_cast<const char*>(data), size);
  auto next_line = [&in]() {
    const auto nl = in.find('\n');
    std::string_view line = in.substr(0, nl);
    in = nl == std::string_view::npos ? std::string_view() : in.substr(nl + 1);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    return line;
  };
  const std::string_view request_line = next_line();
  const auto sp = request_line.find(' ');
  if (sp == std::string_view::npos) return 0;
  Request r;
  r.method = std::string(request_line.substr(0, sp));
  r.target = std::string(request_line.substr(sp + 1));
  bool with_token = false;
  while (!in.empty()) {
    const std::string_view line = next_line();
    if (line.empty()) break;
    const auto colon = line.find(':');
    if (colon == std::string_view::npos) continue;
    const std::string name = lower(trim(line.substr(0, colon)));
    const std::string value(trim(line.substr(colon + 1)));
    if (name == "content-type") r.content_type = value;
    else if (name == "authorization") r.authorization = value;
    else if (name == "host") r.host = value;
    else if (name == "origin") r.origin = value;
    else if (name == "x-fuzz-router") with_token = value == "token";
  }
  r.body = std::string(in);
  if (r.target.empty() || r.target[0] != '/' || !magnav::api::parse_target(r.target, &r.path, &r.query))
    return 0;

  auto& f = magnav::fuzz::rest_fixture();
  f.prune();
  const auto& router = with_token ? f.token_router : f.open_router;
  const Response res = router.dispatch(r);

  const std::string what = r.method + " " + r.target + " -> " + std::to_string(res.status) + " " +
                           res.body.substr(0, 300);
  static const std::set<int> documented = {200, 201, 204, 400, 401, 403, 404, 405,
                                           409, 413, 415, 421, 422, 429, 503};
  FUZZ_CHECK(documented.count(res.status), what);
  if (res.status >= 400) {
    FUZZ_CHECK(res.content_type == "application/problem+json", what);
    const auto j = nlohmann::json::parse(res.body, nullptr, false);
    FUZZ_CHECK(j.is_object() && j.contains("status") && j["status"] == res.status &&
                   j.contains("detail") && j["detail"].is_string(),
               what);
  } else if (magnav::fuzz::starts_with(res.content_type, "application/json") && !res.body.empty()) {
    FUZZ_CHECK(!nlohmann::json::parse(res.body, nullptr, false).is_discarded(), what);
  }
  // Stopping is everyone's (PROTOCOL.md): the e-stop may succeed without the token; every other
  // change of state must have carried it (the scheme in any case).
  if (with_token && res.status < 300 && r.method != "GET" && r.method != "HEAD" && r.path != "/api/v1/robot/estop")
    FUZZ_CHECK(router.authorized(r.authorization), what);
  return 0;
}

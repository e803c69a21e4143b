#pragma once
// The REST router: (method, pattern) -> handler, patterns like /api/v1/routes/{id}. Checks the
// operator token for mutating routes and maps every failure to a problem+json response.
#include <cstdint>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "server/api/http_types.h"

namespace magnav::api {

struct PathParams {
  std::map<std::string, std::string> values;
  const std::string& text(const std::string& name) const;
  std::int64_t id(const std::string& name) const;  // ApiError 400 unless a positive integer
};

using Handler = std::function<Response(const Request&, const PathParams&)>;

struct RouteEntry {
  std::string method;
  std::string pattern;
  bool mutating = false;  // needs the operator token
  Handler handler;
};

class Router {
 public:
  // An empty token: every client is an operator (loopback without a configured token).
  void set_operator_token(std::string token) { token_ = std::move(token); }
  void add(std::string method, std::string pattern, Handler handler);
  // Never throws: 404 unknown path, 405 wrong method, 401/403 token, 400/422/500 from handlers.
  Response dispatch(const Request& request) const;
  const std::vector<RouteEntry>& routes() const { return routes_; }
  // True when authorization carries the operator token (constant-time comparison).
  bool authorized(const std::string& authorization) const;
  bool token_required() const { return !token_.empty(); }
  const std::string& token() const { return token_; }

 private:
  std::vector<RouteEntry> routes_;
  std::string token_;
};

bool match_pattern(const std::string& pattern, const std::string& path, PathParams* params);
bool constant_time_equal(const std::string& a, const std::string& b);

}  // namespace magnav::api

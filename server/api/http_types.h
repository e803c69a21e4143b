#pragma once
// Plain request/response structs: the router and the REST handlers never see a socket or a
// Beast type, so they compile fast and are tested as functions (style.md).
#include <map>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace magnav::api {

struct Request {
  std::string method;  // "GET", "POST", ...
  std::string target;  // as received: path + query
  std::string path;    // decoded path without the query
  std::map<std::string, std::string> query;
  std::string body;
  std::string content_type;
  std::string authorization;  // the Authorization header, verbatim
  std::string host;           // the Host header, verbatim (empty: none sent)
  std::string origin;         // the Origin header, verbatim (empty: none sent, not a browser)
  std::string peer;           // remote address, for logs
};

struct Response {
  int status = 200;
  std::string content_type = "application/json";
  std::string body;
  std::vector<std::pair<std::string, std::string>> headers;
  // Non-empty: the body is this file, streamed by the network shell in pieces (body is unused);
  // the handler has checked the path. Content-Length is the file's size when it is opened.
  std::string file_path;
};

// Thrown by handlers; the router turns it into application/problem+json (the one place).
class ApiError : public std::runtime_error {
 public:
  ApiError(int status, const std::string& detail) : std::runtime_error(detail), status_(status) {}
  int status() const { return status_; }

 private:
  int status_;
};

std::string status_title(int status);
Response problem(int status, const std::string& detail);
Response json_response(int status, std::string body);

// Splits target into path and query (percent-decoded). False on a malformed escape.
bool parse_target(const std::string& target, std::string* path,
                  std::map<std::string, std::string>* query);

}  // namespace magnav::api

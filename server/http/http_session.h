#pragma once
// Internal to server/http: one HTTP/1.1 connection. Reads a request with header/body limits and
// timeouts, hands it to handle_request (or to the bulk pool), writes the answer; an upgrade goes
// through upgrade() to the WebSocket session of its path.
#include <optional>

#include "server/http/shared_state.h"

namespace magnav::http {

class HttpSession : public std::enable_shared_from_this<HttpSession> {
 public:
  using Request = beast::http::request<beast::http::string_body>;
  HttpSession(tcp::socket&& socket, std::shared_ptr<Server::Impl> srv, std::unique_ptr<ConnectionSlot> slot);
  void run();

 private:
  void do_read();
  void on_header(beast::error_code ec, std::size_t);
  void on_read(beast::error_code ec, std::size_t);
  void on_error(beast::error_code ec);
  void send_problem(int status, const std::string& detail);
  api::Request to_api_request(Request& req);
  // The upgrade dispatch: the path picks the WebSocket session; the Host/Origin/key checks are
  // the same for every path.
  void upgrade(Request req);
  void refuse_upgrade(int status, const std::string& detail, unsigned version);
  void write(const api::Response& r, unsigned version, bool keep_alive, bool head);
  // Response::file_path: the file streamed in pieces (a run's scan recording can be 350 MB).
  void write_file(const api::Response& r, unsigned version, bool keep_alive, bool head);
  template <class Out>
  void write_file_piece(std::shared_ptr<Out> out, bool keep_alive);
  void after_write(bool keep_alive);  // keep-alive: read the next request; else shut down

  beast::tcp_stream stream_;
  beast::flat_buffer buffer_;
  std::optional<beast::http::request_parser<beast::http::string_body>> parser_;
  std::shared_ptr<Server::Impl> srv_;
  std::unique_ptr<ConnectionSlot> slot_;
};

}  // namespace magnav::http

// One HTTP connection: limits, timeouts, keep-alive, the bulk pool, the upgrade dispatch.
#include "server/http/http_session.h"

#include <boost/beast/websocket.hpp>

#include "server/http/websocket_session.h"

namespace magnav::http {

namespace bhttp = beast::http;

HttpSession::HttpSession(tcp::socket&& socket, std::shared_ptr<Server::Impl> srv, std::unique_ptr<ConnectionSlot> slot)
    : stream_(std::move(socket)), srv_(std::move(srv)), slot_(std::move(slot)) {}

void HttpSession::run() {
  net::dispatch(stream_.get_executor(), beast::bind_front_handler(&HttpSession::do_read, shared_from_this()));
}

void HttpSession::do_read() {
  parser_.emplace();
  parser_->header_limit(static_cast<std::uint32_t>(srv_->options.header_limit_bytes));
  // Beast checks Content-Length against the limit while parsing the header: start with the
  // larger (import) limit and enforce the resource's own in on_header.
  parser_->body_limit(std::max(srv_->options.body_limit_bytes, srv_->options.import_body_limit_bytes));
  stream_.expires_after(seconds(srv_->options.idle_timeout_seconds));
  bhttp::async_read_header(stream_, buffer_, *parser_,
                           beast::bind_front_handler(&HttpSession::on_header, shared_from_this()));
}

void HttpSession::on_header(beast::error_code ec, std::size_t) {
  if (ec) return on_error(ec);
  const std::string_view target = parser_->get().target();
  const std::size_t limit = target.starts_with("/api/v1/routes/import") ? srv_->options.import_body_limit_bytes
                                                                       : srv_->options.body_limit_bytes;
  if (const auto length = parser_->content_length(); length && *length > limit)
    return send_problem(413, "the body exceeds the limit for this resource");
  parser_->body_limit(limit);  // chunked bodies
  stream_.expires_after(seconds(srv_->options.read_timeout_seconds));
  bhttp::async_read(stream_, buffer_, *parser_, beast::bind_front_handler(&HttpSession::on_read, shared_from_this()));
}

void HttpSession::on_error(beast::error_code ec) {
  if (ec == bhttp::error::body_limit) return send_problem(413, "the body exceeds the limit for this resource");
  if (ec == bhttp::error::header_limit) return send_problem(431, "the request header is too large");
  if (ec.category() == bhttp::make_error_code(bhttp::error::bad_target).category() &&
      ec != bhttp::error::end_of_stream && ec != bhttp::error::partial_message)
    return send_problem(400, "malformed HTTP request: " + ec.message());
  beast::error_code ignored;
  stream_.socket().shutdown(tcp::socket::shutdown_both, ignored);
}

void HttpSession::send_problem(int status, const std::string& detail) { write(api::problem(status, detail), 11, false, false); }

api::Request HttpSession::to_api_request(Request& req) {
  api::Request r;
  r.method = std::string(req.method_string());
  r.target = std::string(req.target());
  r.body = std::move(req.body());
  r.content_type = std::string(req[bhttp::field::content_type]);
  r.authorization = std::string(req[bhttp::field::authorization]);
  r.host = std::string(req[bhttp::field::host]);
  r.origin = std::string(req[bhttp::field::origin]);
  beast::error_code ec;
  const auto ep = stream_.socket().remote_endpoint(ec);
  if (!ec) r.peer = ep.address().to_string();
  return r;
}

void HttpSession::on_read(beast::error_code ec, std::size_t) {
  if (ec) return on_error(ec);
  Request req = parser_->release();
  if (beast::websocket::is_upgrade(req)) return upgrade(std::move(req));
  const bool head = req.method() == bhttp::verb::head;
  const unsigned version = req.version();
  const bool keep_alive = req.keep_alive();
  api::Request r = to_api_request(req);
  if (!parse_request_target(r))
    return write(api::problem(400, "the target must be an absolute path with valid escapes"), version, keep_alive, head);
  if (is_api_path(r.path) && bulk_route(r.method, r.path) && srv_->bulk) {
    // Off the io threads; the answer comes back to this session's strand.
    net::post(*srv_->bulk, [self = shared_from_this(), r = std::move(r), version, keep_alive, head]() mutable {
      auto out = std::make_shared<api::Response>(handle_request(self->srv_->router, self->srv_->files, r));
      net::post(self->stream_.get_executor(), [self, out, version, keep_alive, head] {
        self->write(*out, version, keep_alive, head);
      });
    });
    return;
  }
  write(handle_request(srv_->router, srv_->files, r), version, keep_alive, head);
}

void HttpSession::upgrade(Request req) {
  std::string path;
  std::map<std::string, std::string> query;
  if (!api::parse_target(std::string(req.target()), &path, &query) || (path != "/ws" && path != "/foxglove"))
    return refuse_upgrade(404, "WebSocket upgrades are served at /ws and /foxglove", req.version());
  if (auto why = upgrade_refusal(srv_->router.policy(), std::string(req[bhttp::field::host]),
                                 std::string(req[bhttp::field::origin]),
                                 std::string(req[bhttp::field::sec_websocket_key])))
    return refuse_upgrade(403, *why, req.version());
  if (path == "/foxglove") {  // the Foxglove protocol (foxglove_session.h), same Host/Origin rules
    if (!FoxgloveHub::subprotocol(req))
      return refuse_upgrade(400, "/foxglove speaks the subprotocols foxglove.websocket.v1 and foxglove.sdk.v1",
                            req.version());
    stream_.expires_never();
    return srv_->foxglove->accept(stream_.release_socket(), std::move(req), std::shared_ptr<void>(std::move(slot_)));
  }
  stream_.expires_never();
  std::make_shared<WebSocketSession>(stream_.release_socket(), srv_, std::move(slot_))->run(std::move(req));
}

void HttpSession::refuse_upgrade(int status, const std::string& detail, unsigned version) {
  ++srv_->ws_rejected;
  write(api::problem(status, detail), version, false, false);
}

void HttpSession::write(const api::Response& r, unsigned version, bool keep_alive, bool head) {
  if (!r.file_path.empty()) return write_file(r, version, keep_alive, head);
  srv_->count(r.status);
  auto res = std::make_shared<bhttp::response<bhttp::string_body>>(static_cast<bhttp::status>(r.status), version);
  res->set(bhttp::field::server, "magnav");
  res->set(bhttp::field::content_type, r.content_type);
  res->set("X-Content-Type-Options", "nosniff");
  for (const auto& [k, v] : r.headers) res->set(k, v);
  res->keep_alive(keep_alive);
  if (head) {
    res->content_length(r.body.size());
  } else {
    res->body() = r.body;
    res->prepare_payload();
  }
  bhttp::async_write(stream_, *res, [self = shared_from_this(), res, keep_alive](beast::error_code ec, std::size_t) {
    if (!ec) self->after_write(keep_alive);
  });
}

void HttpSession::after_write(bool keep_alive) {
  if (!keep_alive) {
    beast::error_code ignored;
    stream_.socket().shutdown(tcp::socket::shutdown_send, ignored);
    return;
  }
  do_read();
}

// A file body (a run's scan recording): opened here, so a file that vanished since the handler
// looked is a 404; then written piece by piece (Beast's file_body reads 4 kB at a time), the
// timer re-armed with the idle timeout before each piece: a large download on a slow link goes
// on as long as it makes progress, a client that stops reading is dropped.
void HttpSession::write_file(const api::Response& r, unsigned version, bool keep_alive, bool head) {
  struct Out {
    bhttp::response<bhttp::file_body> res;
    std::optional<bhttp::response_serializer<bhttp::file_body>> sr;
  };
  auto out = std::make_shared<Out>();
  beast::error_code ec;
  out->res.body().open(r.file_path.c_str(), beast::file_mode::scan, ec);
  if (ec) return write(api::problem(404, "the file is no longer there: " + ec.message()), version, keep_alive, head);
  srv_->count(r.status);
  out->res.result(static_cast<bhttp::status>(r.status));
  out->res.version(version);
  out->res.set(bhttp::field::server, "magnav");
  out->res.set(bhttp::field::content_type, r.content_type);
  out->res.set("X-Content-Type-Options", "nosniff");
  for (const auto& [k, v] : r.headers) out->res.set(k, v);
  out->res.keep_alive(keep_alive);
  out->res.prepare_payload();  // Content-Length: the file's size
  out->sr.emplace(out->res);
  if (head) {
    out->sr->split(true);
    stream_.expires_after(seconds(srv_->options.idle_timeout_seconds));
    bhttp::async_write_header(stream_, *out->sr, [self = shared_from_this(), out, keep_alive](beast::error_code e, std::size_t) {
      if (!e) self->after_write(keep_alive);
    });
    return;
  }
  write_file_piece(std::move(out), keep_alive);
}

template <class Out>
void HttpSession::write_file_piece(std::shared_ptr<Out> out, bool keep_alive) {
  stream_.expires_after(seconds(srv_->options.idle_timeout_seconds));
  bhttp::async_write_some(stream_, *out->sr, [self = shared_from_this(), out, keep_alive](beast::error_code ec, std::size_t) {
    if (ec) return;  // the client went away or stalled: the connection closes
    if (!out->sr->is_done()) return self->write_file_piece(out, keep_alive);
    self->after_write(keep_alive);
  });
}

}  // namespace magnav::http

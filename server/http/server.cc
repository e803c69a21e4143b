// All Beast code of the project: listener, HTTP sessions (REST + static files) and WebSocket
// sessions with bounded per-client queues. Habits of the Beast examples (advanced_server,
// websocket chat-multi): sessions on strands, body/header limits and timeouts, exactly one
// write in flight per socket, broadcast copies the session list under the lock and sends after.
// Unlike chat-multi, the per-client queue is bounded: a newer state or scan replaces the unsent
// one, events queue (never dropped), and a client that stays behind is closed with a reason.
#include "server/http/server.h"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <boost/asio.hpp>
#include <boost/beast.hpp>
#include <boost/beast/websocket.hpp>
#include <chrono>
#include <cstdio>
#include <deque>
#include <latch>
#include <future>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <thread>

#include <sys/resource.h>
#include <unistd.h>

#include <nlohmann/json.hpp>

#include "server/http/foxglove_session.h"

namespace magnav::http {

namespace beast = boost::beast;
namespace bhttp = beast::http;
namespace websocket = beast::websocket;
namespace net = boost::asio;
using tcp = net::ip::tcp;
using nlohmann::json;

namespace {

// Lowers the calling thread's scheduling priority by `increment` nice levels (Linux: nice is per
// thread). Lowering is always permitted, so bulk work yields the two cores to the control loop and
// to the io threads that carry e-stops. Returns false (and leaves the priority) when refused.
bool lower_thread_priority(int increment) {
  if (increment <= 0) return true;
  const auto tid = static_cast<id_t>(::gettid());
  errno = 0;
  const int now = ::getpriority(PRIO_PROCESS, tid);
  if (errno != 0) return false;
  return ::setpriority(PRIO_PROCESS, tid, std::min(19, now + increment)) == 0;
}

double steady_s() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

std::chrono::steady_clock::duration seconds(double s) {
  return std::chrono::duration_cast<std::chrono::steady_clock::duration>(std::chrono::duration<double>(s));
}

std::string dump(const json& j) { return j.dump(-1, ' ', false, json::error_handler_t::replace); }

bool starts_with(std::string_view s, std::string_view p) { return s.substr(0, p.size()) == p; }

}  // namespace

std::optional<std::string> static_file_path(const std::string& web_root, const std::string& path) {
  if (path.empty() || path[0] != '/') return std::nullopt;
  if (path.find("..") != std::string::npos || path.find('\0') != std::string::npos ||
      path.find('\\') != std::string::npos)
    return std::nullopt;
  std::string p = web_root;
  if (!p.empty() && p.back() == '/') p.pop_back();
  p += path;
  if (path.back() == '/') p += "index.html";
  return p;
}

std::string mime_type(const std::string& path) {
  const auto dot = path.rfind('.');
  const std::string ext = dot == std::string::npos ? "" : path.substr(dot);
  static const std::map<std::string, std::string> types = {
      {".html", "text/html; charset=utf-8"}, {".htm", "text/html; charset=utf-8"},
      {".css", "text/css; charset=utf-8"},   {".js", "text/javascript; charset=utf-8"},
      {".mjs", "text/javascript; charset=utf-8"}, {".json", "application/json"},
      {".map", "application/json"},          {".svg", "image/svg+xml"},
      {".png", "image/png"},                 {".jpg", "image/jpeg"},
      {".jpeg", "image/jpeg"},               {".ico", "image/x-icon"},
      {".woff2", "font/woff2"},              {".woff", "font/woff"},
      {".txt", "text/plain; charset=utf-8"}, {".wasm", "application/wasm"},
      {".csv", "text/csv; charset=utf-8"},   {".geojson", "application/geo+json"}};
  auto it = types.find(ext);
  return it == types.end() ? "application/octet-stream" : it->second;
}

bool static_asset_allowed(const std::string& path) {
  if (path == "/") return true;
  auto ends_with = [&](std::string_view suffix) {
    return path.size() >= suffix.size() && path.compare(path.size() - suffix.size(), suffix.size(), suffix) == 0;
  };
  const auto slashes = std::count(path.begin(), path.end(), '/');
  if (slashes == 1 && ends_with(".html")) return true;
  if (starts_with(path, "/js/") && slashes == 2 && (ends_with(".js") || ends_with(".mjs"))) return true;
  if (starts_with(path, "/css/") && slashes == 2 && ends_with(".css")) return true;
  if (starts_with(path, "/vendor/") && (ends_with(".js") || ends_with(".css"))) return true;
  return false;
}

std::optional<std::string> upgrade_refusal(const api::RequestPolicy& policy, const std::string& host,
                                           const std::string& origin, const std::string& key) {
  if (auto why = api::host_refusal(policy, host)) return why;
  if (auto why = api::origin_refusal(policy, origin, host)) return why;
  // 16 bytes in base64: 22 characters of the alphabet and "==".
  bool ok = key.size() == 24 && key[22] == '=' && key[23] == '=';
  for (std::size_t i = 0; ok && i < 22; ++i) {
    const unsigned char c = static_cast<unsigned char>(key[i]);
    ok = std::isalnum(c) || c == '+' || c == '/';
  }
  // The 22nd character carries only 2 bits: A, Q, g or w.
  if (ok && std::string_view("AQgw").find(key[21]) == std::string_view::npos) ok = false;
  if (!ok) return "Sec-WebSocket-Key must be 16 bytes in base64 (RFC 6455)";
  return std::nullopt;
}

// ---------------------------------------------------------------------------------------------

struct Broadcast {
  std::shared_ptr<const std::string> state;
  std::shared_ptr<const std::string> scan;
  std::vector<std::shared_ptr<const std::string>> events;
  runtime::Mission mission = runtime::Mission::kIdle;
};

class WsSession;

// One open connection, counted against HttpOptions::max_connections while it lives; it moves
// from the HTTP session to the WebSocket session on an upgrade.
struct ConnectionSlot {
  explicit ConnectionSlot(std::shared_ptr<Server::Impl> s);
  ~ConnectionSlot();
  ConnectionSlot(const ConnectionSlot&) = delete;
  ConnectionSlot& operator=(const ConnectionSlot&) = delete;
  std::shared_ptr<Server::Impl> srv;
};

// Routes whose work is bulk (files of megabytes): the router runs them on the bulk pool.
bool bulk_route(const std::string& method, const std::string& path) {
  if (method == "POST") return path == "/api/v1/routes/import";
  if (method != "GET") return false;
  auto ends_with = [&](std::string_view suffix) {
    return path.size() >= suffix.size() && path.compare(path.size() - suffix.size(), suffix.size(), suffix) == 0;
  };
  return starts_with(path, "/api/v1/") &&
         (ends_with("/export") || ends_with("/samples") || ends_with("/transitions") || ends_with("/nodes") ||
          ends_with("/trajectory"));
}

struct Server::Impl : std::enable_shared_from_this<Server::Impl> {
  Impl(HttpOptions o, api::Router& r, runtime::Runtime& rt, api::StateCache& c)
      : options(std::move(o)), router(r), runtime(rt), cache(c), acceptor(ioc),
        broadcast_strand(net::make_strand(ioc)), foxglove(std::make_shared<FoxgloveHub>(options, r, rt)) {}

  HttpOptions options;
  api::Router& router;
  runtime::Runtime& runtime;
  api::StateCache& cache;
  net::io_context ioc;
  tcp::acceptor acceptor;
  net::strand<net::io_context::executor_type> broadcast_strand;
  std::vector<std::thread> threads;
  std::optional<net::executor_work_guard<net::io_context::executor_type>> work;
  std::string web_root_canonical;

  std::mutex sessions_mutex;
  std::map<const WsSession*, std::weak_ptr<WsSession>> sessions;

  std::atomic<std::uint64_t> http_requests{0}, http_4xx{0}, http_5xx{0}, ws_connections_total{0},
      ws_messages_sent{0}, ws_states_replaced{0}, ws_scans_replaced{0}, ws_slow_closed{0},
      ws_rejected{0}, ws_commands{0}, ws_queue_max{0}, connections_refused{0};
  std::atomic<std::size_t> connections_open{0};
  std::atomic<bool> stopped{false};
  // Route imports and exports, run samples: parsed and encoded here, never on the io threads, so
  // that an e-stop request never waits behind them (issue: e-stop 416 ms median under load).
  std::optional<net::thread_pool> bulk;
  std::shared_ptr<FoxgloveHub> foxglove;  // the Foxglove WebSocket sessions (/foxglove)

  void do_accept();
  void on_accept(beast::error_code ec, tcp::socket socket);
  void broadcast(const std::shared_ptr<const runtime::Snapshot>& snap);
  void add_session(const std::shared_ptr<WsSession>& s);
  void remove_session(const WsSession* s);
  api::Response serve_static(const api::Request& req);
  void count(int status) {
    ++http_requests;
    if (status >= 500) ++http_5xx;
    else if (status >= 400) ++http_4xx;
  }
};

// ---------------------------------------------------------------------------------------------
// WebSocket session.

class WsSession : public std::enable_shared_from_this<WsSession> {
 public:
  WsSession(tcp::socket&& socket, std::shared_ptr<Server::Impl> srv, std::unique_ptr<ConnectionSlot> slot)
      : ws_(std::move(socket)), srv_(std::move(srv)), kill_timer_(ws_.get_executor()), slot_(std::move(slot)) {
    state_period_s_ = 1.0 / srv_->options.ws_state_rate_hz;
    scan_period_s_ = 1.0 / srv_->options.ws_scan_rate_hz;
    authenticated_ = !srv_->router.token_required();
  }
  ~WsSession() { srv_->remove_session(this); }

  auto executor() { return ws_.get_executor(); }

  void run(bhttp::request<bhttp::string_body> req) {
    net::dispatch(ws_.get_executor(), [self = shared_from_this(), req = std::move(req)]() mutable {
      self->on_run(std::move(req));
    });
  }

  // On this session's strand.
  void deliver(const std::shared_ptr<const Broadcast>& b) {
    if (!open_ || closing_) return;
    const double now = steady_s();
    if (want_event_)
      for (const auto& e : b->events) events_.push_back(e);
    if (events_.size() > srv_->options.ws_queue_limit_messages) {
      close_slow("client too slow: event queue full");
      return;
    }
    auto qmax = srv_->ws_queue_max.load();
    while (events_.size() > qmax && !srv_->ws_queue_max.compare_exchange_weak(qmax, events_.size())) {
    }
    if (want_state_ && b->state &&
        (now - last_state_s_ >= 0.8 * state_period_s_ || b->mission != last_mission_)) {
      if (pending_state_) ++srv_->ws_states_replaced;
      pending_state_ = b->state;
      last_state_s_ = now;
      last_mission_ = b->mission;
    }
    if (want_scan_ && b->scan && now - last_scan_s_ >= 0.8 * scan_period_s_) {
      if (pending_scan_) ++srv_->ws_scans_replaced;
      pending_scan_ = b->scan;
      last_scan_s_ = now;
    }
    if (writing_ && now - write_started_s_ > srv_->options.ws_slow_client_close_seconds) {
      close_slow("client too slow: no progress for " +
                 std::to_string(srv_->options.ws_slow_client_close_seconds) + " s");
      return;
    }
    if (!writing_) do_write();
  }

  void shutdown() {
    net::dispatch(ws_.get_executor(), [self = shared_from_this()] {
      if (!self->open_ || self->closing_) return;
      self->closing_ = true;
      self->ws_.async_close({websocket::close_code::going_away, "server shutting down"}, [](beast::error_code) {});
    });
  }

 private:
  void on_run(bhttp::request<bhttp::string_body> req) {
    ws_.set_option(websocket::stream_base::timeout::suggested(beast::role_type::server));
    ws_.set_option(websocket::stream_base::decorator(
        [](websocket::response_type& res) { res.set(bhttp::field::server, "magnav"); }));
    ws_.read_message_max(srv_->options.ws_message_limit_bytes);
    if (srv_->options.ws_send_buffer_bytes > 0) {
      beast::error_code ec;
      beast::get_lowest_layer(ws_).socket().set_option(
          net::socket_base::send_buffer_size(srv_->options.ws_send_buffer_bytes), ec);
    }
    ws_.async_accept(req, beast::bind_front_handler(&WsSession::on_accept, shared_from_this()));
  }

  void on_accept(beast::error_code ec) {
    if (ec) return;
    open_ = true;
    ++srv_->ws_connections_total;
    srv_->add_session(shared_from_this());
    events_.push_back(std::make_shared<const std::string>(snapshot_message()));
    do_write();
    do_read();
  }

  std::string snapshot_message() {
    json j;
    j["type"] = "snapshot";
    auto snap = srv_->runtime.latest();
    const auto state_text = srv_->cache.encode(snap);
    j["state"] = json::parse(*state_text, nullptr, false);
    j["route"] = j["state"].is_object() && j["state"].contains("route") ? j["state"]["route"] : json(nullptr);
    j["run"] = j["state"].is_object() && j["state"].contains("run") ? j["state"]["run"] : json(nullptr);
    j["world"] = json::parse(srv_->runtime.world_json(), nullptr, false);
    if (j["world"].is_discarded()) j["world"] = nullptr;
    json events = json::array();
    for (const auto& e : srv_->runtime.active_events()) events.push_back(api::event_json(e));
    j["events"] = std::move(events);
    j["operator"] = authenticated_;
    j["token_required"] = srv_->router.token_required();
    j["rates_hz"] = {{"state", 1.0 / state_period_s_}, {"scan", 1.0 / scan_period_s_}};
    return dump(j);
  }

  void do_read() {
    ws_.async_read(buffer_, beast::bind_front_handler(&WsSession::on_read, shared_from_this()));
  }

  void on_read(beast::error_code ec, std::size_t) {
    if (ec) {
      open_ = false;
      return;  // closed, too big (Beast answers 1009 itself), or timed out
    }
    std::string text = beast::buffers_to_string(buffer_.data());
    buffer_.consume(buffer_.size());
    if (!closing_) {
      if (!ws_.got_text()) {
        reply_error("bad_message", "binary messages are not accepted");
      } else {
        handle_message(text);
      }
    }
    do_read();
  }

  void reply(std::string text) {
    events_.push_back(std::make_shared<const std::string>(std::move(text)));
    if (!writing_) do_write();
  }
  void reply_error(const std::string& code, const std::string& text) {
    reply(dump({{"type", "error"}, {"code", code}, {"text", text}}));
  }

  bool token_ok(const json& msg) const {
    auto it = msg.find("token");
    if (it == msg.end() || !it->is_string()) return false;
    return srv_->router.authorized("Bearer " + it->get<std::string>());
  }

  void handle_message(const std::string& text) {
    json msg = json::parse(text, nullptr, false);
    if (msg.is_discarded() || !msg.is_object()) return reply_error("bad_message", "malformed JSON");
    auto type = msg.find("type");
    if (type == msg.end() || !type->is_string()) return reply_error("bad_message", "a message needs a string type");
    if (*type == "hello") return handle_hello(msg);
    if (*type == "command") return handle_command(msg);
    if (*type == "ping") return reply(dump({{"type", "pong"}}));
    reply_error("bad_message", "unknown message type");
  }

  void handle_hello(const json& msg) {
    if (msg.contains("token")) {
      if (token_ok(msg)) {
        authenticated_ = true;
      } else {
        reply_error("forbidden", "wrong operator token: read-only viewer");
      }
    }
    if (auto t = msg.find("topics"); t != msg.end()) {
      if (!t->is_array()) return reply_error("bad_message", "topics must be an array");
      bool s = false, sc = false, e = false;
      for (const auto& x : *t) {
        if (x == "state") s = true;
        else if (x == "scan") sc = true;
        else if (x == "event") e = true;
        else return reply_error("bad_message", "topics are state, scan and event");
      }
      want_state_ = s;
      want_scan_ = sc;
      want_event_ = e;
      if (!s) pending_state_.reset();
      if (!sc) pending_scan_.reset();
    }
    if (auto r = msg.find("rates_hz"); r != msg.end()) {
      if (!r->is_object()) return reply_error("bad_message", "rates_hz must be an object");
      for (const auto& [k, v] : r->items()) {
        if (!v.is_number() || !(v.get<double>() > 0)) return reply_error("bad_message", "rates must be positive numbers");
        const double hz = std::clamp(v.get<double>(), 0.1, 40.0);
        if (k == "state") state_period_s_ = 1.0 / hz;
        else if (k == "scan") scan_period_s_ = 1.0 / hz;
        else return reply_error("bad_message", "rates_hz has state and scan");
      }
    }
    json topics = json::array();
    if (want_state_) topics.push_back("state");
    if (want_scan_) topics.push_back("scan");
    if (want_event_) topics.push_back("event");
    reply(dump({{"type", "hello_ack"}, {"operator", authenticated_}, {"topics", topics},
                {"rates_hz", {{"state", 1.0 / state_period_s_}, {"scan", 1.0 / scan_period_s_}}}}));
  }

  void handle_command(const json& msg) {
    ++srv_->ws_commands;
    auto c = msg.find("command");
    if (c == msg.end() || !c->is_string()) return reply_error("bad_message", "command must be a string");
    const std::string command = *c;
    json id = msg.contains("id") ? msg["id"] : json(nullptr);
    // Stopping is everyone's: a read-only viewer may e-stop. Moving and releasing need the token.
    if (command != "estop" && !(authenticated_ || token_ok(msg)))
      return reply_error("forbidden", "commands need the operator token (estop does not)");
    json args = msg.contains("args") ? msg["args"] : json::object();
    if (!args.is_object()) return reply_error("bad_message", "args must be an object");
    runtime::Runtime& rt = srv_->runtime;
    auto active_run = [&]() -> std::int64_t {
      if (args.contains("run_id") && args["run_id"].is_number_integer()) return args["run_id"].get<std::int64_t>();
      auto s = rt.latest();
      return s && s->run ? s->run->id : 0;
    };
    runtime::CommandResult r;
    if (command == "estop") {
      r = rt.estop("websocket");
    } else if (command == "release") {
      const std::string to = args.contains("to") && args["to"].is_string() ? args["to"].get<std::string>() : "idle";
      if (to != "idle" && to != "paused") return reply_error("bad_message", "release to idle or paused");
      r = rt.release(to == "idle" ? runtime::Mission::kIdle : runtime::Mission::kPaused);
    } else if (command == "pause") {
      r = rt.pause(active_run());
    } else if (command == "resume") {
      r = rt.resume(active_run());
    } else if (command == "stop") {
      r = rt.stop(active_run());
    } else if (command == "teleop") {
      if (!args.contains("v_mps") || !args["v_mps"].is_number() || !args.contains("omega_radps") ||
          !args["omega_radps"].is_number())
        return reply_error("bad_message", "teleop needs numbers v_mps and omega_radps");
      r = rt.teleop(args["v_mps"].get<double>(), args["omega_radps"].get<double>(), client_id_);
    } else {
      return reply_error("bad_message", "unknown command '" + command + "'");
    }
    if (!r.ok()) {
      json e = {{"type", "error"}, {"code", std::to_string(r.status)}, {"text", r.detail}, {"command", command}, {"id", id}};
      return reply(dump(e));
    }
    reply(dump({{"type", "ack"}, {"command", command}, {"id", id}, {"ok", true}}));
  }

  void do_write() {
    if (writing_ || closing_ || !open_) return;
    std::shared_ptr<const std::string> msg;
    bool binary = false;
    if (!events_.empty()) {
      msg = std::move(events_.front());
      events_.pop_front();
    } else if (pending_state_) {
      msg = std::move(pending_state_);
      pending_state_.reset();
    } else if (pending_scan_) {
      msg = std::move(pending_scan_);
      pending_scan_.reset();
      binary = true;
    } else {
      return;
    }
    writing_ = true;
    write_started_s_ = steady_s();
    ws_.binary(binary);
    ws_.async_write(net::buffer(*msg), [self = shared_from_this(), msg](beast::error_code ec, std::size_t) {
      self->on_write(ec);
    });
  }

  void on_write(beast::error_code ec) {
    writing_ = false;
    if (ec) {
      open_ = false;
      return;
    }
    ++srv_->ws_messages_sent;
    do_write();
  }

  void close_slow(const std::string& reason) {
    if (closing_) return;
    closing_ = true;
    ++srv_->ws_slow_closed;
    events_.clear();
    pending_state_.reset();
    pending_scan_.reset();
    ws_.async_close({websocket::close_code::policy_error, reason}, [](beast::error_code) {});
    // A client that reads nothing never lets the close frame out: cut the socket after 1 s.
    kill_timer_.expires_after(std::chrono::seconds(1));
    kill_timer_.async_wait([self = shared_from_this()](beast::error_code) {
      beast::error_code ignored;
      beast::get_lowest_layer(self->ws_).socket().close(ignored);
    });
  }

  websocket::stream<beast::tcp_stream> ws_;
  beast::flat_buffer buffer_;
  std::shared_ptr<Server::Impl> srv_;
  net::steady_timer kill_timer_;
  std::deque<std::shared_ptr<const std::string>> events_;
  std::shared_ptr<const std::string> pending_state_, pending_scan_;
  bool open_ = false, closing_ = false, writing_ = false;
  double write_started_s_ = 0;
  bool want_state_ = true, want_scan_ = true, want_event_ = true;
  double state_period_s_ = 0.05, scan_period_s_ = 0.1;
  double last_state_s_ = -1e300, last_scan_s_ = -1e300;
  runtime::Mission last_mission_ = runtime::Mission::kIdle;
  bool authenticated_ = false;
  std::unique_ptr<ConnectionSlot> slot_;
  // The teleop rate limit is per client: one client's flood never refuses another's.
  std::string client_id_ = "ws:" + std::to_string(reinterpret_cast<std::uintptr_t>(this));
};

// ---------------------------------------------------------------------------------------------
// HTTP session.

class HttpSession : public std::enable_shared_from_this<HttpSession> {
 public:
  HttpSession(tcp::socket&& socket, std::shared_ptr<Server::Impl> srv, std::unique_ptr<ConnectionSlot> slot)
      : stream_(std::move(socket)), srv_(std::move(srv)), slot_(std::move(slot)) {}

  void run() {
    net::dispatch(stream_.get_executor(), beast::bind_front_handler(&HttpSession::do_read, shared_from_this()));
  }

 private:
  void do_read() {
    parser_.emplace();
    parser_->header_limit(static_cast<std::uint32_t>(srv_->options.header_limit_bytes));
    // Beast checks Content-Length against the limit while parsing the header: start with the
    // larger (import) limit and enforce the resource's own in on_header.
    parser_->body_limit(std::max(srv_->options.body_limit_bytes, srv_->options.import_body_limit_bytes));
    stream_.expires_after(seconds(srv_->options.idle_timeout_seconds));
    bhttp::async_read_header(stream_, buffer_, *parser_,
                             beast::bind_front_handler(&HttpSession::on_header, shared_from_this()));
  }

  void on_header(beast::error_code ec, std::size_t) {
    if (ec) return on_error(ec);
    const std::size_t limit = starts_with(parser_->get().target(), "/api/v1/routes/import")
                                  ? srv_->options.import_body_limit_bytes
                                  : srv_->options.body_limit_bytes;
    if (const auto length = parser_->content_length(); length && *length > limit)
      return send_problem(413, "the body exceeds the limit for this resource");
    parser_->body_limit(limit);  // chunked bodies
    stream_.expires_after(seconds(srv_->options.read_timeout_seconds));
    bhttp::async_read(stream_, buffer_, *parser_, beast::bind_front_handler(&HttpSession::on_read, shared_from_this()));
  }

  void on_error(beast::error_code ec) {
    if (ec == bhttp::error::body_limit) return send_problem(413, "the body exceeds the limit for this resource");
    if (ec == bhttp::error::header_limit) return send_problem(431, "the request header is too large");
    if (ec.category() == bhttp::make_error_code(bhttp::error::bad_target).category() &&
        ec != bhttp::error::end_of_stream && ec != bhttp::error::partial_message)
      return send_problem(400, "malformed HTTP request: " + ec.message());
    beast::error_code ignored;
    stream_.socket().shutdown(tcp::socket::shutdown_both, ignored);
  }

  void send_problem(int status, const std::string& detail) {
    api::Response r = api::problem(status, detail);
    write(r, 11, false, false);
  }

  void on_read(beast::error_code ec, std::size_t) {
    if (ec) return on_error(ec);
    bhttp::request<bhttp::string_body> req = parser_->release();
    if (websocket::is_upgrade(req)) return upgrade(std::move(req));

    api::Request r;
    r.method = std::string(req.method_string());
    r.target = std::string(req.target());
    r.body = std::move(req.body());
    r.content_type = std::string(req[bhttp::field::content_type]);
    r.authorization = std::string(req[bhttp::field::authorization]);
    r.host = std::string(req[bhttp::field::host]);
    r.origin = std::string(req[bhttp::field::origin]);
    {
      beast::error_code pec;
      const auto ep = stream_.socket().remote_endpoint(pec);
      if (!pec) r.peer = ep.address().to_string();
    }
    const bool head = req.method() == bhttp::verb::head;
    const unsigned version = req.version();
    const bool keep_alive = req.keep_alive();
    api::Response res;
    if (r.target.empty() || r.target[0] != '/' || !api::parse_target(r.target, &r.path, &r.query)) {
      res = api::problem(400, "the target must be an absolute path with valid escapes");
    } else if (starts_with(r.path, "/api/") || r.path == "/healthz" || r.path == "/metrics") {
      if (bulk_route(r.method, r.path) && srv_->bulk) {
        // Off the io threads; the answer comes back to this session's strand.
        net::post(*srv_->bulk, [self = shared_from_this(), r = std::move(r), version, keep_alive, head]() mutable {
          auto out = std::make_shared<api::Response>(self->srv_->router.dispatch(r));
          net::post(self->stream_.get_executor(), [self, out, version, keep_alive, head] {
            self->write(*out, version, keep_alive, head);
          });
        });
        return;
      }
      res = srv_->router.dispatch(r);
    } else if (auto why = api::host_refusal(srv_->router.policy(), r.host)) {
      res = api::problem(421, *why);
    } else {
      res = srv_->serve_static(r);
    }
    write(res, version, keep_alive, head);
  }

  void upgrade(bhttp::request<bhttp::string_body> req) {
    std::string path;
    std::map<std::string, std::string> query;
    const std::string target(req.target());
    if (!api::parse_target(target, &path, &query) || (path != "/ws" && path != "/foxglove")) {
      ++srv_->ws_rejected;
      return write(api::problem(404, "WebSocket upgrades are served at /ws and /foxglove"), req.version(), false, false);
    }
    const std::string origin(req[bhttp::field::origin]);
    const std::string host(req[bhttp::field::host]);
    const std::string key(req[bhttp::field::sec_websocket_key]);
    if (auto why = upgrade_refusal(srv_->router.policy(), host, origin, key)) {
      ++srv_->ws_rejected;
      return write(api::problem(403, *why), req.version(), false, false);
    }
    if (path == "/foxglove") {  // the Foxglove protocol (foxglove_session.h), same Host/Origin rules
      if (!FoxgloveHub::subprotocol(req)) {
        ++srv_->ws_rejected;
        return write(api::problem(400, "/foxglove speaks the subprotocols foxglove.websocket.v1 and foxglove.sdk.v1"),
                     req.version(), false, false);
      }
      stream_.expires_never();
      return srv_->foxglove->accept(stream_.release_socket(), std::move(req), std::shared_ptr<void>(std::move(slot_)));
    }
    stream_.expires_never();
    std::make_shared<WsSession>(stream_.release_socket(), srv_, std::move(slot_))->run(std::move(req));
  }

  void write(const api::Response& r, unsigned version, bool keep_alive, bool head) {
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
      if (ec) return;
      if (!keep_alive) {
        beast::error_code ignored;
        self->stream_.socket().shutdown(tcp::socket::shutdown_send, ignored);
        return;
      }
      self->do_read();
    });
  }

  beast::tcp_stream stream_;
  beast::flat_buffer buffer_;
  std::optional<bhttp::request_parser<bhttp::string_body>> parser_;
  std::shared_ptr<Server::Impl> srv_;
  std::unique_ptr<ConnectionSlot> slot_;
};

ConnectionSlot::ConnectionSlot(std::shared_ptr<Server::Impl> s) : srv(std::move(s)) { ++srv->connections_open; }
ConnectionSlot::~ConnectionSlot() { --srv->connections_open; }

// ---------------------------------------------------------------------------------------------
// Server.

api::Response Server::Impl::serve_static(const api::Request& req) {
  if (req.method != "GET" && req.method != "HEAD") return api::problem(405, "static files are GET only");
  auto path = static_file_path(options.web_root, req.path);
  if (!path) return api::problem(400, "the path may not contain '..', NUL or backslashes");
  if (!static_asset_allowed(req.path)) return api::problem(404, "no file at " + req.path);
  std::error_code ec;
  auto canonical = std::filesystem::weakly_canonical(*path, ec);
  if (ec || !starts_with(canonical.string(), web_root_canonical))
    return api::problem(404, "no file at " + req.path);
  std::ifstream in(canonical, std::ios::binary);
  if (!in || std::filesystem::is_directory(canonical, ec)) {
    if (req.path == "/") {
      api::Response r;
      r.content_type = "text/html; charset=utf-8";
      r.body =
          "<!doctype html><title>MagNav</title><h1>MagNav supervisor</h1><p>The dashboard is not built "
          "(web/index.html missing). API: <a href=/api/v1/openapi.json>/api/v1/openapi.json</a>, "
          "<a href=/api/v1/state>/api/v1/state</a>, WebSocket /ws.</p>";
      return r;
    }
    return api::problem(404, "no file at " + req.path);
  }
  api::Response r;
  r.content_type = mime_type(canonical.string());
  r.body.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  r.headers.emplace_back("Cache-Control", "no-cache");
  return r;
}

void Server::Impl::do_accept() {
  acceptor.async_accept(net::make_strand(ioc), beast::bind_front_handler(&Impl::on_accept, shared_from_this()));
}

void Server::Impl::on_accept(beast::error_code ec, tcp::socket socket) {
  if (stopped) return;
  if (!ec) {
    beast::error_code ignored;
    socket.set_option(tcp::no_delay(true), ignored);
    if (connections_open.load() >= options.max_connections) {
      // A clear refusal, then close: the server stays reachable for the connections it has.
      ++connections_refused;
      static const std::string refusal = [] {
        const std::string body = api::problem(503, "too many connections: try again later").body;
        return "HTTP/1.1 503 Service Unavailable\r\nContent-Type: application/problem+json\r\n"
               "Connection: close\r\nRetry-After: 5\r\nContent-Length: " +
               std::to_string(body.size()) + "\r\n\r\n" + body;
      }();
      auto sock = std::make_shared<tcp::socket>(std::move(socket));
      net::async_write(*sock, net::buffer(refusal), [sock](beast::error_code, std::size_t) {
        beast::error_code e;
        sock->shutdown(tcp::socket::shutdown_both, e);
        sock->close(e);
      });
    } else {
      auto slot = std::make_unique<ConnectionSlot>(shared_from_this());
      std::make_shared<HttpSession>(std::move(socket), shared_from_this(), std::move(slot))->run();
    }
  }
  if (acceptor.is_open()) do_accept();
}

void Server::Impl::add_session(const std::shared_ptr<WsSession>& s) {
  std::lock_guard lock(sessions_mutex);
  sessions[s.get()] = s;
}

void Server::Impl::remove_session(const WsSession* s) {
  std::lock_guard lock(sessions_mutex);
  sessions.erase(s);
}

void Server::Impl::broadcast(const std::shared_ptr<const runtime::Snapshot>& snap) {
  auto b = std::make_shared<Broadcast>();
  b->state = cache.encode(snap);
  b->mission = snap->mission;
  if (snap->has_scan) b->scan = std::make_shared<const std::string>(api::scan_frame(snap->scan));
  for (const auto& e : snap->events) b->events.push_back(std::make_shared<const std::string>(dump(api::event_json(e))));
  std::vector<std::shared_ptr<WsSession>> targets;
  {
    std::lock_guard lock(sessions_mutex);
    targets.reserve(sessions.size());
    for (const auto& [p, w] : sessions)
      if (auto s = w.lock()) targets.push_back(std::move(s));
  }
  std::shared_ptr<const Broadcast> shared = std::move(b);
  for (auto& s : targets) net::post(s->executor(), [s, shared] { s->deliver(shared); });
  foxglove->publish(snap);
}

Server::Server(HttpOptions options, api::Router& router, runtime::Runtime& runtime, api::StateCache& cache)
    : impl_(std::make_shared<Impl>(std::move(options), router, runtime, cache)) {}

Server::~Server() { stop(); }

unsigned short Server::start() {
  auto& im = *impl_;
  std::error_code fec;
  im.web_root_canonical = std::filesystem::weakly_canonical(im.options.web_root, fec).string();
  const tcp::endpoint endpoint(net::ip::make_address(im.options.host), im.options.port);
  im.acceptor.open(endpoint.protocol());
  im.acceptor.set_option(net::socket_base::reuse_address(true));
  im.acceptor.bind(endpoint);
  im.acceptor.listen(net::socket_base::max_listen_connections);
  const unsigned short port = im.acceptor.local_endpoint().port();
  im.work.emplace(net::make_work_guard(im.ioc));
  const int bulk_threads = std::max(1, im.options.bulk_threads);
  im.bulk.emplace(static_cast<std::size_t>(bulk_threads));
  {
    // One task per worker, each held at the latch until all have run: every worker lowers its own
    // priority exactly once before any bulk request reaches it. The latch is shared: a worker may
    // still be inside arrive_and_wait() when this thread's wait() returns.
    struct Renice {
      explicit Renice(int n) : all(n) {}
      std::latch all;
      std::atomic<int> refused{0};
    };
    auto renice = std::make_shared<Renice>(bulk_threads);
    for (int i = 0; i < bulk_threads; ++i)
      net::post(*im.bulk, [renice, inc = im.options.bulk_nice_increment] {
        if (!lower_thread_priority(inc)) renice->refused.fetch_add(1);
        renice->all.arrive_and_wait();
      });
    renice->all.wait();
    if (renice->refused.load() > 0)
      std::fprintf(stderr, "magnav: could not lower the priority of %d bulk worker(s); bulk work competes "
                           "with the control loop at equal priority\n", renice->refused.load());
  }
  im.do_accept();
  for (int i = 0; i < std::max(1, im.options.threads); ++i)
    im.threads.emplace_back([impl = impl_] { impl->ioc.run(); });
  return port;
}

void Server::stop() {
  auto& im = *impl_;
  if (im.stopped.exchange(true)) return;
  net::post(im.ioc, [impl = impl_] {
    beast::error_code ignored;
    impl->acceptor.close(ignored);
  });
  std::vector<std::shared_ptr<WsSession>> targets;
  {
    std::lock_guard lock(im.sessions_mutex);
    for (const auto& [p, w] : im.sessions)
      if (auto s = w.lock()) targets.push_back(std::move(s));
  }
  for (auto& s : targets) s->shutdown();
  targets.clear();
  im.foxglove->shutdown();
  im.work.reset();
  // Give sessions a moment to send their close frames, then stop everything.
  net::steady_timer timer(im.ioc);
  std::promise<void> done;
  timer.expires_after(std::chrono::milliseconds(200));
  timer.async_wait([&done](beast::error_code) { done.set_value(); });
  if (!im.threads.empty()) done.get_future().wait_for(std::chrono::seconds(2));
  if (im.bulk) im.bulk->join();
  im.ioc.stop();
  for (auto& t : im.threads)
    if (t.joinable()) t.join();
  im.threads.clear();
}

void Server::publish(std::shared_ptr<const runtime::Snapshot> snapshot) {
  if (!snapshot || impl_->stopped) return;
  net::post(impl_->broadcast_strand, [impl = impl_, snapshot = std::move(snapshot)] { impl->broadcast(snapshot); });
}

ServerMetrics Server::metrics() const {
  const auto& im = *impl_;
  ServerMetrics m;
  m.http_requests = im.http_requests;
  m.http_4xx = im.http_4xx;
  m.http_5xx = im.http_5xx;
  {
    std::lock_guard lock(const_cast<std::mutex&>(im.sessions_mutex));
    m.ws_clients = im.sessions.size();
  }
  m.ws_connections_total = im.ws_connections_total;
  m.ws_messages_sent = im.ws_messages_sent;
  m.ws_states_replaced = im.ws_states_replaced;
  m.ws_scans_replaced = im.ws_scans_replaced;
  m.ws_slow_closed = im.ws_slow_closed;
  m.ws_rejected = im.ws_rejected;
  m.ws_commands = im.ws_commands;
  m.ws_queue_max = im.ws_queue_max;
  m.connections_open = im.connections_open;
  m.connections_refused = im.connections_refused;
  return m;
}

}  // namespace magnav::http

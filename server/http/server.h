#pragma once
// The network shell (Boost.Beast): one port for REST, the WebSocket /ws and the dashboard's
// static files. Sessions only move bytes: requests go to the Router as plain structs. All Beast
// code of the project is in server.cc, the one heavy translation unit.
#include <atomic>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "server/api/router.h"
#include "server/api/state_json.h"
#include "server/runtime/runtime.h"

namespace magnav::http {

struct HttpOptions {
  std::string host = "127.0.0.1";
  unsigned short port = 8080;       // 0: an ephemeral port (tests)
  std::string web_root = "web";
  std::size_t body_limit_bytes = 1 << 20;
  std::size_t import_body_limit_bytes = 64u << 20;
  std::size_t header_limit_bytes = 16u << 10;
  double read_timeout_seconds = 10.0;
  double idle_timeout_seconds = 60.0;
  std::size_t ws_message_limit_bytes = 64u << 10;
  double ws_state_rate_hz = 20.0;       // default per client; a client may ask for less or more
  double ws_scan_rate_hz = 10.0;
  double ws_slow_client_close_seconds = 5.0;
  std::size_t ws_queue_limit_messages = 64;  // queued events per client before it counts as dead
  int ws_send_buffer_bytes = 64 << 10;       // SO_SNDBUF of WebSocket sockets; 0: system default
  int threads = 2;
  // Bulk pool (route imports/exports, run samples): its workers and how many nice levels below the
  // rest of the process they run, so the control loop and e-stops win the cores under load.
  int bulk_threads = 2;
  int bulk_nice_increment = 10;
  // Open connections (HTTP and WebSocket) at most; one more is answered 503 and closed.
  std::size_t max_connections = 512;
};

struct ServerMetrics {
  std::uint64_t http_requests = 0;
  std::uint64_t http_4xx = 0;
  std::uint64_t http_5xx = 0;
  std::uint64_t ws_clients = 0;
  std::uint64_t ws_connections_total = 0;
  std::uint64_t ws_messages_sent = 0;
  std::uint64_t ws_states_replaced = 0;   // a newer state replaced one not yet sent
  std::uint64_t ws_scans_replaced = 0;
  std::uint64_t ws_slow_closed = 0;       // closed for staying behind
  std::uint64_t ws_rejected = 0;          // upgrade refused (origin, path)
  std::uint64_t ws_commands = 0;
  std::uint64_t ws_queue_max = 0;         // deepest per-client event queue seen
  std::uint64_t connections_open = 0;
  std::uint64_t connections_refused = 0;  // over max_connections
};

class Server {
 public:
  Server(HttpOptions options, api::Router& router, runtime::Runtime& runtime, api::StateCache& cache);
  ~Server();
  Server(const Server&) = delete;
  Server& operator=(const Server&) = delete;

  // Binds, listens and starts the io threads. Returns the bound port. Throws on bind failure.
  unsigned short start();
  // Closes the listener and every session, joins the io threads. Idempotent.
  void stop();
  // From the control-loop thread, after each publication: never blocks (one post to io).
  void publish(std::shared_ptr<const runtime::Snapshot> snapshot);
  ServerMetrics metrics() const;

  struct Impl;

 private:
  std::shared_ptr<Impl> impl_;
};

// The static-file part, as functions (tested without sockets). Empty optional: the target is
// refused (does not start with '/', contains "..", a NUL or a backslash).
std::optional<std::string> static_file_path(const std::string& web_root, const std::string& path);
std::string mime_type(const std::string& path);
// Only the dashboard's own assets are served: "/", top-level *.html, js/*.js, css/*.css and
// vendor/**/*.{js,css}. Everything else under web_root (node_modules, package.json, READMEs,
// tools) answers 404.
bool static_asset_allowed(const std::string& path);
// The WebSocket upgrade's checks besides the path: Host and Origin (api::RequestPolicy) and a
// Sec-WebSocket-Key of 16 bytes in base64 (RFC 6455 4.2.1). The reason, or nullopt.
std::optional<std::string> upgrade_refusal(const api::RequestPolicy& policy, const std::string& host,
                                           const std::string& origin, const std::string& key);

}  // namespace magnav::http

// WebSocket fan-out and e-stop latency benchmark against a running `magnav serve`.
//   magnav_ws_bench [--host 127.0.0.1] [--port 8080] [--clients 100] [--seconds 10]
//                   [--token T] [--estops 50] [--import-loops 2] [--export-loops 4]
//                   [--route-nodes 10000]
// Each client subscribes to `state` at 20 Hz; latency = receive time - published_unix_s (same
// machine, system clock). Then e-stop latency: POST /api/v1/robot/estop -> response and ->
// first e-stopped state on a WebSocket, repeated with a release in between, first quiet, then
// while import and export loops run (bulk work that must not delay an e-stop: safety issue).
#include <algorithm>
#include <atomic>
#include <boost/asio.hpp>
#include <boost/beast.hpp>
#include <boost/beast/websocket.hpp>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "db/route_file.h"

namespace beast = boost::beast;
namespace bhttp = beast::http;
namespace websocket = beast::websocket;
namespace net = boost::asio;
using tcp = net::ip::tcp;

namespace {

double unix_now() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

double pct(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[static_cast<std::size_t>(q * static_cast<double>(v.size() - 1))];
}

struct Shared {
  std::mutex mutex;
  std::vector<double> latencies_ms;
  std::atomic<bool> recording{false};
  std::atomic<long> messages{0};
};

class Client : public std::enable_shared_from_this<Client> {
 public:
  Client(net::io_context& ioc, Shared& shared) : ws_(net::make_strand(ioc)), shared_(shared) {}
  void start(const tcp::endpoint& ep, const std::string& host) {
    host_ = host;
    beast::get_lowest_layer(ws_).async_connect(ep, [self = shared_from_this()](beast::error_code ec) {
      if (ec) return (void)std::fprintf(stderr, "connect: %s\n", ec.message().c_str());
      self->ws_.async_handshake(self->host_, "/ws", [self](beast::error_code ec2) {
        if (ec2) return (void)std::fprintf(stderr, "handshake: %s\n", ec2.message().c_str());
        self->hello_ = R"({"type":"hello","topics":["state"],"rates_hz":{"state":20}})";
        self->ws_.async_write(net::buffer(self->hello_), [self](beast::error_code, std::size_t) { self->read(); });
      });
    });
  }

 private:
  void read() {
    ws_.async_read(buf_, [self = shared_from_this()](beast::error_code ec, std::size_t) {
      if (ec) return;
      const double now = unix_now();
      if (self->ws_.got_text() && self->shared_.recording) {
        const std::string text = beast::buffers_to_string(self->buf_.data());
        const auto p = text.find("\"published_unix_s\":");
        if (p != std::string::npos && text.find("\"type\":\"state\"") != std::string::npos) {
          const double pub = std::strtod(text.c_str() + p + 19, nullptr);
          std::lock_guard lock(self->shared_.mutex);
          self->shared_.latencies_ms.push_back((now - pub) * 1000.0);
        }
        ++self->shared_.messages;
      }
      self->buf_.consume(self->buf_.size());
      self->read();
    });
  }
  websocket::stream<beast::tcp_stream> ws_;
  beast::flat_buffer buf_;
  Shared& shared_;
  std::string host_, hello_;
};

int http_post(const tcp::endpoint& ep, const std::string& host, const std::string& target, const std::string& body,
              const std::string& token, const std::string& content_type = "application/json") {
  net::io_context ioc;
  tcp::socket s(ioc);
  s.connect(ep);
  bhttp::request<bhttp::string_body> req(bhttp::verb::post, target, 11);
  req.set(bhttp::field::host, host);
  req.set(bhttp::field::content_type, content_type);
  if (!token.empty()) req.set(bhttp::field::authorization, "Bearer " + token);
  req.body() = body;
  req.prepare_payload();
  bhttp::write(s, req);
  beast::flat_buffer b;
  bhttp::response<bhttp::string_body> res;
  bhttp::read(s, b, res);
  return static_cast<int>(res.result_int());
}

std::string http_get(const tcp::endpoint& ep, const std::string& host, const std::string& target) {
  net::io_context ioc;
  tcp::socket s(ioc);
  s.connect(ep);
  bhttp::request<bhttp::string_body> req(bhttp::verb::get, target, 11);
  req.set(bhttp::field::host, host);
  bhttp::write(s, req);
  beast::flat_buffer b;
  bhttp::response<bhttp::string_body> res;
  bhttp::read(s, b, res);
  return res.body();
}

// A straight route of n nodes as CSV (about 100 bytes a node).
std::string route_csv(std::size_t n) {
  std::vector<magnav::nav::RouteNode> nodes(n);
  for (std::size_t i = 0; i < n; ++i) {
    auto& x = nodes[i];
    x.d_m = 0.1 * static_cast<double>(i);
    x.theta_rad = 0.0;
    x.bz_gauss = 0.35 + 0.02 * std::sin(0.37 * static_cast<double>(i));
    x.theta_y_rad = 0.4 + 0.05 * std::sin(0.11 * static_cast<double>(i));
    x.gl_m = 1.5;
    x.gr_m = 2.0;
    x.x_m = x.d_m;
    x.y_m = 0.0;
  }
  magnav::db::RouteDocument doc;
  doc.name = "bench-load";
  doc.map = magnav::nav::RouteMap(std::move(nodes));
  return magnav::db::export_route(doc, magnav::db::RouteFormat::kCsv);
}

struct Load {
  std::atomic<bool> run{true};
  std::atomic<long> imports{0}, exports{0}, errors{0};
  std::vector<std::thread> threads;
};

void start_load(Load& load, const tcp::endpoint& ep, const std::string& host, const std::string& token, int import_loops,
                int export_loops, std::size_t nodes) {
  const std::string csv = route_csv(nodes);
  const int st = http_post(ep, host, "/api/v1/routes/import?format=csv&name=bench-load", csv, token, "text/csv");
  if (st != 201) std::fprintf(stderr, "load: first import HTTP %d\n", st);
  for (int i = 0; i < import_loops; ++i)
    load.threads.emplace_back([&load, ep, host, token, csv] {
      while (load.run) {
        if (http_post(ep, host, "/api/v1/routes/import?format=csv&name=bench-load", csv, token, "text/csv") == 201) ++load.imports;
        else ++load.errors;
      }
    });
  for (int i = 0; i < export_loops; ++i)
    load.threads.emplace_back([&load, ep, host] {
      while (load.run) {
        const std::string body = http_get(ep, host, "/api/v1/routes/1/versions/1/export?format=json");
        if (body.size() > 1000) ++load.exports;
        else ++load.errors;
      }
    });
}

void stop_load(Load& load) {
  load.run = false;
  for (auto& t : load.threads) t.join();
  load.threads.clear();
}

double metric(const std::string& text, const std::string& name) {
  const auto p = text.find("\n" + name + " ");
  if (p == std::string::npos) return -1;
  return std::strtod(text.c_str() + p + name.size() + 2, nullptr);
}

struct Options {
  std::string host = "127.0.0.1", token;
  int port = 8080, clients = 100, estops = 50, import_loops = 2, export_loops = 4;
  std::size_t route_nodes = 10000;
  double seconds = 10;
};

Options parse_options(int argc, char** argv) {
  Options o;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string a = argv[i], v = argv[i + 1];
    if (a == "--host") o.host = v;
    else if (a == "--port") o.port = std::stoi(v);
    else if (a == "--clients") o.clients = std::stoi(v);
    else if (a == "--seconds") o.seconds = std::stod(v);
    else if (a == "--token") o.token = v;
    else if (a == "--estops") o.estops = std::stoi(v);
    else if (a == "--import-loops") o.import_loops = std::stoi(v);
    else if (a == "--export-loops") o.export_loops = std::stoi(v);
    else if (a == "--route-nodes") o.route_nodes = static_cast<std::size_t>(std::stoul(v));
  }
  return o;
}

struct Target {
  tcp::endpoint ep;
  std::string hostport, token;
};

// The fan-out figures of the recorded window: states per client, latency, loop period.
void report_fanout(Shared& shared, const Target& t, const Options& o, double p99_idle) {
  const std::string m1 = http_get(t.ep, t.hostport, "/metrics");
  std::vector<double> lat;
  {
    std::lock_guard lock(shared.mutex);
    lat = shared.latencies_ms;
  }
  const int clients = o.clients;
  const double seconds = o.seconds;
  std::printf("fan-out: %d clients, %.0f s, %zu states (%.1f per client per s)\n", clients, seconds, lat.size(),
              static_cast<double>(lat.size()) / clients / seconds);
  std::printf("publish-to-receive latency: p50 %.3f ms, p99 %.3f ms, max %.3f ms\n", pct(lat, 0.5), pct(lat, 0.99),
              pct(lat, 1.0));
  std::printf("control-loop period p99: %.3f ms without clients, %.3f ms with %d clients (target %.3f ms)\n",
              p99_idle * 1e3, metric(m1, "magnav_loop_period_seconds{quantile=\"0.99\"}") * 1e3, clients,
              metric(m1, "magnav_loop_target_period_seconds") * 1e3);
  std::printf("ws clients %.0f, states replaced %.0f, slow closed %.0f, loop overruns %.0f\n",
              metric(m1, "magnav_ws_clients"), metric(m1, "magnav_ws_states_replaced_total"),
              metric(m1, "magnav_ws_slow_closed_total"), metric(m1, "magnav_loop_overruns_total"));
}

// E-stop latency: request -> response (the loop has applied it: the next command is zero, and
// the latch is on disk), each followed by a release to idle.
void measure_estops(const Target& t, int estops, const char* label) {
  std::vector<double> estop_ms;
  for (int i = 0; i < estops; ++i) {
    const auto t0 = std::chrono::steady_clock::now();
    const int st = http_post(t.ep, t.hostport, "/api/v1/robot/estop", "", t.token);
    const auto t1 = std::chrono::steady_clock::now();
    if (st != 200) {
      std::fprintf(stderr, "estop: HTTP %d\n", st);
      break;
    }
    estop_ms.push_back(std::chrono::duration<double, std::milli>(t1 - t0).count());
    const int rs = http_post(t.ep, t.hostport, "/api/v1/robot/release", R"({"to":"idle"})", t.token);
    if (rs != 200) std::fprintf(stderr, "release: HTTP %d (token?)\n", rs);
  }
  if (!estop_ms.empty())
    std::printf("e-stop request->stopped %s: p50 %.3f ms, p99 %.3f ms, max %.3f ms (n=%zu)\n", label,
                pct(estop_ms, 0.5), pct(estop_ms, 0.99), pct(estop_ms, 1.0), estop_ms.size());
}

// The same e-stops while route imports and exports load the server.
void measure_estops_under_load(const Target& t, const Options& o) {
  Load load;
  start_load(load, t.ep, t.hostport, t.token, o.import_loops, o.export_loops, o.route_nodes);
  std::this_thread::sleep_for(std::chrono::seconds(1));  // let the load build up (benchmark, not a test)
  const std::string before = http_get(t.ep, t.hostport, "/metrics");
  char label[128];
  std::snprintf(label, sizeof label, "(%d import + %d export loops, %zu-node route)", o.import_loops, o.export_loops,
                o.route_nodes);
  measure_estops(t, o.estops, label);
  const std::string after = http_get(t.ep, t.hostport, "/metrics");
  stop_load(load);
  std::printf("load: %ld imports, %ld exports, %ld errors; control-loop period p99 under load %.3f ms (before %.3f ms)\n",
              load.imports.load(), load.exports.load(), load.errors.load(),
              metric(after, "magnav_loop_period_seconds{quantile=\"0.99\"}") * 1e3,
              metric(before, "magnav_loop_period_seconds{quantile=\"0.99\"}") * 1e3);
}

}  // namespace

int main(int argc, char** argv) {
  const Options o = parse_options(argc, argv);
  const Target t{tcp::endpoint(net::ip::make_address(o.host), static_cast<unsigned short>(o.port)),
                 o.host + ":" + std::to_string(o.port), o.token};
  const std::string m0 = http_get(t.ep, t.hostport, "/metrics");
  const double p99_idle = metric(m0, "magnav_loop_period_seconds{quantile=\"0.99\"}");

  // The clients stay connected through the e-stop measurements below.
  net::io_context ioc;
  Shared shared;
  std::vector<std::shared_ptr<Client>> all;
  for (int i = 0; i < o.clients; ++i) {
    all.push_back(std::make_shared<Client>(ioc, shared));
    all.back()->start(t.ep, t.hostport);
  }
  std::vector<std::thread> threads;
  for (int i = 0; i < 2; ++i) threads.emplace_back([&] { ioc.run(); });
  std::this_thread::sleep_for(std::chrono::seconds(2));  // connect and settle (benchmark, not a test)
  shared.recording = true;
  std::this_thread::sleep_for(std::chrono::duration<double>(o.seconds));
  shared.recording = false;
  report_fanout(shared, t, o, p99_idle);

  measure_estops(t, o.estops, "(quiet)");
  if (o.import_loops + o.export_loops > 0) measure_estops_under_load(t, o);
  ioc.stop();
  for (auto& th : threads) th.join();
  return 0;
}

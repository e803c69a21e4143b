// WebSocket fan-out and e-stop latency benchmark against a running `magnav serve`.
//   magnav_ws_bench [--host 127.0.0.1] [--port 8080] [--clients 100] [--seconds 10]
//                   [--token T] [--estops 50]
// Each client subscribes to `state` at 20 Hz; latency = receive time - published_unix_s (same
// machine, system clock). Then e-stop latency: POST /api/v1/robot/estop -> response and ->
// first e-stopped state on a WebSocket, repeated with a release in between.
#include <algorithm>
#include <atomic>
#include <boost/asio.hpp>
#include <boost/beast.hpp>
#include <boost/beast/websocket.hpp>
#include <chrono>
#include <cstdio>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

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
              const std::string& token) {
  net::io_context ioc;
  tcp::socket s(ioc);
  s.connect(ep);
  bhttp::request<bhttp::string_body> req(bhttp::verb::post, target, 11);
  req.set(bhttp::field::host, host);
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

double metric(const std::string& text, const std::string& name) {
  const auto p = text.find("\n" + name + " ");
  if (p == std::string::npos) return -1;
  return std::strtod(text.c_str() + p + name.size() + 2, nullptr);
}

}  // namespace

int main(int argc, char** argv) {
  std::string host = "127.0.0.1", token;
  int port = 8080, clients = 100, estops = 50;
  double seconds = 10;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string a = argv[i], v = argv[i + 1];
    if (a == "--host") host = v;
    else if (a == "--port") port = std::stoi(v);
    else if (a == "--clients") clients = std::stoi(v);
    else if (a == "--seconds") seconds = std::stod(v);
    else if (a == "--token") token = v;
    else if (a == "--estops") estops = std::stoi(v);
  }
  const tcp::endpoint ep(net::ip::make_address(host), static_cast<unsigned short>(port));
  const std::string hostport = host + ":" + std::to_string(port);

  const std::string m0 = http_get(ep, hostport, "/metrics");
  const double p99_idle = metric(m0, "magnav_loop_period_seconds{quantile=\"0.99\"}");

  net::io_context ioc;
  Shared shared;
  std::vector<std::shared_ptr<Client>> all;
  for (int i = 0; i < clients; ++i) {
    all.push_back(std::make_shared<Client>(ioc, shared));
    all.back()->start(ep, hostport);
  }
  std::vector<std::thread> threads;
  for (int i = 0; i < 2; ++i) threads.emplace_back([&] { ioc.run(); });
  std::this_thread::sleep_for(std::chrono::seconds(2));  // connect and settle (benchmark, not a test)
  shared.recording = true;
  std::this_thread::sleep_for(std::chrono::duration<double>(seconds));
  shared.recording = false;
  const std::string m1 = http_get(ep, hostport, "/metrics");
  std::vector<double> lat;
  {
    std::lock_guard lock(shared.mutex);
    lat = shared.latencies_ms;
  }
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

  // E-stop latency: request -> response (the loop has applied it: the next command is zero).
  std::vector<double> estop_ms;
  for (int i = 0; i < estops; ++i) {
    const auto t0 = std::chrono::steady_clock::now();
    const int st = http_post(ep, hostport, "/api/v1/robot/estop", "", token);
    const auto t1 = std::chrono::steady_clock::now();
    if (st != 200) {
      std::fprintf(stderr, "estop: HTTP %d (token?)\n", st);
      break;
    }
    estop_ms.push_back(std::chrono::duration<double, std::milli>(t1 - t0).count());
    http_post(ep, hostport, "/api/v1/robot/release", R"({"to":"idle"})", token);
  }
  if (!estop_ms.empty())
    std::printf("e-stop request->stopped (response after the loop applied it): p50 %.3f ms, p99 %.3f ms, max %.3f ms (n=%zu)\n",
                pct(estop_ms, 0.5), pct(estop_ms, 0.99), pct(estop_ms, 1.0), estop_ms.size());
  ioc.stop();
  for (auto& t : threads) t.join();
  return 0;
}

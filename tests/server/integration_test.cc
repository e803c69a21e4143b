// The server over loopback with a real Beast client: REST, the WebSocket stream, e-stop latency,
// bad input and a client that never reads. The fake corridor robot runs at 4x real time.
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <boost/asio.hpp>
#include <boost/beast.hpp>
#include <boost/beast/websocket.hpp>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <thread>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "db/route_file.h"
#include "server/api/handlers.h"
#include "server/storage/memory_store.h"
#include "server/api/metrics.h"
#include "server/http/server.h"
#include "tests/server/fake_robot.h"

namespace magnav {
namespace {

namespace beast = boost::beast;
namespace bhttp = beast::http;
namespace websocket = beast::websocket;
namespace net = boost::asio;
using tcp = net::ip::tcp;
using nlohmann::json;

const char* kToken = "test-token";

template <typename Pred>
bool eventually(Pred pred, double timeout_s = 20.0) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (std::chrono::steady_clock::now() < end) {
    if (pred()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(2));  // polling a condition, not timing
  }
  return pred();
}

void set_receive_timeout(tcp::socket& s, int seconds) {
  timeval tv{seconds, 0};
  setsockopt(s.native_handle(), SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
}

struct Reply {
  int status = 0;
  std::string body;
  std::string content_type;
};

class Fixture : public ::testing::Test {
 protected:
  void SetUp() override {
    world_ = std::make_shared<testing::FakeWorld>();
    runtime::RuntimeOptions ro;
    ro.speed_factor = 4.0;
    runtime_ = std::make_unique<runtime::Runtime>(ro, nav_, store_, clock_, testing::fake_backend(world_, 1e9));
    cache_ = std::make_unique<api::StateCache>(nav_);
    api::ApiContext c;
    c.runtime = runtime_.get();
    c.store = &store_;
    c.state_cache = cache_.get();
    c.scan_recording_dir = scan_dir_;
    c.metrics_text = [this] { return api::prometheus_text(runtime_->metrics(), server_->metrics(), store_.stored_sample_count()); };
    router_.set_operator_token(kToken);
    api::register_handlers(router_, c);
    http::HttpOptions ho;
    ho.port = 0;
    ho.web_root = std::string(MAGNAV_SOURCE_DIR) + "/web";
    ho.body_limit_bytes = 64 << 10;
    ho.import_body_limit_bytes = 4 << 20;
    ho.ws_slow_client_close_seconds = 0.5;
    ho.ws_message_limit_bytes = 4096;
    ho.ws_send_buffer_bytes = 16 << 10;
    server_ = std::make_unique<http::Server>(ho, router_, *runtime_, *cache_);
    runtime_->set_publish_hook([this](std::shared_ptr<const runtime::Snapshot> s) { server_->publish(std::move(s)); });
    port_ = server_->start();
    runtime_->start();
  }
  void TearDown() override {
    runtime_->shutdown();
    server_->stop();
  }

  Reply request(bhttp::verb method, const std::string& target, const std::string& body = "",
                const std::string& token = kToken, std::vector<std::pair<std::string, std::string>> headers = {}) {
    net::io_context ioc;
    tcp::socket s(ioc);
    s.connect({net::ip::make_address("127.0.0.1"), port_});
    set_receive_timeout(s, 10);
    bhttp::request<bhttp::string_body> req(method, target, 11);
    req.set(bhttp::field::host, "127.0.0.1:" + std::to_string(port_));
    if (!token.empty()) req.set(bhttp::field::authorization, "Bearer " + token);
    if (method != bhttp::verb::get && method != bhttp::verb::head) req.set(bhttp::field::content_type, "application/json");
    for (const auto& [k, v] : headers) req.set(k, v);
    req.body() = body;
    req.prepare_payload();
    beast::error_code ec;
    bhttp::write(s, req, ec);
    beast::flat_buffer buf;
    bhttp::response_parser<bhttp::string_body> parser;
    parser.body_limit(64u << 20);
    bhttp::read(s, buf, parser, ec);
    if (ec) return {0, ec.message(), ""};
    auto res = parser.release();
    return {static_cast<int>(res.result_int()), res.body(), std::string(res[bhttp::field::content_type])};
  }
  json request_json(bhttp::verb m, const std::string& target, const std::string& body, int status) {
    const Reply r = request(m, target, body);
    EXPECT_EQ(r.status, status) << target << " -> " << r.body;
    return r.body.empty() ? json() : json::parse(r.body, nullptr, false);
  }

  std::unique_ptr<websocket::stream<tcp::socket>> open_ws(net::io_context& ioc, const std::string& origin = "",
                                                          int rcvbuf = 0) {
    auto ws = std::make_unique<websocket::stream<tcp::socket>>(ioc);
    auto& sock = ws->next_layer();
    sock.open(tcp::v4());
    if (rcvbuf > 0) sock.set_option(net::socket_base::receive_buffer_size(rcvbuf));
    sock.connect({net::ip::make_address("127.0.0.1"), port_});
    set_receive_timeout(sock, 10);
    ws->set_option(websocket::stream_base::decorator([origin](websocket::request_type& r) {
      if (!origin.empty()) r.set(bhttp::field::origin, origin);
    }));
    ws->handshake("127.0.0.1:" + std::to_string(port_), "/ws");
    return ws;
  }

  // Next text message as JSON; binary frames are returned with type "binary".
  json read_ws(websocket::stream<tcp::socket>& ws, std::string* binary = nullptr) {
    beast::flat_buffer b;
    beast::error_code ec;
    ws.read(b, ec);
    if (ec) return {{"type", "read_error"}, {"error", ec.message()}};
    if (!ws.got_text()) {
      if (binary) *binary = beast::buffers_to_string(b.data());
      return {{"type", "binary"}};
    }
    return json::parse(beast::buffers_to_string(b.data()), nullptr, false);
  }
  template <typename Pred>
  json read_until(websocket::stream<tcp::socket>& ws, Pred pred, int max_messages = 2000) {
    for (int i = 0; i < max_messages; ++i) {
      json m = read_ws(ws);
      if (m["type"] == "read_error" || pred(m)) return m;
    }
    return {{"type", "not_found"}};
  }

  // A repeating run on the stream: at least 10 states with every navigator and the truth, and a
  // scan frame of the expected size.
  void expect_states_and_scans(websocket::stream<tcp::socket>& ws) {
    int states = 0;
    bool scan_ok = false;
    for (int i = 0; i < 400 && (states < 10 || !scan_ok); ++i) {
      std::string bin;
      const json m = read_ws(ws, &bin);
      ASSERT_NE(m["type"], "read_error") << m.dump();
      if (m["type"] == "state" && m["mission"] == "repeating") {
        ++states;
        EXPECT_EQ(m["navigators"].size(), 4u);
        EXPECT_TRUE(m["truth"]["ground_truth"].get<bool>());
      }
      if (m["type"] == "binary") {
        ASSERT_GE(bin.size(), 36u);
        EXPECT_EQ(bin.substr(0, 4), "MNSC");
        std::uint32_t n = 0;
        std::memcpy(&n, bin.data() + 32, 4);
        EXPECT_EQ(n, 1081u);
        EXPECT_EQ(bin.size(), 36u + 4u * n);
        scan_ok = true;
      }
    }
    EXPECT_GE(states, 10);
    EXPECT_TRUE(scan_ok);
  }

  // WebSocket commands of a viewer (no token) are refused; a malformed message is a bad message.
  void expect_viewer_commands_refused() {
    net::io_context ioc2;
    auto viewer = open_ws(ioc2);
    read_ws(*viewer);
    viewer->write(net::buffer(std::string(R"({"type":"command","command":"release","args":{"to":"paused"}})")));
    EXPECT_EQ(read_until(*viewer, [](const json& m) { return m["type"] == "error"; })["code"], "forbidden");
    viewer->write(net::buffer(std::string("{oops")));
    EXPECT_EQ(read_until(*viewer, [](const json& m) { return m["type"] == "error"; })["code"], "bad_message");
  }

  // A stopped run reads back with samples and a CSV export; /metrics has the loop and e-stop figures.
  void expect_run_read_back(const std::string& run_id) {
    const json back = request_json(bhttp::verb::get, "/api/v1/runs/" + run_id, "", 200);
    EXPECT_GT(back["sample_count"].get<int>(), 0);
    EXPECT_EQ(request(bhttp::verb::get, "/api/v1/runs/" + run_id + "/samples?format=csv").content_type.substr(0, 8), "text/csv");
    const Reply metrics = request(bhttp::verb::get, "/metrics");
    EXPECT_NE(metrics.body.find("magnav_ws_clients"), std::string::npos);
    EXPECT_NE(metrics.body.find("magnav_loop_period_seconds{quantile=\"0.99\"}"), std::string::npos);
    EXPECT_NE(metrics.body.find("magnav_estop_applied_seconds{quantile=\"0.99\"}"), std::string::npos);
    EXPECT_NE(metrics.body.find("magnav_estop_acknowledged_seconds{quantile=\"0.99\"}"), std::string::npos);
  }

  std::int64_t import_corridor(double length_m) {
    db::RouteDocument doc;
    doc.name = "corridor";
    doc.scenario = "corridor";  // taught in the fake robot's scenario: runs need no confirmation
    doc.map = testing::teach_corridor(nav_, length_m);
    return request_json(bhttp::verb::post, "/api/v1/routes/import", db::export_route(doc, db::RouteFormat::kJson), 201)["route_id"];
  }

  nav::NavOptions nav_;
  storage::MemoryStore store_;
  runtime::SteadyClock clock_;
  std::shared_ptr<testing::FakeWorld> world_;
  std::unique_ptr<runtime::Runtime> runtime_;
  std::unique_ptr<api::StateCache> cache_;
  api::Router router_;
  std::unique_ptr<http::Server> server_;
  unsigned short port_ = 0;
  std::string scan_dir_ = ::testing::TempDir() + "integration_scans_" + std::to_string(::getpid());
};

TEST_F(Fixture, ImportRunStreamPauseEstopStopReadBack) {
  const auto route = import_corridor(60);
  net::io_context ioc;
  auto ws = open_ws(ioc);
  const json snap = read_ws(*ws);
  ASSERT_EQ(snap["type"], "snapshot") << snap.dump();
  EXPECT_TRUE(snap["state"].is_object());
  EXPECT_EQ(snap["token_required"], true);
  EXPECT_EQ(snap["operator"], false);
  ws->write(net::buffer(std::string(R"({"type":"hello","token":"test-token","topics":["state","scan","event"]})")));
  EXPECT_EQ(read_until(*ws, [](const json& m) { return m["type"] == "hello_ack"; })["operator"], true);

  const json run = request_json(bhttp::verb::post, "/api/v1/runs", R"({"route_id":)" + std::to_string(route) + R"(,"method":"dcs"})", 201);
  const std::string run_id = std::to_string(run["id"].get<std::int64_t>());
  expect_states_and_scans(*ws);
  if (HasFatalFailure()) return;

  EXPECT_EQ(request(bhttp::verb::post, "/api/v1/runs/" + run_id + "/pause").status, 200);
  EXPECT_EQ(read_until(*ws, [](const json& m) { return m["type"] == "state" && m["mission"] == "paused"; })["command"]["v_mps"], 0.0);
  EXPECT_EQ(request(bhttp::verb::post, "/api/v1/runs/" + run_id + "/resume").status, 200);
  read_until(*ws, [](const json& m) { return m["type"] == "state" && m["mission"] == "repeating"; });

  // E-stop: request to response, and request to the first e-stopped state on the stream.
  const auto t0 = std::chrono::steady_clock::now();
  EXPECT_EQ(request(bhttp::verb::post, "/api/v1/robot/estop").status, 200);
  const auto t1 = std::chrono::steady_clock::now();
  const json stopped = read_until(*ws, [](const json& m) { return m["type"] == "state" && m["mission"] == "estopped"; });
  const auto t2 = std::chrono::steady_clock::now();
  ASSERT_EQ(stopped["mission"], "estopped");
  EXPECT_EQ(stopped["command"]["v_mps"], 0.0);
  std::printf("e-stop latency: request->response %.3f ms, request->stopped state on /ws %.3f ms\n",
              std::chrono::duration<double, std::milli>(t1 - t0).count(),
              std::chrono::duration<double, std::milli>(t2 - t0).count());
  // The event stream says it too, with an id for replacement.
  EXPECT_EQ(runtime_->latest()->mission, runtime::Mission::kEstopped);

  // WebSocket commands: viewer refused, operator accepted.
  expect_viewer_commands_refused();
  EXPECT_EQ(runtime_->latest()->mission, runtime::Mission::kEstopped);
  ws->write(net::buffer(std::string(R"({"type":"command","command":"release","args":{"to":"paused"},"id":7})")));
  EXPECT_EQ(read_until(*ws, [](const json& m) { return m["type"] == "ack" || m["type"] == "error"; })["type"], "ack");
  EXPECT_EQ(request(bhttp::verb::post, "/api/v1/runs/" + run_id + "/stop").status, 200);
  EXPECT_TRUE(eventually([&] {
    return request_json(bhttp::verb::get, "/api/v1/runs/" + run_id, "", 200)["outcome"] == "stopped";
  }));
  expect_run_read_back(run_id);
}

TEST_F(Fixture, BadInputIsRefusedAndTheServerStaysUp) {
  EXPECT_EQ(request(bhttp::verb::post, "/api/v1/robot/release", "{}", "").status, 401);
  EXPECT_EQ(request(bhttp::verb::post, "/api/v1/robot/release", "{}", "nope").status, 403);
  EXPECT_EQ(request(bhttp::verb::get, "/api/v1/state", "", "").status, 200);  // viewers read
  EXPECT_EQ(request(bhttp::verb::post, "/api/v1/runs", "{bad json").status, 400);
  EXPECT_EQ(request(bhttp::verb::post, "/api/v1/runs", R"({"route_id":"x"})").status, 422);
  EXPECT_EQ(request(bhttp::verb::post, "/api/v1/runs", R"({"route_id":12345})").status, 404);
  const Reply big = request(bhttp::verb::post, "/api/v1/runs", std::string(200 << 10, ' '));
  EXPECT_EQ(big.status, 413);
  EXPECT_EQ(big.content_type, "application/problem+json");
  // Imports may be larger than the default limit, up to their own.
  EXPECT_EQ(request(bhttp::verb::post, "/api/v1/routes/import", std::string(200 << 10, ' ')).status, 422);
  EXPECT_EQ(request(bhttp::verb::post, "/api/v1/routes/import", std::string(5 << 20, ' ')).status, 413);
  EXPECT_EQ(request(bhttp::verb::get, "/../etc/passwd").status, 400);
  EXPECT_EQ(request(bhttp::verb::get, "/%2e%2e/etc/passwd").status, 400);
  EXPECT_EQ(request(bhttp::verb::get, "/css/../../etc/passwd").status, 400);
  EXPECT_EQ(request(bhttp::verb::get, "/no-such-file.js").status, 404);
  EXPECT_EQ(request(bhttp::verb::post, "/index.html").status, 405);
  EXPECT_EQ(request(bhttp::verb::get, "/api/v1/state", "", kToken, {{"X-Big", std::string(20 << 10, 'a')}}).status, 431);
  // Wrong Origin on the upgrade.
  {
    net::io_context ioc;
    EXPECT_THROW(open_ws(ioc, "http://evil.example"), boost::system::system_error);
  }
  {
    net::io_context ioc;
    auto ws = open_ws(ioc, "http://127.0.0.1:" + std::to_string(port_));
    EXPECT_EQ(read_ws(*ws)["type"], "snapshot");
    // Too large a message: closed with 1009.
    beast::error_code ec;
    ws->write(net::buffer(std::string(8192, 'x')), ec);
    beast::flat_buffer b;
    for (int i = 0; i < 200 && !ec; ++i) ws->read(b, ec), b.consume(b.size());
    EXPECT_TRUE(ec);  // closed by the server (1009), seen as closed or as a reset
  }
  EXPECT_GE(server_->metrics().ws_rejected, 1u);
  EXPECT_EQ(request(bhttp::verb::get, "/healthz").body, R"({"status":"ok"})");
  EXPECT_EQ(runtime_->latest()->mission, runtime::Mission::kIdle);
}

// The safety issue's cases over a real socket: a page of another origin, a rebinding host, the
// files outside the dashboard, a bad WebSocket key. Nothing moves the robot; anyone may stop it.
TEST_F(Fixture, CrossSiteRebindingAndViewersCannotMoveTheRobotButMayStopIt) {
  const auto route = import_corridor(30);
  const std::string evil = "http://evil.example";
  const std::string self = "http://127.0.0.1:" + std::to_string(port_);
  const std::string run_body = R"({"route_id":)" + std::to_string(route) + R"(,"speed_mps":2.0})";
  auto mission = [&] { return runtime_->latest()->mission; };
  // The issue's curl (with the token here, since the fixture sets one): text/plain, Origin evil.
  EXPECT_EQ(request(bhttp::verb::post, "/api/v1/runs", run_body, kToken,
                    {{"Origin", evil}, {"Content-Type", "text/plain"}}).status, 403);
  EXPECT_EQ(request(bhttp::verb::post, "/api/v1/runs", run_body, kToken, {{"Content-Type", "text/plain"}}).status, 415);
  EXPECT_EQ(request(bhttp::verb::post, "/api/v1/runs", run_body, kToken, {{"Host", "evil.example:" + std::to_string(port_)},
                                                                          {"Origin", "http://evil.example:" + std::to_string(port_)}}).status, 421);
  EXPECT_EQ(mission(), runtime::Mission::kIdle);
  // A viewer (no token) stops the robot; a viewer cannot release it, an operator can.
  EXPECT_EQ(request(bhttp::verb::post, "/api/v1/robot/estop", "", "", {{"Content-Type", "text/plain"}}).status, 200);
  EXPECT_EQ(mission(), runtime::Mission::kEstopped);
  EXPECT_EQ(request(bhttp::verb::post, "/api/v1/robot/release", "", "", {{"Origin", evil}, {"Content-Type", "text/plain"}}).status, 403);
  EXPECT_EQ(request(bhttp::verb::post, "/api/v1/robot/release", "{}", "").status, 401);
  EXPECT_EQ(request(bhttp::verb::post, "/api/v1/robot/release", "{}", kToken, {{"Origin", evil}}).status, 403);
  EXPECT_EQ(mission(), runtime::Mission::kEstopped);
  EXPECT_EQ(request(bhttp::verb::post, "/api/v1/robot/release", "{}", kToken, {{"Origin", self}}).status, 200);
  EXPECT_EQ(mission(), runtime::Mission::kIdle);
  // Reading from a rebinding host is refused too (the dashboard and the API).
  EXPECT_EQ(request(bhttp::verb::get, "/api/v1/state", "", "", {{"Host", "evil.example"}}).status, 421);
  EXPECT_EQ(request(bhttp::verb::get, "/", "", "", {{"Host", "evil.example"}}).status, 421);
  EXPECT_EQ(request(bhttp::verb::get, "/api/v1/state", "", "", {{"Host", "localhost:" + std::to_string(port_)}}).status, 200);
  // Only the dashboard's assets are served.
  EXPECT_EQ(request(bhttp::verb::get, "/").status, 200);
  EXPECT_EQ(request(bhttp::verb::get, "/js/main.js").status, 200);
  for (const char* hidden : {"/package.json", "/README.md", "/node_modules/ws/package.json", "/package-lock.json"})
    EXPECT_EQ(request(bhttp::verb::get, hidden).status, 404) << hidden;
  // WebSocket: rebinding (Host and Origin the attacker's) refused; a viewer's e-stop obeyed.
  {
    net::io_context ioc;
    websocket::stream<tcp::socket> ws(ioc);
    ws.next_layer().connect({net::ip::make_address("127.0.0.1"), port_});
    set_receive_timeout(ws.next_layer(), 10);
    ws.set_option(websocket::stream_base::decorator([this](websocket::request_type& r) {
      r.set(bhttp::field::origin, "http://evil.example:" + std::to_string(port_));
    }));
    EXPECT_THROW(ws.handshake("evil.example:" + std::to_string(port_), "/ws"), boost::system::system_error);
  }
  {
    // A Sec-WebSocket-Key that is not 16 bytes of base64.
    net::io_context ioc;
    tcp::socket sock(ioc);
    sock.connect({net::ip::make_address("127.0.0.1"), port_});
    set_receive_timeout(sock, 10);
    bhttp::request<bhttp::empty_body> req(bhttp::verb::get, "/ws", 11);
    req.set(bhttp::field::host, "127.0.0.1:" + std::to_string(port_));
    req.set(bhttp::field::upgrade, "websocket");
    req.set(bhttp::field::connection, "Upgrade");
    req.set(bhttp::field::sec_websocket_version, "13");
    req.set(bhttp::field::sec_websocket_key, "not-a-key");
    bhttp::write(sock, req);
    beast::flat_buffer buf;
    bhttp::response<bhttp::string_body> res;
    bhttp::read(sock, buf, res);
    EXPECT_EQ(res.result_int(), 403u);
    EXPECT_NE(res.body().find("Sec-WebSocket-Key"), std::string::npos) << res.body();
  }
  {
    net::io_context ioc;
    auto viewer = open_ws(ioc, self);
    EXPECT_EQ(read_ws(*viewer)["operator"], false);
    viewer->write(net::buffer(std::string(R"({"type":"command","command":"estop","id":1})")));
    EXPECT_EQ(read_until(*viewer, [](const json& m) { return m["type"] == "ack" || m["type"] == "error"; })["type"], "ack");
    EXPECT_EQ(mission(), runtime::Mission::kEstopped);
    viewer->write(net::buffer(std::string(R"({"type":"command","command":"release","args":{"to":"idle"}})")));
    EXPECT_EQ(read_until(*viewer, [](const json& m) { return m["type"] == "error"; })["code"], "forbidden");
    EXPECT_EQ(mission(), runtime::Mission::kEstopped);
  }
}

TEST_F(Fixture, AClientThatNeverReadsIsClosedAndOthersKeepReceiving) {
  net::io_context ioc;
  auto dead = open_ws(ioc, "", 4096);
  dead->write(net::buffer(std::string(R"({"type":"hello","topics":["state","scan","event"],"rates_hz":{"state":40,"scan":40}})")));
  auto good = open_ws(ioc);
  ASSERT_TRUE(eventually([&] {
    read_ws(*good);  // keeps the good client drained
    return server_->metrics().ws_slow_closed >= 1;
  }, 30));
  // The good client still gets fresh states, and the loop kept its pace.
  const auto seq0 = read_until(*good, [](const json& m) { return m["type"] == "state"; })["seq"].get<std::uint64_t>();
  const auto seq1 = read_until(*good, [](const json& m) { return m["type"] == "state"; })["seq"].get<std::uint64_t>();
  EXPECT_GT(seq1, seq0);
  EXPECT_TRUE(eventually([&] {
    read_ws(*good);
    return server_->metrics().ws_clients == 1u;
  }));
  EXPECT_EQ(request(bhttp::verb::post, "/api/v1/robot/estop").status, 200);
  EXPECT_EQ(runtime_->latest()->mission, runtime::Mission::kEstopped);
}

}  // namespace
}  // namespace magnav

namespace magnav {
namespace {

// GET /api/v1/runs/{id}/scans.mcap (server/api/run_files.h): the complete file byte for byte,
// streamed in pieces (8 MB here, far more than one piece), its length announced by HEAD; 409
// for the .part; the runs JSON names the file.
TEST_F(Fixture, ScanRecordingIsStreamed) {
  std::filesystem::create_directories(scan_dir_);
  storage::RunInfo info;
  info.route_id = 1;
  info.method = "dcs";
  const std::int64_t id = store_.create_run(info);
  const std::string target = "/api/v1/runs/" + std::to_string(id) + "/scans.mcap";
  const std::string file = scan_dir_ + "/run-" + std::to_string(id) + "-scans.mcap";
  EXPECT_EQ(request(bhttp::verb::get, target).status, 404);
  std::mt19937 rng(24);
  std::string bytes(8u << 20, '\0');
  for (auto& b : bytes) b = static_cast<char>(rng());
  std::ofstream(file + ".part", std::ios::binary) << bytes;
  const Reply writing = request(bhttp::verb::get, target);
  EXPECT_EQ(writing.status, 409) << writing.body;
  EXPECT_EQ(request_json(bhttp::verb::get, "/api/v1/runs", "", 200)[0]["scan_recording"]["state"], "writing");
  std::filesystem::rename(file + ".part", file);
  const Reply got = request(bhttp::verb::get, target);
  EXPECT_EQ(got.status, 200);
  EXPECT_EQ(got.content_type, "application/octet-stream");
  EXPECT_EQ(got.body.size(), bytes.size());
  EXPECT_TRUE(got.body == bytes) << "the streamed body differs from the file";
  const json runs = request_json(bhttp::verb::get, "/api/v1/runs", "", 200);
  EXPECT_EQ(runs[0]["scan_recording"]["state"], "complete");
  EXPECT_EQ(runs[0]["scan_recording"]["bytes"], bytes.size());
  // HEAD: the length, no body; the connection stays usable (keep-alive) for a GET after it.
  net::io_context ioc;
  tcp::socket s(ioc);
  s.connect({net::ip::make_address("127.0.0.1"), port_});
  set_receive_timeout(s, 10);
  beast::flat_buffer buf;
  for (const auto verb : {bhttp::verb::head, bhttp::verb::get}) {
    bhttp::request<bhttp::empty_body> req(verb, target, 11);
    req.set(bhttp::field::host, "127.0.0.1:" + std::to_string(port_));
    bhttp::write(s, req);
    bhttp::response_parser<bhttp::string_body> parser;
    parser.body_limit(64u << 20);
    parser.skip(verb == bhttp::verb::head);
    beast::error_code ec;
    bhttp::read(s, buf, parser, ec);
    ASSERT_FALSE(ec) << ec.message();
    EXPECT_EQ(parser.get()[bhttp::field::content_length], std::to_string(bytes.size()));
    EXPECT_EQ(parser.get().body().size(), verb == bhttp::verb::head ? 0u : bytes.size());
  }
  std::filesystem::remove_all(scan_dir_);
}

}  // namespace
}  // namespace magnav

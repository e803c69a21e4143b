// magnav serve: minimal supervisor until the server issue lands: loads the config strictly and
// answers GET /healthz. The full REST/WebSocket server replaces this file.
#include <boost/asio.hpp>
#include <boost/beast.hpp>
#include <cstdio>
#include <string>

#include "server/cli/commands.h"
#include "server/config/config.h"

namespace magnav::cli {

namespace beast = boost::beast;
namespace http = beast::http;
using tcp = boost::asio::ip::tcp;

int run_serve(const Args& args) {
  std::string config_path = "config/magnav.json";
  std::string listen;
  for (std::size_t i = 0; i < args.size(); ++i) {
    if (args[i] == "--help") {
      std::printf("usage: magnav serve [--config FILE] [--listen HOST:PORT]\n");
      return 0;
    } else if (args[i] == "--config" && i + 1 < args.size()) {
      config_path = args[++i];
    } else if (args[i] == "--listen" && i + 1 < args.size()) {
      listen = args[++i];
    } else {
      std::fprintf(stderr, "magnav serve: unknown argument '%s'\n", args[i].c_str());
      return 2;
    }
  }
  config::Config cfg;
  try {
    cfg = config::load_config_file(config_path);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "magnav serve: %s\n", e.what());
    return 2;
  }
  std::string host = cfg.server.listen_host;
  int port = cfg.server.listen_port;
  if (!listen.empty()) {
    auto colon = listen.rfind(':');
    host = listen.substr(0, colon);
    port = std::stoi(listen.substr(colon + 1));
  }
  boost::asio::io_context io;
  tcp::acceptor acceptor(io, {boost::asio::ip::make_address(host), static_cast<unsigned short>(port)});
  std::printf("magnav serve: dashboard at http://%s:%d\n", host.c_str(), port);
  std::fflush(stdout);
  for (;;) {
    tcp::socket socket(io);
    acceptor.accept(socket);
    beast::flat_buffer buffer;
    http::request<http::string_body> req;
    beast::error_code ec;
    http::read(socket, buffer, req, ec);
    if (ec) continue;
    http::response<http::string_body> res;
    res.version(req.version());
    if (req.target() == "/healthz") {
      res.result(http::status::ok);
      res.set(http::field::content_type, "application/json");
      res.body() = R"({"status":"ok"})";
    } else {
      res.result(http::status::not_found);
      res.body() = "not found\n";
    }
    res.prepare_payload();
    http::write(socket, res, ec);
  }
}

}  // namespace magnav::cli

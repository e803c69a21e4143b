// magnav serve, phases parse and overrides: the command line, the config file with the
// command line's and the environment's overrides.
#include <cstdio>
#include <cstdlib>
#include <random>
#include <string>

#include "server/api/request_policy.h"
#include "server/cli/serve_phases.h"
#include "server/cli/serve_robot.h"

namespace magnav::cli {

const char* const kServeUsage =
    "usage: magnav serve [--config FILE] [--db FILE] [--listen HOST:PORT] [--scenario NAME|FILE]\n"
    "                    [--speed X] [--no-auto-teach]\n"
    "                    [--replay-teach TEACH.csv --replay-repeat REPEAT.csv [--azimuth-clockwise]]\n"
    "                    [--robot config/robots/NAME.json]\n"
    "  --config FILE     config/magnav.json by default (strict: unknown keys are errors)\n"
    "  --db FILE         SQLite database (server.database_path); \"none\": in memory only\n"
    "  --listen H:P      address to bind, 127.0.0.1:8080 by default; port 0 picks a free one\n"
    "  --scenario S      scenario name in server.scenarios_dir or a file (campus by default)\n"
    "  --speed X         simulated seconds per wall second (1 = real time)\n"
    "  --no-auto-teach   do not teach a default route when the scenario has none\n"
    "  --replay-teach F  instead of the simulator, a recorded route log (format v1): F is taught\n"
    "                    into the route 'replay-<F's name>' (a new version only when it changed)\n"
    "  --replay-repeat F the log each run plays; it moves on while the robot is commanded to move\n"
    "  --azimuth-clockwise  the logs' theta_y is clockwise: negate it (the compass check refuses\n"
    "                    a route whose azimuth turns against its heading)\n"
    "  --robot F         the real robot described by F (config/README.md): its LIDAR, magnetometer\n"
    "                    and base instead of the simulator; teaching by teleop from the dashboard\n"
    "environment: MAGNAV_OPERATOR_TOKEN sets the operator token (overrides the config)\n";

namespace {

bool is_loopback(const std::string& host) {
  return host == "127.0.0.1" || host == "::1" || host == "localhost" || host.rfind("127.", 0) == 0;
}

std::string random_token() {
  std::random_device rd;
  std::string out;
  const char* hex = "0123456789abcdef";
  for (int i = 0; i < 32; ++i) out += hex[rd() % 16];
  return out;
}

}  // namespace

std::optional<int> parse_serve_args(const Args& args, ServeArgs* out) {
  ServeArgs& o = *out;
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    auto value = [&](const char* what) -> std::string {
      if (i + 1 >= args.size()) {
        std::fprintf(stderr, "magnav serve: %s needs a value\n%s", what, kServeUsage);
        std::exit(2);
      }
      return args[++i];
    };
    if (a == "--help" || a == "-h") {
      std::printf("%s", kServeUsage);
      return 0;
    } else if (a == "--config") {
      o.config_path = value("--config");
    } else if (a == "--listen") {
      o.listen = value("--listen");
    } else if (a == "--db") {
      o.db_path = value("--db");
    } else if (a == "--scenario") {
      o.scenario_arg = value("--scenario");
    } else if (a == "--speed") {
      const std::string v = value("--speed");
      char* end = nullptr;
      o.speed = std::strtod(v.c_str(), &end);
      if (end == v.c_str() || *end || !(o.speed > 0) || o.speed > 10000) {
        std::fprintf(stderr, "magnav serve: --speed must be a number in (0, 10000]\n");
        return 2;
      }
    } else if (a == "--no-auto-teach") {
      o.no_auto_teach = true;
    } else if (a == "--replay-teach") {
      o.replay_teach = value("--replay-teach");
    } else if (a == "--replay-repeat") {
      o.replay_repeat = value("--replay-repeat");
    } else if (a == "--robot") {
      o.robot_file = value("--robot");
    } else if (a == "--azimuth-clockwise") {
      o.azimuth_clockwise = true;
    } else {
      std::fprintf(stderr, "magnav serve: unknown argument '%s'\n%s", a.c_str(), kServeUsage);
      return 2;
    }
  }
  const bool replaying = o.replaying();
  if (replaying && (o.replay_teach.empty() || o.replay_repeat.empty())) {
    std::fprintf(stderr, "magnav serve: --replay-teach and --replay-repeat go together\n%s", kServeUsage);
    return 2;
  }
  if (replaying && !o.scenario_arg.empty()) {
    std::fprintf(stderr, "magnav serve: --scenario and --replay-* exclude each other\n%s", kServeUsage);
    return 2;
  }
  if (o.azimuth_clockwise && !replaying) {
    std::fprintf(stderr, "magnav serve: --azimuth-clockwise applies to --replay-* logs only\n%s", kServeUsage);
    return 2;
  }
  return std::nullopt;
}

std::optional<int> load_serve_config(const ServeArgs& a, config::Config* cfg,
                                     std::optional<runtime::RobotBackend>* robot) {
  try {
    *cfg = config::load_config_file(a.config_path);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "magnav serve: %s\n", e.what());
    return 2;
  }
  auto& so = cfg->server;
  if (!a.listen.empty()) {
    const auto colon = a.listen.rfind(':');
    if (colon == std::string::npos) {
      std::fprintf(stderr, "magnav serve: --listen wants HOST:PORT\n");
      return 2;
    }
    so.listen_host = a.listen.substr(0, colon);
    if (so.listen_host.size() > 2 && so.listen_host.front() == '[') so.listen_host = so.listen_host.substr(1, so.listen_host.size() - 2);
    try {
      so.listen_port = std::stoi(a.listen.substr(colon + 1));
    } catch (...) {
      so.listen_port = -1;
    }
    if (so.listen_port < 0 || so.listen_port > 65535) {
      std::fprintf(stderr, "magnav serve: bad port in --listen\n");
      return 2;
    }
  }
  if (!a.db_path.empty()) so.database_path = a.db_path;
  if (!a.scenario_arg.empty()) so.scenario = a.scenario_arg;
  if (a.speed > 0) so.sim_speed_factor = a.speed;
  if (a.no_auto_teach) so.auto_teach = false;
  if (!a.robot_file.empty()) {
    std::string why;
    if (a.replaying() || !a.scenario_arg.empty()) why = "--robot excludes --scenario and --replay-*";
    else if (!(*robot = robot_backend_for_serve(a.robot_file, *cfg, &why))) why = "robot: " + why;
    if (!*robot) {
      std::fprintf(stderr, "magnav serve: %s\n", why.c_str());
      return 2;
    }
    so.auto_teach = false;
  }
  if (const char* env = std::getenv("MAGNAV_OPERATOR_TOKEN"); env && *env) so.operator_token = env;
  // Host names the dashboard is reached by (DNS rebinding guard; IP literals and localhost
  // always pass): config server.allowed_hosts, plus MAGNAV_ALLOWED_HOSTS=a.example,b.example.
  if (const char* env = std::getenv("MAGNAV_ALLOWED_HOSTS"); env && *env) {
    std::string list = env;
    for (std::size_t start = 0; start <= list.size();) {
      auto comma = list.find(',', start);
      if (comma == std::string::npos) comma = list.size();
      if (comma > start) so.allowed_hosts.push_back(list.substr(start, comma - start));
      start = comma + 1;
    }
  }
  if (!api::is_ip_literal(so.listen_host)) so.allowed_hosts.push_back(so.listen_host);
  if (so.operator_token.empty() && !is_loopback(so.listen_host)) {
    so.operator_token = random_token();
    std::printf("magnav serve: bound to %s without an operator token: generated one (shown once):\n"
                "  MAGNAV_OPERATOR_TOKEN=%s\n",
                so.listen_host.c_str(), so.operator_token.c_str());
  }
  return std::nullopt;
}

}  // namespace magnav::cli

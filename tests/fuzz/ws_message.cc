// libFuzzer target: WebSocket client messages, as far as they are reachable without a socket.
// The session code (WsSession::handle_message in server/http/server.cc) lives inside the Beast
// translation unit and cannot be called from here; until it moves into a module of its own, this
// target fuzzes what it is made of: the message parse (nlohmann, no exceptions, as the session
// calls it), the reply encoding (dump with invalid UTF-8 replaced) of text taken from the
// message, and the runtime commands a message reaches (estop, release, pause/resume/stop with
// any run id, teleop with any JSON numbers) on the real runtime of rest_fixture.h.
// Contract: nothing throws; every reply is valid JSON; teleop refuses non-finite values with 400
// and answers only 200/400/409/429; run commands answer only documented statuses; the command
// the loop publishes is always finite.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <set>
#include <string>

#include <nlohmann/json.hpp>

#include "tests/fuzz/fuzz_check.h"
#include "tests/fuzz/rest_fixture.h"

namespace {

using nlohmann::json;

std::string dump(const json& j) { return j.dump(-1, ' ', false, json::error_handler_t::replace); }

void check_reply(const json& j) {
  const std::string text = dump(j);
  FUZZ_CHECK(!json::parse(text, nullptr, false).is_discarded(), "reply is not JSON: " + text);
}

double number_or(const json& args, const char* key, double fallback) {
  auto it = args.find(key);
  return it != args.end() && it->is_number() ? it->get<double>() : fallback;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  const json msg = json::parse(text, nullptr, false);
  if (msg.is_discarded() || !msg.is_object()) return check_reply({{"type", "error"}, {"code", "bad_message"}}), 0;
  auto type = msg.find("type");
  if (type == msg.end() || !type->is_string()) return 0;
  if (*type != "command") {
    check_reply({{"type", "error"}, {"text", "unknown type '" + type->get<std::string>() + "'"}});
    return 0;
  }
  auto c = msg.find("command");
  if (c == msg.end() || !c->is_string()) return 0;
  const std::string command = *c;
  const json args = msg.contains("args") ? msg["args"] : json::object();
  if (!args.is_object()) return 0;
  const json id = msg.contains("id") ? msg["id"] : json(nullptr);

  auto& f = magnav::fuzz::rest_fixture();
  auto& rt = *f.runtime;
  static const std::set<int> documented = {200, 201, 400, 404, 409, 429, 503};
  magnav::runtime::CommandResult r;
  if (command == "estop") {
    r = rt.estop("fuzz");
  } else if (command == "release") {
    const std::string to = args.contains("to") && args["to"].is_string() ? args["to"].get<std::string>() : "idle";
    if (to != "idle" && to != "paused") return 0;
    r = rt.release(to == "idle" ? magnav::runtime::Mission::kIdle : magnav::runtime::Mission::kPaused);
  } else if (command == "pause" || command == "resume" || command == "stop") {
    std::int64_t run = 0;
    if (args.contains("run_id") && args["run_id"].is_number_integer()) run = args["run_id"].get<std::int64_t>();
    r = command == "pause" ? rt.pause(run) : command == "resume" ? rt.resume(run) : rt.stop(run);
  } else if (command == "teleop") {
    const double v = number_or(args, "v_mps", NAN), w = number_or(args, "omega_radps", NAN);
    r = rt.teleop(v, w);
    FUZZ_CHECK(r.status == 200 || r.status == 400 || r.status == 409 || r.status == 429,
               std::to_string(r.status) + " " + r.detail);
    if (!std::isfinite(v) || !std::isfinite(w)) FUZZ_CHECK(r.status == 400, std::to_string(r.status));
  } else {
    check_reply({{"type", "error"}, {"text", "unknown command '" + command + "'"}, {"id", id}});
    return 0;
  }
  FUZZ_CHECK(documented.count(r.status), command + ": " + std::to_string(r.status) + " " + r.detail);
  check_reply({{"type", "error"}, {"code", std::to_string(r.status)}, {"text", r.detail}, {"command", command}, {"id", id}});
  if (auto s = rt.latest())
    FUZZ_CHECK(std::isfinite(s->command.v_mps) && std::isfinite(s->command.omega_radps), "published command not finite");
  return 0;
}

#include "server/api/handlers.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <ctime>

#include <nlohmann/json.hpp>

#include "server/api/command_args.h"
#include "server/api/handler_support.h"

// register_handlers and the small resource groups: service endpoints, scenarios, teach, robot.
// Routes: route_handlers.cc; runs: run_handlers.cc.
namespace magnav::api {

using nlohmann::json;

namespace detail {

std::string dump(const json& j) { return j.dump(-1, ' ', false, json::error_handler_t::replace); }
json num(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

json body_object(const Request& req, std::initializer_list<const char*> allowed) {
  if (req.body.find_first_not_of(" \t\r\n") == std::string::npos) return json::object();
  json j;
  try {
    j = json::parse(req.body);
  } catch (const json::parse_error& e) {
    throw ApiError(400, std::string("malformed JSON body: ") + e.what());
  }
  if (!j.is_object()) throw ApiError(422, "the body must be a JSON object");
  check_fields(j, allowed);
  return j;
}

Response result_response(const runtime::CommandResult& r, json body) {
  if (!r.ok()) return problem(http_status(r.status), r.detail);
  return json_response(http_status(r.status), dump(body));
}

std::string format_param(const Request& req, const char* fallback) {
  auto it = req.query.find("format");
  const std::string f = it == req.query.end() || it->second.empty() ? fallback : it->second;
  return f;
}

void register_service_handlers(Router& router, const ApiContext& c) {
  runtime::Runtime& rt = *c.runtime;
  StateCache& cache = *c.state_cache;
  router.add("GET", "/healthz", [](const Request&, const PathParams&) {
    return json_response(200, R"({"status":"ok"})");
  });
  router.add("GET", "/metrics", [c](const Request&, const PathParams&) {
    Response r;
    r.content_type = "text/plain; version=0.0.4; charset=utf-8";
    r.body = c.metrics_text ? c.metrics_text() : std::string();
    return r;
  });
  router.add("GET", "/api/v1/openapi.json", [](const Request&, const PathParams&) {
    return json_response(200, openapi_document());
  });
  router.add("GET", "/api/v1/state", [&rt, &cache](const Request&, const PathParams&) {
    return json_response(200, *cache.encode(rt.latest()));
  });
  router.add("GET", "/api/v1/events", [&rt](const Request&, const PathParams&) {
    json out = json::array();
    for (const auto& e : rt.active_events()) out.push_back(event_json(e));
    return json_response(200, dump(out));
  });
  router.add("GET", "/api/v1/config", [c](const Request&, const PathParams&) {
    return json_response(200, c.config_json);
  });
  router.add("GET", "/api/v1/world", [&rt](const Request&, const PathParams&) {
    return json_response(200, rt.world_json());
  });
}

void register_scenario_handlers(Router& router, const ApiContext& c) {
  runtime::Runtime& rt = *c.runtime;
  router.add("GET", "/api/v1/scenarios", [c, &rt](const Request&, const PathParams&) {
    json out = json::array();
    if (c.list_scenarios)
      for (const auto& s : c.list_scenarios())
        out.push_back({{"name", s.name}, {"path", s.path}, {"description", s.description},
                       {"selected", s.name == rt.scenario()}, {"usable", s.usable},
                       {"problem", s.usable ? json(nullptr) : json(s.problem)}});
    return json_response(200, dump(out));
  });
  router.add("POST", "/api/v1/scenarios/select", [c, &rt](const Request& req, const PathParams&) {
    const json b = body_object(req, {"name"});
    const auto name = opt_string(b, "name");
    if (!name || name->empty()) throw ApiError(422, "name is required");
    // A name from the scenarios directory, never a path: the request cannot make the server open
    // (and quote in its error) any other file.
    if (name->size() > 64 || !std::all_of(name->begin(), name->end(), [](unsigned char ch) {
          return std::isalnum(ch) || ch == '_' || ch == '-';
        }))
      throw ApiError(422, "a scenario is selected by its name in the scenarios directory (letters, digits, '_' "
                          "and '-', at most 64), not by a path");
    if (!c.make_backend) throw ApiError(409, "this driver has no scenarios");
    auto backend = c.make_backend(*name);
    return result_response(rt.select_backend(std::move(backend)), {{"scenario", *name}});
  });
}

void register_teach_handlers(Router& router, const ApiContext& c) {
  runtime::Runtime& rt = *c.runtime;
  router.add("POST", "/api/v1/teach/start", [&rt](const Request& req, const PathParams&) {
    const json b = body_object(req, {"name", "description"});
    const auto name = opt_string(b, "name");
    if (!name || name->empty()) throw ApiError(422, "name is required");
    const auto r = rt.start_teach(*name, opt_string(b, "description").value_or(""));
    return result_response(r, {{"mission", "teaching"}, {"name", *name}});
  });
  router.add("POST", "/api/v1/teach/stop", [&rt](const Request& req, const PathParams&) {
    body_object(req, {});
    const auto r = rt.stop_teach();
    return result_response(r, {{"route_id", r.id}, {"version", r.version}});
  });
}

void register_robot_handlers(Router& router, const ApiContext& c) {
  runtime::Runtime& rt = *c.runtime;
  router.add_stop("POST", "/api/v1/robot/estop", [&rt](const Request& req, const PathParams&) {
    // An e-stop must work whatever the body says: it is read but never refused for its content.
    (void)req;
    const auto r = rt.estop("rest");
    return result_response(r, {{"mission", "estopped"}});
  });
  router.add("POST", "/api/v1/robot/release", [&rt](const Request& req, const PathParams&) {
    const auto to = release_target(body_object(req, {"to"}));
    const auto r = rt.release(to);
    return result_response(r, {{"mission", std::string(runtime::to_string(to))}});
  });
  router.add("POST", "/api/v1/robot/teleop", [&rt](const Request& req, const PathParams&) {
    const TeleopArgs t = teleop_args(body_object(req, {"v_mps", "omega_radps"}));
    const auto r = rt.teleop(t.v_mps, t.omega_radps, "rest:" + req.peer);
    return result_response(r, {{"v_mps", t.v_mps}, {"omega_radps", t.omega_radps}});
  });
}

}  // namespace detail

std::string iso8601_utc(double unix_s) {
  if (!std::isfinite(unix_s) || unix_s <= 0) return "";
  const auto secs = static_cast<std::time_t>(std::floor(unix_s));
  const int ms = static_cast<int>((unix_s - std::floor(unix_s)) * 1000.0);
  std::tm tm{};
  gmtime_r(&secs, &tm);
  char buf[96];
  std::snprintf(buf, sizeof buf, "%04d-%02d-%02dT%02d:%02d:%02d.%03dZ", tm.tm_year + 1900, tm.tm_mon + 1,
                tm.tm_mday, tm.tm_hour, tm.tm_min, tm.tm_sec, ms);
  return buf;
}

// The phases in the order the routes were always added (Router::dispatch takes the first match).
void register_handlers(Router& router, const ApiContext& c) {
  detail::register_service_handlers(router, c);
  detail::register_scenario_handlers(router, c);
  detail::register_route_handlers(router, c);
  detail::register_teach_handlers(router, c);
  detail::register_run_handlers(router, c);
  detail::register_robot_handlers(router, c);
}

}  // namespace magnav::api

#include "server/api/handlers.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <sstream>

#include <nlohmann/json.hpp>

#include "db/route_file.h"
#include "server/api/command_args.h"
#include "db/sample_columns.h"
#include "nav/compass_check.h"
#include "server/api/route_provenance.h"
#include "server/api/run_mcap.h"
#include "server/api/run_files.h"

namespace magnav::api {

using nlohmann::json;

namespace {

std::string dump(const json& j) { return j.dump(-1, ' ', false, json::error_handler_t::replace); }
json num(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

// The body as a JSON object: empty body -> {} (all fields optional), malformed -> 400,
// not an object -> 422, a key outside `allowed` -> 422.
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

json route_json(const storage::RouteInfo& r) {
  return {{"id", r.id},
          {"name", r.name},
          {"description", r.description},
          {"created", r.created.empty() ? iso8601_utc(r.created_unix_s) : r.created},
          {"latest_version", r.latest_version},
          {"length_m", r.length_m},
          {"node_count", r.node_count},
          {"scenario", r.scenario.empty() ? json(nullptr) : json(r.scenario)}};
}

// scan_dir: storage.scan_recording_dir, for "scan_recording" (run_files.h).
json run_json(const storage::RunInfo& r, const std::string& scan_dir) {
  return {{"id", r.id},
          {"route_id", r.route_id},
          {"version", r.version},
          {"method", r.method},
          {"scenario", r.scenario},
          {"seed", r.seed},
          {"day", r.day ? json(*r.day) : json(nullptr)},
          {"started", r.started.empty() ? iso8601_utc(r.started_unix_s) : r.started},
          {"ended", !r.ended.empty() ? json(r.ended) : r.ended_unix_s ? json(iso8601_utc(*r.ended_unix_s)) : json(nullptr)},
          {"outcome", r.outcome},
          {"stats", stats_json(r.stats)},
          {"scan_recording", scan_recording_json(scan_dir, r)}};
}

storage::RouteInfo need_route(storage::RouteStore& store, std::int64_t id) {
  auto r = store.get_route(id);
  if (!r) throw ApiError(404, "no route " + std::to_string(id));
  return *r;
}

int version_param(const PathParams& p) {
  const auto v = p.id("version");
  if (v > 1000000) throw ApiError(404, "no such version");
  return static_cast<int>(v);
}

nav::RouteMap need_version(storage::RouteStore& store, std::int64_t id, int version) {
  need_route(store, id);
  auto m = store.load_version(id, version);
  if (!m) throw ApiError(404, "route " + std::to_string(id) + " has no version " + std::to_string(version));
  return *m;
}

std::string format_param(const Request& req, const char* fallback) {
  auto it = req.query.find("format");
  const std::string f = it == req.query.end() || it->second.empty() ? fallback : it->second;
  return f;
}

std::string csv_num(double v) {
  if (!std::isfinite(v)) return "";
  std::ostringstream o;
  o.precision(17);
  o << v;
  return o.str();
}

std::string csv_text(const std::string& s) {
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string out = "\"";
  for (char c : s) {
    if (c == '"') out += '"';
    out += c;
  }
  return out + "\"";
}

Response csv_response(std::string body, const std::string& filename) {
  Response r;
  r.content_type = "text/csv; charset=utf-8";
  r.body = std::move(body);
  r.headers.emplace_back("Content-Disposition", "attachment; filename=\"" + filename + "\"");
  return r;
}

std::string safe_file_name(const std::string& name) {
  std::string out;
  for (char c : name) out += (std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_') ? c : '_';
  return out.empty() ? "route" : out;
}

}  // namespace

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

void register_handlers(Router& router, const ApiContext& c) {
  runtime::Runtime& rt = *c.runtime;
  storage::RouteStore& store = *c.store;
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

  // Routes.
  router.add("GET", "/api/v1/routes", [&store](const Request&, const PathParams&) {
    json out = json::array();
    for (const auto& r : store.list_routes()) out.push_back(route_json(r));
    return json_response(200, dump(out));
  });
  router.add("GET", "/api/v1/routes/{id}", [&store](const Request&, const PathParams& p) {
    return json_response(200, dump(route_json(need_route(store, p.id("id")))));
  });
  router.add("PATCH", "/api/v1/routes/{id}", [&store](const Request& req, const PathParams& p) {
    const auto id = p.id("id");
    const json b = body_object(req, {"name", "description"});
    const auto name = opt_string(b, "name");
    const auto description = opt_string(b, "description");
    if (name && name->empty()) throw ApiError(422, "name may not be empty");
    if (name) {
      auto other = store.find_route(*name);
      if (other && other->id != id) throw ApiError(409, "a route named '" + *name + "' exists");
    }
    if (!store.update_route(id, name, description)) throw ApiError(404, "no route " + std::to_string(id));
    return json_response(200, dump(route_json(need_route(store, id))));
  });
  router.add("DELETE", "/api/v1/routes/{id}", [&store](const Request& req, const PathParams& p) {
    const auto id = p.id("id");
    auto f = req.query.find("force");
    const bool force = f != req.query.end() && (f->second == "true" || f->second == "1");
    switch (store.delete_route(id, force)) {
      case storage::DeleteResult::kNotFound: throw ApiError(404, "no route " + std::to_string(id));
      case storage::DeleteResult::kHasRuns: throw ApiError(409, "route " + std::to_string(id) + " has runs: use ?force=true");
      case storage::DeleteResult::kDeleted: break;
    }
    Response r;
    r.status = 204;
    return r;
  });
  router.add("GET", "/api/v1/routes/{id}/versions", [&store](const Request&, const PathParams& p) {
    const auto id = p.id("id");
    need_route(store, id);
    json out = json::array();
    for (const auto& v : store.list_versions(id))
      out.push_back({{"version", v.version}, {"created", v.created.empty() ? iso8601_utc(v.created_unix_s) : v.created},
                     {"node_count", v.node_count}, {"length_m", v.length_m}, {"checksum", v.checksum},
                     {"scenario", v.scenario.empty() ? json(nullptr) : json(v.scenario)}, {"true_path_count", v.true_path_count}});
    return json_response(200, dump(out));
  });
  router.add("GET", "/api/v1/routes/{id}/versions/{version}/nodes", [&store](const Request&, const PathParams& p) {
    const auto map = need_version(store, p.id("id"), version_param(p));
    json nodes = json::array();
    for (const auto& n : map.nodes())
      nodes.push_back({{"d_m", n.d_m}, {"theta_rad", n.theta_rad}, {"bz_gauss", n.bz_gauss},
                       {"theta_y_rad", n.theta_y_rad}, {"gl_m", num(n.gl_m)}, {"gr_m", num(n.gr_m)},
                       {"x_m", n.x_m}, {"y_m", n.y_m}});
    return json_response(200, dump({{"spacing_m", map.spacing_m()}, {"nodes", std::move(nodes)}}));
  });
  // The simulator's true teach path (world frame, for drawing the route in the world): empty
  // for imports, replayed logs and real robots, where only the teach odometry (nodes) exists.
  router.add("GET", "/api/v1/routes/{id}/versions/{version}/trajectory", [&store](const Request&, const PathParams& p) {
    const auto id = p.id("id");
    const int version = version_param(p);
    (void)need_version(store, id, version);
    json points = json::array();
    for (const auto& q : store.load_trajectory(id, version)) points.push_back({q.x_m, q.y_m});
    const bool any = !points.empty();
    return json_response(200, dump({{"source", any ? "sim_truth" : "none"}, {"points", std::move(points)}}));
  });
  router.add("GET", "/api/v1/routes/{id}/versions/{version}/export", [&store](const Request& req, const PathParams& p) {
    const auto id = p.id("id");
    const int version = version_param(p);
    const auto format = db::parse_route_format(format_param(req, "json"));
    const db::RouteDocument doc = route_document(store, id, version);  // with scenario, true path
    Response r;
    r.content_type = std::string(db::content_type(format));
    r.body = db::export_route(doc, format);
    r.headers.emplace_back("Content-Disposition", "attachment; filename=\"" + safe_file_name(doc.name) + "_v" +
                                                      std::to_string(version) + "." +
                                                      std::string(db::to_string(format)) + "\"");
    return r;
  });
  router.add("POST", "/api/v1/routes/import", [&store, &rt](const Request& req, const PathParams&) {
    const auto format = db::parse_route_format(format_param(req, "json"));
    db::RouteDocument doc = db::import_route(req.body, format);
    if (auto why = nav::check_compass_sense(doc.map, rt.nav_options().compass_check)) {
      throw ApiError(422, "invalid route: " + *why);
    }
    auto qn = req.query.find("name");
    const std::string name = qn != req.query.end() && !qn->second.empty() ? qn->second : doc.name;
    if (name.empty()) throw ApiError(422, "the route needs a name: ?name=... or a name in the file");
    // An identical re-import (the same node content hash as the route's latest version) adds
    // no version: 200 with "unchanged" and the version that already holds it.
    const std::string checksum = storage::route_checksum(doc.map);
    if (auto existing = store.find_route(name); existing && existing->latest_version > 0) {
      for (const auto& v : store.list_versions(existing->id)) {
        if (v.version != existing->latest_version || v.checksum != checksum) continue;
        return json_response(200, dump({{"route_id", existing->id}, {"version", v.version}, {"unchanged", true},
                                        {"message", "unchanged, version " + std::to_string(v.version)},
                                        {"node_count", doc.map.size()}, {"length_m", doc.map.length_m()},
                                        {"checksum", checksum}}));
      }
    }
    const auto saved = store.save_route(name, doc.description, doc.map, doc.true_path, {doc.scenario, true});
    return json_response(201, dump({{"route_id", saved.route_id}, {"version", saved.version}, {"node_count", doc.map.size()},
                                    {"length_m", doc.map.length_m()}, {"checksum", checksum}, {"unchanged", false}}));
  }).accepting({"application/json", "text/csv", "application/geo+json"});

  // Teach.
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

  // Runs.
  router.add("GET", "/api/v1/runs", [&store, dir = c.scan_recording_dir](const Request&, const PathParams&) {
    json out = json::array();
    for (const auto& r : store.list_runs()) out.push_back(run_json(r, dir));
    return json_response(200, dump(out));
  });
  router.add("POST", "/api/v1/runs", [&rt, &store, default_method = c.default_method](const Request& req, const PathParams&) {
    const json b = body_object(req, {"route_id", "version", "method", "speed", "speed_mps", "day", "seed", "confirm_other_scenario"});
    runtime::RunRequest rr;
    const auto route_id = opt_integer(b, "route_id", 1, INT64_MAX);
    if (!route_id) throw ApiError(422, "route_id is required");
    rr.route_id = *route_id;
    rr.version = static_cast<int>(opt_integer(b, "version", 1, 1000000).value_or(0));
    const std::string method = opt_string(b, "method").value_or(default_method);
    if (!nav::parse_method(method, &rr.method))
      throw ApiError(422, "method must be dcs, odometry, geometric, magnetic, mnpc, dcs_hysteresis or dcs_recovery");
    rr.speed_mps = opt_number(b, "speed_mps", 0.05, 2.0);
    if (!rr.speed_mps) rr.speed_mps = opt_number(b, "speed", 0.05, 2.0);
    rr.day = static_cast<int>(opt_integer(b, "day", 0, 1000).value_or(1));
    if (auto s = opt_integer(b, "seed", 0, INT64_MAX)) rr.seed = static_cast<std::uint64_t>(*s);
    check_run_scenario(store, rt.scenario(), rr.route_id, rr.version, opt_bool(b, "confirm_other_scenario").value_or(false));
    const auto r = rt.start_run(rr);
    return result_response(r, {{"id", r.id}, {"route_id", rr.route_id}, {"version", r.version},
                               {"method", method}, {"outcome", "running"}});
  });
  router.add("GET", "/api/v1/runs/{id}", [&store, dir = c.scan_recording_dir](const Request&, const PathParams& p) {
    const auto id = p.id("id");
    auto r = store.get_run(id);
    if (!r) throw ApiError(404, "no run " + std::to_string(id));
    json j = run_json(*r, dir);
    j["sample_count"] = store.samples(id).size();
    j["transition_count"] = store.transitions(id).size();
    return json_response(200, dump(j));
  });
  // An operator's act (the operator token, as every change): the active run is refused.
  router.add("DELETE", "/api/v1/runs/{id}", [&rt, &store](const Request&, const PathParams& p) {
    const auto id = p.id("id");
    if (const auto snap = rt.latest(); snap && snap->run && snap->run->id == id)
      throw ApiError(409, "run " + std::to_string(id) + " is the active run: stop it first");
    switch (store.delete_run(id)) {
      case storage::RunDeleteResult::kNotFound: throw ApiError(404, "no run " + std::to_string(id));
      case storage::RunDeleteResult::kRunning:
        throw ApiError(409, "run " + std::to_string(id) + " is still running: stop it first");
      case storage::RunDeleteResult::kDeleted: break;
    }
    Response r;
    r.status = 204;
    return r;
  });
  for (const char* action : {"pause", "resume", "stop"}) {
    const std::string a = action;
    router.add("POST", "/api/v1/runs/{id}/" + a, [&rt, &store, a](const Request& req, const PathParams& p) {
      body_object(req, {});
      const auto id = p.id("id");
      if (!store.get_run(id)) throw ApiError(404, "no run " + std::to_string(id));
      const auto r = a == "pause" ? rt.pause(id) : a == "resume" ? rt.resume(id) : rt.stop(id);
      const auto snap = rt.latest();
      return result_response(r, {{"id", id}, {"mission", snap ? std::string(runtime::to_string(snap->mission)) : ""}});
    });
  }
  router.add("GET", "/api/v1/runs/{id}/samples", [&store](const Request& req, const PathParams& p) {
    const auto id = p.id("id");
    if (!store.get_run(id)) throw ApiError(404, "no run " + std::to_string(id));
    const auto rows = store.samples(id);
    const std::string format = format_param(req, "json");
    if (format == "csv") {
      // The first columns as before schema 5; then every other stored column (db/sample_columns).
      const auto& columns = db::sample_columns();
      std::string out = "t_s,d_m,x_m,y_m,theta_rad,v_mps,omega_radps,winner,pm,confidence,stop,truth_x_m,truth_y_m,lateral_error_m,truth_along_m,node_index";
      for (const char* col : {"p_odometry", "p_geometric", "p_magnetic", "p_mnpc", "dgl_m", "dgr_m"}) out += std::string(",") + col;
      for (std::size_t k = db::kFirstSchema5Column; k < columns.size(); ++k) out += "," + columns[k].name;
      out += "\n";
      for (const auto& s : rows) {
        out += csv_num(s.t_s) + "," + csv_num(s.d_m) + "," + csv_num(s.x_m) + "," + csv_num(s.y_m) + "," +
               csv_num(s.theta_rad) + "," + csv_num(s.v_mps) + "," + csv_num(s.omega_radps) + "," +
               std::string(db::navigator_name(s.winner).value_or("none")) + "," + csv_num(s.pm) + "," +
               csv_num(s.confidence) + "," + std::string(nav::to_string(s.stop)) + "," + csv_num(s.true_x_m) +
               "," + csv_num(s.true_y_m) + "," + csv_num(s.lateral_error_m) + "," + csv_num(s.true_along_m) + "," +
               std::to_string(s.node_index);
        for (double pr : s.priority) out += "," + csv_num(pr);
        out += "," + csv_num(s.dgl_m) + "," + csv_num(s.dgr_m);
        for (std::size_t k = db::kFirstSchema5Column; k < columns.size(); ++k) out += "," + columns[k].text(s);
        out += "\n";
      }
      return csv_response(std::move(out), "run" + std::to_string(id) + "_samples.csv");
    }
    if (format != "json") throw ApiError(400, "format must be json or csv");
    json out = json::array();
    for (const auto& s : rows) out.push_back(sample_json(s));
    return json_response(200, dump(out));
  });
  register_run_file_handlers(router, store, c.scan_recording_dir);  // export, scans.mcap (run_files.h)
  router.add("GET", "/api/v1/runs/{id}/transitions", [&store](const Request& req, const PathParams& p) {
    const auto id = p.id("id");
    if (!store.get_run(id)) throw ApiError(404, "no run " + std::to_string(id));
    const auto rows = store.transitions(id);
    const std::string format = format_param(req, "json");
    if (format == "csv") {
      std::string out = "t_s,d_m,from,to,reason\n";
      for (const auto& t : rows)
        out += csv_num(t.t_s) + "," + csv_num(t.d_m) + "," + t.from + "," + t.to + "," + csv_text(t.reason) + "\n";
      return csv_response(std::move(out), "run" + std::to_string(id) + "_transitions.csv");
    }
    if (format != "json") throw ApiError(400, "format must be json or csv");
    json out = json::array();
    for (const auto& t : rows)
      out.push_back({{"t_s", num(t.t_s)}, {"d_m", num(t.d_m)}, {"from", t.from}, {"to", t.to}, {"reason", t.reason}});
    return json_response(200, dump(out));
  });

  // Robot.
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

}  // namespace magnav::api

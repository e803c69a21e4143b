#include "server/api/handler_support.h"

#include <cmath>
#include <cstdint>
#include <sstream>

#include "db/sample_columns.h"
#include "server/api/command_args.h"
#include "server/api/route_provenance.h"
#include "server/api/run_files.h"
#include "server/api/run_mcap.h"

// REST v1 runs: /api/v1/runs, a run's actions, samples and transitions (its files: run_files.cc).
namespace magnav::api::detail {

using nlohmann::json;

namespace {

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

// The first columns as before schema 5; then every other stored column (db/sample_columns).
std::string samples_csv(const std::vector<db::Sample>& rows) {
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
  return out;
}

Response samples_response(const Request& req, std::int64_t id, const std::vector<db::Sample>& rows) {
  const std::string format = format_param(req, "json");
  if (format == "csv") return csv_response(samples_csv(rows), "run" + std::to_string(id) + "_samples.csv");
  if (format != "json") throw ApiError(400, "format must be json or csv");
  json out = json::array();
  for (const auto& s : rows) out.push_back(sample_json(s));
  return json_response(200, dump(out));
}

Response transitions_response(const Request& req, std::int64_t id, const std::vector<storage::TransitionRow>& rows) {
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
}

// The run a POST /api/v1/runs body asks for; *method: its method as named (or the default).
runtime::RunRequest run_request(const json& b, const std::string& default_method, std::string* method) {
  runtime::RunRequest rr;
  const auto route_id = opt_integer(b, "route_id", 1, INT64_MAX);
  if (!route_id) throw ApiError(422, "route_id is required");
  rr.route_id = *route_id;
  rr.version = static_cast<int>(opt_integer(b, "version", 1, 1000000).value_or(0));
  *method = opt_string(b, "method").value_or(default_method);
  if (!nav::parse_method(*method, &rr.method))
    throw ApiError(422, "method must be dcs, odometry, geometric, magnetic, mnpc, dcs_hysteresis or dcs_recovery");
  rr.speed_mps = opt_number(b, "speed_mps", 0.05, 2.0);
  if (!rr.speed_mps) rr.speed_mps = opt_number(b, "speed", 0.05, 2.0);
  rr.day = static_cast<int>(opt_integer(b, "day", 0, 1000).value_or(1));
  if (auto s = opt_integer(b, "seed", 0, INT64_MAX)) rr.seed = static_cast<std::uint64_t>(*s);
  return rr;
}

void register_run_collection(Router& router, const ApiContext& c) {
  runtime::Runtime& rt = *c.runtime;
  storage::RouteStore& store = *c.store;
  router.add("GET", "/api/v1/runs", [&store, dir = c.scan_recording_dir](const Request&, const PathParams&) {
    json out = json::array();
    for (const auto& r : store.list_runs()) out.push_back(run_json(r, dir));
    return json_response(200, dump(out));
  });
  router.add("POST", "/api/v1/runs", [&rt, &store, default_method = c.default_method](const Request& req, const PathParams&) {
    const json b = body_object(req, {"route_id", "version", "method", "speed", "speed_mps", "day", "seed", "confirm_other_scenario"});
    std::string method;
    const runtime::RunRequest rr = run_request(b, default_method, &method);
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
  // Its scan recording goes with it; one that cannot be removed is named in a 200 answer.
  router.add("DELETE", "/api/v1/runs/{id}", [&rt, &store, dir = c.scan_recording_dir](const Request&, const PathParams& p) {
    const auto id = p.id("id");
    if (const auto snap = rt.latest(); snap && snap->run && snap->run->id == id)
      throw ApiError(409, "run " + std::to_string(id) + " is the active run: stop it first");
    switch (store.delete_run(id)) {
      case storage::RunDeleteResult::kNotFound: throw ApiError(404, "no run " + std::to_string(id));
      case storage::RunDeleteResult::kRunning:
        throw ApiError(409, "run " + std::to_string(id) + " is still running: stop it first");
      case storage::RunDeleteResult::kDeleted: break;
    }
    if (const std::string left = remove_scan_files(dir, id); !left.empty())
      return json_response(200, dump(json{{"id", id}, {"deleted", true},
                                          {"warning", "the run is deleted, but its scan recording could not be removed: " + left}}));
    Response r;
    r.status = 204;
    return r;
  });
}

void register_run_actions(Router& router, runtime::Runtime& rt, storage::RouteStore& store) {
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
}

void register_run_records(Router& router, const ApiContext& c) {
  storage::RouteStore& store = *c.store;
  router.add("GET", "/api/v1/runs/{id}/samples", [&store](const Request& req, const PathParams& p) {
    const auto id = p.id("id");
    if (!store.get_run(id)) throw ApiError(404, "no run " + std::to_string(id));
    return samples_response(req, id, store.samples(id));
  });
  register_run_file_handlers(router, store, c.scan_recording_dir);  // export, scans.mcap (run_files.h)
  router.add("GET", "/api/v1/runs/{id}/transitions", [&store](const Request& req, const PathParams& p) {
    const auto id = p.id("id");
    if (!store.get_run(id)) throw ApiError(404, "no run " + std::to_string(id));
    return transitions_response(req, id, store.transitions(id));
  });
}

}  // namespace

void register_run_handlers(Router& router, const ApiContext& c) {
  register_run_collection(router, c);
  register_run_actions(router, *c.runtime, *c.store);
  register_run_records(router, c);
}

}  // namespace magnav::api::detail

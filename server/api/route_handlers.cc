#include "server/api/handler_support.h"

#include <cctype>

#include "db/route_file.h"
#include "nav/compass_check.h"
#include "server/api/command_args.h"
#include "server/api/route_provenance.h"

// REST v1 routes: /api/v1/routes, their versions, nodes, true path, export and import.
namespace magnav::api::detail {

using nlohmann::json;

namespace {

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

std::string safe_file_name(const std::string& name) {
  std::string out;
  for (char c : name) out += (std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_') ? c : '_';
  return out.empty() ? "route" : out;
}

void register_route_crud(Router& router, storage::RouteStore& store) {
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
}

void register_route_versions(Router& router, storage::RouteStore& store) {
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
}

// POST /api/v1/routes/import: 201 with the new version, or 200 "unchanged" for an identical file.
Response import_route(storage::RouteStore& store, runtime::Runtime& rt, const Request& req) {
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
}

}  // namespace

void register_route_handlers(Router& router, const ApiContext& c) {
  storage::RouteStore& store = *c.store;
  runtime::Runtime& rt = *c.runtime;
  register_route_crud(router, store);
  register_route_versions(router, store);
  router.add("POST", "/api/v1/routes/import", [&store, &rt](const Request& req, const PathParams&) {
    return import_route(store, rt, req);
  }).accepting({"application/json", "text/csv", "application/geo+json"});
}

}  // namespace magnav::api::detail

#include "server/api/route_provenance.h"

#include "server/api/http_types.h"

namespace magnav::api {

db::RouteDocument route_document(storage::RouteStore& store, std::int64_t route_id, int version) {
  const auto info = store.get_route(route_id);
  if (!info) throw ApiError(404, "no route " + std::to_string(route_id));
  auto map = store.load_version(route_id, version);
  if (!map) {
    throw ApiError(404, "route " + std::to_string(route_id) + " has no version " +
                            std::to_string(version));
  }
  db::RouteDocument doc;
  doc.name = info->name;
  doc.description = info->description;
  doc.map = std::move(*map);
  for (const auto& v : store.list_versions(route_id)) {
    if (v.version == version) doc.scenario = v.scenario;
  }
  doc.true_path = store.load_trajectory(route_id, version);
  return doc;
}

void check_run_scenario(storage::RouteStore& store, const std::string& loaded,
                        std::int64_t route_id, int version, bool confirmed) {
  if (confirmed) return;
  const auto info = store.get_route(route_id);
  if (!info) return;
  const int wanted = version > 0 ? version : info->latest_version;
  for (const auto& v : store.list_versions(route_id)) {
    if (v.version != wanted || v.scenario == loaded) continue;
    const std::string route = "route '" + info->name + "' (id " + std::to_string(route_id) +
                              ") version " + std::to_string(wanted);
    const std::string taught = v.scenario.empty()
                                   ? " has no recorded scenario (imported without one, or "
                                     "taught before the server recorded it)"
                                   : " was taught in scenario '" + v.scenario + "'";
    throw ApiError(409, route + taught + ", but the loaded scenario is '" + loaded +
                            "': its nodes and true path belong to another world. Send "
                            "\"confirm_other_scenario\": true to run it anyway");
  }
}

}  // namespace magnav::api

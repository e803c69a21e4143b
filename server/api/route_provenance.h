#pragma once
// Where a route version was taught (PROTOCOL.md "Routes and scenarios"): its route file with the
// scenario and the true taught path, and the guard that a run of a route taught in another
// scenario (or in an unknown one) is started only when the operator confirms it.
#include <cstdint>
#include <string>

#include "db/route_file.h"
#include "server/storage/store.h"

namespace magnav::api {

// The version as a route file document: nodes, name, description, the scenario it was taught
// in and its true path when stored. ApiError 404 for a missing route or version.
db::RouteDocument route_document(storage::RouteStore& store, std::int64_t route_id, int version);

// ApiError 409 naming both scenarios when version `version` (0: latest) of the route was not
// taught in `loaded` (another scenario, or none recorded) and the request does not confirm it.
// A missing route or version passes: starting the run reports it.
void check_run_scenario(storage::RouteStore& store, const std::string& loaded,
                        std::int64_t route_id, int version, bool confirmed);

}  // namespace magnav::api

#pragma once
// The REST v1 handlers (server/PROTOCOL.md), registered on a Router. Free of Beast: they take
// a Request and return a Response, and are unit-tested without sockets.
#include <functional>
#include <string>
#include <vector>

#include "server/api/router.h"
#include "server/api/state_json.h"
#include "server/storage/store.h"
#include "server/runtime/runtime.h"
#include "server/runtime/scenario_info.h"

namespace magnav::api {

struct ApiContext {
  runtime::Runtime* runtime = nullptr;
  storage::RouteStore* store = nullptr;
  StateCache* state_cache = nullptr;
  std::string config_json = "{}";  // the loaded config, token redacted
  std::string default_method = "dcs_recovery";  // a run's method when the request names none
  std::string scan_recording_dir;  // storage.scan_recording_dir; empty: scan recording is off
  std::function<std::string()> metrics_text;  // Prometheus text; may be null
  // Builds the backend of a scenario (name or file); throws ApiError (404 unknown, 422 invalid).
  std::function<runtime::RobotBackend(const std::string&)> make_backend;
  std::function<std::vector<runtime::ScenarioInfo>()> list_scenarios;
};

void register_handlers(Router& router, const ApiContext& context);

// The OpenAPI 3 description served at /api/v1/openapi.json (hand-written: a test compares it
// with the router's table, so that neither drifts).
const std::string& openapi_document();

std::string iso8601_utc(double unix_s);

}  // namespace magnav::api

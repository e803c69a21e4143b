#pragma once
// What the REST handler files (handlers.cc, route_handlers.cc, run_handlers.cc) share: body
// parsing, the runtime-result response, and the registration phase of each resource group.
// Internal to server/api: nothing outside this folder includes it.
#include <initializer_list>
#include <string>

#include <nlohmann/json.hpp>

#include "server/api/handlers.h"

namespace magnav::api::detail {

// Compact JSON; invalid UTF-8 is replaced, never thrown.
std::string dump(const nlohmann::json& j);
// A finite number, or null (JSON has no NaN).
nlohmann::json num(double v);

// The body as a JSON object: empty body -> {} (all fields optional), malformed -> 400,
// not an object -> 422, a key outside `allowed` -> 422.
nlohmann::json body_object(const Request& req, std::initializer_list<const char*> allowed);

// A runtime command's answer: `body` with the result's status, or problem+json when refused.
Response result_response(const runtime::CommandResult& r, nlohmann::json body);

// ?format=..., or `fallback` when absent or empty.
std::string format_param(const Request& req, const char* fallback);

// The registration phases of register_handlers, in the order it calls them.
void register_service_handlers(Router& router, const ApiContext& c);   // health, metrics, state, config
void register_scenario_handlers(Router& router, const ApiContext& c);  // handlers.cc
void register_route_handlers(Router& router, const ApiContext& c);     // route_handlers.cc
void register_teach_handlers(Router& router, const ApiContext& c);     // handlers.cc
void register_run_handlers(Router& router, const ApiContext& c);       // run_handlers.cc
void register_robot_handlers(Router& router, const ApiContext& c);     // handlers.cc

}  // namespace magnav::api::detail

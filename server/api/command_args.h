#pragma once
// The validation of command arguments and request bodies, one rule per field, shared by the REST
// handlers (handlers.cc) and the WebSocket protocol (ws_protocol.cc): a command means the same,
// and is refused for the same reasons, whichever way it arrives. Every failure is an ApiError
// (422 unless noted) whose text names the field.
#include <cstdint>
#include <initializer_list>
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include "server/api/http_types.h"
#include "server/runtime/mission.h"

namespace magnav::api {

// A key of `object` outside `allowed`: 422 "unknown field '<key>'".
void check_fields(const nlohmann::json& object, std::initializer_list<const char*> allowed);

// Optional fields: absent or null -> nullopt; the wrong type or a value outside [min, max] -> 422.
std::optional<std::string> opt_string(const nlohmann::json& j, const char* key);
std::optional<bool> opt_bool(const nlohmann::json& j, const char* key);
std::optional<double> opt_number(const nlohmann::json& j, const char* key, double min, double max);
std::optional<std::int64_t> opt_integer(const nlohmann::json& j, const char* key, std::int64_t min,
                                        std::int64_t max);

// robot/release {"to"?: "idle" | "paused"} (default idle).
runtime::Mission release_target(const nlohmann::json& args);

// robot/teleop {"v_mps" in [-5, 5], "omega_radps" in [-10, 10]}, both required (the runtime
// clamps further to the robot's limits).
struct TeleopArgs {
  double v_mps = 0;
  double omega_radps = 0;
};
TeleopArgs teleop_args(const nlohmann::json& args);

// runs/{id}/pause|resume|stop over the WebSocket: {"run_id"?: positive integer}.
std::optional<std::int64_t> run_id_arg(const nlohmann::json& args);

}  // namespace magnav::api

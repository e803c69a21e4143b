#include "server/api/command_args.h"

#include <cmath>

namespace magnav::api {

using nlohmann::json;

void check_fields(const json& object, std::initializer_list<const char*> allowed) {
  for (const auto& [k, v] : object.items()) {
    bool ok = false;
    for (const char* a : allowed) ok |= k == a;
    if (!ok) throw ApiError(422, "unknown field '" + k + "'");
  }
}

std::optional<std::string> opt_string(const json& j, const char* key) {
  auto it = j.find(key);
  if (it == j.end() || it->is_null()) return std::nullopt;
  if (!it->is_string()) throw ApiError(422, std::string(key) + " must be a string");
  return it->get<std::string>();
}

std::optional<bool> opt_bool(const json& j, const char* key) {
  auto it = j.find(key);
  if (it == j.end() || it->is_null()) return std::nullopt;
  if (!it->is_boolean()) throw ApiError(422, std::string(key) + " must be true or false");
  return it->get<bool>();
}

std::optional<double> opt_number(const json& j, const char* key, double min, double max) {
  auto it = j.find(key);
  if (it == j.end() || it->is_null()) return std::nullopt;
  if (!it->is_number()) throw ApiError(422, std::string(key) + " must be a number");
  const double v = it->get<double>();
  if (!std::isfinite(v) || v < min || v > max)
    throw ApiError(422, std::string(key) + " must be in [" + std::to_string(min) + ", " + std::to_string(max) + "]");
  return v;
}

std::optional<std::int64_t> opt_integer(const json& j, const char* key, std::int64_t min, std::int64_t max) {
  auto it = j.find(key);
  if (it == j.end() || it->is_null()) return std::nullopt;
  if (!it->is_number_integer() && !it->is_number_unsigned())
    throw ApiError(422, std::string(key) + " must be an integer");
  const auto v = it->get<std::int64_t>();
  if (v < min || v > max)
    throw ApiError(422, std::string(key) + " must be in [" + std::to_string(min) + ", " + std::to_string(max) + "]");
  return v;
}

runtime::Mission release_target(const json& args) {
  const std::string to = opt_string(args, "to").value_or("idle");
  if (to == "idle") return runtime::Mission::kIdle;
  if (to == "paused") return runtime::Mission::kPaused;
  throw ApiError(422, "to must be \"idle\" or \"paused\"");
}

TeleopArgs teleop_args(const json& args) {
  const auto v = opt_number(args, "v_mps", -5.0, 5.0);
  const auto w = opt_number(args, "omega_radps", -10.0, 10.0);
  if (!v || !w) throw ApiError(422, "v_mps and omega_radps are required");
  return {*v, *w};
}

std::optional<std::int64_t> run_id_arg(const json& args) { return opt_integer(args, "run_id", 1, INT64_MAX); }

}  // namespace magnav::api

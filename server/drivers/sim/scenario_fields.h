#pragma once
// Internal to the scenario loader (scenario*.cc): the field readers shared by its files.
#include <cstddef>
#include <utility>
#include <vector>

#include "server/drivers/sim/json_reader.h"
#include "server/drivers/sim/scenario.h"

namespace magnav::sim {

Vec2 to_vec(const std::pair<double, double>& p);
// The points under key, each coordinate within +-1e6 m.
std::vector<Vec2> read_points(json::Reader& r, const char* key, std::size_t min_count);
// The optional "days" list (empty: every day).
std::vector<int> read_days(json::Reader& r);
// Three numbers under key, each within +-bound.
Vec3 read_vec3(json::Reader& r, const char* key, double bound);
// The "world" object (scenario_world.cc).
void read_world(json::Reader w, Scenario& s);

}  // namespace magnav::sim

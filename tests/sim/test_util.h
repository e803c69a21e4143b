#pragma once
#include <memory>
#include <string>

#include "server/drivers/sim/scenario.h"
#include "server/drivers/sim/simulator.h"

namespace magnav::sim::testing {

// A minimal scenario: straight 20 m path along +x, optional extra world/pedestrian JSON.
inline std::string tiny_scenario(const std::string& world_extra = "",
                                 const std::string& magnetics_extra = "",
                                 const std::string& top_extra = "") {
  return std::string(R"({
  "name": "tiny",
  "days": [{"day": 0}, {"day": 1}],
  "world": {)") + world_extra + R"(},
  "magnetics": {"earth_field_gauss": [0.0, 0.3, -0.35])" +
         (magnetics_extra.empty() ? "" : ", " + magnetics_extra) + R"(},
  "desired_path": [[0, 0], [20, 0]])" +
         (top_extra.empty() ? "" : ", " + top_extra) + "\n}";
}

inline std::shared_ptr<const Scenario> parse(const std::string& text) {
  return parse_scenario_text(text, "test.json");
}

}  // namespace magnav::sim::testing

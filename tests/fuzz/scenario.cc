// libFuzzer target: scenario files from text (server/drivers/sim/scenario.h, parse_scenario_text).
// Contract: the only refusal is ScenarioError, naming the source ("<fuzz>"); a scenario that
// loads has its teach and repeat days listed, a desired path of >= 2 finite points, and every
// bicycle group yields a bounded set of finite bicycles on every day (what the simulator does
// with it first).
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>

#include "server/drivers/sim/scenario.h"
#include "tests/fuzz/fuzz_check.h"

using magnav::fuzz::starts_with;
namespace sim = magnav::sim;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  std::shared_ptr<const sim::Scenario> s;
  try {
    s = sim::parse_scenario_text(text, "<fuzz>");
  } catch (const sim::ScenarioError& e) {
    FUZZ_CHECK(starts_with(e.what(), "<fuzz>"), e.what());
    return 0;
  }
  FUZZ_CHECK(s != nullptr, "null scenario");
  FUZZ_CHECK(s->find_day(s->teach_day) && s->find_day(s->repeat_day), "teach/repeat day not listed");
  FUZZ_CHECK(s->desired_path.size() >= 2, "desired path too short");
  for (const auto& p : s->desired_path) FUZZ_CHECK(p.allFinite(), "desired path point not finite");
  for (const auto& g : s->bicycle_groups) {
    for (const auto& d : s->days) {
      const auto bikes = sim::bicycles_on_day(g, d.day);
      for (const auto& b : bikes)
        FUZZ_CHECK(b.center.allFinite() && std::isfinite(b.heading_rad), g.name + ": bicycle not finite");
    }
  }
  return 0;
}

// libFuzzer target: route log v1 parsing (server/drivers/replay/route_log.h).
// Contract: never throws; a refusal names the source ("<fuzz>:"); a log that parses has at least
// one row, every row's mandatory values finite, gl/gr absent or >= 0, time strictly increasing,
// travel not decreasing by more than the tolerance, and line numbers increasing.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

#include "server/drivers/replay/route_log.h"
#include "tests/fuzz/fuzz_check.h"

using magnav::fuzz::starts_with;
namespace replay = magnav::replay;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  const auto r = replay::parse_route_log_text(text, "<fuzz>");
  if (!r) {
    FUZZ_CHECK(starts_with(r.error(), "<fuzz>:"), r.error());
    return 0;
  }
  FUZZ_CHECK(r.error().empty(), r.error());
  const auto& rows = r->rows;
  FUZZ_CHECK(!rows.empty(), "no rows");
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const auto& row = rows[i];
    const std::string at = "row " + std::to_string(i) + " (line " + std::to_string(row.line) + ")";
    for (double v : {row.t_s, row.odom_m, row.heading_rad, row.bz_gauss, row.theta_y_rad})
      FUZZ_CHECK(std::isfinite(v), at + ": a mandatory value is not finite");
    FUZZ_CHECK(std::isnan(row.gl_m) || (std::isfinite(row.gl_m) && row.gl_m >= 0), at + ": gl_m");
    FUZZ_CHECK(std::isnan(row.gr_m) || (std::isfinite(row.gr_m) && row.gr_m >= 0), at + ": gr_m");
    FUZZ_CHECK(std::isnan(row.truth_along_m) || std::isfinite(row.truth_along_m), at + ": truth");
    if (i > 0) {
      const auto& prev = rows[i - 1];
      FUZZ_CHECK(row.line > prev.line, at + ": line numbers do not increase");
      FUZZ_CHECK(row.t_s > prev.t_s, at + ": time does not increase");
      FUZZ_CHECK(row.odom_m >= prev.odom_m - replay::kRouteLogTravelToleranceMeters,
                 at + ": travel decreases");
    }
  }
  return 0;
}

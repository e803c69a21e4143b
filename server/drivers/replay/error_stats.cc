#include "server/drivers/replay/error_stats.h"

#include <algorithm>
#include <cmath>

namespace magnav::replay {

double quantile_sorted(const std::vector<double>& sorted, double q) {
  if (sorted.empty()) return nav::kNaN;
  const double pos = std::clamp(q, 0.0, 1.0) * static_cast<double>(sorted.size() - 1);
  const auto lo = static_cast<std::size_t>(std::floor(pos));
  const std::size_t hi = std::min(lo + 1, sorted.size() - 1);
  const double frac = pos - static_cast<double>(lo);
  return sorted[lo] + frac * (sorted[hi] - sorted[lo]);
}

ErrorStats summarize_abs(const std::vector<double>& errors) {
  std::vector<double> a;
  a.reserve(errors.size());
  for (double e : errors) {
    if (std::isfinite(e)) a.push_back(std::fabs(e));
  }
  ErrorStats s;
  s.count = a.size();
  if (a.empty()) return s;
  std::sort(a.begin(), a.end());
  s.median = quantile_sorted(a, 0.5);
  s.p90 = quantile_sorted(a, 0.9);
  s.max = a.back();
  double sum = 0.0;
  for (double v : a) sum += v;
  s.mean = sum / static_cast<double>(a.size());
  return s;
}

}  // namespace magnav::replay

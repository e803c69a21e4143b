#pragma once
// Summary figures of a set of absolute errors.
#include <cstddef>
#include <vector>

#include "nav/types.h"

namespace magnav::replay {

struct ErrorStats {
  std::size_t count = 0;
  double median = nav::kNaN;  // of |error|
  double p90 = nav::kNaN;     // 90th percentile of |error| (linear between order statistics)
  double max = nav::kNaN;
  double mean = nav::kNaN;
};

// Non-finite values are ignored; the sign is dropped (|error|).
ErrorStats summarize_abs(const std::vector<double>& errors);
// q in [0, 1], linear interpolation between order statistics of sorted (ascending) values.
double quantile_sorted(const std::vector<double>& sorted, double q);

}  // namespace magnav::replay

#include "server/drivers/replay/error_stats.h"

#include <cmath>

#include <gtest/gtest.h>

namespace magnav::replay {
namespace {

TEST(ErrorStats, MedianP90MaxOfAbsoluteValues) {
  const ErrorStats s = summarize_abs({-1, 2, -3, 4, 5, 6, -7, 8, 9, 10, nav::kNaN});
  EXPECT_EQ(s.count, 10u);
  EXPECT_DOUBLE_EQ(s.median, 5.5);
  EXPECT_DOUBLE_EQ(s.p90, 9.1);
  EXPECT_DOUBLE_EQ(s.max, 10.0);
  EXPECT_DOUBLE_EQ(s.mean, 5.5);
  const ErrorStats empty = summarize_abs({});
  EXPECT_EQ(empty.count, 0u);
  EXPECT_TRUE(std::isnan(empty.median));
}

}  // namespace
}  // namespace magnav::replay

#include "server/drivers/replay/route_log.h"

#include <cmath>
#include <string>

#include <gtest/gtest.h>

namespace magnav::replay {
namespace {

const std::string kHead =
    "# magnav route log v1; test\n"
    "t_s,odom_m,heading_rad,bz_gauss,theta_y_rad,gl_m,gr_m,truth_along_m\n";

TEST(RouteLog, ParsesRowsWithAbsentValues) {
  const auto r = parse_route_log_text(kHead +
                                      "0.0,0.0,0.1,-0.5,-2.4,,,0.0\n"
                                      "0.1,0.05,0.1,-0.51,-2.41,1.5,2.25,\r\n"
                                      "\n"
                                      "0.2,0.10,0.1,-0.52,-2.42,,0.5,0.1\n");
  ASSERT_TRUE(r) << r.error();
  ASSERT_EQ(r->rows.size(), 3u);
  EXPECT_EQ(r->comment, "magnav route log v1; test");
  EXPECT_TRUE(std::isnan(r->rows[0].gl_m));
  EXPECT_DOUBLE_EQ(r->rows[1].gl_m, 1.5);
  EXPECT_DOUBLE_EQ(r->rows[1].gr_m, 2.25);
  EXPECT_TRUE(std::isnan(r->rows[1].truth_along_m));
  EXPECT_EQ(r->rows[2].line, 6);
  EXPECT_DOUBLE_EQ(r->rows[2].bz_gauss, -0.52);
  EXPECT_TRUE(r->has_truth());
}

struct BadCase {
  const char* name;
  std::string body;
  const char* expected;  // substring of the error
};

TEST(RouteLog, BadInputIsAnErrorNamingTheLine) {
  const BadCase cases[] = {
      {"missing column", "0.0,0.0,0.1,-0.5,-2.4,,\n", "x.csv:3: expected 8 columns, got 7"},
      {"extra column", "0.0,0.0,0.1,-0.5,-2.4,,,,\n", "x.csv:3: expected 8 columns, got 9"},
      {"garbage", "0.0,0.0,0.1,-0.5,-2.4,,,0\nhello world\n", "x.csv:4: expected 8 columns"},
      {"not a number", "0.0,0.0,0.1,abc,-2.4,,,\n", "x.csv:3: column 'bz_gauss': not a finite"},
      {"trailing junk", "0.0,0.0,0.1,-0.5x,-2.4,,,\n", "x.csv:3: column 'bz_gauss'"},
      {"nan", "0.0,0.0,nan,-0.5,-2.4,,,\n", "x.csv:3: column 'heading_rad'"},
      {"inf", "0.0,0.0,0.1,-0.5,-2.4,inf,,\n", "x.csv:3: column 'gl_m'"},
      {"empty required", "0.0,,0.1,-0.5,-2.4,,,\n", "x.csv:3: column 'odom_m' is empty"},
      {"time backwards", "0.0,0.0,0.1,-0.5,-2.4,,,\n0.2,0.1,0.1,-0.5,-2.4,,,\n"
                         "0.1,0.2,0.1,-0.5,-2.4,,,\n", "x.csv:5: time does not increase"},
      {"time repeated", "0.0,0.0,0.1,-0.5,-2.4,,,\n0.0,0.1,0.1,-0.5,-2.4,,,\n",
       "x.csv:4: time does not increase"},
      {"travel backwards", "0.0,0.5,0.1,-0.5,-2.4,,,\n0.1,0.4,0.1,-0.5,-2.4,,,\n",
       "x.csv:4: odom_m decreases"},
      {"negative lateral", "0.0,0.0,0.1,-0.5,-2.4,-1,,\n", "x.csv:3: lateral distance"},
      {"binary", std::string("\x01\x02\xff,\x00,", 7) + "\n", "x.csv:3: expected 8 columns"},
  };
  for (const auto& c : cases) {
    const auto r = parse_route_log_text(kHead + c.body, "x.csv");
    ASSERT_FALSE(r) << c.name;
    EXPECT_NE(r.error().find(c.expected), std::string::npos) << c.name << ": " << r.error();
  }
}

TEST(RouteLog, HeaderAndMagicAreChecked) {
  auto r = parse_route_log_text("t_s,odom_m\n", "a.csv");
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().find("a.csv:1: expected the comment line"), std::string::npos) << r.error();
  r = parse_route_log_text("# magnav route log v1\nt_s,odom,heading_rad\n", "a.csv");
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().find("a.csv:2: expected the header"), std::string::npos) << r.error();
  r = parse_route_log_text(kHead, "a.csv");
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().find("a.csv: no samples"), std::string::npos) << r.error();
  r = parse_route_log_text("", "a.csv");
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().find("a.csv: empty"), std::string::npos) << r.error();
  EXPECT_FALSE(load_route_log("/nonexistent/route.csv"));
}

}  // namespace
}  // namespace magnav::replay

#include "db/route_file.h"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "db/checksum.h"
#include "db/error.h"
#include "tests/db/import_error.h"
#include "tests/db/test_util.h"

namespace magnav::db {
namespace {

using nlohmann::json;
using testing::make_route;

constexpr RouteFormat kFormats[] = {RouteFormat::kJson, RouteFormat::kCsv, RouteFormat::kGeoJson};

RouteDocument doc_of(std::size_t n, std::uint32_t seed) {
  return RouteDocument{"campus", "line1\nline2, \"q\"", make_route(n, seed), std::nullopt};
}

using testing::import_error;

TEST(RouteFile, RoundTripOfEveryFormatIsBitExact) {
  for (RouteFormat f : kFormats) {
    SCOPED_TRACE(std::string(to_string(f)));
    for (std::size_t n : {2u, 7u, 1000u}) {
      const RouteDocument doc = doc_of(n, static_cast<std::uint32_t>(n));
      const RouteDocument back = import_route(export_route(doc, f), f);
      EXPECT_EQ(back.name, doc.name);
      EXPECT_EQ(back.description, doc.description);
      EXPECT_TRUE(testing::same_nodes(back.map, doc.map));
      EXPECT_EQ(back.checksum, route_checksum(doc.map));
    }
  }
}

TEST(RouteFile, ExtremeDoublesSurvive) {
  std::vector<nav::RouteNode> nodes = make_route(4, 1).nodes();
  nodes[1].bz_gauss = 5e-324;  // denormal
  nodes[2].theta_rad = -3.141592653589793;
  nodes[3].x_m = 1.0000000000000002;
  nodes[3].gl_m = 1e300;
  const RouteDocument doc{"x", "", nav::RouteMap(nodes), std::nullopt};
  for (RouteFormat f : kFormats) {
    EXPECT_TRUE(testing::same_nodes(import_route(export_route(doc, f), f).map, doc.map))
        << to_string(f);
  }
}

TEST(RouteFile, FormatNames) {
  EXPECT_EQ(parse_route_format("geojson"), RouteFormat::kGeoJson);
  EXPECT_THROW(parse_route_format("xml"), DbError);
}

TEST(RouteFile, TruncatedFilesAreRefused) {
  for (RouteFormat f : kFormats) {
    SCOPED_TRACE(std::string(to_string(f)));
    const std::string full = export_route(doc_of(50, 1), f);
    for (double frac : {0.0, 0.1, 0.5, 0.77, 0.99}) {
      const std::string cut = full.substr(0, static_cast<std::size_t>(frac * full.size()));
      EXPECT_FALSE(import_error(cut, f).empty()) << "cut at " << cut.size();
    }
  }
  // A CSV cut exactly at a row boundary is caught by node_count and the checksum.
  const std::string csv = export_route(doc_of(50, 1), RouteFormat::kCsv);
  const std::string rows = csv.substr(0, csv.rfind('\n', csv.size() - 2) + 1);
  EXPECT_HAS(import_error(rows, RouteFormat::kCsv), "node_count");
  EXPECT_HAS(import_error(csv.substr(0, csv.find("\n0,")), RouteFormat::kCsv), "0 nodes");
}

TEST(RouteFile, CsvErrorsNameTheLineAndField) {
  const std::string csv = export_route(doc_of(10, 1), RouteFormat::kCsv);
  auto replace_row = [&](int node, const std::string& row) {
    const std::string key = "\n" + std::to_string(node) + ",";
    const std::size_t at = csv.find(key) + 1;
    return csv.substr(0, at) + row + csv.substr(csv.find('\n', at));
  };
  // Line numbers: 7 comment lines, the header on line 8, node k on line 9 + k.
  EXPECT_HAS(import_error(replace_row(3, "3,0.3,x,0,0,,,0,0"), RouteFormat::kCsv),
             "line 12, theta_rad: not a number");
  EXPECT_HAS(import_error(replace_row(3, "3,0.3,0,0,0,nan,,0,0"), RouteFormat::kCsv),
             "line 12, gl_m: not a finite number");
  EXPECT_HAS(import_error(replace_row(3, "3,0.3,0,NaN,0,,,0,0"), RouteFormat::kCsv),
             "line 12, bz_gauss: not a finite number");
  EXPECT_HAS(import_error(replace_row(3, "3,0.3,0,0,0,,,0"), RouteFormat::kCsv),
             "line 12: 8 fields, expected 9");
  EXPECT_HAS(import_error(replace_row(3, "2,0.3,0,0,0,,,0,0"), RouteFormat::kCsv),
             "line 12, index: duplicate index 2");
  EXPECT_HAS(import_error(replace_row(3, "3,0.1,0,0,0,,,0,0"), RouteFormat::kCsv),
             "line 12, d_m: 0.1 is not greater than the previous");
  EXPECT_HAS(import_error(replace_row(3, "3,0.35,0,0,0,,,0,0"), RouteFormat::kCsv),
             "line 12, d_m: 0.35, expected 0.3");
  EXPECT_HAS(import_error(replace_row(3, "3,0.3,0,0,0,-1,,0,0"), RouteFormat::kCsv),
             "line 12, gl_m: must be >= 0");
  EXPECT_HAS(import_error(replace_row(3, "3,0.3,0,0,,,,0,0"), RouteFormat::kCsv),
             "line 12, theta_y_rad: empty");
  std::string wrong_header = csv;
  wrong_header.replace(wrong_header.find("index,d_m"), 9, "index,d_x");
  EXPECT_HAS(import_error(wrong_header, RouteFormat::kCsv), "line 8: expected the header");
  std::string unknown = "# colour: \"red\"\n" + csv;
  EXPECT_HAS(import_error(unknown, RouteFormat::kCsv), "line 1, colour: unknown key");
  // An edited value with a stale checksum.
  EXPECT_HAS(import_error(replace_row(3, "3,0.3,0,0,0,,,0,0"), RouteFormat::kCsv), "checksum");
}

// Found by tests/fuzz (route_csv): a metadata number past the double range made nlohmann throw
// out_of_range through import_route instead of DbError(kInvalidArgument).
TEST(RouteFile, CsvMetadataNumberOverflowIsAnImportError) {
  std::string csv = export_route(doc_of(10, 1), RouteFormat::kCsv);
  csv.replace(csv.find("# node_count: 10"), 16, "# node_count: 1e999");
  EXPECT_HAS(import_error(csv, RouteFormat::kCsv), "line 6, node_count: not a JSON value: 1e999");
  csv = "# spacing_m: -1e400\n" + export_route(doc_of(3, 1), RouteFormat::kCsv);
  EXPECT_HAS(import_error(csv, RouteFormat::kCsv), "line 1, spacing_m: not a JSON value");
}

TEST(RouteFile, JsonErrorsNameTheField) {
  const json good = json::parse(export_route(doc_of(10, 1), RouteFormat::kJson));
  auto with = [&](auto&& edit) {
    json j = good;
    j.erase("checksum");
    edit(j);
    return import_error(j.dump(), RouteFormat::kJson);
  };
  EXPECT_HAS(with([](json& j) { j["nodes"][4]["bz_gauss"] = "0.3"; }),
             "nodes[4].bz_gauss: expected a number, got string");
  EXPECT_HAS(with([](json& j) { j["nodes"][4]["gl_m"] = true; }), "nodes[4].gl_m: expected a number");
  EXPECT_HAS(with([](json& j) { j["nodes"][4].erase("x_m"); }), "nodes[4].x_m: missing");
  EXPECT_HAS(with([](json& j) { j["nodes"][4]["extra"] = 1; }), "nodes[4].extra: unknown key");
  EXPECT_HAS(with([](json& j) { j["nodes"][4]["index"] = 3; }), "nodes[4], index: duplicate index 3");
  EXPECT_HAS(with([](json& j) { j["nodes"][4]["index"] = 4.5; }), "nodes[4].index: expected an integer");
  EXPECT_HAS(with([](json& j) { j["nodes"][4]["d_m"] = 0.2; }), "nodes[4], d_m: 0.2 is not greater");
  EXPECT_HAS(with([](json& j) { j["nodes"] = json::array(); j.erase("node_count"); }), "0 nodes");
  EXPECT_HAS(with([](json& j) { j["nodes"] = "none"; }), "nodes: expected an array");
  EXPECT_HAS(with([](json& j) { j["spacing_m"] = -0.1; }), "spacing_m");
  EXPECT_HAS(with([](json& j) { j["format_version"] = 2; }), "format_version");
  EXPECT_HAS(with([](json& j) { j["node_count"] = 11; }), "node_count");
  // NaN is not JSON: a syntax error with the line.
  std::string text = good.dump(1);
  text.replace(text.find("\"bz_gauss\": ") + 12, 1, "NaN,0");
  EXPECT_HAS(import_error(text, RouteFormat::kJson), "JSON syntax");
  EXPECT_HAS(import_error(text, RouteFormat::kJson), "line");
  EXPECT_HAS(import_error("[1, 2]", RouteFormat::kJson), "not a JSON object");
  json overflow = good;
  overflow.erase("checksum");
  std::string big = overflow.dump();
  const std::size_t value = big.find("\"theta_rad\":") + 12;
  big.replace(value, big.find(',', value) - value, "1e999");  // overflows a double
  EXPECT_HAS(import_error(big, RouteFormat::kJson), "1e999");
}

TEST(RouteFile, GeoJsonErrorsNameTheField) {
  const json good = json::parse(export_route(doc_of(10, 1), RouteFormat::kGeoJson));
  auto with = [&](auto&& edit) {
    json j = good;
    j["features"][0]["properties"].erase("checksum");
    edit(j["features"][0]);
    return import_error(j.dump(), RouteFormat::kGeoJson);
  };
  EXPECT_HAS(with([](json& f) { f["geometry"]["type"] = "Point"; }), "LineString");
  EXPECT_HAS(with([](json& f) { f["properties"]["bz_gauss"][2] = nullptr; }),
             "properties.bz_gauss[2]: expected a number, got null");
  EXPECT_HAS(with([](json& f) { f["properties"]["d_m"].erase(9); }),
             "properties.d_m: 9 values, but coordinates holds 10");
  EXPECT_HAS(with([](json& f) { f["geometry"]["coordinates"][3] = json::array({1}); }),
             "coordinates[3]: expected [x_m, y_m]");
  EXPECT_HAS(with([](json& f) { f["properties"]["index"][5] = 4; }), "duplicate index 4");
  EXPECT_HAS(with([](json& f) { f["properties"]["d_m"][5] = 0.3; }), "is not greater");
  EXPECT_HAS(with([](json& f) {
               f["geometry"]["coordinates"] = json::array();
               f["properties"].erase("node_count");
               for (const char* k : {"index", "d_m", "theta_rad", "bz_gauss", "theta_y_rad", "gl_m", "gr_m"}) {
                 f["properties"][k] = json::array();
               }
             }),
             "0 nodes");
  json two = good;
  two["features"].push_back(two["features"][0]);
  EXPECT_HAS(import_error(two.dump(), RouteFormat::kGeoJson), "exactly one Feature");
  // A bare Feature is accepted too.
  EXPECT_NO_THROW(import_route(good["features"][0].dump(), RouteFormat::kGeoJson));
}

TEST(RouteFile, OneNodeIsTooFew) {
  std::vector<nav::RouteNode> nodes = make_route(2, 1).nodes();
  nodes.pop_back();
  const RouteDocument doc{"x", "", nav::RouteMap(nodes), std::nullopt};
  for (RouteFormat f : kFormats) EXPECT_HAS(import_error(export_route(doc, f), f), "1 node");
}

}  // namespace
}  // namespace magnav::db

namespace magnav::db {
namespace {

// The checksum's definition is frozen: every stored version depends on it. This value was
// computed independently (a few lines of Python over the documented canonical bytes).
TEST(Checksum, DefinitionIsFrozen) {
  const nav::RouteMap map({{0.0, 0.0, 0.35, 0.0, nav::kNaN, 1.5, 0.0, -0.0},
                           {0.1, 0.1, 0.36, 0.1, 2.0, nav::kNaN, 0.1, 0.0}},
                          0.1);
  EXPECT_EQ(route_checksum(map), "fnv1a64:725cc91997e066f9");
  std::vector<nav::RouteNode> other = map.nodes();
  other[1].bz_gauss = std::nextafter(0.36, 1.0);  // one ulp
  EXPECT_NE(route_checksum(nav::RouteMap(other, 0.1)), route_checksum(map));
  EXPECT_NE(route_checksum(nav::RouteMap(map.nodes(), 0.2)), route_checksum(map));
}

}  // namespace
}  // namespace magnav::db

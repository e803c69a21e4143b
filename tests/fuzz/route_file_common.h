#pragma once
// One route-file fuzz step (route_json.cc, route_csv.cc, route_geojson.cc): import the bytes in
// one format. Contract: the only refusal is DbError(kInvalidArgument) with a message; a file that
// imports is a valid map (RouteMap::validate) within the node limit, and exporting it in every
// format and importing that again gives the same nodes: the same checksum, node count, name and
// description (export -> import is exact, db/route_file.h).
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

#include "db/checksum.h"
#include "db/error.h"
#include "db/route_file.h"
#include "tests/fuzz/fuzz_check.h"

namespace magnav::fuzz {

inline int route_file_one_input(const std::uint8_t* data, std::size_t size, db::RouteFormat format) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  db::RouteDocument doc;
  try {
    doc = db::import_route(text, format);
  } catch (const db::DbError& e) {
    FUZZ_CHECK(e.code() == db::DbErrorCode::kInvalidArgument, e.what());
    FUZZ_CHECK(std::string_view(e.what()).size() > 0, "empty error message");
    return 0;
  }
  FUZZ_CHECK(!doc.map.validate().has_value(), *doc.map.validate());
  FUZZ_CHECK(doc.map.size() >= 2 && doc.map.size() <= db::kMaxRouteNodes,
             std::to_string(doc.map.size()) + " nodes");
  const std::string sum = db::route_checksum(doc.map);
  if (doc.checksum) FUZZ_CHECK(*doc.checksum == sum, *doc.checksum + " declared, " + sum + " computed");
  for (db::RouteFormat out : {db::RouteFormat::kJson, db::RouteFormat::kCsv, db::RouteFormat::kGeoJson}) {
    const std::string file = db::export_route(doc, out);
    db::RouteDocument again;
    try {
      again = db::import_route(file, out);
    } catch (const db::DbError& e) {
      contract_broken(__FILE__, __LINE__, "an exported route re-imports",
                      std::string(db::to_string(out)) + ": " + e.what());
    }
    const std::string sum2 = db::route_checksum(again.map);
    FUZZ_CHECK(sum2 == sum, std::string(db::to_string(out)) + ": " + sum + " -> " + sum2);
    FUZZ_CHECK(again.map.size() == doc.map.size(), std::string(db::to_string(out)) + ": node count");
    FUZZ_CHECK(again.name == doc.name, std::string(db::to_string(out)) + ": name '" + doc.name + "' -> '" + again.name + "'");
    FUZZ_CHECK(again.description == doc.description, std::string(db::to_string(out)) + ": description");
  }
  return 0;
}

}  // namespace magnav::fuzz

#include "db/route_file.h"

#include <charconv>
#include <cmath>
#include <cstdint>
#include <functional>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <vector>

#include "db/checksum.h"
#include "db/error.h"
#include "db/route_file_meta.h"
#include "nav/types.h"

namespace magnav::db {

namespace {

using nlohmann::json;
using nav::RouteNode;

constexpr const char* kFormatName = "magnav-route";
constexpr int kFormatVersion = 1;
constexpr const char* kCsvHeader = "index,d_m,theta_rad,bz_gauss,theta_y_rad,gl_m,gr_m,x_m,y_m";
constexpr const char* kGeoJsonFrame =
    "teach-run odometry frame, metres, x east y north (not WGS84 longitude/latitude)";

[[noreturn]] void bad(const std::string& what) {
  throw DbError(DbErrorCode::kInvalidArgument, what);
}

std::string fmt(double v) {
  char buf[64];
  auto r = std::to_chars(buf, buf + sizeof(buf), v);
  return std::string(buf, r.ptr);
}

// Checks what every format shares; where(i) names node i's place in the file.
void check_nodes(const std::vector<RouteNode>& nodes, double spacing_m,
                 const std::function<std::string(std::size_t)>& where) {
  if (!std::isfinite(spacing_m) || !(spacing_m > 0.0)) {
    bad("spacing_m must be a finite number > 0, is " + fmt(spacing_m));
  }
  if (nodes.empty()) bad("the route has 0 nodes (at least 2 needed)");
  if (nodes.size() < 2) bad("the route has 1 node (at least 2 needed)");
  if (nodes.size() > kMaxRouteNodes) {
    bad("the route has more than " + std::to_string(kMaxRouteNodes) + " nodes (the limit)");
  }
  for (std::size_t i = 0; i < nodes.size(); ++i) {
    const RouteNode& n = nodes[i];
    const auto field = [&](const char* name) { return where(i) + ", " + name + ": "; };
    const std::pair<const char*, double> finite[] = {
        {"d_m", n.d_m},         {"theta_rad", n.theta_rad}, {"bz_gauss", n.bz_gauss},
        {"theta_y_rad", n.theta_y_rad}, {"x_m", n.x_m},     {"y_m", n.y_m}};
    for (const auto& [name, v] : finite) {
      if (!std::isfinite(v)) bad(field(name) + "not a finite number");
    }
    if (std::isinf(n.gl_m) || (std::isfinite(n.gl_m) && n.gl_m < 0.0)) {
      bad(field("gl_m") + "must be >= 0 or absent");
    }
    if (std::isinf(n.gr_m) || (std::isfinite(n.gr_m) && n.gr_m < 0.0)) {
      bad(field("gr_m") + "must be >= 0 or absent");
    }
    if (i > 0 && !(n.d_m > nodes[i - 1].d_m)) {
      bad(field("d_m") + fmt(n.d_m) + " is not greater than the previous node's " +
          fmt(nodes[i - 1].d_m) + " (d must increase)");
    }
    const double expected = static_cast<double>(i) * spacing_m;
    if (std::abs(n.d_m - expected) > 1e-6) {
      bad(field("d_m") + fmt(n.d_m) + ", expected " + fmt(expected) + " (node " +
          std::to_string(i) + " at spacing " + fmt(spacing_m) + " m from d = 0)");
    }
  }
}

RouteDocument finish(std::string name, std::string description, std::vector<RouteNode> nodes,
                     double spacing_m, std::optional<std::string> checksum,
                     const std::function<std::string(std::size_t)>& where) {
  check_nodes(nodes, spacing_m, where);
  RouteDocument doc{std::move(name), std::move(description),
                    nav::RouteMap(std::move(nodes), spacing_m), std::nullopt};
  if (auto why = doc.map.validate()) bad("invalid route: " + *why);
  const std::string actual = route_checksum(doc.map);
  if (checksum && *checksum != actual) {
    bad("checksum: the file declares " + *checksum + " but its nodes give " + actual +
        " (truncated or edited file)");
  }
  doc.checksum = actual;
  return doc;
}

void check_index(std::int64_t index, std::size_t position, std::set<std::int64_t>& seen,
                 const std::string& where) {
  if (!seen.insert(index).second) bad(where + ", index: duplicate index " + std::to_string(index));
  if (index != static_cast<std::int64_t>(position)) {
    bad(where + ", index: " + std::to_string(index) + ", expected " + std::to_string(position) +
        " (indices must count 0, 1, 2, ... in order)");
  }
}

// ---- JSON and GeoJSON ------------------------------------------------------------------------

json parse_json(std::string_view text) {
  if (text.size() > kMaxImportBytes) {
    bad("the file is " + std::to_string(text.size()) + " bytes, more than the limit of " +
        std::to_string(kMaxImportBytes) + " bytes (a route holds at most " +
        std::to_string(kMaxRouteNodes) + " nodes)");
  }
  // Bounded work: stop once there are more values than a route at the node limit can hold.
  constexpr std::size_t kMaxValues = kMaxRouteNodes * 12 + kMaxTruePathPoses * 4 + 1000;
  std::size_t values = 0;
  json::parser_callback_t cb = [&values](int, json::parse_event_t event, json&) {
    if (event == json::parse_event_t::value && ++values > kMaxValues) {
      bad("the file holds more than " + std::to_string(kMaxValues) +
          " values: more than the limit of " + std::to_string(kMaxRouteNodes) + " nodes");
    }
    return true;
  };
  try {
    return json::parse(text.begin(), text.end(), cb);
  } catch (const json::exception& e) {  // syntax (with line and column), number overflow
    bad(std::string("JSON syntax: ") + e.what());
  }
}

const json& member(const json& obj, const char* key, const std::string& path) {
  auto it = obj.find(key);
  if (it == obj.end()) bad(path + key + ": missing");
  return *it;
}

double number(const json& v, const std::string& where) {
  if (!v.is_number()) bad(where + ": expected a number, got " + std::string(v.type_name()));
  const double d = v.get<double>();
  if (!std::isfinite(d)) bad(where + ": not a finite number");
  return d;
}

double number_or_null(const json& v, const std::string& where) {
  if (v.is_null()) return nav::kNaN;
  return number(v, where);
}

std::string text_field(const json& obj, const char* key, const std::string& path,
                       bool required) {
  auto it = obj.find(key);
  if (it == obj.end()) {
    if (required) bad(path + key + ": missing");
    return {};
  }
  if (!it->is_string()) bad(path + key + ": expected a string, got " + it->type_name());
  return it->get<std::string>();
}

std::int64_t integer(const json& v, const std::string& where) {
  if (!v.is_number_integer()) bad(where + ": expected an integer, got " + v.dump().substr(0, 40));
  return v.get<std::int64_t>();
}

void check_header(const json& obj, const std::string& path) {
  if (text_field(obj, "format", path, true) != kFormatName) {
    bad(path + "format: expected \"" + kFormatName + "\"");
  }
  const json& version = member(obj, "format_version", path);
  if (!version.is_number_integer() || version.get<std::int64_t>() != kFormatVersion) {
    bad(path + "format_version: expected " + std::to_string(kFormatVersion) + ", got " +
        version.dump());
  }
}

std::optional<std::string> declared_checksum(const json& obj, const std::string& path) {
  if (!obj.contains("checksum")) return std::nullopt;
  return text_field(obj, "checksum", path, true);
}

json null_or(double v) { return std::isnan(v) ? json(nullptr) : json(v); }

std::string export_json(const RouteDocument& doc) {
  json nodes = json::array();
  const auto& ns = doc.map.nodes();
  for (std::size_t i = 0; i < ns.size(); ++i) {
    const RouteNode& n = ns[i];
    nodes.push_back(json{{"index", i},          {"d_m", n.d_m},
                         {"theta_rad", n.theta_rad}, {"bz_gauss", n.bz_gauss},
                         {"theta_y_rad", n.theta_y_rad}, {"gl_m", null_or(n.gl_m)},
                         {"gr_m", null_or(n.gr_m)}, {"x_m", n.x_m},
                         {"y_m", n.y_m}});
  }
  json root{{"format", kFormatName},
            {"format_version", kFormatVersion},
            {"name", doc.name},
            {"description", doc.description},
            {"spacing_m", doc.map.spacing_m()},
            {"node_count", ns.size()},
            {"checksum", route_checksum(doc.map)},
            {"nodes", std::move(nodes)}};
  detail::put_provenance(root, doc);
  return root.dump(1) + "\n";
}

RouteDocument import_json(std::string_view text) {
  const json root = parse_json(text);
  if (!root.is_object()) bad("the file is not a JSON object");
  static const std::set<std::string> kKeys = {"format", "format_version", "name", "description",
      "spacing_m", "node_count", "checksum", "nodes", "scenario", "true_path"};
  for (const auto& [key, value] : root.items()) {
    if (!kKeys.count(key)) bad(key + ": unknown key");
  }
  check_header(root, "");
  const double spacing = number(member(root, "spacing_m", ""), "spacing_m");
  const json& arr = member(root, "nodes", "");
  if (!arr.is_array()) bad(std::string("nodes: expected an array, got ") + arr.type_name());
  if (root.contains("node_count") &&
      integer(root["node_count"], "node_count") != static_cast<std::int64_t>(arr.size())) {
    bad("node_count: " + root["node_count"].dump() + " but nodes holds " +
        std::to_string(arr.size()) + " (truncated file?)");
  }
  if (arr.size() > kMaxRouteNodes) {
    bad("nodes: " + std::to_string(arr.size()) + " nodes, more than the limit of " +
        std::to_string(kMaxRouteNodes));
  }
  static const std::set<std::string> kNodeKeys = {"index", "d_m", "theta_rad", "bz_gauss",
                                                  "theta_y_rad", "gl_m", "gr_m", "x_m", "y_m"};
  std::vector<RouteNode> nodes;
  nodes.reserve(arr.size());
  std::set<std::int64_t> seen;
  for (std::size_t i = 0; i < arr.size(); ++i) {
    const std::string path = "nodes[" + std::to_string(i) + "]";
    const json& o = arr[i];
    if (!o.is_object()) bad(path + ": expected an object, got " + o.type_name());
    for (const auto& [key, value] : o.items()) {
      if (!kNodeKeys.count(key)) bad(path + "." + key + ": unknown key");
    }
    const std::string p = path + ".";
    check_index(integer(member(o, "index", p), p + "index"), i, seen, path);
    RouteNode n;
    n.d_m = number(member(o, "d_m", p), p + "d_m");
    n.theta_rad = number(member(o, "theta_rad", p), p + "theta_rad");
    n.bz_gauss = number(member(o, "bz_gauss", p), p + "bz_gauss");
    n.theta_y_rad = number(member(o, "theta_y_rad", p), p + "theta_y_rad");
    n.gl_m = number_or_null(member(o, "gl_m", p), p + "gl_m");
    n.gr_m = number_or_null(member(o, "gr_m", p), p + "gr_m");
    n.x_m = number(member(o, "x_m", p), p + "x_m");
    n.y_m = number(member(o, "y_m", p), p + "y_m");
    nodes.push_back(n);
  }
  const auto where = [](std::size_t i) { return "nodes[" + std::to_string(i) + "]"; };
  return detail::with_provenance(root, "", finish(text_field(root, "name", "", false),
      text_field(root, "description", "", false), std::move(nodes), spacing,
      declared_checksum(root, ""), where));
}

constexpr const char* kArrays[] = {"d_m", "theta_rad", "bz_gauss", "theta_y_rad", "gl_m", "gr_m"};

std::string export_geojson(const RouteDocument& doc) {
  const auto& ns = doc.map.nodes();
  json coords = json::array();
  json index = json::array();
  std::vector<json> arrays(6, json::array());
  for (std::size_t i = 0; i < ns.size(); ++i) {
    const RouteNode& n = ns[i];
    coords.push_back(json::array({n.x_m, n.y_m}));
    index.push_back(i);
    arrays[0].push_back(n.d_m);
    arrays[1].push_back(n.theta_rad);
    arrays[2].push_back(n.bz_gauss);
    arrays[3].push_back(n.theta_y_rad);
    arrays[4].push_back(null_or(n.gl_m));
    arrays[5].push_back(null_or(n.gr_m));
  }
  json props{{"format", kFormatName},       {"format_version", kFormatVersion},
             {"name", doc.name},            {"description", doc.description},
             {"spacing_m", doc.map.spacing_m()}, {"node_count", ns.size()},
             {"checksum", route_checksum(doc.map)}, {"frame", kGeoJsonFrame},
             {"index", std::move(index)}};
  for (int k = 0; k < 6; ++k) props[kArrays[k]] = std::move(arrays[static_cast<std::size_t>(k)]);
  detail::put_provenance(props, doc);
  json feature{{"type", "Feature"},
               {"geometry", {{"type", "LineString"}, {"coordinates", std::move(coords)}}},
               {"properties", std::move(props)}};
  json root{{"type", "FeatureCollection"}, {"features", json::array({std::move(feature)})}};
  return root.dump() + "\n";
}

RouteDocument import_geojson(std::string_view text) {
  const json root = parse_json(text);
  if (!root.is_object()) bad("the file is not a JSON object");
  const std::string type = text_field(root, "type", "", true);
  const json* feature = &root;
  std::string fp;
  if (type == "FeatureCollection") {
    const json& features = member(root, "features", "");
    if (!features.is_array() || features.size() != 1) {
      bad("features: expected an array of exactly one Feature");
    }
    feature = &features[0];
    fp = "features[0].";
    if (!feature->is_object() || text_field(*feature, "type", fp, true) != "Feature") {
      bad(fp + "type: expected \"Feature\"");
    }
  } else if (type != "Feature") {
    bad("type: expected \"FeatureCollection\" or \"Feature\", got \"" + type + "\"");
  }
  const json& geometry = member(*feature, "geometry", fp);
  const std::string gp = fp + "geometry.";
  if (!geometry.is_object() || text_field(geometry, "type", gp, true) != "LineString") {
    bad(gp + "type: expected \"LineString\"");
  }
  const json& coords = member(geometry, "coordinates", gp);
  if (!coords.is_array()) bad(gp + "coordinates: expected an array");
  const json& props = member(*feature, "properties", fp);
  const std::string pp = fp + "properties.";
  if (!props.is_object()) bad(pp + ": expected an object");
  check_header(props, pp);
  const double spacing = number(member(props, "spacing_m", pp), pp + "spacing_m");
  const std::size_t n = coords.size();
  if (n > kMaxRouteNodes) {
    bad(gp + "coordinates: " + std::to_string(n) + " nodes, more than the limit of " +
        std::to_string(kMaxRouteNodes) + " nodes");
  }
  if (props.contains("node_count") &&
      integer(props["node_count"], pp + "node_count") != static_cast<std::int64_t>(n)) {
    bad(pp + "node_count: " + props["node_count"].dump() + " but coordinates holds " +
        std::to_string(n) + " (truncated file?)");
  }
  auto array = [&](const char* key) -> const json& {
    const json& a = member(props, key, pp);
    if (!a.is_array()) bad(pp + key + ": expected an array");
    if (a.size() != n) {
      bad(pp + key + ": " + std::to_string(a.size()) + " values, but coordinates holds " +
          std::to_string(n));
    }
    return a;
  };
  const json& index = array("index");
  const json* arrays[6];
  for (int k = 0; k < 6; ++k) arrays[k] = &array(kArrays[k]);
  std::vector<RouteNode> nodes(n);
  std::set<std::int64_t> seen;
  for (std::size_t i = 0; i < n; ++i) {
    const std::string is = "[" + std::to_string(i) + "]";
    check_index(integer(index[i], pp + "index" + is), i, seen, pp + "index" + is);
    const json& c = coords[i];
    if (!c.is_array() || c.size() < 2) bad(gp + "coordinates" + is + ": expected [x_m, y_m]");
    RouteNode& node = nodes[i];
    node.x_m = number(c[0], gp + "coordinates" + is + "[0]");
    node.y_m = number(c[1], gp + "coordinates" + is + "[1]");
    const auto at = [&](int k) { return pp + kArrays[k] + is; };
    node.d_m = number((*arrays[0])[i], at(0));
    node.theta_rad = number((*arrays[1])[i], at(1));
    node.bz_gauss = number((*arrays[2])[i], at(2));
    node.theta_y_rad = number((*arrays[3])[i], at(3));
    node.gl_m = number_or_null((*arrays[4])[i], at(4));
    node.gr_m = number_or_null((*arrays[5])[i], at(5));
  }
  const auto where = [pp](std::size_t i) { return pp + "d_m[" + std::to_string(i) + "] (node)"; };
  return detail::with_provenance(props, pp, finish(text_field(props, "name", pp, false),
      text_field(props, "description", pp, false), std::move(nodes), spacing,
      declared_checksum(props, pp), where));
}

// ---- CSV -------------------------------------------------------------------------------------

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r')) {
    s.remove_suffix(1);
  }
  return s;
}

std::string csv_string(const std::string& s) { return json(s).dump(); }

std::string export_csv(const RouteDocument& doc) {
  std::string out;
  out.reserve(doc.map.size() * 120 + 256);
  out += "# format: \"magnav-route\"\n# format_version: 1\n";
  out += "# name: " + csv_string(doc.name) + "\n";
  out += "# description: " + csv_string(doc.description) + "\n";
  out += "# spacing_m: " + fmt(doc.map.spacing_m()) + "\n";
  out += "# node_count: " + std::to_string(doc.map.size()) + "\n";
  out += "# checksum: \"" + route_checksum(doc.map) + "\"\n";
  out += detail::csv_provenance(doc);
  out += kCsvHeader;
  out += '\n';
  const auto& ns = doc.map.nodes();
  for (std::size_t i = 0; i < ns.size(); ++i) {
    const RouteNode& n = ns[i];
    out += std::to_string(i);
    for (double v : {n.d_m, n.theta_rad, n.bz_gauss, n.theta_y_rad, n.gl_m, n.gr_m, n.x_m, n.y_m}) {
      out += ',';
      if (!std::isnan(v)) out += fmt(v);
    }
    out += '\n';
  }
  return out;
}

RouteDocument import_csv(std::string_view text) {
  if (text.size() > kMaxImportBytes) {
    bad("the file is " + std::to_string(text.size()) + " bytes, more than the limit of " +
        std::to_string(kMaxImportBytes) + " bytes (a route holds at most " +
        std::to_string(kMaxRouteNodes) + " nodes)");
  }
  std::string name, description;
  double spacing = nav::RouteMap::kDefaultSpacingMeters;
  std::optional<std::string> checksum;
  std::optional<std::int64_t> node_count;
  bool header_seen = false, format_seen = false;
  detail::CsvProvenance provenance;
  std::vector<RouteNode> nodes;
  std::vector<std::size_t> lines;  // line number of each node
  std::set<std::int64_t> seen;
  std::size_t line_no = 0;
  std::size_t pos = 0;
  static constexpr const char* kColumns[] = {"d_m",  "theta_rad", "bz_gauss", "theta_y_rad",
                                             "gl_m", "gr_m",      "x_m",      "y_m"};
  while (pos < text.size()) {
    const std::size_t end = std::min(text.find('\n', pos), text.size());
    const std::string_view line = trim(text.substr(pos, end - pos));
    pos = end + 1;
    ++line_no;
    const std::string at = "line " + std::to_string(line_no);
    if (line.empty()) {
      if (trim(text.substr(std::min(pos, text.size()))).find_first_not_of("\r\n") !=
          std::string_view::npos) {
        bad(at + ": empty line inside the file");
      }
      continue;
    }
    if (!header_seen) {
      if (line.front() == '#') {
        const std::string_view body = trim(line.substr(1));
        const std::size_t colon = body.find(':');
        if (colon == std::string_view::npos) bad(at + ": expected '# key: value'");
        const std::string key(trim(body.substr(0, colon)));
        const std::string value(trim(body.substr(colon + 1)));
        auto as_json = [&]() {
          try {
            return json::parse(value);
          } catch (const json::exception&) {  // syntax, or a number past the double range
            bad(at + ", " + key + ": not a JSON value: " + value);
          }
        };
        const json v = as_json();
        if (key == "format") {
          if (v != kFormatName) bad(at + ", format: expected \"magnav-route\"");
          format_seen = true;
        } else if (key == "format_version") {
          if (v != kFormatVersion) bad(at + ", format_version: expected 1");
        } else if (key == "name" || key == "description" || key == "checksum") {
          if (!v.is_string()) bad(at + ", " + key + ": expected a quoted string");
          if (key == "name") name = v.get<std::string>();
          if (key == "description") description = v.get<std::string>();
          if (key == "checksum") checksum = v.get<std::string>();
        } else if (key == "spacing_m") {
          spacing = number(v, at + ", spacing_m");
        } else if (key == "node_count") {
          node_count = integer(v, at + ", node_count");
        } else if (!provenance.read(key, v, at)) {
          bad(at + ", " + key + ": unknown key");
        }
        continue;
      }
      if (line != kCsvHeader) {
        bad(at + ": expected the header '" + std::string(kCsvHeader) + "', got '" +
            std::string(line.substr(0, 100)) + "'");
      }
      if (!format_seen) bad(at + ": missing '# format: \"magnav-route\"' before the header");
      header_seen = true;
      continue;
    }
    if (nodes.size() >= kMaxRouteNodes) {
      bad(at + ": more than " + std::to_string(kMaxRouteNodes) + " nodes (the limit)");
    }
    std::string_view fields[9];
    std::size_t count = 0;
    std::size_t start = 0;
    for (;;) {
      const std::size_t comma = line.find(',', start);
      if (count < 9) fields[count] = trim(line.substr(start, comma - start));
      ++count;
      if (comma == std::string_view::npos) break;
      start = comma + 1;
    }
    if (count != 9) {
      bad(at + ": " + std::to_string(count) + " fields, expected 9 (" + kCsvHeader + ")");
    }
    std::int64_t index = 0;
    {
      const auto f = fields[0];
      auto r = std::from_chars(f.data(), f.data() + f.size(), index);
      if (r.ec != std::errc() || r.ptr != f.data() + f.size()) {
        bad(at + ", index: not an integer: '" + std::string(f) + "'");
      }
    }
    check_index(index, nodes.size(), seen, at);
    double v[8];
    for (int k = 0; k < 8; ++k) {
      const std::string_view f = fields[k + 1];
      const bool optional = k == 4 || k == 5;
      if (f.empty()) {
        if (!optional) bad(at + ", " + kColumns[k] + ": empty (only gl_m and gr_m may be)");
        v[k] = nav::kNaN;
        continue;
      }
      auto r = std::from_chars(f.data(), f.data() + f.size(), v[k]);
      if (r.ec != std::errc() || r.ptr != f.data() + f.size()) {
        bad(at + ", " + kColumns[k] + ": not a number: '" + std::string(f.substr(0, 40)) + "'");
      }
      if (!std::isfinite(v[k])) {
        bad(at + ", " + kColumns[k] + ": not a finite number: '" + std::string(f) + "'" +
            (optional ? " (leave the field empty for an absent value)" : ""));
      }
    }
    nodes.push_back(RouteNode{v[0], v[1], v[2], v[3], v[4], v[5], v[6], v[7]});
    lines.push_back(line_no);
  }
  if (!header_seen) bad("line " + std::to_string(line_no) + ": no header line (truncated file?)");
  if (node_count && *node_count != static_cast<std::int64_t>(nodes.size())) {
    bad("node_count: the file declares " + std::to_string(*node_count) + " nodes but holds " +
        std::to_string(nodes.size()) + " (truncated file?)");
  }
  return provenance.apply(finish(std::move(name), std::move(description), std::move(nodes),
      spacing, checksum, [&lines](std::size_t i) { return "line " + std::to_string(lines[i]); }));
}

}  // namespace

std::string export_route(const RouteDocument& doc, RouteFormat format) {
  switch (format) {
    case RouteFormat::kJson: return export_json(doc);
    case RouteFormat::kCsv: return export_csv(doc);
    case RouteFormat::kGeoJson: return export_geojson(doc);
  }
  return {};
}

RouteDocument import_route(std::string_view text, RouteFormat format) {
  switch (format) {
    case RouteFormat::kJson: return import_json(text);
    case RouteFormat::kCsv: return import_csv(text);
    case RouteFormat::kGeoJson: return import_geojson(text);
  }
  bad("unknown format");
}

}  // namespace magnav::db

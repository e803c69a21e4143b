// The JSON and GeoJSON route files (schemas in db/README.md "Route files").
#include <cmath>
#include <cstdint>
#include <set>
#include <string>
#include <vector>

#include "db/checksum.h"
#include "db/route_file_formats.h"
#include "db/route_file_meta.h"

namespace magnav::db::detail {

namespace {

using nlohmann::json;
using nav::RouteNode;

constexpr const char* kGeoJsonFrame =
    "teach-run odometry frame, metres, x east y north (not WGS84 longitude/latitude)";
constexpr const char* kArrays[] = {"d_m", "theta_rad", "bz_gauss", "theta_y_rad", "gl_m", "gr_m"};

json parse_json(std::string_view text) {
  check_import_size(text);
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

}  // namespace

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


}  // namespace magnav::db::detail

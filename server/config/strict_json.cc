#include "server/config/strict_json.h"

#include <cmath>
#include <fstream>
#include <sstream>

namespace magnav::config {

StrictObject::StrictObject(const nlohmann::json& value, std::string path, std::string source)
    : value_(value.is_null() ? nlohmann::json::object() : value),
      path_(std::move(path)),
      source_(std::move(source)) {
  if (!value_.is_object()) fail("", "must be a JSON object");
}

void StrictObject::fail(const std::string& key, const std::string& what) const {
  std::string full = path_;
  if (!key.empty()) full += (full.empty() ? "" : ".") + key;
  throw ConfigError(source_ + ": " + (full.empty() ? "<root>" : full) + ": " + what);
}

const nlohmann::json* StrictObject::find(const char* key) {
  auto it = value_.find(key);
  if (it == value_.end()) return nullptr;
  used_.insert(key);
  return &*it;
}

bool StrictObject::has(const char* key) const { return value_.contains(key); }

void StrictObject::number(const char* key, double& out, double min, double max) {
  const nlohmann::json* v = find(key);
  if (!v) return;
  if (!v->is_number()) fail(key, "must be a number, got " + std::string(v->type_name()));
  const double x = v->get<double>();
  if (!std::isfinite(x) || x < min || x > max) {
    std::ostringstream s;
    s << "value " << x << " is out of range [" << min << ", " << max << "]";
    fail(key, s.str());
  }
  out = x;
}

void StrictObject::integer(const char* key, int& out, int min, int max) {
  const nlohmann::json* v = find(key);
  if (!v) return;
  if (!v->is_number_integer()) fail(key, "must be an integer, got " + std::string(v->type_name()));
  const long long x = v->get<long long>();
  if (x < min || x > max) {
    fail(key, "value " + std::to_string(x) + " is out of range [" + std::to_string(min) + ", " +
                  std::to_string(max) + "]");
  }
  out = static_cast<int>(x);
}

void StrictObject::size(const char* key, std::size_t& out, std::size_t min, std::size_t max) {
  const nlohmann::json* v = find(key);
  if (!v) return;
  if (!v->is_number_unsigned() && !(v->is_number_integer() && v->get<long long>() >= 0)) {
    fail(key, "must be a non-negative integer");
  }
  const auto x = v->get<unsigned long long>();
  if (x < min || x > max) {
    fail(key, "value " + std::to_string(x) + " is out of range [" + std::to_string(min) + ", " +
                  std::to_string(max) + "]");
  }
  out = static_cast<std::size_t>(x);
}

void StrictObject::boolean(const char* key, bool& out) {
  const nlohmann::json* v = find(key);
  if (!v) return;
  if (!v->is_boolean()) fail(key, "must be true or false");
  out = v->get<bool>();
}

void StrictObject::string(const char* key, std::string& out) {
  const nlohmann::json* v = find(key);
  if (!v) return;
  if (!v->is_string()) fail(key, "must be a string");
  out = v->get<std::string>();
}

void StrictObject::strings(const char* key, std::vector<std::string>& out) {
  const nlohmann::json* v = find(key);
  if (!v) return;
  if (!v->is_array()) fail(key, "must be an array of strings");
  std::vector<std::string> r;
  for (const auto& e : *v) {
    if (!e.is_string()) fail(key, "must be an array of strings");
    r.push_back(e.get<std::string>());
  }
  out = std::move(r);
}

void StrictObject::degrees_as_radians(const char* key, double& out_radians, double min_deg,
                                      double max_deg) {
  double deg = out_radians * 180.0 / M_PI;
  number(key, deg, min_deg, max_deg);
  out_radians = deg * M_PI / 180.0;
}

StrictObject StrictObject::child(const char* key) {
  const nlohmann::json* v = find(key);
  std::string p = path_.empty() ? key : path_ + "." + key;
  if (v && !v->is_object()) fail(key, "must be a JSON object");
  return StrictObject(v ? *v : nlohmann::json::object(), p, source_);
}

void StrictObject::finish() const {
  for (auto it = value_.begin(); it != value_.end(); ++it) {
    if (!used_.count(it.key())) fail(it.key(), "unknown key");
  }
}

nlohmann::json parse_json_text(const std::string& text, const std::string& source) {
  try {
    return nlohmann::json::parse(text);
  } catch (const nlohmann::json::parse_error& e) {
    // Translate the byte offset into a line number.
    std::size_t line = 1;
    for (std::size_t i = 0; i < text.size() && i < e.byte; ++i) line += text[i] == '\n';
    throw ConfigError(source + ":" + std::to_string(line) + ": invalid JSON: " + e.what());
  } catch (const nlohmann::json::exception& e) {  // a number past the double range (1e999)
    throw ConfigError(source + ": invalid JSON: " + e.what());
  }
}

nlohmann::json parse_json_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ConfigError(path + ": cannot open file");
  std::stringstream ss;
  ss << in.rdbuf();
  return parse_json_text(ss.str(), path);
}

}  // namespace magnav::config

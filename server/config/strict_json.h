#pragma once
// Strict reading of JSON config objects: every key must be consumed, every value in range.
// Errors name the full key path ("nav.arbiter.pm_threshold") and the source file.
#include <limits>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace magnav::config {

class ConfigError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class StrictObject {
 public:
  StrictObject(const nlohmann::json& value, std::string path, std::string source);

  // Each reader leaves `out` unchanged when the key is absent (the default stands).
  void number(const char* key, double& out, double min = -std::numeric_limits<double>::max(),
              double max = std::numeric_limits<double>::max());
  void integer(const char* key, int& out, int min = std::numeric_limits<int>::min(),
               int max = std::numeric_limits<int>::max());
  void size(const char* key, std::size_t& out, std::size_t min = 0,
            std::size_t max = std::numeric_limits<std::size_t>::max());
  void boolean(const char* key, bool& out);
  void string(const char* key, std::string& out);
  void strings(const char* key, std::vector<std::string>& out);
  // Degrees at the edge, radians inside: reads `key` (whose name ends in _degrees) into radians.
  void degrees_as_radians(const char* key, double& out_radians, double min_deg, double max_deg);
  bool has(const char* key) const;
  StrictObject child(const char* key);  // an absent child reads as an empty object
  // Throws when any key was not consumed.
  void finish() const;
  [[noreturn]] void fail(const std::string& key, const std::string& what) const;

 private:
  const nlohmann::json* find(const char* key);
  nlohmann::json value_;
  std::string path_;
  std::string source_;
  std::set<std::string> used_;
};

// Parses text as JSON, with the source name and line in the error.
nlohmann::json parse_json_text(const std::string& text, const std::string& source);
nlohmann::json parse_json_file(const std::string& path);

}  // namespace magnav::config

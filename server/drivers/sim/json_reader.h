#pragma once
// A small JSON reader that remembers where every value is (line and column), for the strict
// scenario loader: errors name the file, the field path and the position of the offending value.
// The simulator may depend on nav types and Eigen only (architecture), so it carries its own
// parser instead of nlohmann-json.
#include <cstdint>
#include <limits>
#include <string>
#include <utility>
#include <vector>

namespace magnav::sim::json {

struct Member;  // a key and its value (below: std::pair<std::string, Value> would need Value
                // complete here, which clang's libstdc++ checks and gcc does not)

struct Value {
  enum class Type { kNull, kBool, kNumber, kString, kArray, kObject };
  Type type = Type::kNull;
  bool boolean = false;
  double number = 0.0;
  bool integral = false;  // the number was written without fraction or exponent
  std::string text;       // string value
  std::vector<Value> items;
  std::vector<Member> members;
  std::vector<int> member_lines;  // line of each member's key
  int line = 0;
  int column = 0;
};

struct Member {
  std::string first;  // the key
  Value second;       // the value
};

const char* type_name(Value::Type t);
// A number as error messages show it (shortest, e.g. 0.5, 1e+04).
std::string format_number(double x);

// Throws ScenarioError "<source>:<line>:<column>: <what>" on malformed text.
Value parse(const std::string& text, const std::string& source);

// Strict view of a JSON object: every member must be read, unknown keys are errors.
// All errors are ScenarioError "<source>:<line>:<col>: <path>: <what>".
class Reader {
 public:
  Reader(const Value& value, std::string path, const std::string& source);

  bool has(const char* key) const;
  const Value* get(const char* key);  // marks the key used; nullptr when absent

  double number(const char* key, double min = -kMax, double max = kMax);
  double number_or(const char* key, double fallback, double min = -kMax, double max = kMax);
  std::int64_t integer(const char* key, std::int64_t min, std::int64_t max);
  std::int64_t integer_or(const char* key, std::int64_t fallback, std::int64_t min,
                          std::int64_t max);
  std::string string(const char* key);
  std::string string_or(const char* key, const std::string& fallback);
  bool boolean_or(const char* key, bool fallback);
  // Degrees in the file, radians returned.
  double degrees_or(const char* key, double fallback_deg, double min_deg, double max_deg);

  // [x, y] and [[x, y], ...]
  std::pair<double, double> point(const char* key);
  std::vector<std::pair<double, double>> points(const char* key, std::size_t min_count);
  // Fixed-size numeric array.
  std::vector<double> numbers(const char* key, std::size_t count);
  std::vector<double> numbers_or(const char* key, std::vector<double> fallback);
  std::vector<std::int64_t> integers_or(const char* key, std::vector<std::int64_t> fallback,
                                        std::int64_t min, std::int64_t max);

  Reader object(const char* key);           // required
  bool optional_object(const char* key, Reader* out);
  std::vector<Reader> objects(const char* key, bool required);  // array of objects

  // Throws for the first key that was never read.
  void finish() const;

  [[noreturn]] void fail(const char* key, const std::string& what) const;
  [[noreturn]] void fail_at(const Value& at, const std::string& field_path,
                            const std::string& what) const;
  const std::string& path() const { return path_; }
  const Value& value() const { return *value_; }

  static constexpr double kMax = std::numeric_limits<double>::max();

 private:
  std::string key_path(const char* key) const;
  const Value& require(const char* key);
  int key_line(const char* key) const;

  const Value* value_;
  std::string path_;
  std::string source_;
  std::vector<bool> used_;
};

}  // namespace magnav::sim::json

#include "server/drivers/sim/json_reader.h"

#include <cmath>
#include <cstdlib>
#include <cstring>
#include <sstream>

#include "server/drivers/sim/simulator.h"

namespace magnav::sim::json {
namespace {

class Parser {
 public:
  Parser(const std::string& text, const std::string& source) : t_(text), source_(source) {}

  Value parse_document() {
    skip_ws();
    Value v = parse_value(0);
    skip_ws();
    if (pos_ != t_.size()) error("unexpected text after the JSON document");
    return v;
  }

 private:
  [[noreturn]] void error(const std::string& what) const {
    throw ScenarioError(source_ + ":" + std::to_string(line_) + ":" + std::to_string(col_) +
                        ": " + what);
  }
  char peek() const { return pos_ < t_.size() ? t_[pos_] : '\0'; }
  void advance() {
    if (pos_ >= t_.size()) return;
    if (t_[pos_] == '\n') {
      ++line_;
      col_ = 1;
    } else {
      ++col_;
    }
    ++pos_;
  }
  void skip_ws() {
    while (pos_ < t_.size()) {
      const char c = t_[pos_];
      if (c == ' ' || c == '\t' || c == '\n' || c == '\r') {
        advance();
      } else {
        break;
      }
    }
  }
  void expect(char c) {
    if (peek() != c) error(std::string("expected '") + c + "'");
    advance();
  }

  Value parse_value(int depth) {
    if (depth > 64) error("nesting deeper than 64 levels");
    Value v;
    v.line = line_;
    v.column = col_;
    const char c = peek();
    if (c == '{') {
      parse_object(depth, &v);
    } else if (c == '[') {
      parse_array(depth, &v);
    } else if (c == '"') {
      v.type = Value::Type::kString;
      v.text = parse_string();
    } else if (c == 't' || c == 'f' || c == 'n') {
      parse_literal(c, &v);
    } else if (c == '-' || (c >= '0' && c <= '9')) {
      parse_number(&v);
    } else if (c == '\0') {
      error("unexpected end of text");
    } else {
      error(std::string("unexpected character '") + c + "'");
    }
    return v;
  }

  // '{' at the cursor: the members in order; a duplicate key is an error.
  void parse_object(int depth, Value* out) {
    Value& v = *out;
    v.type = Value::Type::kObject;
    advance();
    skip_ws();
    if (peek() == '}') {
      advance();
      return;
    }
    for (;;) {
      skip_ws();
      if (peek() != '"') error("expected a string key");
      const int key_line = line_;
      std::string key = parse_string();
      for (const auto& m : v.members) {
        if (m.first == key) error("duplicate key \"" + key + "\"");
      }
      skip_ws();
      expect(':');
      skip_ws();
      Value child = parse_value(depth + 1);
      v.members.push_back({std::move(key), std::move(child)});
      v.member_lines.push_back(key_line);
      skip_ws();
      if (peek() == ',') {
        advance();
        continue;
      }
      expect('}');
      return;
    }
  }

  // '[' at the cursor: the items in order.
  void parse_array(int depth, Value* out) {
    Value& v = *out;
    v.type = Value::Type::kArray;
    advance();
    skip_ws();
    if (peek() == ']') {
      advance();
      return;
    }
    for (;;) {
      skip_ws();
      v.items.push_back(parse_value(depth + 1));
      skip_ws();
      if (peek() == ',') {
        advance();
        continue;
      }
      expect(']');
      return;
    }
  }

  // true, false or null (c is its first character).
  void parse_literal(char c, Value* out) {
    Value& v = *out;
    const char* word = c == 't' ? "true" : (c == 'f' ? "false" : "null");
    const std::size_t n = std::strlen(word);
    if (t_.compare(pos_, n, word) != 0) error("invalid literal");
    for (std::size_t i = 0; i < n; ++i) advance();
    if (c == 'n') {
      v.type = Value::Type::kNull;
    } else {
      v.type = Value::Type::kBool;
      v.boolean = c == 't';
    }
  }

  // A JSON number; integral when it has neither fraction nor exponent.
  void parse_number(Value* out) {
    Value& v = *out;
    const std::size_t start = pos_;
    bool integral = true;
    if (peek() == '-') advance();
    if (!(peek() >= '0' && peek() <= '9')) error("invalid number");
    while (peek() >= '0' && peek() <= '9') advance();
    if (peek() == '.') {
      integral = false;
      advance();
      if (!(peek() >= '0' && peek() <= '9')) error("invalid number");
      while (peek() >= '0' && peek() <= '9') advance();
    }
    if (peek() == 'e' || peek() == 'E') {
      integral = false;
      advance();
      if (peek() == '+' || peek() == '-') advance();
      if (!(peek() >= '0' && peek() <= '9')) error("invalid number");
      while (peek() >= '0' && peek() <= '9') advance();
    }
    const std::string num = t_.substr(start, pos_ - start);
    v.type = Value::Type::kNumber;
    v.number = std::strtod(num.c_str(), nullptr);
    v.integral = integral;
    if (!std::isfinite(v.number)) error("number out of range");
  }

  std::string parse_string() {
    expect('"');
    std::string out;
    for (;;) {
      if (pos_ >= t_.size()) error("unterminated string");
      const char c = t_[pos_];
      if (c == '"') {
        advance();
        return out;
      }
      if (static_cast<unsigned char>(c) < 0x20) error("control character in string");
      if (c == '\\') {
        advance();
        const char e = peek();
        advance();
        switch (e) {
          case '"': out += '"'; break;
          case '\\': out += '\\'; break;
          case '/': out += '/'; break;
          case 'b': out += '\b'; break;
          case 'f': out += '\f'; break;
          case 'n': out += '\n'; break;
          case 'r': out += '\r'; break;
          case 't': out += '\t'; break;
          case 'u': {
            unsigned code = 0;
            for (int i = 0; i < 4; ++i) {
              const char h = peek();
              advance();
              code <<= 4;
              if (h >= '0' && h <= '9') code |= static_cast<unsigned>(h - '0');
              else if (h >= 'a' && h <= 'f') code |= static_cast<unsigned>(h - 'a' + 10);
              else if (h >= 'A' && h <= 'F') code |= static_cast<unsigned>(h - 'A' + 10);
              else error("invalid \\u escape");
            }
            // UTF-8 encode (surrogate pairs are kept as two code units; descriptions only).
            if (code < 0x80) {
              out += static_cast<char>(code);
            } else if (code < 0x800) {
              out += static_cast<char>(0xC0 | (code >> 6));
              out += static_cast<char>(0x80 | (code & 0x3F));
            } else {
              out += static_cast<char>(0xE0 | (code >> 12));
              out += static_cast<char>(0x80 | ((code >> 6) & 0x3F));
              out += static_cast<char>(0x80 | (code & 0x3F));
            }
            break;
          }
          default: error("invalid escape in string");
        }
        continue;
      }
      out += c;
      advance();
    }
  }

  const std::string& t_;
  const std::string& source_;
  std::size_t pos_ = 0;
  int line_ = 1;
  int col_ = 1;
};

}  // namespace

std::string format_number(double x) {
  std::ostringstream s;
  s << x;
  return s.str();
}

const char* type_name(Value::Type t) {
  switch (t) {
    case Value::Type::kNull: return "null";
    case Value::Type::kBool: return "a boolean";
    case Value::Type::kNumber: return "a number";
    case Value::Type::kString: return "a string";
    case Value::Type::kArray: return "an array";
    case Value::Type::kObject: return "an object";
  }
  return "?";
}

Value parse(const std::string& text, const std::string& source) {
  return Parser(text, source).parse_document();
}

Reader::Reader(const Value& value, std::string path, const std::string& source)
    : value_(&value), path_(std::move(path)), source_(source) {
  if (value.type != Value::Type::kObject) {
    fail_at(value, path_, std::string("must be an object, got ") + type_name(value.type));
  }
  used_.assign(value.members.size(), false);
}

std::string Reader::key_path(const char* key) const {
  if (path_.empty()) return key;
  return path_ + "." + key;
}

void Reader::fail_at(const Value& at, const std::string& field_path,
                     const std::string& what) const {
  throw ScenarioError(source_ + ":" + std::to_string(at.line) + ":" + std::to_string(at.column) +
                      ": " + (field_path.empty() ? std::string("<root>") : field_path) + ": " +
                      what);
}

void Reader::fail(const char* key, const std::string& what) const {
  for (std::size_t i = 0; i < value_->members.size(); ++i) {
    if (value_->members[i].first == key) fail_at(value_->members[i].second, key_path(key), what);
  }
  fail_at(*value_, key_path(key), what);
}

bool Reader::has(const char* key) const {
  for (const auto& m : value_->members) {
    if (m.first == key) return true;
  }
  return false;
}

const Value* Reader::get(const char* key) {
  for (std::size_t i = 0; i < value_->members.size(); ++i) {
    if (value_->members[i].first == key) {
      used_[i] = true;
      return &value_->members[i].second;
    }
  }
  return nullptr;
}

const Value& Reader::require(const char* key) {
  const Value* v = get(key);
  if (!v) fail_at(*value_, key_path(key), "missing required field");
  return *v;
}

static double checked_number(const Reader& r, const char* key, const Value& v, double min,
                             double max) {
  if (v.type != Value::Type::kNumber) {
    r.fail(key, std::string("must be a number, got ") + type_name(v.type));
  }
  if (v.number < min || v.number > max) {
    r.fail(key, "value " + format_number(v.number) + " is out of range [" + format_number(min) +
                    ", " + format_number(max) + "]");
  }
  return v.number;
}

double Reader::number(const char* key, double min, double max) {
  return checked_number(*this, key, require(key), min, max);
}

double Reader::number_or(const char* key, double fallback, double min, double max) {
  const Value* v = get(key);
  return v ? checked_number(*this, key, *v, min, max) : fallback;
}

static std::int64_t checked_integer(const Reader& r, const char* key, const Value& v,
                                    std::int64_t min, std::int64_t max) {
  if (v.type != Value::Type::kNumber || !v.integral) {
    r.fail(key, std::string("must be an integer, got ") +
                    (v.type == Value::Type::kNumber ? format_number(v.number) : type_name(v.type)));
  }
  if (v.number < static_cast<double>(min) || v.number > static_cast<double>(max)) {
    r.fail(key, "value " + format_number(v.number) + " is out of range [" + std::to_string(min) +
                    ", " + std::to_string(max) + "]");
  }
  return static_cast<std::int64_t>(v.number);
}

std::int64_t Reader::integer(const char* key, std::int64_t min, std::int64_t max) {
  return checked_integer(*this, key, require(key), min, max);
}

std::int64_t Reader::integer_or(const char* key, std::int64_t fallback, std::int64_t min,
                                std::int64_t max) {
  const Value* v = get(key);
  return v ? checked_integer(*this, key, *v, min, max) : fallback;
}

std::string Reader::string(const char* key) {
  const Value& v = require(key);
  if (v.type != Value::Type::kString) {
    fail(key, std::string("must be a string, got ") + type_name(v.type));
  }
  return v.text;
}

std::string Reader::string_or(const char* key, const std::string& fallback) {
  if (!has(key)) return fallback;
  return string(key);
}

bool Reader::boolean_or(const char* key, bool fallback) {
  const Value* v = get(key);
  if (!v) return fallback;
  if (v->type != Value::Type::kBool) {
    fail(key, std::string("must be true or false, got ") + type_name(v->type));
  }
  return v->boolean;
}

double Reader::degrees_or(const char* key, double fallback_deg, double min_deg, double max_deg) {
  return number_or(key, fallback_deg, min_deg, max_deg) * M_PI / 180.0;
}

static std::pair<double, double> to_point(const Reader& r, const std::string& path,
                                          const Value& v) {
  if (v.type != Value::Type::kArray || v.items.size() != 2 ||
      v.items[0].type != Value::Type::kNumber || v.items[1].type != Value::Type::kNumber) {
    r.fail_at(v, path, "must be a point [x_m, y_m] of two numbers");
  }
  return {v.items[0].number, v.items[1].number};
}

std::pair<double, double> Reader::point(const char* key) {
  return to_point(*this, key_path(key), require(key));
}

std::vector<std::pair<double, double>> Reader::points(const char* key, std::size_t min_count) {
  const Value& v = require(key);
  if (v.type != Value::Type::kArray) fail(key, "must be an array of points [[x_m, y_m], ...]");
  if (v.items.size() < min_count) {
    fail(key, "needs at least " + std::to_string(min_count) + " points, got " +
                  std::to_string(v.items.size()));
  }
  std::vector<std::pair<double, double>> out;
  out.reserve(v.items.size());
  for (std::size_t i = 0; i < v.items.size(); ++i) {
    out.push_back(to_point(*this, key_path(key) + "[" + std::to_string(i) + "]", v.items[i]));
  }
  return out;
}

std::vector<double> Reader::numbers(const char* key, std::size_t count) {
  const Value& v = require(key);
  if (v.type != Value::Type::kArray || v.items.size() != count) {
    fail(key, "must be an array of " + std::to_string(count) + " numbers");
  }
  std::vector<double> out;
  for (std::size_t i = 0; i < v.items.size(); ++i) {
    if (v.items[i].type != Value::Type::kNumber) {
      fail_at(v.items[i], key_path(key) + "[" + std::to_string(i) + "]", "must be a number");
    }
    out.push_back(v.items[i].number);
  }
  return out;
}

std::vector<double> Reader::numbers_or(const char* key, std::vector<double> fallback) {
  if (!has(key)) return fallback;
  return numbers(key, fallback.size());
}

std::vector<std::int64_t> Reader::integers_or(const char* key, std::vector<std::int64_t> fallback,
                                              std::int64_t min, std::int64_t max) {
  const Value* v = get(key);
  if (!v) return fallback;
  if (v->type != Value::Type::kArray) fail(key, "must be an array of integers");
  std::vector<std::int64_t> out;
  for (std::size_t i = 0; i < v->items.size(); ++i) {
    const Value& e = v->items[i];
    const std::string p = key_path(key) + "[" + std::to_string(i) + "]";
    if (e.type != Value::Type::kNumber || !e.integral) fail_at(e, p, "must be an integer");
    if (e.number < static_cast<double>(min) || e.number > static_cast<double>(max)) {
      fail_at(e, p, "value " + format_number(e.number) + " is out of range [" +
                        std::to_string(min) + ", " + std::to_string(max) + "]");
    }
    out.push_back(static_cast<std::int64_t>(e.number));
  }
  return out;
}

Reader Reader::object(const char* key) {
  const Value& v = require(key);
  return Reader(v, key_path(key), source_);
}

bool Reader::optional_object(const char* key, Reader* out) {
  const Value* v = get(key);
  if (!v) return false;
  *out = Reader(*v, key_path(key), source_);
  return true;
}

std::vector<Reader> Reader::objects(const char* key, bool required) {
  const Value* v = required ? &require(key) : get(key);
  std::vector<Reader> out;
  if (!v) return out;
  if (v->type != Value::Type::kArray) {
    fail(key, std::string("must be an array of objects, got ") + type_name(v->type));
  }
  for (std::size_t i = 0; i < v->items.size(); ++i) {
    out.emplace_back(v->items[i], key_path(key) + "[" + std::to_string(i) + "]", source_);
  }
  return out;
}

int Reader::key_line(const char* key) const {
  for (std::size_t i = 0; i < value_->members.size(); ++i) {
    if (value_->members[i].first == key) return value_->member_lines[i];
  }
  return value_->line;
}

void Reader::finish() const {
  for (std::size_t i = 0; i < value_->members.size(); ++i) {
    if (!used_[i]) {
      const std::string& k = value_->members[i].first;
      throw ScenarioError(source_ + ":" + std::to_string(key_line(k.c_str())) + ": " +
                          key_path(k.c_str()) + ": unknown key");
    }
  }
}

}  // namespace magnav::sim::json

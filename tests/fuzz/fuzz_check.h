#pragma once
// What the fuzz targets share: a contract check that aborts with a message (libFuzzer then saves
// the input as a crash), and the rule that a parser's only way to refuse is its documented error.
#include <cstdio>
#include <cstdlib>
#include <string>
#include <string_view>

namespace magnav::fuzz {

[[noreturn]] inline void contract_broken(const char* file, int line, const char* what,
                                         const std::string& detail) {
  std::fprintf(stderr, "%s:%d: fuzz contract broken: %s\n  %s\n", file, line, what, detail.c_str());
  std::abort();
}

inline bool starts_with(std::string_view text, std::string_view prefix) {
  return text.substr(0, prefix.size()) == prefix;
}

}  // namespace magnav::fuzz

// FUZZ_CHECK(cond, detail): the parser's contract; detail is a std::string built only on failure.
#define FUZZ_CHECK(cond, detail)                                                    \
  do {                                                                              \
    if (!(cond)) ::magnav::fuzz::contract_broken(__FILE__, __LINE__, #cond, (detail)); \
  } while (0)

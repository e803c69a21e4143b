#pragma once
// The sensor side of SCIP 2.0, as bytes: what a Hokuyo sends. Used by fake sensors in tests, by
// benchmarks and by anything that turns a simulated scan into device bytes. Pure.
#include <cstdint>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace magnav::drivers::hokuyo {

// value in `width` SCIP characters (6 bits each, most significant first), appended to *out.
void scip_encode(std::uint32_t value, int width, std::string* out);

// "SSc\n": a status line with its checksum.
std::string scip_status_line(std::string_view status);
// echo, status and no body: "QT\n00P\n\n".
std::string scip_simple_response(std::string_view echo, std::string_view status);
// echo, status, "KEY:VALUE;c" lines, empty line.
std::string scip_parameter_response(std::string_view echo, std::string_view status,
                                    const std::vector<std::pair<std::string, std::string>>& kv);
// A data response: echo, status, the timestamp line, values in `width` characters cut into lines
// of 64 characters each with its checksum, empty line. Appended to *out (no allocation when *out
// has the capacity).
void scip_scan_response(std::string_view echo, std::string_view status, std::uint32_t timestamp_ms24,
                        const std::vector<std::uint32_t>& values, int width, std::string* out);

}  // namespace magnav::drivers::hokuyo

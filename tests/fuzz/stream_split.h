#pragma once
// Split points derived from the input itself (fuzz targets of byte-stream parsers): the same
// input is fed once whole and once in up to four reads, so framing across reads is exercised and
// the two parses can be compared. Deterministic: FNV-1a of the bytes picks the cuts.
#include <algorithm>
#include <array>
#include <cstddef>
#include <cstdint>

namespace magnav::fuzz {

// Three cut positions in [0, size], non-decreasing.
inline std::array<std::size_t, 3> split_points(const std::uint8_t* data, std::size_t size) {
  std::uint64_t h = 1469598103934665603ull;
  for (std::size_t i = 0; i < size; ++i) h = (h ^ data[i]) * 1099511628211ull;
  std::array<std::size_t, 3> cuts{};
  for (std::size_t k = 0; k < cuts.size(); ++k) {
    cuts[k] = size == 0 ? 0 : static_cast<std::size_t>((h >> (16 * k)) & 0xFFFF) % (size + 1);
  }
  std::sort(cuts.begin(), cuts.end());
  return cuts;
}

}  // namespace magnav::fuzz

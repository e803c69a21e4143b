#include "db/checksum.h"

#include <bit>
#include <cmath>
#include <cstdint>
#include <cstdio>

namespace magnav::db {

namespace {

class Fnv1a64 {
 public:
  void bytes(const void* data, std::size_t n) {
    const auto* p = static_cast<const unsigned char*>(data);
    for (std::size_t i = 0; i < n; ++i) {
      h_ ^= p[i];
      h_ *= 0x100000001b3ull;
    }
  }
  void u64(std::uint64_t v) {
    unsigned char b[8];
    for (int i = 0; i < 8; ++i) b[i] = static_cast<unsigned char>(v >> (8 * i));
    bytes(b, 8);
  }
  void real(double v) {
    if (std::isnan(v)) {
      u64(0x7ff8000000000000ull);
    } else {
      u64(std::bit_cast<std::uint64_t>(v == 0.0 ? 0.0 : v));
    }
  }
  std::uint64_t value() const { return h_; }

 private:
  std::uint64_t h_ = 0xcbf29ce484222325ull;
};

}  // namespace

std::string route_checksum(const nav::RouteMap& map) {
  Fnv1a64 h;
  static constexpr char kTag[] = "magnav-route-v1";
  h.bytes(kTag, sizeof(kTag) - 1);
  h.real(map.spacing_m());
  h.u64(map.size());
  for (const nav::RouteNode& n : map.nodes()) {
    h.real(n.d_m);
    h.real(n.theta_rad);
    h.real(n.bz_gauss);
    h.real(n.theta_y_rad);
    h.real(n.gl_m);
    h.real(n.gr_m);
    h.real(n.x_m);
    h.real(n.y_m);
  }
  char buf[32];
  std::snprintf(buf, sizeof(buf), "fnv1a64:%016llx", static_cast<unsigned long long>(h.value()));
  return buf;
}

}  // namespace magnav::db

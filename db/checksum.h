#pragma once
// The checksum of a route version: FNV-1a 64 over the canonical bytes of spacing and nodes.
// Canonical bytes: "magnav-route-v1", spacing_m, node count (uint64), then per node d, theta,
// bz, theta_y, gl, gr, x, y; every double as its IEEE-754 bits little-endian, with every NaN
// (absent gl/gr) as 0x7ff8000000000000 and -0.0 as +0.0 (SQLite stores integral REALs as
// integers, which loses the sign of zero). Text form: "fnv1a64:" + 16 lower-case hex digits.
// It detects accidental corruption and edited files, not tampering.
#include <string>

#include "nav/route_map.h"

namespace magnav::db {

std::string route_checksum(const nav::RouteMap& map);

}  // namespace magnav::db

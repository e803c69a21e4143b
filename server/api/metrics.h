#pragma once
// /metrics in the Prometheus text exposition format.
#include <cstdint>
#include <string>

#include "server/http/server.h"
#include "server/runtime/runtime.h"

namespace magnav::api {

std::string prometheus_text(const runtime::RuntimeMetrics& r, const http::ServerMetrics& s,
                            std::uint64_t stored_samples);

}  // namespace magnav::api

// libFuzzer target: route file import, csv format (route_file_common.h states the contract).
#include "tests/fuzz/route_file_common.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return magnav::fuzz::route_file_one_input(data, size, magnav::db::RouteFormat::kCsv);
}

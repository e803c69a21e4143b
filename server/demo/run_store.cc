#include "server/demo/run_store.h"

#include <stdexcept>

namespace magnav::demo {

std::unique_ptr<RunStore> open_run_store(const std::string& path) {
  throw std::runtime_error("--db " + path +
                           ": storing runs is not available yet (the storage API has not landed)");
}

}  // namespace magnav::demo

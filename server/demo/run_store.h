#pragma once
// `--db FILE`: stores every run of a demo or tour (the taught route as a route version, each run,
// its decimated samples and its arbitration transitions) through db/'s API, so that the
// dashboard can show them later. Errors: std::runtime_error / db::DbError naming what failed.
#include <memory>
#include <string>

#include "server/demo/batch.h"

namespace magnav::demo {

class RunStore {
 public:
  virtual ~RunStore() = default;
  // Returns a one-line summary ("stored 60 runs in FILE ...").
  virtual std::string store_demo(const DemoReport& report) = 0;
  virtual std::string store_tour(const TourReport& report) = 0;
};

// Opens (creating) the database; throws when it cannot, or when storage is not available.
std::unique_ptr<RunStore> open_run_store(const std::string& path);

}  // namespace magnav::demo

#pragma once
// The entry point of db/: one SQLite file. Database opens (creating it when absent), migrates
// to the current schema and hands out repositories, each with its own connection. The server
// holds one Database, one RunWriter (the only writer of samples/transitions/events) and a
// RouteRepository / RunRepository per thread that reads or commits routes and runs.
#include <memory>
#include <string>

#include "db/options.h"
#include "db/route_repository.h"
#include "db/run_repository.h"
#include "db/run_writer.h"
#include "db/safety_latch.h"

namespace magnav::db {

class Database {
 public:
  // Creates the file when absent and migrates it (DbError(kSchema) when it is newer or foreign).
  explicit Database(std::string path, DbOptions options = {});

  const std::string& path() const { return path_; }
  const DbOptions& options() const { return options_; }
  int schema_version();

  RouteRepository routes() const { return RouteRepository(path_, options_); }
  RunRepository runs() const { return RunRepository(path_, options_); }
  SafetyLatchRepository safety_latch() const { return SafetyLatchRepository(path_, options_); }
  std::unique_ptr<RunWriter> make_writer() const {
    return std::make_unique<RunWriter>(path_, options_);
  }

  // "ok" or SQLite's list of problems (PRAGMA integrity_check).
  std::string integrity_check();
  // PRAGMA wal_checkpoint(TRUNCATE): folds the WAL into the file (e.g. before a backup).
  void checkpoint();

 private:
  std::string path_;
  DbOptions options_;
  sql::Connection conn_;
};

}  // namespace magnav::db

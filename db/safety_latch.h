#pragma once
// The e-stop latch (ISO 13850: an e-stop is reset only by a deliberate act): one row that says
// the robot is e-stopped, why and since when. Written with full durability before the e-stop
// is acknowledged and cleared before a release takes effect, so that a restart, a crash or a
// SIGKILL never lifts an e-stop. Its own connection; one thread at a time (the caller locks).
#include <optional>
#include <string>

#include "db/options.h"
#include "db/sqlite.h"

namespace magnav::db {

struct EstopLatch {
  std::string reason;         // as the operator saw it: "emergency stop (rest): ..."
  std::string since;          // ISO-8601 UTC, set by the database
};

class SafetyLatchRepository {
 public:
  SafetyLatchRepository(const std::string& path, const DbOptions& options);
  // Committed (FULL sync) when it returns; throws DbError otherwise.
  void latch(const std::string& reason);
  void clear();
  std::optional<EstopLatch> load();

 private:
  sql::Connection conn_;
};

}  // namespace magnav::db

#include "db/safety_latch.h"

namespace magnav::db {

SafetyLatchRepository::SafetyLatchRepository(const std::string& path, const DbOptions& options)
    : conn_(path, sql::Durability::kFull, options.busy_timeout_seconds, /*create=*/false) {}

void SafetyLatchRepository::latch(const std::string& reason) {
  sql::Transaction tx(conn_);
  sql::Statement s(conn_,
                   "INSERT INTO safety_latch(id, reason) VALUES(1, ?) "
                   "ON CONFLICT(id) DO UPDATE SET reason = excluded.reason, "
                   "since = strftime('%Y-%m-%dT%H:%M:%fZ','now')");
  s.bind(1, reason);
  s.run();
  tx.commit();
}

void SafetyLatchRepository::clear() {
  sql::Transaction tx(conn_);
  conn_.exec("DELETE FROM safety_latch");
  tx.commit();
}

std::optional<EstopLatch> SafetyLatchRepository::load() {
  sql::Statement s(conn_, "SELECT reason, since FROM safety_latch WHERE id = 1");
  if (!s.step()) return std::nullopt;
  return EstopLatch{s.column_text(0), s.column_text(1)};
}

}  // namespace magnav::db

#include "db/database.h"

#include "db/schema.h"

namespace magnav::db {

Database::Database(std::string path, DbOptions options)
    : path_(std::move(path)),
      options_(options),
      conn_(path_, sql::Durability::kFull, options.busy_timeout_seconds, /*create=*/true) {
  migrate(conn_);
}

int Database::schema_version() { return db::schema_version(conn_); }

std::string Database::integrity_check() {
  sql::Statement s(conn_, "PRAGMA integrity_check");
  std::string out;
  while (s.step()) {
    if (!out.empty()) out += "\n";
    out += s.column_text(0);
  }
  return out;
}

void Database::checkpoint() { conn_.exec("PRAGMA wal_checkpoint(TRUNCATE)"); }

}  // namespace magnav::db

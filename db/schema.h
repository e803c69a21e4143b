#pragma once
// The schema and its migrations. PRAGMA user_version is the schema version; migration k turns
// version k-1 into version k inside one BEGIN IMMEDIATE transaction that also sets user_version,
// so a crash or a failing step leaves the file at the previous version. PRAGMA application_id
// marks the file as a MagNav database.
#include <string>
#include <vector>

#include "db/sqlite.h"

namespace magnav::db {

inline constexpr int kSchemaVersion = 7;
inline constexpr int kApplicationId = 0x4D4E4156;  // "MNAV"

struct Migration {
  int to_version;   // the user_version after it
  std::string sql;  // statements run inside the migration's transaction
};

// The project's migrations, in order: 1 routes/versions/nodes, 2 runs/samples/transitions/
// events, 3 route_versions.source and the run indexes.
const std::vector<Migration>& migrations();

// Brings the file to `target` (default: the newest) and returns the version it is at. Throws
// DbError(kSchema) when the file is newer than this program or is not a MagNav database.
int migrate(sql::Connection& conn, int target = kSchemaVersion);

// The same with a given list (tests use it to check that a failing migration rolls back).
int migrate_with(sql::Connection& conn, const std::vector<Migration>& list, int target);

int schema_version(sql::Connection& conn);

}  // namespace magnav::db

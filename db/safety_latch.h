#pragma once
// The e-stop latch (ISO 13850: an e-stop is reset only by a deliberate act): whether the robot is
// e-stopped, why and since when, so that a restart, a crash or a SIGKILL never lifts an e-stop.
//
// It lives in its own small file beside the database (`<database>.estop-latch`), not in SQLite:
// an e-stop must not wait for the database's write lock behind a route import, nor for a
// FULL-sync commit (p99 16 ms on this disk under load, docs/experiments.md). One fixed 4 KiB
// block, overwritten in place:
//   "MAGNAV ESTOP LATCH 1\n" | '1' latched / '0' clear | since (24 chars, ISO-8601 UTC) |
//   reason length (u32 LE) | reason | FNV-1a 64 of all before it (u64 LE) | zeros.
// latch() and clear() return once the block is written to the kernel: from then on no crash of
// this process (SIGKILL included) loses it. sync() (fdatasync) makes it survive a power loss too;
// DbStore runs it on its own thread right after, so an e-stop is acknowledged without waiting for
// the disk. A block that does not check (a write torn by a power loss) loads as latched: the
// fail-safe side. An empty file was never written: clear.
//
// A database from before the file (schema table safety_latch) is migrated at the first open: a
// latched row becomes the file's latch (synced), then the row is deleted.
// One thread at a time writes (the caller locks); sync() may run beside a write.
#include <optional>
#include <string>

#include "db/options.h"

namespace magnav::db {

struct EstopLatch {
  std::string reason;         // as the operator saw it: "emergency stop (rest): ..."
  std::string since;          // ISO-8601 UTC with milliseconds
};

class SafetyLatchRepository {
 public:
  // The file for the database at database_path; created when absent. Throws DbError(kIo).
  SafetyLatchRepository(const std::string& database_path, const DbOptions& options);
  ~SafetyLatchRepository();
  SafetyLatchRepository(SafetyLatchRepository&& o) noexcept;
  SafetyLatchRepository& operator=(SafetyLatchRepository&&) = delete;
  SafetyLatchRepository(const SafetyLatchRepository&) = delete;
  SafetyLatchRepository& operator=(const SafetyLatchRepository&) = delete;

  // Written (crash-safe) when they return; throw DbError(kIo) otherwise.
  void latch(const std::string& reason);
  void clear();
  // Durable against a power loss when it returns; throws DbError(kIo).
  void sync();
  std::optional<EstopLatch> load();

  static std::string file_for(const std::string& database_path) { return database_path + ".estop-latch"; }
  const std::string& path() const { return path_; }

 private:
  void write_block(bool latched, const std::string& reason);
  void migrate_from_table(const std::string& database_path, const DbOptions& options);

  std::string path_;
  int fd_ = -1;
};

}  // namespace magnav::db

#pragma once
// A thin RAII layer over the SQLite C API, used only inside db/. Every failure throws DbError
// naming the SQL step. A Connection belongs to one thread at a time.
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

#include "db/error.h"

struct sqlite3;
struct sqlite3_stmt;

namespace magnav::db::sql {

// Durability of a connection's commits (PRAGMA synchronous, per connection; see db/README.md).
enum class Durability {
  kFull,    // route commits, runs: the commit returns after the WAL is fsynced
  kNormal,  // telemetry (writer thread): survives a process crash; a power cut may lose the
            // last transactions, never corrupts the file
};

class Connection {
 public:
  // Opens (creating if asked) and configures: WAL, foreign keys, busy timeout, synchronous.
  Connection(const std::string& path, Durability durability, double busy_timeout_seconds,
             bool create = true);
  ~Connection();
  Connection(Connection&& other) noexcept;
  Connection& operator=(Connection&&) = delete;
  Connection(const Connection&) = delete;
  Connection& operator=(const Connection&) = delete;

  sqlite3* handle() const { return db_; }
  const std::string& path() const { return path_; }
  // Runs one or more statements without results.
  void exec(const std::string& sql);
  // First column of the first row of a query as integer / text.
  std::int64_t query_int(const std::string& sql);
  std::string query_text(const std::string& sql);
  std::int64_t last_insert_rowid() const;
  int changes() const;

  // Throws DbError for SQLite result code rc, naming `what` and SQLite's message.
  [[noreturn]] void fail(int rc, std::string_view what) const;

 private:
  sqlite3* db_ = nullptr;
  std::string path_;
};

class Statement {
 public:
  Statement(Connection& conn, std::string_view sql);
  ~Statement();
  Statement(const Statement&) = delete;
  Statement& operator=(const Statement&) = delete;

  // Binding (1-based indices, as in SQLite). A NaN double binds NULL.
  Statement& bind(int i, double v);
  Statement& bind(int i, std::int64_t v);
  Statement& bind(int i, int v) { return bind(i, static_cast<std::int64_t>(v)); }
  Statement& bind(int i, std::string_view v);
  Statement& bind_null(int i);
  // Text that outlives the statement's execution (string literals): no copy.
  Statement& bind_static(int i, std::string_view v);
  template <typename T>
  Statement& bind(int i, const std::optional<T>& v) {
    return v ? bind(i, *v) : bind_null(i);
  }

  // Steps once: true when a row is available, false when done.
  bool step();
  // Steps to completion (for statements without rows).
  void run();
  // Resets for re-execution (keeps bindings unless cleared).
  void reset();
  void clear_bindings();

  bool is_null(int col) const;
  double column_double(int col) const;         // NULL reads as NaN
  double column_real(int col) const;           // NOT NULL columns: no type check (NULL: 0.0)
  std::int64_t column_int(int col) const;
  std::string column_text(int col) const;
  std::optional<std::int64_t> column_optional_int(int col) const;

 private:
  Connection& conn_;
  sqlite3_stmt* stmt_ = nullptr;
  std::string sql_;
};

// BEGIN IMMEDIATE ... COMMIT; rolls back in the destructor unless committed. IMMEDIATE takes the
// write lock up front so that two writers never deadlock on a lock upgrade; the busy timeout
// bounds the wait.
class Transaction {
 public:
  enum class Mode { kWrite, kRead };  // kRead: BEGIN DEFERRED, a consistent snapshot, no lock
  explicit Transaction(Connection& conn, Mode mode = Mode::kWrite);
  ~Transaction();
  Transaction(const Transaction&) = delete;
  Transaction& operator=(const Transaction&) = delete;
  void commit();

 private:
  Connection& conn_;
  bool done_ = false;
};

}  // namespace magnav::db::sql

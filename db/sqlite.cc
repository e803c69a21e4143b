#include "db/sqlite.h"

#include <sqlite3.h>

#include <cmath>
#include <utility>

namespace magnav::db {

std::string_view to_string(DbErrorCode code) {
  switch (code) {
    case DbErrorCode::kInvalidArgument: return "invalid_argument";
    case DbErrorCode::kNotFound: return "not_found";
    case DbErrorCode::kConflict: return "conflict";
    case DbErrorCode::kCorrupt: return "corrupt";
    case DbErrorCode::kBusy: return "busy";
    case DbErrorCode::kSchema: return "schema";
    case DbErrorCode::kIo: return "io";
  }
  return "unknown";
}

}  // namespace magnav::db

namespace magnav::db::sql {

namespace {

DbErrorCode code_for(int rc) {
  if (rc == SQLITE_CONSTRAINT_NOTNULL || rc == SQLITE_CONSTRAINT_CHECK) {
    return DbErrorCode::kInvalidArgument;
  }
  switch (rc & 0xff) {
    case SQLITE_BUSY:
    case SQLITE_LOCKED: return DbErrorCode::kBusy;
    case SQLITE_CONSTRAINT: return DbErrorCode::kConflict;
    case SQLITE_CORRUPT:
    case SQLITE_NOTADB: return DbErrorCode::kCorrupt;
    default: return DbErrorCode::kIo;
  }
}

}  // namespace

Connection::Connection(const std::string& path, Durability durability,
                       double busy_timeout_seconds, bool create)
    : path_(path) {
  int flags = SQLITE_OPEN_READWRITE | SQLITE_OPEN_NOMUTEX;
  if (create) flags |= SQLITE_OPEN_CREATE;
  const int rc = sqlite3_open_v2(path.c_str(), &db_, flags, nullptr);
  if (rc != SQLITE_OK) {
    std::string msg = db_ ? sqlite3_errmsg(db_) : sqlite3_errstr(rc);
    sqlite3_close(db_);
    db_ = nullptr;
    throw DbError(code_for(rc), path + ": cannot open: " + msg);
  }
  sqlite3_extended_result_codes(db_, 1);
  const double ms = busy_timeout_seconds * 1000.0;
  sqlite3_busy_timeout(db_, ms > 2e9 ? 2000000000 : (ms < 0 ? 0 : static_cast<int>(ms)));
  // WAL is persistent in the file; asking again is cheap and repairs a file made elsewhere.
  const std::string mode = query_text("PRAGMA journal_mode=WAL");
  if (mode != "wal") {
    throw DbError(DbErrorCode::kIo, path + ": cannot enable WAL (journal_mode=" + mode + ")");
  }
  exec(std::string("PRAGMA synchronous=") +
       (durability == Durability::kFull ? "FULL" : "NORMAL") +
       "; PRAGMA foreign_keys=ON; PRAGMA journal_size_limit=67108864; PRAGMA temp_store=MEMORY;");
}

Connection::~Connection() {
  if (db_) sqlite3_close_v2(db_);
}

Connection::Connection(Connection&& other) noexcept
    : db_(std::exchange(other.db_, nullptr)), path_(std::move(other.path_)) {}

void Connection::fail(int rc, std::string_view what) const {
  std::string msg = path_ + ": " + std::string(what) + ": " +
                    (db_ ? sqlite3_errmsg(db_) : sqlite3_errstr(rc));
  throw DbError(code_for(rc), msg);
}

void Connection::exec(const std::string& sql) {
  char* err = nullptr;
  const int rc = sqlite3_exec(db_, sql.c_str(), nullptr, nullptr, &err);
  if (rc != SQLITE_OK) {
    std::string msg = err ? err : sqlite3_errstr(rc);
    sqlite3_free(err);
    throw DbError(code_for(rc), path_ + ": " + msg + " (in: " + sql.substr(0, 80) + ")");
  }
}

std::int64_t Connection::query_int(const std::string& sql) {
  Statement s(*this, sql);
  if (!s.step()) fail(SQLITE_ERROR, "no row from: " + sql);
  return s.column_int(0);
}

std::string Connection::query_text(const std::string& sql) {
  Statement s(*this, sql);
  if (!s.step()) fail(SQLITE_ERROR, "no row from: " + sql);
  return s.column_text(0);
}

std::int64_t Connection::last_insert_rowid() const { return sqlite3_last_insert_rowid(db_); }
int Connection::changes() const { return sqlite3_changes(db_); }

Statement::Statement(Connection& conn, std::string_view sql) : conn_(conn), sql_(sql) {
  const int rc = sqlite3_prepare_v3(conn.handle(), sql.data(), static_cast<int>(sql.size()),
                                    SQLITE_PREPARE_PERSISTENT, &stmt_, nullptr);
  if (rc != SQLITE_OK) conn_.fail(rc, "prepare " + sql_.substr(0, 80));
}

Statement::~Statement() { sqlite3_finalize(stmt_); }

Statement& Statement::bind(int i, double v) {
  const int rc = std::isnan(v) ? sqlite3_bind_null(stmt_, i) : sqlite3_bind_double(stmt_, i, v);
  if (rc != SQLITE_OK) conn_.fail(rc, "bind");
  return *this;
}

Statement& Statement::bind(int i, std::int64_t v) {
  const int rc = sqlite3_bind_int64(stmt_, i, v);
  if (rc != SQLITE_OK) conn_.fail(rc, "bind");
  return *this;
}

Statement& Statement::bind(int i, std::string_view v) {
  // A default string_view has a null data(), which SQLite would bind as NULL.
  const int rc = sqlite3_bind_text(stmt_, i, v.data() ? v.data() : "", static_cast<int>(v.size()),
                                   SQLITE_TRANSIENT);
  if (rc != SQLITE_OK) conn_.fail(rc, "bind");
  return *this;
}

Statement& Statement::bind_static(int i, std::string_view v) {
  const int rc = sqlite3_bind_text(stmt_, i, v.data() ? v.data() : "", static_cast<int>(v.size()),
                                   SQLITE_STATIC);
  if (rc != SQLITE_OK) conn_.fail(rc, "bind");
  return *this;
}

Statement& Statement::bind_null(int i) {
  const int rc = sqlite3_bind_null(stmt_, i);
  if (rc != SQLITE_OK) conn_.fail(rc, "bind");
  return *this;
}

bool Statement::step() {
  const int rc = sqlite3_step(stmt_);
  if (rc == SQLITE_ROW) return true;
  if (rc == SQLITE_DONE) return false;
  sqlite3_reset(stmt_);
  conn_.fail(rc, "step " + sql_.substr(0, 80));
}

void Statement::run() {
  while (step()) {
  }
}

void Statement::reset() { sqlite3_reset(stmt_); }
void Statement::clear_bindings() { sqlite3_clear_bindings(stmt_); }

bool Statement::is_null(int col) const { return sqlite3_column_type(stmt_, col) == SQLITE_NULL; }

double Statement::column_double(int col) const {
  if (is_null(col)) return std::nan("");
  return sqlite3_column_double(stmt_, col);
}

double Statement::column_real(int col) const { return sqlite3_column_double(stmt_, col); }

std::int64_t Statement::column_int(int col) const { return sqlite3_column_int64(stmt_, col); }

std::string Statement::column_text(int col) const {
  const unsigned char* p = sqlite3_column_text(stmt_, col);
  if (!p) return {};
  return std::string(reinterpret_cast<const char*>(p),
                     static_cast<std::size_t>(sqlite3_column_bytes(stmt_, col)));
}

std::optional<std::int64_t> Statement::column_optional_int(int col) const {
  if (is_null(col)) return std::nullopt;
  return column_int(col);
}

Transaction::Transaction(Connection& conn, Mode mode) : conn_(conn) {
  conn_.exec(mode == Mode::kWrite ? "BEGIN IMMEDIATE" : "BEGIN DEFERRED");
}

Transaction::~Transaction() {
  if (!done_) sqlite3_exec(conn_.handle(), "ROLLBACK", nullptr, nullptr, nullptr);
}

void Transaction::commit() {
  conn_.exec("COMMIT");
  done_ = true;
}

}  // namespace magnav::db::sql

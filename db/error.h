#pragma once
// The one error style of db/: every failure is a DbError (an exception) carrying a code that the
// server maps to an HTTP status in one place, and a message that names what failed (the route
// version, the file line or field, the SQL step). Nothing in db/ returns a bool for failure.
// The writer thread (run_writer.h) never throws into its producers: it counts and records.
#include <stdexcept>
#include <string>
#include <string_view>

namespace magnav::db {

enum class DbErrorCode {
  kInvalidArgument,  // bad input: invalid route, bad import file, bad name (HTTP 400/422)
  kNotFound,         // no such route, version or run (HTTP 404)
  kConflict,         // name taken, route still referenced by runs (HTTP 409)
  kCorrupt,          // checksum mismatch, integrity check failed (HTTP 500)
  kBusy,             // the database stayed locked longer than the busy timeout (HTTP 503)
  kSchema,           // the file has a newer or foreign schema (HTTP 500)
  kIo,               // any other SQLite failure: disk full, I/O error, ... (HTTP 500)
};

std::string_view to_string(DbErrorCode code);

class DbError : public std::runtime_error {
 public:
  DbError(DbErrorCode code, const std::string& message)
      : std::runtime_error(message), code_(code) {}
  DbErrorCode code() const { return code_; }

 private:
  DbErrorCode code_;
};

}  // namespace magnav::db

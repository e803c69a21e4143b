#include "db/safety_latch.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <array>
#include <cerrno>
#include <chrono>
#include <cstdint>
#include <cstring>
#include <ctime>

#include "db/error.h"
#include "db/sqlite.h"

namespace magnav::db {

namespace {

constexpr std::size_t kBlock = 4096;
constexpr char kMagic[] = "MAGNAV ESTOP LATCH 1\n";
constexpr std::size_t kMagicSize = sizeof kMagic - 1;
constexpr std::size_t kSinceSize = 24;
constexpr std::size_t kHeader = kMagicSize + 1 + kSinceSize + 4;
constexpr std::size_t kMaxReason = kBlock - kHeader - 8;

std::uint64_t fnv1a(const unsigned char* p, std::size_t n) {
  std::uint64_t h = 1469598103934665603ull;
  for (std::size_t i = 0; i < n; ++i) h = (h ^ p[i]) * 1099511628211ull;
  return h;
}

std::string iso_now() {
  const auto now = std::chrono::system_clock::now();
  const auto ms = std::chrono::duration_cast<std::chrono::milliseconds>(now.time_since_epoch()).count();
  const std::time_t s = static_cast<std::time_t>(ms / 1000);
  std::tm tm{};
  gmtime_r(&s, &tm);
  char b[64];
  std::snprintf(b, sizeof b, "%04d-%02d-%02dT%02d:%02d:%02d.%03dZ", tm.tm_year + 1900, tm.tm_mon + 1, tm.tm_mday,
                tm.tm_hour, tm.tm_min, tm.tm_sec, static_cast<int>(ms % 1000));
  return b;
}

[[noreturn]] void io_error(const std::string& what, const std::string& path) {
  throw DbError(DbErrorCode::kIo, "e-stop latch file " + path + ": " + what + ": " + std::strerror(errno));
}

}  // namespace

SafetyLatchRepository::SafetyLatchRepository(const std::string& database_path, const DbOptions& options)
    : path_(file_for(database_path)) {
  fd_ = ::open(path_.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (fd_ < 0) io_error("cannot open", path_);
  struct stat st{};
  if (::fstat(fd_, &st) == 0 && st.st_size == 0) migrate_from_table(database_path, options);
}

SafetyLatchRepository::~SafetyLatchRepository() {
  if (fd_ >= 0) ::close(fd_);
}

SafetyLatchRepository::SafetyLatchRepository(SafetyLatchRepository&& o) noexcept
    : path_(std::move(o.path_)), fd_(o.fd_) {
  o.fd_ = -1;
}

void SafetyLatchRepository::migrate_from_table(const std::string& database_path, const DbOptions& options) {
  sql::Connection conn(database_path, sql::Durability::kFull, options.busy_timeout_seconds, /*create=*/false);
  std::optional<std::string> reason;
  {
    sql::Statement s(conn, "SELECT reason FROM safety_latch WHERE id = 1");
    if (s.step()) reason = s.column_text(0);
  }
  if (!reason) return;
  write_block(true, *reason);
  sync();
  sql::Transaction tx(conn);
  conn.exec("DELETE FROM safety_latch");
  tx.commit();
}

void SafetyLatchRepository::write_block(bool latched, const std::string& reason_in) {
  const std::string reason = reason_in.substr(0, kMaxReason);
  std::array<unsigned char, kBlock> b{};
  std::size_t o = 0;
  std::memcpy(b.data(), kMagic, kMagicSize);
  o += kMagicSize;
  b[o++] = latched ? '1' : '0';
  const std::string since = iso_now();
  std::memcpy(b.data() + o, since.data(), kSinceSize);
  o += kSinceSize;
  const auto n = static_cast<std::uint32_t>(reason.size());
  for (int i = 0; i < 4; ++i) b[o++] = static_cast<unsigned char>(n >> (8 * i));
  std::memcpy(b.data() + o, reason.data(), reason.size());
  o += reason.size();
  const std::uint64_t h = fnv1a(b.data(), o);
  for (int i = 0; i < 8; ++i) b[o++] = static_cast<unsigned char>(h >> (8 * i));
  const ssize_t w = ::pwrite(fd_, b.data(), b.size(), 0);
  if (w != static_cast<ssize_t>(b.size())) io_error("cannot write", path_);
}

void SafetyLatchRepository::latch(const std::string& reason) { write_block(true, reason); }

void SafetyLatchRepository::clear() { write_block(false, ""); }

void SafetyLatchRepository::sync() {
  if (::fdatasync(fd_) != 0) io_error("cannot sync to disk", path_);
}

std::optional<EstopLatch> SafetyLatchRepository::load() {
  std::array<unsigned char, kBlock> b{};
  const ssize_t r = ::pread(fd_, b.data(), b.size(), 0);
  if (r < 0) io_error("cannot read", path_);
  if (r == 0) return std::nullopt;  // never written
  const auto damaged = [&] {
    return EstopLatch{"the e-stop latch file " + path_ +
                          " does not check (a write cut by a power loss?): e-stopped until an operator releases",
                      iso_now()};
  };
  if (static_cast<std::size_t>(r) < kHeader + 8 || std::memcmp(b.data(), kMagic, kMagicSize) != 0) return damaged();
  std::uint32_t n = 0;
  for (int i = 0; i < 4; ++i) n |= static_cast<std::uint32_t>(b[kHeader - 4 + static_cast<std::size_t>(i)]) << (8 * i);
  if (n > kMaxReason || kHeader + n + 8 > static_cast<std::size_t>(r)) return damaged();
  std::uint64_t h = 0;
  for (int i = 0; i < 8; ++i) h |= static_cast<std::uint64_t>(b[kHeader + n + static_cast<std::size_t>(i)]) << (8 * i);
  if (h != fnv1a(b.data(), kHeader + n)) return damaged();
  const char state = static_cast<char>(b[kMagicSize]);
  if (state == '0') return std::nullopt;
  if (state != '1') return damaged();
  return EstopLatch{std::string(reinterpret_cast<const char*>(b.data() + kHeader), n),
                    std::string(reinterpret_cast<const char*>(b.data() + kMagicSize + 1), kSinceSize)};
}

}  // namespace magnav::db

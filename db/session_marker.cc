#include "db/session_marker.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <sstream>

#include "db/error.h"

namespace magnav::db {

std::string SessionMarker::boot_id() {
  std::ifstream in("/proc/sys/kernel/random/boot_id");
  std::string id;
  std::getline(in, id);
  return id;
}

SessionMarker::SessionMarker(const std::string& database_path) : path_(file_for(database_path)) {
  const std::string now = boot_id();
  {
    std::ifstream in(path_);
    std::string previous;
    if (in && std::getline(in, previous) && !now.empty() && previous != now) {
      restart_reason_ = "the supervisor's machine restarted while it was running (boot " + previous.substr(0, 8) +
                        "...; a power loss or a crash of the system): e-stopped until an operator releases";
    }
  }
  const int fd = ::open(path_.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0)
    throw DbError(DbErrorCode::kIo, "session marker " + path_ + ": cannot open: " + std::strerror(errno));
  const std::string line = now + "\n";
  const bool ok = ::write(fd, line.data(), line.size()) == static_cast<ssize_t>(line.size()) && ::fsync(fd) == 0;
  const int err = errno;
  ::close(fd);
  if (!ok) throw DbError(DbErrorCode::kIo, "session marker " + path_ + ": cannot write: " + std::strerror(err));
}

SessionMarker::~SessionMarker() { ::unlink(path_.c_str()); }

}  // namespace magnav::db

#pragma once
// Whether the previous server on a database was still running when its machine went down.
//
// The e-stop latch (safety_latch.h) is acknowledged once written to the kernel: no crash of the
// process loses it, but a power loss or a kernel crash within one fsync of the write could. That
// window is closed here: while a server runs, `<database>.session` holds the machine's boot id
// (/proc/sys/kernel/random/boot_id), written durably at start and removed at a clean end. A
// marker left by another boot means the machine restarted under a running server; the store then
// comes back e-stopped (fail-safe) until an operator releases. A marker of this same boot is a
// crashed process: the latch file is whole and is trusted. Without a readable boot id (not
// Linux) the check is off and says so.
#include <optional>
#include <string>

namespace magnav::db {

class SessionMarker {
 public:
  // Reads the previous marker and writes this session's (fsync). Throws DbError(kIo).
  explicit SessionMarker(const std::string& database_path);
  ~SessionMarker();  // a clean end: the marker is removed
  SessionMarker(const SessionMarker&) = delete;
  SessionMarker& operator=(const SessionMarker&) = delete;

  // Why the store must come back e-stopped, when the previous session ended with its machine.
  const std::optional<std::string>& restart_reason() const { return restart_reason_; }
  static std::string file_for(const std::string& database_path) { return database_path + ".session"; }
  static std::string boot_id();  // empty when unknown

 private:
  std::string path_;
  std::optional<std::string> restart_reason_;
};

}  // namespace magnav::db

// The e-stop latch of a DbStore across the ways a session can end (db/safety_latch.h,
// db/session_marker.h): a crash of the process trusts the latch file; a restart of the machine
// under a running server comes back e-stopped until a release; a clean end leaves nothing behind.
#include <gtest/gtest.h>

#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "db/session_marker.h"
#include "server/storage/db_store.h"

namespace magnav::test {
namespace {

struct TempDb {
  std::string path = ::testing::TempDir() + "estop_session_test_" + std::to_string(::getpid()) + ".db";
  TempDb() { clean(); }
  ~TempDb() { clean(); }
  void clean() const {
    for (const char* ext : {"", "-wal", "-shm", ".estop-latch", ".session"}) std::filesystem::remove(path + ext);
  }
};

TEST(EstopSession, ACleanEndLeavesNoMarkerAndNoLatch) {
  if (db::SessionMarker::boot_id().empty()) GTEST_SKIP() << "no boot id on this system: the check is off";
  TempDb db;
  {
    storage::DbStore store(db.path, {}, true);
    EXPECT_TRUE(std::filesystem::exists(db::SessionMarker::file_for(db.path)));
    EXPECT_FALSE(store.estop_latch());
  }
  EXPECT_FALSE(std::filesystem::exists(db::SessionMarker::file_for(db.path)));
  storage::DbStore again(db.path, {}, true);
  EXPECT_FALSE(again.estop_latch());
}

TEST(EstopSession, AMarkerOfThisBootIsACrashedProcessAndTheLatchFileIsTrusted) {
  if (db::SessionMarker::boot_id().empty()) GTEST_SKIP() << "no boot id on this system: the check is off";
  TempDb db;
  { storage::DbStore store(db.path, {}, true); }
  std::ofstream(db::SessionMarker::file_for(db.path)) << db::SessionMarker::boot_id() << "\n";
  {
    storage::DbStore reader(db.path, {});  // a tool that only reads: no marker of its own
    EXPECT_TRUE(std::filesystem::exists(db::SessionMarker::file_for(db.path)));
  }
  EXPECT_TRUE(std::filesystem::exists(db::SessionMarker::file_for(db.path)));
  storage::DbStore store(db.path, {}, true);
  EXPECT_FALSE(store.estop_latch());  // not e-stopped before the crash: idle after it
}

TEST(EstopSession, AMachineRestartUnderARunningServerComesBackEstopped) {
  if (db::SessionMarker::boot_id().empty()) GTEST_SKIP() << "no boot id on this system: the check is off";
  TempDb db;
  { storage::DbStore store(db.path, {}, true); }
  // What a power loss leaves: the marker of a boot that is not this one, the latch file clear
  // (its last write may not have reached the disk).
  std::ofstream(db::SessionMarker::file_for(db.path)) << "00000000-dead-beef-0000-000000000000\n";
  {
    storage::DbStore store(db.path, {}, true);
    const auto reason = store.estop_latch();
    ASSERT_TRUE(reason);
    EXPECT_NE(reason->find("machine restarted while it was running"), std::string::npos) << *reason;
    EXPECT_NE(reason->find("00000000"), std::string::npos) << *reason;
    store.latch_estop("emergency stop (rest)");  // a real reason wins
    EXPECT_NE(store.estop_latch()->find("(rest)"), std::string::npos);
    store.clear_estop_latch();  // the operator's release clears both
    EXPECT_FALSE(store.estop_latch());
  }
  storage::DbStore after(db.path, {}, true);
  EXPECT_FALSE(after.estop_latch());  // ended cleanly this time
}

}  // namespace
}  // namespace magnav::test

// The e-stop latch: a round trip, and the rule that matters: once latch() has returned, no
// SIGKILL loses it (a child latches and clears at seeded random moments and reports each
// acknowledged state through a pipe; the parent kills it and checks the file agrees).
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <chrono>
#include <fstream>
#include <random>
#include <thread>

#include "db/database.h"
#include "db/sqlite.h"
#include "tests/db/test_util.h"

namespace magnav::db {
namespace {

TEST(SafetyLatch, LatchClearLoad) {
  testing::TempDir dir("latch");
  Database db(dir.file("m.db"));
  auto latch = db.safety_latch();
  EXPECT_FALSE(latch.load());
  latch.latch("emergency stop (rest)");
  auto l = latch.load();
  ASSERT_TRUE(l);
  EXPECT_EQ(l->reason, "emergency stop (rest)");
  EXPECT_EQ(l->since.size(), 24u);  // 2026-12-17T19:00:00.000Z
  latch.latch("emergency stop (websocket)");  // one row: the newest reason
  EXPECT_EQ(db.safety_latch().load()->reason, "emergency stop (websocket)");
  latch.clear();
  EXPECT_FALSE(db.safety_latch().load());
  latch.clear();  // idempotent
  EXPECT_FALSE(latch.load());
}

// The child latches or clears (seeded), reports the state it committed, then waits for the
// parent's go before the next step: a kill while it waits is a kill after the acknowledgement.
[[noreturn]] void latch_child(const std::string& path, int report_fd, int go_fd, std::uint32_t seed) {
  try {
    Database db(path);
    auto latch = db.safety_latch();
    std::mt19937 rng(seed);
    for (;;) {
      const char state = (rng() % 2) ? 'L' : 'C';
      if (state == 'L') latch.latch("emergency stop (crash test " + std::to_string(seed) + ")");
      else latch.clear();
      if (::write(report_fd, &state, 1) != 1) ::_exit(3);
      char go = 0;
      if (::read(go_fd, &go, 1) != 1) ::_exit(0);
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "child: %s\n", e.what());
    ::_exit(2);
  }
}

TEST(SafetyLatch, SigkillNeverLosesAnAcknowledgedLatch) {
  testing::TempDir dir("latch-crash", /*in_memory_fs=*/true);
  const std::string path = dir.file("m.db");
  { Database db(path); }
  std::mt19937 rng(20261217);
  int kills = 0, latched_kills = 0, mid_write_kills = 0;
  for (int round = 0; round < 40; ++round) {
    int report[2], go[2];
    ASSERT_EQ(::pipe(report), 0);
    ASSERT_EQ(::pipe(go), 0);
    const pid_t pid = ::fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
      ::close(report[0]);
      ::close(go[1]);
      latch_child(path, report[1], go[0], static_cast<std::uint32_t>(rng()));
    }
    ::close(report[1]);
    ::close(go[0]);
    const int steps = 1 + static_cast<int>(rng() % 8);
    const bool mid_write = rng() % 3 == 0;  // kill right after a go: during the next commit
    char last = 0;
    for (int i = 0; i < steps; ++i) {
      ASSERT_EQ(::read(report[0], &last, 1), 1);
      if (i + 1 < steps || mid_write) {
        ASSERT_EQ(::write(go[1], "g", 1), 1);
      }
    }
    ::kill(pid, SIGKILL);
    int status = 0;
    ::waitpid(pid, &status, 0);
    ::close(report[0]);
    ::close(go[1]);
    ASSERT_TRUE(WIFSIGNALED(status)) << "child exited by itself: " << status;
    ++kills;
    Database db(path);
    ASSERT_EQ(db.integrity_check(), "ok");
    const bool on_disk = db.safety_latch().load().has_value();
    if (mid_write) {
      ++mid_write_kills;  // either state may be on disk; the file must be intact (checked)
    } else {
      EXPECT_EQ(on_disk, last == 'L') << "round " << round << ": acknowledged " << last;
      latched_kills += last == 'L';
    }
  }
  std::printf("latch crash test: %d SIGKILLs (%d after an acknowledged latch, %d mid-commit), 0 lost\n", kills,
              latched_kills, mid_write_kills);
  EXPECT_GT(latched_kills, 0);
}

// A block that does not check (a write torn by a power loss, a stray editor) is the fail-safe
// side: latched, and the reason says why.
TEST(SafetyLatch, ADamagedLatchFileLoadsAsLatched) {
  testing::TempDir dir("latch-damaged");
  Database db(dir.file("m.db"));
  auto latch = db.safety_latch();
  latch.clear();
  EXPECT_FALSE(latch.load());
  {
    std::fstream f(SafetyLatchRepository::file_for(dir.file("m.db")), std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(23);
    f.put('x');  // inside the "since" field: the checksum no longer matches
  }
  const auto l = db.safety_latch().load();
  ASSERT_TRUE(l);
  EXPECT_NE(l->reason.find("does not check"), std::string::npos) << l->reason;
  latch.clear();  // an operator's release rewrites it whole
  EXPECT_FALSE(db.safety_latch().load());
}

// A database from before the latch file: its latched row becomes the file's latch, once.
TEST(SafetyLatch, ALatchedRowOfAnOlderDatabaseIsMigrated) {
  testing::TempDir dir("latch-migrate");
  const std::string path = dir.file("m.db");
  { Database db(path); }
  std::remove(SafetyLatchRepository::file_for(path).c_str());
  {
    sql::Connection c(path, sql::Durability::kFull, 5.0, false);
    c.exec("INSERT INTO safety_latch(id, reason) VALUES(1, 'emergency stop (rest)')");
  }
  Database db(path);
  const auto l = db.safety_latch().load();
  ASSERT_TRUE(l);
  EXPECT_EQ(l->reason, "emergency stop (rest)");
  sql::Connection c(path, sql::Durability::kFull, 5.0, false);
  sql::Statement s(c, "SELECT COUNT(*) FROM safety_latch");
  ASSERT_TRUE(s.step());
  EXPECT_EQ(s.column_int(0), 0);  // moved, not copied: a release later cannot be undone by it
}

}  // namespace
}  // namespace magnav::db

// The crash test: a child process commits route versions and streams samples; the parent kills
// it with SIGKILL at seeded random moments, then checks that the file is intact and that every
// version whose commit had returned (the child reports them through a pipe) is present with
// its checksum.
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <chrono>
#include <cstring>
#include <map>
#include <random>
#include <thread>

#include "db/database.h"
#include "tests/db/test_util.h"

namespace magnav::db {
namespace {

struct Report {
  std::int64_t version_id;
  char checksum[32];
};
static_assert(sizeof(Report) <= PIPE_BUF, "one write() per report is atomic");

[[noreturn]] void child(const std::string& path, int fd, std::uint32_t seed) {
  try {
    Database db(path);
    auto routes = db.routes();
    auto runs = db.runs();
    auto writer = db.make_writer();
    std::mt19937 rng(seed);
    std::int64_t run_id = 0;
    for (std::int64_t seq = 0;; ++seq) {
      const std::size_t n = 2 + rng() % 300;
      const VersionInfo v =
          routes.save_by_name("route" + std::to_string(rng() % 4), "", testing::make_route(n, rng()));
      Report r{v.id, {}};
      std::snprintf(r.checksum, sizeof(r.checksum), "%s", v.checksum.c_str());
      if (::write(fd, &r, sizeof(r)) != static_cast<ssize_t>(sizeof(r))) ::_exit(3);
      if (run_id == 0) run_id = runs.create_run({v.id, "dcs", "crash", seed});
      for (int i = 0; i < 200; ++i) {
        Sample s;
        s.run_id = run_id;
        s.seq = seq * 200 + i;
        s.t_s = static_cast<double>(s.seq) * 0.1;
        writer->offer_sample(s);
      }
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "child: %s\n", e.what());
    ::_exit(2);
  }
}

TEST(Crash, SigkillAtRandomMomentsNeverLosesACommittedVersion) {
  // On tmpfs when available: a SIGKILL is a process crash, after which the kernel still holds
  // every write() the child made, so fsync plays no part in what this test checks (power-cut
  // safety rests on synchronous=FULL + WAL, db/README.md) and would only make it slow.
  testing::TempDir dir("crash", /*in_memory_fs=*/true);
  const std::string path = dir.file("crash.db");
  constexpr int kKills = 100;
  std::mt19937 rng(20261213);
  std::map<std::int64_t, std::string> committed;
  int killed_mid_write = 0;
  for (int kill_no = 0; kill_no < kKills; ++kill_no) {
    int fds[2];
    ASSERT_EQ(::pipe(fds), 0);
    const std::uint32_t child_seed = rng();
    const pid_t pid = ::fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
      ::close(fds[0]);
      child(path, fds[1], child_seed);
    }
    ::close(fds[1]);
    // Let the child commit 0..3 versions, then kill it somewhere in the next ~3 ms.
    const int wait_reports = static_cast<int>(rng() % 4);
    std::vector<Report> reports;
    for (int i = 0; i < wait_reports; ++i) {
      Report r;
      if (::read(fds[0], &r, sizeof(r)) != static_cast<ssize_t>(sizeof(r))) break;
      reports.push_back(r);
    }
    std::this_thread::sleep_for(std::chrono::microseconds(rng() % 3000));  // the random moment
    ::kill(pid, SIGKILL);
    int status = 0;
    ASSERT_EQ(::waitpid(pid, &status, 0), pid);
    if (WIFEXITED(status)) {
      ADD_FAILURE() << "child exited by itself with status " << WEXITSTATUS(status);
    } else {
      EXPECT_EQ(WTERMSIG(status), SIGKILL);
      ++killed_mid_write;
    }
    Report r;
    while (::read(fds[0], &r, sizeof(r)) == static_cast<ssize_t>(sizeof(r))) reports.push_back(r);
    ::close(fds[0]);
    for (const Report& x : reports) committed[x.version_id] = x.checksum;

    Database db(path);
    ASSERT_EQ(db.integrity_check(), "ok") << "after kill " << kill_no;
    auto routes = db.routes();
    for (const Report& x : reports) {  // the versions of this life: load, verify the checksum
      const StoredRoute s = routes.load_version_id(x.version_id);
      EXPECT_EQ(s.info.checksum, x.checksum);
    }
  }
  EXPECT_EQ(killed_mid_write, kKills);
  Database db(path);
  auto routes = db.routes();
  for (const auto& [id, checksum] : committed) {  // and every life's, at the end
    EXPECT_EQ(routes.load_version_id(id).info.checksum, checksum) << "version id " << id;
  }
  EXPECT_GT(committed.size(), 50u);
  std::printf("crash test: %d SIGKILLs, %zu committed versions verified, integrity ok\n", kKills,
              committed.size());
}

}  // namespace
}  // namespace magnav::db

// A run's files (server/api/run_files.h): where its live scan recording stands, and GET
// /api/v1/runs/{id}/scans.mcap as a function: the answers for off, missing, still written and
// complete, and that nothing but `<dir>/run-<id>-scans.mcap` is ever named. The streaming itself
// is the network shell's (tests/server/integration_test.cc ScanRecordingIsStreamed).
#include "server/api/run_files.h"

#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "server/storage/memory_store.h"

namespace magnav::api {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

class RunFilesTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::path(::testing::TempDir()) /
           ("run_files_test_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    storage::RunInfo r;
    r.route_id = 1;
    r.version = 1;
    r.method = "dcs";
    r.started_unix_s = 1.0e9;
    run_ = store_.create_run(r);
    other_ = store_.create_run(r);
  }
  void TearDown() override { fs::remove_all(dir_); }

  void write(const std::string& name, const std::string& bytes) {
    std::ofstream(dir_ / name, std::ios::binary) << bytes;
  }
  Response get(const std::string& dir, const std::string& id) {
    Router router;
    register_run_file_handlers(router, store_, dir);
    Request req;
    req.method = "GET";
    req.target = "/api/v1/runs/" + id + "/scans.mcap";
    EXPECT_TRUE(parse_target(req.target, &req.path, &req.query));
    return router.dispatch(req);
  }
  std::string detail(const Response& r) { return json::parse(r.body).value("detail", ""); }

  fs::path dir_;
  storage::MemoryStore store_;
  std::int64_t run_ = 0, other_ = 0;
};

TEST_F(RunFilesTest, StatesFollowTheFiles) {
  EXPECT_EQ(find_scan_file("", run_).state, ScanFileState::kOff);
  EXPECT_EQ(find_scan_file(dir_.string(), run_).state, ScanFileState::kNone);
  write("run-" + std::to_string(run_) + "-scans.mcap.part", "abc");
  ScanFile f = find_scan_file(dir_.string(), run_);
  EXPECT_EQ(f.state, ScanFileState::kWriting);
  EXPECT_EQ(f.bytes, 3u);
  // The rename after the summary: the complete file wins.
  write("run-" + std::to_string(run_) + "-scans.mcap", "abcdefg");
  f = find_scan_file(dir_.string(), run_);
  EXPECT_EQ(f.state, ScanFileState::kComplete);
  EXPECT_EQ(f.bytes, 7u);
  EXPECT_EQ(fs::path(f.path), dir_ / ("run-" + std::to_string(run_) + "-scans.mcap"));
  // Another run's file is not this run's.
  EXPECT_EQ(find_scan_file(dir_.string(), other_).state, ScanFileState::kNone);
}

TEST_F(RunFilesTest, RunsJsonSaysWhetherARecordingExists) {
  const storage::RunInfo run = store_.get_run(run_).value();
  EXPECT_TRUE(scan_recording_json("", run).is_null());
  EXPECT_TRUE(scan_recording_json(dir_.string(), run).is_null());
  write("run-" + std::to_string(run_) + "-scans.mcap.part", "ab");
  EXPECT_EQ(scan_recording_json(dir_.string(), run)["state"], "writing");
  write("run-" + std::to_string(run_) + "-scans.mcap", "abcd");
  const json j = scan_recording_json(dir_.string(), run);
  EXPECT_EQ(j["state"], "complete");
  EXPECT_EQ(j["bytes"], 4);
  EXPECT_EQ(j["href"], "/api/v1/runs/" + std::to_string(run_) + "/scans.mcap");
}

TEST_F(RunFilesTest, ScansEndpointAnswers) {
  const std::string id = std::to_string(run_);
  Response r = get("", id);
  EXPECT_EQ(r.status, 404);
  EXPECT_NE(detail(r).find("scan recording is off"), std::string::npos) << r.body;
  EXPECT_NE(detail(r).find("storage.scan_recording_dir"), std::string::npos) << r.body;
  r = get(dir_.string(), "999");
  EXPECT_EQ(r.status, 404);
  EXPECT_EQ(detail(r), "no run 999");
  r = get(dir_.string(), id);
  EXPECT_EQ(r.status, 404);
  EXPECT_NE(detail(r).find("has no scan recording"), std::string::npos) << r.body;
  write("run-" + id + "-scans.mcap.part", "partial");
  r = get(dir_.string(), id);
  EXPECT_EQ(r.status, 409);
  EXPECT_NE(detail(r).find("still being written"), std::string::npos) << r.body;
  EXPECT_TRUE(r.file_path.empty());
  write("run-" + id + "-scans.mcap", "complete");
  fs::remove(dir_ / ("run-" + id + "-scans.mcap.part"));
  r = get(dir_.string(), id);
  EXPECT_EQ(r.status, 200);
  EXPECT_EQ(r.content_type, "application/octet-stream");
  EXPECT_EQ(fs::path(r.file_path), dir_ / ("run-" + id + "-scans.mcap"));
  EXPECT_TRUE(r.body.empty()) << "the handler never reads the file: the network shell streams it";
  ASSERT_EQ(r.headers.size(), 1u);
  EXPECT_EQ(r.headers[0].second, "attachment; filename=\"run-" + id + "-scans.mcap\"");
}

// A reused run number (SQLite after deleting the last run; --db none after a restart): the
// earlier run's file, last written before this run started, is not this run's.
TEST_F(RunFilesTest, AnEarlierRunsFileWithTheSameNumberIsNotServed) {
  storage::RunInfo now;
  now.route_id = 1;
  now.started_unix_s =
      std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
  const std::int64_t id = store_.create_run(now);
  const fs::path file = dir_ / ("run-" + std::to_string(id) + "-scans.mcap");
  write(file.filename().string(), "old");
  fs::last_write_time(file, fs::file_time_type::clock::now() - std::chrono::hours(1));
  EXPECT_EQ(find_scan_file(dir_.string(), id, now.started_unix_s).state, ScanFileState::kNone);
  EXPECT_EQ(find_scan_file(dir_.string(), id).state, ScanFileState::kComplete);  // no start: no check
  EXPECT_TRUE(scan_recording_json(dir_.string(), store_.get_run(id).value()).is_null());
  const Response r = get(dir_.string(), std::to_string(id));
  EXPECT_EQ(r.status, 404);
  EXPECT_NE(detail(r).find("earlier run with the same number"), std::string::npos) << r.body;
  // Written during the run: this run's.
  fs::last_write_time(file, fs::file_time_type::clock::now());
  EXPECT_EQ(get(dir_.string(), std::to_string(id)).status, 200);
}

TEST(RunStart, FromUnixSecondsOrTheStoredText) {
  storage::RunInfo r;
  EXPECT_EQ(run_start_unix_s(r), 0.0);
  r.started = "2001-09-09T01:46:40.250Z";
  EXPECT_DOUBLE_EQ(run_start_unix_s(r), 1.0e9 + 0.25);
  r.started = "not a time";
  EXPECT_EQ(run_start_unix_s(r), 0.0);
  r.started_unix_s = 42.5;
  EXPECT_EQ(run_start_unix_s(r), 42.5);
}

TEST_F(RunFilesTest, NothingOutsideTheRecordingDirectory) {
  // The id is a positive integer or the request is refused: no path can be smuggled in.
  for (const std::string id : {"..", "%2e%2e", "1%2F..%2F..%2Fetc%2Fpasswd", "-1", "0", "1a"})
    EXPECT_EQ(get(dir_.string(), id).status, id == "1%2F..%2F..%2Fetc%2Fpasswd" ? 404 : 400) << id;
  // A symlink planted under the file's name is not followed.
  const fs::path outside = dir_.parent_path() / ("run_files_outside_" + std::to_string(::getpid()));
  std::ofstream(outside) << "secret";
  fs::create_symlink(outside, dir_ / ("run-" + std::to_string(run_) + "-scans.mcap"));
  EXPECT_EQ(find_scan_file(dir_.string(), run_).state, ScanFileState::kNone);
  const Response r = get(dir_.string(), std::to_string(run_));
  EXPECT_EQ(r.status, 404);
  EXPECT_TRUE(r.file_path.empty());
  fs::remove(outside);
}

}  // namespace
}  // namespace magnav::api

#include "server/api/run_files.h"

#include <chrono>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <system_error>

#include "server/api/run_mcap.h"
#include "server/api/scan_recording.h"

namespace magnav::api {

namespace fs = std::filesystem;

const char* to_string(ScanFileState s) {
  switch (s) {
    case ScanFileState::kOff: return "off";
    case ScanFileState::kNone: return "none";
    case ScanFileState::kWriting: return "writing";
    case ScanFileState::kComplete: return "complete";
  }
  return "none";
}

double run_start_unix_s(const storage::RunInfo& run) {
  if (run.started_unix_s > 0) return run.started_unix_s;
  std::tm tm{};
  double seconds = 0;
  if (std::sscanf(run.started.c_str(), "%4d-%2d-%2dT%2d:%2d:%lf", &tm.tm_year, &tm.tm_mon, &tm.tm_mday, &tm.tm_hour,
                  &tm.tm_min, &seconds) != 6)
    return 0;
  tm.tm_year -= 1900;
  tm.tm_mon -= 1;
  return static_cast<double>(timegm(&tm)) + seconds;
}

namespace {
// Last written before `not_before_unix_s` - 1 s: an earlier run's file.
bool stale(const fs::path& p, double not_before_unix_s) {
  if (not_before_unix_s <= 0) return false;
  std::error_code ec;
  const auto t = fs::last_write_time(p, ec);
  if (ec) return false;
  const double unix_s =
      std::chrono::duration<double>(std::chrono::file_clock::to_sys(t).time_since_epoch()).count();
  return unix_s < not_before_unix_s - 1.0;
}
}  // namespace

ScanFile find_scan_file(const std::string& dir, std::int64_t run_id, double not_before_unix_s) {
  ScanFile out;
  if (dir.empty()) return out;
  out.state = ScanFileState::kNone;
  const fs::path complete = fs::path(dir) / ScanRecorder::file_name(run_id);
  fs::path part = complete;
  part += ".part";
  std::error_code ec;
  // symlink_status: a link planted in the directory is not followed (it could lead anywhere).
  if (fs::is_regular_file(fs::symlink_status(complete, ec))) {
    out.state = ScanFileState::kComplete;
    out.path = complete.string();
  } else if (fs::is_regular_file(fs::symlink_status(part, ec))) {
    out.state = ScanFileState::kWriting;
    out.path = part.string();
  } else {
    return out;
  }
  if (stale(out.path, not_before_unix_s)) {
    out = ScanFile{ScanFileState::kNone, "", 0};
    return out;
  }
  out.bytes = fs::file_size(out.path, ec);
  if (ec) out.bytes = 0;
  return out;
}

std::string remove_scan_files(const std::string& dir, std::int64_t run_id) {
  if (dir.empty()) return "";
  const fs::path complete = fs::path(dir) / ScanRecorder::file_name(run_id);
  fs::path part = complete;
  part += ".part";
  std::string failed;
  for (const fs::path& p : {complete, part}) {
    std::error_code ec;
    if (!fs::is_regular_file(fs::symlink_status(p, ec))) continue;
    if (!fs::remove(p, ec) || ec)
      failed += (failed.empty() ? "" : "; ") + p.string() + ": " + (ec ? ec.message() : "not removed");
  }
  return failed;
}

nlohmann::json scan_recording_json(const std::string& dir, const storage::RunInfo& run) {
  const std::int64_t run_id = run.id;
  const ScanFile f = find_scan_file(dir, run_id, run_start_unix_s(run));
  if (f.state != ScanFileState::kComplete && f.state != ScanFileState::kWriting) return nullptr;
  return {{"state", to_string(f.state)},
          {"bytes", f.bytes},
          {"href", "/api/v1/runs/" + std::to_string(run_id) + "/scans.mcap"}};
}

namespace {

Response scans_response(storage::RouteStore& store, const std::string& dir, std::int64_t id) {
  const auto run = store.get_run(id);
  if (!run) throw ApiError(404, "no run " + std::to_string(id));
  const ScanFile f = find_scan_file(dir, id, run_start_unix_s(*run));
  switch (f.state) {
    case ScanFileState::kOff:
      throw ApiError(404, "scan recording is off on this server (config storage.scan_recording_dir is empty): run " +
                              std::to_string(id) + " has no scan recording");
    case ScanFileState::kNone:
      throw ApiError(404, "run " + std::to_string(id) +
                              " has no scan recording (no scan was recorded while it ran, it ran before "
                              "recording was on, or the file was removed; a file of an earlier run with "
                              "the same number is not served)");
    case ScanFileState::kWriting:
      throw ApiError(409, "the scan recording of run " + std::to_string(id) +
                              " is still being written (" + ScanRecorder::file_name(id) +
                              ".part): it is served once the run has ended and its summary is written");
    case ScanFileState::kComplete: break;
  }
  Response r;
  r.content_type = "application/octet-stream";
  r.file_path = f.path;
  r.headers.emplace_back("Content-Disposition", "attachment; filename=\"" + ScanRecorder::file_name(id) + "\"");
  return r;
}

}  // namespace

void register_run_file_handlers(Router& router, storage::RouteStore& store, std::string scan_recording_dir) {
  // The whole run as an MCAP file (run_mcap.h): for Foxglove, Lichtblick and the MCAP tools.
  router.add("GET", "/api/v1/runs/{id}/export", [&store](const Request& req, const PathParams& p) {
    const auto id = p.id("id");
    auto it = req.query.find("format");
    const std::string format = it == req.query.end() || it->second.empty() ? "mcap" : it->second;
    if (format != "mcap") throw ApiError(400, "format must be mcap");
    const RunExport run = gather_run_export(store, id);
    Response r;
    r.content_type = "application/octet-stream";
    r.body = run_to_mcap(run);
    r.headers.emplace_back("Content-Disposition", "attachment; filename=\"run" + std::to_string(id) + ".mcap\"");
    return r;
  });
  // The live scan recording (scan_recording.h), streamed from the disk by the network shell.
  router.add("GET", "/api/v1/runs/{id}/scans.mcap",
             [&store, dir = std::move(scan_recording_dir)](const Request&, const PathParams& p) {
               return scans_response(store, dir, p.id("id"));
             });
}

}  // namespace magnav::api

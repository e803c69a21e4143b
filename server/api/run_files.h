#pragma once
// A run's files for download (server/PROTOCOL.md "MCAP export", "Scan recording"): the MCAP export built from the
// store (GET /api/v1/runs/{id}/export?format=mcap) and the live scan recording the supervisor
// wrote to its disk (GET /api/v1/runs/{id}/scans.mcap, api/scan_recording.h). The scan file is
// never read here: the handler answers with its path (Response::file_path) and the network shell
// streams it, so a 350 MB recording is never held in memory.
#include <cstdint>
#include <string>

#include <nlohmann/json.hpp>

#include "server/api/router.h"
#include "server/storage/store.h"

namespace magnav::api {

// Where a run's scan recording stands. kOff: no storage.scan_recording_dir; kNone: no file (no
// scan arrived, or the run predates recording); kWriting: only `run-<id>-scans.mcap.part`
// exists (the run is still going, or its summary is being written; a crash leaves it so);
// kComplete: `run-<id>-scans.mcap`, summary and CRCs written, a regular file (never a symlink).
enum class ScanFileState { kOff, kNone, kWriting, kComplete };
const char* to_string(ScanFileState s);

struct ScanFile {
  ScanFileState state = ScanFileState::kOff;
  std::string path;         // the file's path (kComplete) or the .part's (kWriting)
  std::uintmax_t bytes = 0;  // its size now
};

// Looks in `dir` (storage.scan_recording_dir) for run `run_id`'s recording. The name is made
// from the number alone (ScanRecorder::file_name): nothing outside `dir` is ever looked at.
// A file last written more than 1 s before `not_before_unix_s` (the run's start; 0: no check)
// belongs to an earlier run that had the same number (a deleted last run's id is reused by
// SQLite; `--db none` counts from 1 at every start) and counts as absent.
ScanFile find_scan_file(const std::string& dir, std::int64_t run_id, double not_before_unix_s = 0);

// DELETE /api/v1/runs/{id}: removes run `run_id`'s recording from `dir`, the complete file and a
// `.part` left by a supervisor that died while writing it (regular files only: a link planted
// under the name is left alone, and nothing outside `dir` is named). Returns what could not be
// removed, "" when nothing is left (or `dir` is empty: recording off).
std::string remove_scan_files(const std::string& dir, std::int64_t run_id);

// The run's start in Unix seconds: started_unix_s, else its ISO-8601 UTC text; 0 when unknown.
double run_start_unix_s(const storage::RunInfo& run);

// The runs JSON's "scan_recording": null unless the run has a file, else {"state": "complete" |
// "writing", "bytes": N, "href": "/api/v1/runs/<id>/scans.mcap"}.
nlohmann::json scan_recording_json(const std::string& dir, const storage::RunInfo& run);

// GET /api/v1/runs/{id}/export (format mcap) and GET /api/v1/runs/{id}/scans.mcap.
void register_run_file_handlers(Router& router, storage::RouteStore& store, std::string scan_recording_dir);

}  // namespace magnav::api

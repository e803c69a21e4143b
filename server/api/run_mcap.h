#pragma once
// A stored run as an MCAP file (server/PROTOCOL.md "MCAP export"): what GET
// /api/v1/runs/{id}/export?format=mcap serves and `magnav export --run ID --mcap FILE` writes.
// Channels (JSON messages, JSON-schema schemas; times are the run's driver clock t_s in
// nanoseconds, the same clock the stored samples carry):
//   /magnav/state          magnav.Sample       every stored sample, as GET .../samples serves it
//   /magnav/pose_estimate  foxglove.PoseInFrame  the localized pose (frame "map")
//   /magnav/true_pose      foxglove.PoseInFrame  the simulator's true pose (only with truth)
//   /magnav/transitions    magnav.Transition   changes of the driving navigator, with the reason
//   /magnav/events         foxglove.Log        the run's events
//   /magnav/route          foxglove.SceneUpdate  the taught route as a line (one message)
//   /magnav/trails         foxglove.SceneUpdate  the estimate's and the true path as lines (one)
// plus a Metadata record "magnav_run" (route, version, method, seed, outcome, stats, ...) and
// the route file (db/ route JSON) as an Attachment. Any thread; no I/O.
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "db/run_types.h"
#include "nav/route_map.h"
#include "server/storage/store.h"

namespace magnav::api {

struct RunExport {
  storage::RunInfo run;
  std::string route_name;
  std::optional<nav::RouteMap> route;  // the version the run used; nullopt when gone
  std::vector<db::Sample> samples;
  std::vector<storage::TransitionRow> transitions;
  std::vector<db::Event> events;
};

// Reads everything of run `run_id` from the store; ApiError(404) when there is no such run.
RunExport gather_run_export(storage::RouteStore& store, std::int64_t run_id);

// The MCAP file of a run.
std::string run_to_mcap(const RunExport& run);

// The JSON schemas the file declares, by schema name (also used by the tests).
std::string mcap_schema(const std::string& name);

}  // namespace magnav::api

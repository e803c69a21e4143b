#include "server/storage/memory_store.h"

#include <chrono>

#include "db/checksum.h"
#include "db/route_repository.h"

namespace magnav::storage {

namespace {
double unix_now() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}
}  // namespace

// One checksum in the product: the one the database stores (db/checksum.h).
std::string route_checksum(const nav::RouteMap& map) { return db::route_checksum(map); }

TransitionRow transition_row(const db::Transition& t) {
  TransitionRow r;
  r.t_s = t.t_s;
  r.d_m = t.d_m;
  r.from = std::string(db::navigator_name(t.from).value_or("none"));
  r.to = std::string(db::navigator_name(t.to).value_or("none"));
  r.reason = t.reason;
  return r;
}

RouteInfo MemoryStore::summary(const Route& r) const {
  RouteInfo i = r.info;
  if (!r.versions.empty()) {
    const auto& v = r.versions.back().info;
    i.latest_version = v.version;
    i.length_m = v.length_m;
    i.node_count = v.node_count;
    i.scenario = v.scenario;
  }
  return i;
}

std::vector<RouteInfo> MemoryStore::list_routes() {
  std::lock_guard lock(mutex_);
  std::vector<RouteInfo> out;
  for (const auto& [id, r] : routes_) out.push_back(summary(r));
  return out;
}

std::optional<RouteInfo> MemoryStore::get_route(std::int64_t id) {
  std::lock_guard lock(mutex_);
  auto it = routes_.find(id);
  if (it == routes_.end()) return std::nullopt;
  return summary(it->second);
}

std::optional<RouteInfo> MemoryStore::find_route(const std::string& name) {
  std::lock_guard lock(mutex_);
  for (const auto& [id, r] : routes_)
    if (r.info.name == name) return summary(r);
  return std::nullopt;
}

std::int64_t MemoryStore::create_route(const std::string& name, const std::string& description) {
  std::lock_guard lock(mutex_);
  Route r;
  r.info.id = next_route_id_++;
  r.info.name = name;
  r.info.description = description;
  r.info.created_unix_s = unix_now();
  routes_[r.info.id] = r;
  return r.info.id;
}

bool MemoryStore::update_route(std::int64_t id, const std::optional<std::string>& name,
                               const std::optional<std::string>& description) {
  std::lock_guard lock(mutex_);
  auto it = routes_.find(id);
  if (it == routes_.end()) return false;
  if (name) it->second.info.name = *name;
  if (description) it->second.info.description = *description;
  return true;
}

DeleteResult MemoryStore::delete_route(std::int64_t id, bool force) {
  std::lock_guard lock(mutex_);
  auto it = routes_.find(id);
  if (it == routes_.end()) return DeleteResult::kNotFound;
  bool has_runs = false;
  for (const auto& [rid, run] : runs_) has_runs |= run.info.route_id == id;
  if (has_runs && !force) return DeleteResult::kHasRuns;
  for (auto r = runs_.begin(); r != runs_.end();) {
    if (r->second.info.route_id == id) {
      sample_count_ -= r->second.samples.size();
      r = runs_.erase(r);
    } else {
      ++r;
    }
  }
  routes_.erase(it);
  return DeleteResult::kDeleted;
}

std::vector<VersionInfo> MemoryStore::list_versions(std::int64_t route_id) {
  std::lock_guard lock(mutex_);
  std::vector<VersionInfo> out;
  auto it = routes_.find(route_id);
  if (it != routes_.end())
    for (const auto& v : it->second.versions) out.push_back(v.info);
  return out;
}

int MemoryStore::add_version(std::int64_t route_id, const nav::RouteMap& map,
                             const std::vector<nav::Pose2>& true_trajectory,
                             const RouteOrigin& origin) {
  db::check_route_map(map);
  db::check_provenance({origin.scenario, true_trajectory});
  std::lock_guard lock(mutex_);
  auto it = routes_.find(route_id);
  if (it == routes_.end()) return 0;
  return append_version(it->second, map, true_trajectory, origin.scenario);
}

int MemoryStore::append_version(Route& r, const nav::RouteMap& map,
                                const std::vector<nav::Pose2>& true_trajectory,
                                const std::string& scenario) {
  Version v;
  v.info.version = static_cast<int>(r.versions.size()) + 1;
  v.info.created_unix_s = unix_now();
  v.info.node_count = map.size();
  v.info.length_m = map.length_m();
  v.info.checksum = route_checksum(map);
  v.map = map;
  v.trajectory = true_trajectory;
  v.info.scenario = scenario;
  v.info.true_path_count = true_trajectory.size();
  r.versions.push_back(std::move(v));
  return r.versions.back().info.version;
}

RouteStore::SavedVersion MemoryStore::save_route(const std::string& name, const std::string& description,
                                                 const nav::RouteMap& map,
                                                 const std::vector<nav::Pose2>& true_trajectory,
                                                 const RouteOrigin& origin) {
  db::check_route_name(name);  // the same refusals as the database
  db::check_route_map(map);
  db::check_provenance({origin.scenario, true_trajectory});
  std::lock_guard lock(mutex_);
  Route* route = nullptr;
  for (auto& [id, r] : routes_) {
    if (r.info.name == name) {
      route = &r;
      break;
    }
  }
  if (route == nullptr) {
    Route r;
    r.info.id = next_route_id_++;
    r.info.name = name;
    r.info.description = description;
    r.info.created_unix_s = unix_now();
    route = &(routes_[r.info.id] = r);
  }
  return {route->info.id, append_version(*route, map, true_trajectory, origin.scenario)};
}

std::optional<nav::RouteMap> MemoryStore::load_version(std::int64_t route_id, int version) {
  std::lock_guard lock(mutex_);
  auto it = routes_.find(route_id);
  if (it == routes_.end() || version < 1 ||
      version > static_cast<int>(it->second.versions.size()))
    return std::nullopt;
  return it->second.versions[static_cast<std::size_t>(version - 1)].map;
}

std::vector<nav::Pose2> MemoryStore::load_trajectory(std::int64_t route_id, int version) {
  std::lock_guard lock(mutex_);
  auto it = routes_.find(route_id);
  if (it == routes_.end() || version < 1 ||
      version > static_cast<int>(it->second.versions.size()))
    return {};
  return it->second.versions[static_cast<std::size_t>(version - 1)].trajectory;
}

std::int64_t MemoryStore::create_run(const RunInfo& run) {
  std::lock_guard lock(mutex_);
  Run r;
  r.info = run;
  r.info.id = next_run_id_++;
  runs_[r.info.id] = r;
  return r.info.id;
}

void MemoryStore::finish_run(std::int64_t id, double ended_unix_s, const std::string& outcome,
                             const RunStats& stats) {
  std::lock_guard lock(mutex_);
  auto it = runs_.find(id);
  if (it == runs_.end()) return;
  it->second.info.ended_unix_s = ended_unix_s;
  it->second.info.outcome = outcome;
  it->second.info.stats = stats;
}

std::vector<RunInfo> MemoryStore::list_runs() {
  std::lock_guard lock(mutex_);
  std::vector<RunInfo> out;
  for (const auto& [id, r] : runs_) out.push_back(r.info);
  return out;
}

std::optional<RunInfo> MemoryStore::get_run(std::int64_t id) {
  std::lock_guard lock(mutex_);
  auto it = runs_.find(id);
  if (it == runs_.end()) return std::nullopt;
  return it->second.info;
}

int MemoryStore::abort_open_runs(double now_unix_s) {
  std::lock_guard lock(mutex_);
  int n = 0;
  for (auto& [id, r] : runs_) {
    if (r.info.outcome == "running") {
      r.info.outcome = "interrupted";
      r.info.ended_unix_s = now_unix_s;
      ++n;
    }
  }
  return n;
}

bool MemoryStore::discard_run(std::int64_t id) {
  std::lock_guard lock(mutex_);
  merge_pending();
  auto it = runs_.find(id);
  if (it == runs_.end() || it->second.info.outcome != "running" || !it->second.samples.empty())
    return false;
  runs_.erase(it);
  return true;
}

RunDeleteResult MemoryStore::delete_run(std::int64_t id) {
  std::lock_guard lock(mutex_);
  merge_pending();
  auto it = runs_.find(id);
  if (it == runs_.end()) return RunDeleteResult::kNotFound;
  if (it->second.info.outcome == "running") return RunDeleteResult::kRunning;
  sample_count_ -= it->second.samples.size();
  runs_.erase(it);
  return RunDeleteResult::kDeleted;
}

void MemoryStore::merge_pending() {
  std::lock_guard p(pending_mutex_);
  for (const db::Sample& s : pending_) {
    auto it = runs_.find(s.run_id);
    if (it == runs_.end()) continue;
    it->second.samples.push_back(s);
    ++sample_count_;
  }
  pending_.clear();
}

bool MemoryStore::offer_sample(const db::Sample& sample) {
  std::lock_guard p(pending_mutex_);
  if (pending_.size() >= pending_capacity_) {
    dropped_.fetch_add(1);
    return false;
  }
  pending_.push_back(sample);
  std::unique_lock lock(mutex_, std::try_to_lock);
  if (!lock.owns_lock()) return true;  // a reader has the tables: merged later
  for (const db::Sample& s : pending_) {
    auto it = runs_.find(s.run_id);
    if (it == runs_.end()) continue;
    it->second.samples.push_back(s);
    ++sample_count_;
  }
  pending_.clear();
  return true;
}

void MemoryStore::record_transition(db::Transition transition) {
  std::lock_guard lock(mutex_);
  auto it = runs_.find(transition.run_id);
  if (it != runs_.end()) it->second.transitions.push_back(std::move(transition));
}

void MemoryStore::record_event(db::Event event) {
  std::lock_guard lock(mutex_);
  if (!event.run_id) return;
  auto it = runs_.find(*event.run_id);
  if (it != runs_.end()) it->second.events.push_back(std::move(event));
}

void MemoryStore::post(std::function<void()> job) {
  try {
    job();
  } catch (const std::exception& e) {
    std::function<void(const std::string&)> hook;
    {
      std::lock_guard lock(mutex_);
      hook = failure_hook_;
    }
    if (hook) hook(e.what());
  }
}

void MemoryStore::flush() {
  std::lock_guard lock(mutex_);
  merge_pending();
}

std::size_t MemoryStore::samples_queued() const {
  std::lock_guard p(pending_mutex_);
  return pending_.size();
}

void MemoryStore::set_failure_hook(std::function<void(const std::string&)> hook) {
  std::lock_guard lock(mutex_);
  failure_hook_ = std::move(hook);
}

std::vector<db::Sample> MemoryStore::samples(std::int64_t run_id) {
  std::lock_guard lock(mutex_);
  merge_pending();
  auto it = runs_.find(run_id);
  return it == runs_.end() ? std::vector<db::Sample>{} : it->second.samples;
}

std::vector<db::Event> MemoryStore::run_events(std::int64_t run_id) {
  std::lock_guard lock(mutex_);
  auto it = runs_.find(run_id);
  return it == runs_.end() ? std::vector<db::Event>{} : it->second.events;
}

std::vector<TransitionRow> MemoryStore::transitions(std::int64_t run_id) {
  std::lock_guard lock(mutex_);
  auto it = runs_.find(run_id);
  std::vector<TransitionRow> out;
  if (it == runs_.end()) return out;
  for (const db::Transition& t : it->second.transitions) out.push_back(transition_row(t));
  return out;
}

std::uint64_t MemoryStore::stored_sample_count() {
  std::lock_guard lock(mutex_);
  merge_pending();
  return sample_count_;
}

void MemoryStore::latch_estop(const std::string& reason) {
  std::lock_guard lock(mutex_);
  estop_latch_ = reason;
}

void MemoryStore::clear_estop_latch() {
  std::lock_guard lock(mutex_);
  estop_latch_.reset();
}

std::optional<std::string> MemoryStore::estop_latch() {
  std::lock_guard lock(mutex_);
  return estop_latch_;
}

}  // namespace magnav::storage

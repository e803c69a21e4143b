#include "server/demo/run_store.h"

#include <map>
#include <stdexcept>

#include "db/database.h"
#include "server/demo/report.h"

namespace magnav::demo {

namespace {

db::Sample to_db_sample(const RunSample& s, std::int64_t run_id, std::int64_t seq) {
  db::Sample d;
  d.run_id = run_id;
  d.seq = seq;
  d.t_s = s.t_s;
  d.d_m = s.d_est_m;
  d.node_index = s.node_index;
  d.x_m = s.pose_estimate.x_m;  // as the live server stores it: the core's teach frame
  d.y_m = s.pose_estimate.y_m;
  d.theta_rad = s.pose_estimate.theta_rad;
  d.true_x_m = s.x_true_m;
  d.true_y_m = s.y_true_m;
  d.lateral_error_m = s.lateral_error_m;
  d.true_along_m = s.along_true_m;
  d.winner = s.winner;
  d.priority = s.priority;
  d.pm = s.pm;
  d.dgl_m = s.dgl_m;
  d.dgr_m = s.dgr_m;
  d.v_mps = s.v_mps;
  d.omega_radps = s.omega_radps;
  d.stop = s.stop;
  d.confidence = s.confidence;
  return d;
}

// The run table's outcome vocabulary: done, stopped, failed.
const char* db_outcome(Outcome o) {
  switch (o) {
    case Outcome::kCompleted: return "done";
    case Outcome::kTimedOut:
    case Outcome::kStalled: return "stopped";
    default: return "failed";
  }
}

class DbRunStore : public RunStore {
 public:
  explicit DbRunStore(const std::string& path) : path_(path), db_(path) {}

  std::string store_demo(const DemoReport& rep) override {
    std::vector<std::shared_ptr<const TaughtRoute>> teach = rep.teach;
    return store(rep.scenario, "demo", teach, rep.runs);
  }
  std::string store_tour(const TourReport& rep) override {
    std::vector<std::shared_ptr<const TaughtRoute>> teach;
    if (rep.teach) teach.push_back(rep.teach);
    return store(rep.scenario, "tour", teach, rep.runs);
  }

 private:
  std::string store(const std::string& scenario, const std::string& kind,
                    const std::vector<std::shared_ptr<const TaughtRoute>>& teach,
                    const std::vector<RunResult>& runs) {
    db::RouteRepository routes = db_.routes();
    db::RunRepository run_repo = db_.runs();
    std::map<std::uint64_t, std::int64_t> version_by_seed;
    for (const auto& t : teach) {
      if (!t || !t->error.empty() || !t->map) continue;
      const std::string name = kind + " " + scenario + " seed " + std::to_string(t->seed);
      const db::VersionInfo v = routes.save_by_name(
          name, "taught by magnav " + kind + " on scenario " + scenario + ", seed " + std::to_string(t->seed),
          *t->map, db::VersionSource::kTeach, {scenario, t->true_trajectory});
      version_by_seed[t->seed] = v.id;
    }
    auto writer = db_.make_writer();
    int stored = 0, skipped = 0;
    std::size_t samples = 0;
    for (const auto& r : runs) {
      // Tours share the one map taught with the first seed.
      auto it = kind == "tour" ? version_by_seed.begin() : version_by_seed.find(r.seed);
      if (it == version_by_seed.end()) {
        ++skipped;
        continue;
      }
      db::RunSpec spec;
      spec.route_version_id = it->second;
      spec.method = std::string(nav::to_string(r.method));
      spec.scenario = scenario;
      spec.seed = r.seed;
      spec.day = r.day;
      const std::int64_t id = run_repo.create_run(spec);
      std::int64_t seq = 0;
      for (const auto& s : r.samples) {
        const db::Sample ds = to_db_sample(s, id, seq++);
        if (!writer->offer_sample(ds)) {
          writer->flush();
          if (!writer->offer_sample(ds)) throw std::runtime_error("--db " + path_ + ": sample queue stays full");
        }
      }
      samples += r.samples.size();
      std::int64_t tseq = 0;
      for (const auto& t : r.transitions) {
        db::Transition dt;
        dt.run_id = id;
        dt.seq = tseq++;
        dt.t_s = t.t_s;
        dt.d_m = t.d_est_m;
        dt.from = t.from;
        dt.to = t.to;
        dt.reason = "arbiter";
        writer->record_transition(std::move(dt));
      }
      writer->flush();
      nlohmann::json stats = to_json(r);
      stats.erase("transitions");
      run_repo.finish_run(id, db_outcome(r.outcome), stats.dump());
      ++stored;
    }
    writer->flush();
    const db::RunWriter::Stats st = writer->stats();
    std::string out = "stored " + std::to_string(stored) + " run(s), " + std::to_string(st.samples_written) +
                      " sample(s), " + std::to_string(st.transitions_written) + " transition(s) in " + path_;
    if (skipped > 0) out += "; " + std::to_string(skipped) + " run(s) without a taught route not stored";
    if (st.samples_dropped > 0 || st.failed_records > 0) {
      out += "; WARNING dropped " + std::to_string(st.samples_dropped) + ", failed " +
             std::to_string(st.failed_records) + " (" + st.last_error + ")";
    }
    (void)samples;
    return out;
  }

  std::string path_;
  db::Database db_;
};

}  // namespace

std::unique_ptr<RunStore> open_run_store(const std::string& path) {
  return std::make_unique<DbRunStore>(path);
}

}  // namespace magnav::demo

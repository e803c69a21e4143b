#include "server/demo/batch.h"

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <deque>
#include <mutex>
#include <stdexcept>

#include "server/demo/parallel.h"
#include "server/demo/progress.h"
#include "server/drivers/sim/scenario.h"
#include "server/drivers/sim/simulator.h"

namespace magnav::demo {

std::vector<nav::Method> parse_methods(const std::vector<std::string>& names) {
  std::vector<nav::Method> out;
  for (const auto& n : names) {
    nav::Method m;
    if (!nav::parse_method(n, &m)) throw std::invalid_argument("unknown method '" + n + "'");
    out.push_back(m);
  }
  return out;
}

MethodSummary summarize(nav::Method method, bool extension, const std::vector<const RunResult*>& runs) {
  MethodSummary s;
  s.method = method;
  s.extension = extension;
  double drive_time = 0.0, drive_dist = 0.0;
  std::array<double, nav::kNavigatorCount> time{}, dist{};
  long switch_sum = 0;
  bool first = true;
  for (const RunResult* r : runs) {
    ++s.runs;
    ++s.outcomes[static_cast<int>(r->outcome)];
    if (r->outcome == Outcome::kNotEvaluated) continue;
    ++s.evaluated;
    s.lateral.merge(r->lateral);
    s.along.merge(r->along);
    for (int i = 0; i < nav::kNavigatorCount; ++i) {
      time[i] += r->counts.time_by_navigator_s[i];
      dist[i] += r->counts.distance_by_navigator_m[i];
      drive_time += r->counts.time_by_navigator_s[i];
      drive_dist += r->counts.distance_by_navigator_m[i];
    }
    switch_sum += r->counts.switches;
    s.switches_min = first ? r->counts.switches : std::min(s.switches_min, r->counts.switches);
    s.switches_max = first ? r->counts.switches : std::max(s.switches_max, r->counts.switches);
    first = false;
    s.obstacle_stops += r->counts.obstacle_stops;
    if (r->outcome == Outcome::kCollided) ++s.collisions;
    if (std::isfinite(r->min_clearance_m)) {
      s.min_clearance_m = std::isfinite(s.min_clearance_m) ? std::min(s.min_clearance_m, r->min_clearance_m)
                                                           : r->min_clearance_m;
    }
  }
  for (int i = 0; i < nav::kNavigatorCount; ++i) {
    s.time_share[i] = drive_time > 0.0 ? time[i] / drive_time : 0.0;
    s.distance_share[i] = drive_dist > 0.0 ? dist[i] / drive_dist : 0.0;
  }
  s.switches_mean = s.evaluated > 0 ? static_cast<double>(switch_sum) / s.evaluated : 0.0;
  return s;
}

double desired_path_length(const std::shared_ptr<const sim::Scenario>& scenario) {
  const auto& path = scenario->desired_path;
  double len = 0.0;
  for (std::size_t i = 1; i < path.size(); ++i) len += (path[i] - path[i - 1]).norm();
  return len;
}

namespace {

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

std::string run_line(const RunResult& r) {
  char buf[256];
  std::snprintf(buf, sizeof buf, "%s seed %llu %-14s %-11s mean %.3f m max %.3f m, %.0f m in %.0f s",
                r.kind.c_str(), static_cast<unsigned long long>(r.seed),
                std::string(nav::to_string(r.method)).c_str(), std::string(to_string(r.outcome)).c_str(),
                r.lateral.mean(), r.lateral.max, r.distance_m, r.duration_s);
  std::string s = buf;
  if (r.outcome == Outcome::kNotEvaluated || r.outcome != Outcome::kCompleted) s += " (" + r.detail + ")";
  return s;
}

// Runs the teach jobs then the repeat jobs, with progress; fills results in place.
class Batch {
 public:
  // repeat_noun: what the repeat runs are called in the header ("repeats", "tours").
  Batch(std::string title, const BatchControl& control, std::size_t teach_runs,
        std::size_t repeat_runs, double route_length_m, const std::string& repeat_noun = "repeats")
      : control_(control),
        threads_(resolve_thread_count(control.threads)),
        progress_(std::move(title), teach_runs + repeat_runs,
                  route_length_m * static_cast<double>(teach_runs + repeat_runs), control.progress_tty, stdout,
                  std::to_string(teach_runs) + " teach + " + std::to_string(repeat_runs) + " " +
                      (repeat_runs == 1 ? repeat_noun.substr(0, repeat_noun.size() - 1) : repeat_noun)) {}

  int threads() const { return threads_; }

  void teach(const std::shared_ptr<const sim::Scenario>& scenario, const nav::NavOptions& nav_options,
             const std::vector<std::uint64_t>& seeds, double max_duration_s,
             std::vector<std::shared_ptr<const TaughtRoute>>* out) {
    out->assign(seeds.size(), nullptr);
    run_jobs(
        seeds.size(), threads_,
        [&](std::size_t i) {
          auto t = std::make_shared<TaughtRoute>(teach_route(scenario, nav_options, seeds[i], max_duration_s));
          distance_m_.fetch_add(t->true_length_m, std::memory_order_relaxed);
          char buf[200];
          std::snprintf(buf, sizeof buf, "teach seed %llu: %s, %zu nodes, %.1f m in %.0f s",
                        static_cast<unsigned long long>(seeds[i]), t->error.empty() ? "ok" : t->error.c_str(),
                        t->map ? t->map->size() : 0, t->true_length_m, t->duration_s);
          (*out)[i] = std::move(t);
          finished(buf);
        },
        [&] { tick(); });
  }

  void repeat(const std::vector<RepeatSpec>& specs, const nav::NavOptions& nav_options,
              const EvaluationOptions& eval, std::vector<RunResult>* out) {
    out->assign(specs.size(), RunResult{});
    run_jobs(
        specs.size(), threads_,
        [&](std::size_t i) {
          (*out)[i] = run_repeat(specs[i], nav_options, eval, &distance_m_);
          finished(run_line((*out)[i]));
        },
        [&] { tick(); });
  }

  void finish() {
    tick();
    if (!control_.quiet) {
      progress_.update(done_, distance_m_.load(), true);
      progress_.finish();
    }
  }

 private:
  void finished(std::string line) {
    std::lock_guard<std::mutex> lock(mu_);
    lines_.push_back(std::move(line));
  }
  void tick() {
    std::deque<std::string> lines;
    {
      std::lock_guard<std::mutex> lock(mu_);
      lines.swap(lines_);
    }
    done_ += lines.size();
    if (control_.quiet) return;
    if (!progress_.tty()) {
      for (const auto& l : lines) progress_.log("[" + std::to_string(++logged_) + "] " + l);
    }
    progress_.update(done_, distance_m_.load(), !lines.empty());
  }

  BatchControl control_;
  int threads_;
  Progress progress_;
  std::atomic<double> distance_m_{0.0};
  std::mutex mu_;
  std::deque<std::string> lines_;
  std::size_t done_ = 0;
  std::size_t logged_ = 0;
};

}  // namespace

DemoReport run_demo_batch(std::shared_ptr<const sim::Scenario> scenario, const std::string& name,
                          const std::string& path, const nav::NavOptions& nav_options,
                          const DemoOptions& options, const BatchControl& control) {
  const auto wall0 = std::chrono::steady_clock::now();
  DemoReport rep;
  rep.scenario = name;
  rep.scenario_path = path;
  rep.scenario_name = sim::scenario_info(*scenario).name;
  rep.paper_course = rep.scenario_name == kPaperCourse;
  rep.options = options;
  const std::vector<nav::Method> paper = parse_methods(options.methods);
  const std::vector<nav::Method> ext = parse_methods(options.extension_methods);
  std::vector<nav::Method> all = paper;
  all.insert(all.end(), ext.begin(), ext.end());
  rep.repeat_day = options.repeat_day >= 0 ? options.repeat_day : scenario->repeat_day;
  for (int i = 0; i < options.seeds; ++i) rep.seeds.push_back(options.first_seed + static_cast<std::uint64_t>(i));

  Batch batch("demo on '" + name + "'", control, rep.seeds.size(), rep.seeds.size() * all.size(),
              desired_path_length(scenario));
  rep.threads = batch.threads();
  batch.teach(scenario, nav_options, rep.seeds, options.teach_max_duration_seconds, &rep.teach);

  std::vector<RepeatSpec> specs;
  for (std::size_t s = 0; s < rep.seeds.size(); ++s) {
    for (nav::Method m : all) {
      RepeatSpec spec;
      spec.scenario = scenario;
      spec.route = rep.teach[s];
      spec.method = m;
      spec.seed = rep.seeds[s];
      spec.sim_seed = repeat_sim_seed(rep.seeds[s]);
      spec.day = rep.repeat_day;
      spec.kind = "repeat";
      spec.keep_samples = control.keep_samples;
      specs.push_back(spec);
    }
  }
  batch.repeat(specs, nav_options, options.evaluation, &rep.runs);
  batch.finish();

  for (std::size_t s = 0; s < rep.teach.size(); ++s) {
    if (!rep.teach[s]->error.empty()) {
      rep.errors.push_back("teach seed " + std::to_string(rep.seeds[s]) + ": " + rep.teach[s]->error);
    }
  }
  for (const auto& r : rep.runs) {
    if (r.outcome == Outcome::kNotEvaluated) {
      rep.errors.push_back("repeat seed " + std::to_string(r.seed) + " " +
                           std::string(nav::to_string(r.method)) + ": " + r.detail);
    }
  }
  for (std::size_t k = 0; k < all.size(); ++k) {
    std::vector<const RunResult*> mine;
    for (const auto& r : rep.runs) {
      if (r.method == all[k]) mine.push_back(&r);
    }
    rep.methods.push_back(summarize(all[k], k >= paper.size(), mine));
  }
  rep.wall_time_s = seconds_since(wall0);
  return rep;
}

TourReport run_tour_batch(std::shared_ptr<const sim::Scenario> scenario, const std::string& name,
                          const std::string& path, const nav::NavOptions& nav_options,
                          const TourOptions& options, const BatchControl& control) {
  const auto wall0 = std::chrono::steady_clock::now();
  TourReport rep;
  rep.scenario = name;
  rep.scenario_path = path;
  rep.options = options;
  const nav::Method method = parse_methods({options.method}).front();
  rep.day = options.day >= 0 ? options.day : scenario->repeat_day;

  Batch batch("tour on '" + name + "'", control, 1, static_cast<std::size_t>(options.runs),
              desired_path_length(scenario), "tours");
  rep.threads = batch.threads();
  std::vector<std::shared_ptr<const TaughtRoute>> teach;
  batch.teach(scenario, nav_options, {options.first_seed}, options.teach_max_duration_seconds, &teach);
  rep.teach = teach.front();

  std::vector<RepeatSpec> specs;
  for (int i = 0; i < options.runs; ++i) {
    RepeatSpec spec;
    spec.scenario = scenario;
    spec.route = rep.teach;
    spec.method = method;
    spec.seed = options.first_seed + 1 + static_cast<std::uint64_t>(i);
    spec.sim_seed = repeat_sim_seed(spec.seed);
    spec.day = rep.day;
    spec.kind = "tour";
    spec.keep_samples = control.keep_samples;
    specs.push_back(spec);
  }
  batch.repeat(specs, nav_options, options.evaluation, &rep.runs);
  batch.finish();

  if (!rep.teach->error.empty()) rep.errors.push_back("teach: " + rep.teach->error);
  std::vector<const RunResult*> all;
  for (const auto& r : rep.runs) {
    all.push_back(&r);
    if (r.outcome == Outcome::kNotEvaluated) {
      rep.errors.push_back("tour seed " + std::to_string(r.seed) + ": " + r.detail);
    }
  }
  rep.summary = summarize(method, false, all);
  rep.wall_time_s = seconds_since(wall0);
  return rep;
}

}  // namespace magnav::demo

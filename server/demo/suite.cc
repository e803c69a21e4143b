#include "server/demo/suite.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <set>
#include <stdexcept>

#include "server/drivers/sim/scenario.h"

namespace magnav::demo {

// Each seed teaches its own route: one whose true trajectory falls short of the desired path (the
// teach driver stopped early) judges its runs on part of the course. Said, not hidden.
std::vector<std::string> find_short_teaches(const DemoReport& d, double course_length_m,
                                            double min_fraction) {
  std::vector<std::string> out;
  std::set<std::uint64_t> seen;
  for (const RunResult& r : d.runs) {
    // A run not evaluated has no taught route; the errors say why.
    if (r.outcome == Outcome::kNotEvaluated || !seen.insert(r.seed).second) continue;
    if (r.route_length_m >= min_fraction * course_length_m) continue;
    char buf[160];
    std::snprintf(buf, sizeof buf, "seed %llu: taught %.0f m of the course's %.0f m",
                  static_cast<unsigned long long>(r.seed), r.route_length_m, course_length_m);
    out.emplace_back(buf);
  }
  return out;
}

namespace {

using nlohmann::json;

std::string method_label(nav::Method m) { return std::string(nav::to_string(m)); }

json stats_json(const ErrorStats& e) {
  return {{"mean_m", e.mean()}, {"p50_m", e.quantile(0.5)}, {"p95_m", e.quantile(0.95)},
          {"max_m", e.max},     {"weight_m", e.weight}};
}

json outcomes_json(const std::array<int, kOutcomeCount>& o) {
  json j = json::object();
  for (int i = 0; i < kOutcomeCount; ++i) j[std::string(to_string(static_cast<Outcome>(i)))] = o[i];
  return j;
}

// "left_path 2, stalled 1" for the outcomes other than completed.
std::string failures(const std::array<int, kOutcomeCount>& o) {
  std::string s;
  for (int i = 1; i < kOutcomeCount; ++i) {
    if (o[i] == 0) continue;
    if (!s.empty()) s += ", ";
    s += std::string(to_string(static_cast<Outcome>(i))) + " " + std::to_string(o[i]);
  }
  return s;
}

// "0.123", or "-" when there is no figure (no completed run).
std::string metres(double v) {
  if (!std::isfinite(v)) return "-";
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3f", v);
  return buf;
}

}  // namespace

std::vector<std::string> suite_course_files(const std::string& dir, const std::vector<std::string>& only) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) throw std::runtime_error("suite '" + dir + "' is not a directory");
  std::vector<std::string> files;
  std::set<std::string> wanted(only.begin(), only.end()), found;
  for (const auto& entry : fs::directory_iterator(dir)) {
    if (entry.path().extension() != ".json") continue;
    const std::string stem = entry.path().stem().string();
    if (!wanted.empty() && !wanted.count(stem)) continue;
    found.insert(stem);
    files.push_back(entry.path().string());
  }
  for (const auto& w : wanted)
    if (!found.count(w)) throw std::runtime_error("suite '" + dir + "' has no course '" + w + "' (" + w + ".json)");
  if (files.empty()) throw std::runtime_error("suite '" + dir + "' holds no course (*.json)");
  std::sort(files.begin(), files.end());
  return files;
}

namespace {

// Per method, the course's runs of the batch d: outcomes and the lateral error of the completed.
void add_course_methods(const DemoReport& d, const std::vector<std::pair<nav::Method, bool>>& methods,
                        SuiteCourse* out) {
  SuiteCourse& course = *out;
  for (const auto& [m, ext] : methods) {
    SuiteCourseMethod cm;
    cm.method = m;
    cm.extension = ext;
    for (const RunResult& r : d.runs) {
      if (r.method != m) continue;
      ++cm.runs;
      cm.runs_by_seed.push_back({r.seed, r.outcome, r.detail, r.progress_m, r.route_length_m, r.lateral.mean(),
                                 r.lateral.quantile(0.95), r.lateral.max, r.lateral.weight});
      ++cm.outcomes[static_cast<int>(r.outcome)];
      if (r.outcome != Outcome::kCompleted) continue;
      ++cm.completed;
      cm.lateral_completed.merge(r.lateral);
    }
    course.methods.push_back(std::move(cm));
  }
}

// Method i over the courses: completion, mean of course means, the worst course.
void summarize_method(const std::vector<SuiteCourse>& courses, std::size_t i, SuiteMethodSummary* out) {
  SuiteMethodSummary& s = *out;
  double mean_sum = 0.0;
  bool have_worst = false;
  for (const SuiteCourse& course : courses) {
    const SuiteCourseMethod& cm = course.methods[i];
    ++s.courses;
    s.runs += cm.runs;
    s.completed += cm.completed;
    s.lateral_completed.merge(cm.lateral_completed);
    if (cm.runs > 0 && cm.completed == cm.runs) ++s.courses_all_completed;
    const double mean = cm.lateral_completed.mean();
    if (cm.completed > 0) {
      ++s.courses_with_completion;
      mean_sum += mean;
      if (mean <= kPaperMeanLateralErrorMeters) ++s.courses_within_paper;
    }
    // Worst: the lowest completion fraction, then the highest mean (a course without any
    // completed run is worse than any with one).
    const double frac = cm.runs > 0 ? static_cast<double>(cm.completed) / cm.runs : 0.0;
    const double worst_frac = s.worst_course_runs > 0
                                  ? static_cast<double>(s.worst_course_completed) / s.worst_course_runs
                                  : 0.0;
    const double m = cm.completed > 0 ? mean : INFINITY;
    const double wm = s.worst_course_completed > 0 ? s.worst_course_mean_m : INFINITY;
    if (!have_worst || frac < worst_frac || (frac == worst_frac && m > wm)) {
      have_worst = true;
      s.worst_course = course.name;
      s.worst_course_completed = cm.completed;
      s.worst_course_runs = cm.runs;
      s.worst_course_mean_m = cm.completed > 0 ? mean : nav::kNaN;
    }
  }
  s.mean_of_course_means_m = s.courses_with_completion > 0 ? mean_sum / s.courses_with_completion : nav::kNaN;
}

}  // namespace

SuiteReport run_suite(const std::string& dir, const std::vector<std::string>& files,
                      const std::vector<std::shared_ptr<const sim::Scenario>>& scenarios,
                      const nav::NavOptions& nav_options, const DemoOptions& options,
                      const BatchControl& control,
                      const std::function<void(const SuiteReport&, const SuiteCourse&)>& on_course) {
  const auto t0 = std::chrono::steady_clock::now();
  SuiteReport rep;
  rep.dir = dir;
  rep.options = options;
  std::vector<std::pair<nav::Method, bool>> methods;
  for (nav::Method m : parse_methods(options.methods)) methods.emplace_back(m, false);
  for (nav::Method m : parse_methods(options.extension_methods)) methods.emplace_back(m, true);
  for (const auto& [m, ext] : methods) {
    SuiteMethodSummary s;
    s.method = m;
    s.extension = ext;
    rep.methods.push_back(s);
  }
  BatchControl inner = control;
  inner.quiet = true;  // one line per course instead (on_course)
  inner.keep_samples = false;
  for (std::size_t c = 0; c < files.size(); ++c) {
    SuiteCourse course;
    course.path = files[c];
    course.name = std::filesystem::path(files[c]).stem().string();
    course.length_m = desired_path_length(scenarios[c]);
    const DemoReport d = run_demo_batch(scenarios[c], files[c], files[c], nav_options, options, inner);
    rep.threads = d.threads;
    if (rep.seeds.empty()) rep.seeds = d.seeds;
    course.wall_time_s = d.wall_time_s;
    course.errors = d.errors;
    for (const auto& e : d.errors) rep.errors.push_back(course.name + ": " + e);
    add_course_methods(d, methods, &course);
    course.short_teaches =
        find_short_teaches(d, course.length_m, options.evaluation.min_taught_fraction);
    rep.courses.push_back(std::move(course));
    if (on_course) on_course(rep, rep.courses.back());
  }
  for (std::size_t i = 0; i < rep.methods.size(); ++i) {
    summarize_method(rep.courses, i, &rep.methods[i]);
  }
  rep.wall_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return rep;
}

std::string format_suite_course_line(const SuiteReport& rep, const SuiteCourse& course) {
  char buf[256];
  std::snprintf(buf, sizeof buf, "%-12s %5.0f m %5.0f s:", course.name.c_str(), course.length_m,
                course.wall_time_s);
  (void)rep;
  std::string s = buf;
  for (const auto& cm : course.methods) {
    std::snprintf(buf, sizeof buf, "  %s %d/%d %s/%s", method_label(cm.method).c_str(), cm.completed, cm.runs,
                  metres(cm.lateral_completed.mean()).c_str(), metres(cm.lateral_completed.quantile(0.95)).c_str());
    s += buf;
  }
  return s + "\n";
}

std::string format_suite_table(const SuiteReport& rep) {
  std::string out;
  char buf[512];
  std::snprintf(buf, sizeof buf,
                "suite %s: %zu courses x %zu seeds, %d threads, %.0f s wall\n"
                "lateral error from the taught path over completed runs [m], weighted by distance; "
                "p95 exact to %.3f m\n\n",
                rep.dir.c_str(), rep.courses.size(), rep.seeds.size(), rep.threads, rep.wall_time_s,
                ErrorStats::kBinWidthMeters);
  out += buf;
  out += "per course: completed/runs  mean  p95  (failures)\n";
  for (const auto& course : rep.courses) {
    std::snprintf(buf, sizeof buf, "  %-12s %5.0f m\n", course.name.c_str(), course.length_m);
    out += buf;
    for (const auto& cm : course.methods) {
      const std::string f = failures(cm.outcomes);
      std::snprintf(buf, sizeof buf, "    %-15s %2d/%-2d  %6s  %6s%s%s%s\n",
                    (method_label(cm.method) + (cm.extension ? "*" : "")).c_str(), cm.completed, cm.runs,
                    metres(cm.lateral_completed.mean()).c_str(),
                    metres(cm.lateral_completed.quantile(0.95)).c_str(), f.empty() ? "" : "  (",
                    f.c_str(), f.empty() ? "" : ")");
      out += buf;
    }
  }
  std::snprintf(buf, sizeof buf,
                "\nper method over the set (* = extension, not one of the paper's methods)\n"
                "%-15s %5s %9s %7s %13s %8s %12s  %s\n",
                "method", "runs", "completed", "%", "mean of means", "pooled", "mean<=0.171", "worst course");
  out += buf;
  std::snprintf(buf, sizeof buf, "%-15s %5s %9s %7s %13s %8s %12s\n", "", "", "", "", "[m]", "p95 [m]", "courses");
  out += buf;
  for (const auto& s : rep.methods) {
    std::snprintf(buf, sizeof buf, "%-15s %5d %9d %6.1f%% %13s %8s %7d/%-4d  %s (%d/%d, %s m)\n",
                  (method_label(s.method) + (s.extension ? "*" : "")).c_str(), s.runs, s.completed,
                  s.runs > 0 ? 100.0 * s.completed / s.runs : 0.0, metres(s.mean_of_course_means_m).c_str(),
                  metres(s.lateral_completed.quantile(0.95)).c_str(), s.courses_within_paper, s.courses,
                  s.worst_course.c_str(), s.worst_course_completed, s.worst_course_runs,
                  metres(s.worst_course_mean_m).c_str());
    out += buf;
  }
  for (const auto& e : rep.errors) out += "not evaluated: " + e + "\n";
  for (const auto& course : rep.courses) {
    for (const auto& w : course.short_teaches) out += "short teach: " + course.name + " " + w + "\n";
  }
  return out;
}

nlohmann::json to_json(const SuiteReport& rep) {
  json courses = json::array();
  for (const auto& course : rep.courses) {
    json ms = json::array();
    for (const auto& cm : course.methods) {
      json runs = json::array();
      for (const auto& r : cm.runs_by_seed) {
        runs.push_back({{"seed", r.seed}, {"outcome", std::string(to_string(r.outcome))}, {"detail", r.detail},
                        {"progress_m", r.progress_m}, {"route_length_m", r.route_length_m},
                        {"lateral_mean_m", r.mean_m}, {"lateral_p95_m", r.p95_m}, {"lateral_max_m", r.max_m},
                        {"lateral_weight_m", r.weight_m}});
      }
      ms.push_back({{"method", method_label(cm.method)},
                    {"extension", cm.extension},
                    {"runs", cm.runs},
                    {"completed", cm.completed},
                    {"outcomes", outcomes_json(cm.outcomes)},
                    {"lateral_error_completed", stats_json(cm.lateral_completed)},
                    {"within_paper", cm.completed > 0 && cm.lateral_completed.mean() <= kPaperMeanLateralErrorMeters},
                    {"runs_by_seed", runs}});
    }
    courses.push_back({{"name", course.name},
                       {"path", course.path},
                       {"length_m", course.length_m},
                       {"wall_time_s", course.wall_time_s},
                       {"methods", ms},
                       {"errors", course.errors},
                       {"short_teaches", course.short_teaches}});
  }
  json methods = json::array();
  for (const auto& s : rep.methods) {
    methods.push_back({{"method", method_label(s.method)},
                       {"extension", s.extension},
                       {"runs", s.runs},
                       {"completed", s.completed},
                       {"completed_fraction", s.runs > 0 ? static_cast<double>(s.completed) / s.runs : 0.0},
                       {"courses", s.courses},
                       {"courses_with_completion", s.courses_with_completion},
                       {"courses_all_completed", s.courses_all_completed},
                       {"courses_within_paper", s.courses_within_paper},
                       {"mean_of_course_means_m", s.mean_of_course_means_m},
                       {"lateral_error_completed", stats_json(s.lateral_completed)},
                       {"worst_course",
                        {{"name", s.worst_course},
                         {"completed", s.worst_course_completed},
                         {"runs", s.worst_course_runs},
                         {"mean_m", s.worst_course_mean_m}}}});
  }
  return {{"command", "demo --suite"},
          {"suite", rep.dir},
          {"seeds", rep.seeds},
          {"methods_run", rep.options.methods},
          {"extension_methods_run", rep.options.extension_methods},
          {"paper_mean_m", kPaperMeanLateralErrorMeters},
          {"bin_width_m", ErrorStats::kBinWidthMeters},
          {"threads", rep.threads},
          {"wall_time_s", rep.wall_time_s},
          {"courses", courses},
          {"methods", methods},
          {"errors", rep.errors},
          {"ok", rep.errors.empty()}};
}

}  // namespace magnav::demo

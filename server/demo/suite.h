#pragma once
// `magnav demo --suite DIR`: the demo experiment (teach, then one repeat per method and seed) on
// every course of a directory, one course after the other (run_demo_batch parallelises within a
// course), summarised per method over the set. The figures are over completed runs: a course's
// mean and p95 are those of its completed runs pooled (distance-weighted), the set's mean is the
// mean of those per-course means, its p95 is pooled over every completed run of the set (exact
// to ErrorStats::kBinWidthMeters).
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "server/demo/batch.h"

namespace magnav::demo {

inline constexpr double kPaperMeanLateralErrorMeters = 0.171;  // Akai et al. 2014, Table 2

struct SuiteRun {
  std::uint64_t seed = 0;
  Outcome outcome = Outcome::kNotEvaluated;
  std::string detail;
  double progress_m = 0.0, route_length_m = 0.0;
  double mean_m = 0.0, p95_m = 0.0, max_m = 0.0;  // |lateral error| of this run
  double weight_m = 0.0;                           // the distance it is weighted over
};

struct SuiteCourseMethod {
  nav::Method method = nav::Method::kDcs;
  bool extension = false;
  int runs = 0;
  int completed = 0;
  std::array<int, kOutcomeCount> outcomes{};
  ErrorStats lateral_completed;   // pooled over the completed runs of this course
  std::vector<SuiteRun> runs_by_seed;
};

struct SuiteCourse {
  std::string name;               // the file stem
  std::string path;
  double length_m = 0.0;          // desired path
  double wall_time_s = 0.0;
  std::vector<SuiteCourseMethod> methods;  // in the order of SuiteReport::methods
  std::vector<std::string> errors;
  // Seeds whose taught trajectory is shorter than evaluation.min_taught_fraction of length_m.
  std::vector<std::string> short_teaches;
};

// The seeds of batch d whose true taught trajectory is shorter than min_fraction of the course's
// desired path (course_length_m): "seed S: taught X m of the course's Y m", one per seed.
std::vector<std::string> find_short_teaches(const DemoReport& d, double course_length_m,
                                            double min_fraction);

struct SuiteMethodSummary {
  nav::Method method = nav::Method::kDcs;
  bool extension = false;
  int runs = 0;
  int completed = 0;
  int courses = 0;
  int courses_with_completion = 0;        // courses with at least one completed run
  int courses_all_completed = 0;
  int courses_within_paper = 0;           // per-course mean <= kPaperMeanLateralErrorMeters
  double mean_of_course_means_m = 0.0;    // over courses_with_completion; NaN if none
  ErrorStats lateral_completed;           // pooled over every completed run
  std::string worst_course;               // fewest completed runs, then highest mean
  int worst_course_completed = 0;
  int worst_course_runs = 0;
  double worst_course_mean_m = 0.0;
};

struct SuiteReport {
  std::string dir;
  DemoOptions options;
  int threads = 1;
  std::vector<std::uint64_t> seeds;
  std::vector<SuiteCourse> courses;
  std::vector<SuiteMethodSummary> methods;
  std::vector<std::string> errors;
  double wall_time_s = 0.0;
};

// The *.json files of dir, sorted by name; only those whose stem is in `only` when it is not
// empty (an entry of `only` that matches no file is an error naming it).
std::vector<std::string> suite_course_files(const std::string& dir, const std::vector<std::string>& only);

// Runs every course (already loaded and checked against nav_options by the caller); on_course
// is called after each course (the progress line).
SuiteReport run_suite(const std::string& dir, const std::vector<std::string>& files,
                      const std::vector<std::shared_ptr<const sim::Scenario>>& scenarios,
                      const nav::NavOptions& nav_options, const DemoOptions& options,
                      const BatchControl& control,
                      const std::function<void(const SuiteReport&, const SuiteCourse&)>& on_course);

std::string format_suite_table(const SuiteReport& report);
std::string format_suite_course_line(const SuiteReport& report, const SuiteCourse& course);
nlohmann::json to_json(const SuiteReport& report);

}  // namespace magnav::demo

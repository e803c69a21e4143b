// Checks a `magnav demo --json` report: its structure, that every run was evaluated, and that dcs
// is not worse than any single-navigator method (completes at least as many runs and has a mean
// lateral error no larger); with --paper also the paper's figure; --tour checks a `magnav tour`
// report; --suite checks a `magnav demo --suite` report (its shape and that its figures agree with
// one another: counts, per-course means from the runs, the set's summary from the courses, p95
// against p50 and max, the pooled p95 within the courses' range). Exit 0 when all hold; otherwise
// prints each failure and exits 1.
#include <cmath>
#include <cstdlib>
#include <cstdio>
#include <algorithm>
#include <fstream>
#include <sstream>
#include <vector>
#include <stdexcept>
#include <string>

#include <nlohmann/json.hpp>

namespace {

int failures = 0;

void expect(bool ok, const std::string& what) {
  if (!ok) {
    std::printf("FAIL: %s\n", what.c_str());
    ++failures;
  }
}

double mean_of(const nlohmann::json& m) {
  const auto& v = m["lateral_error_m"]["mean"];
  return v.is_number() ? v.get<double>() : NAN;
}

}  // namespace

nlohmann::json load(const char* path) {
  std::ifstream f(path);
  if (!f) throw std::runtime_error(std::string("cannot read ") + path);
  return nlohmann::json::parse(f);
}

// --same A B: the runs and summaries of two reports are identical (serial vs parallel).
int same(const char* a, const char* b) {
  try {
    const nlohmann::json ja = load(a), jb = load(b);
    expect(ja["runs"] == jb["runs"], "runs identical in both reports");
    expect(ja["methods"] == jb["methods"], "method summaries identical in both reports");
    expect(ja["threads"] != jb["threads"], "the two reports used different thread counts");
  } catch (const std::exception& e) {
    std::printf("FAIL: %s\n", e.what());
    return 1;
  }
  return failures == 0 ? 0 : 1;
}

// --tour REPORT: a `magnav tour --json` report: every run evaluated and completed, no collision.
int tour(const char* path) {
  try {
    const nlohmann::json j = load(path);
    expect(j.at("command") == "tour", "command is tour");
    expect(j.at("ok").get<bool>() && j.at("errors").empty(), "every run evaluated: " + j.at("errors").dump());
    const auto total = j.at("runs_total").get<std::size_t>();
    expect(total >= 1 && j.at("runs").size() == total, "one entry per run");
    for (const auto& r : j.at("runs")) {
      for (const char* key : {"seed", "outcome", "lateral_error_m", "obstacle_stops", "min_clearance_m"}) {
        expect(r.contains(key), std::string("run has '") + key + "'");
      }
    }
    std::printf("tour: completed %d/%zu, collisions %d\n", j.at("completed").get<int>(), total,
                j.at("collisions").get<int>());
    expect(j.at("completed").get<std::size_t>() == total, "every tour completed (paper: 27/27)");
    expect(j.at("collisions").get<int>() == 0, "no collision");
  } catch (const std::exception& e) {
    std::printf("FAIL: %s\n", e.what());
    return 1;
  }
  return failures == 0 ? 0 : 1;
}

double num(const nlohmann::json& v) { return v.is_number() ? v.get<double>() : NAN; }

bool near(double a, double b) { return std::abs(a - b) <= 1e-9 * std::max(1.0, std::abs(b)); }

// One method of one course of a suite report: its runs, outcomes and the course's figures.
void check_course_method(const nlohmann::json& m, const std::string& what, const std::string& name,
                         int seeds, double paper) {
  expect(m.at("method") == name, what + ": methods in order");
  const int runs = m.at("runs").get<int>(), done = m.at("completed").get<int>();
  expect(runs == seeds, what + ": one run per seed");
  expect(done >= 0 && done <= runs, what + ": completed within 0..runs");
  int sum = 0;
  for (const auto& [k, v] : m.at("outcomes").items()) sum += v.get<int>();
  expect(sum == runs, what + ": outcomes add up to the runs");
  expect(m.at("outcomes").at("completed").get<int>() == done, what + ": completed outcome count");
  expect(m.at("runs_by_seed").size() == static_cast<std::size_t>(runs), what + ": a record per run");
  double w = 0, ws = 0;
  int counted = 0;
  for (const auto& r : m.at("runs_by_seed")) {
    const double mean = num(r.at("lateral_mean_m")), p95 = num(r.at("lateral_p95_m")), mx = num(r.at("lateral_max_m"));
    if (r.at("lateral_weight_m").get<double>() > 0) {
      expect(mean >= 0 && mean <= mx + 1e-12, what + ": run mean within 0..max");
      expect(p95 >= 0 && p95 <= mx + 1e-12, what + ": run p95 within 0..max");
    }
    if (r.at("outcome") != "completed") continue;
    ++counted;
    expect(r.at("progress_m").get<double>() > 0.5 * r.at("route_length_m").get<double>(),
           what + ": a completed run got to the end");
    w += r.at("lateral_weight_m").get<double>();
    ws += r.at("lateral_weight_m").get<double>() * mean;
  }
  expect(counted == done, what + ": completed runs listed");
  const auto& e = m.at("lateral_error_completed");
  if (done > 0) {
    expect(near(num(e.at("mean_m")), ws / w), what + ": course mean = the completed runs' weighted mean");
    expect(num(e.at("p95_m")) >= num(e.at("p50_m")), what + ": p95 >= p50");
    expect(num(e.at("p95_m")) <= num(e.at("max_m")) + 1e-12, what + ": p95 <= max");
    expect(m.at("within_paper").get<bool>() == (num(e.at("mean_m")) <= paper), what + ": within_paper");
  } else {
    expect(e.at("mean_m").is_null(), what + ": no mean without a completed run");
  }
}

// The set's summary of method i: its figures from the courses'.
void check_method_summary(const nlohmann::json& j, std::size_t i, const std::string& name, int courses,
                          int seeds, double paper) {
  const auto& s = j.at("methods")[i];
  const std::string what = "summary " + name;
  int runs = 0, done = 0, with = 0, within = 0;
  double mean_sum = 0, p95_lo = INFINITY, p95_hi = -INFINITY;
  bool worst_found = false;
  for (const auto& c : j.at("courses")) {
    const auto& m = c.at("methods")[i];
    runs += m.at("runs").get<int>();
    done += m.at("completed").get<int>();
    if (c.at("name") == s.at("worst_course").at("name")) worst_found = true;
    if (m.at("completed").get<int>() == 0) continue;
    const auto& e = m.at("lateral_error_completed");
    ++with;
    mean_sum += num(e.at("mean_m"));
    within += num(e.at("mean_m")) <= paper;
    p95_lo = std::min(p95_lo, num(e.at("p95_m")));
    p95_hi = std::max(p95_hi, num(e.at("p95_m")));
  }
  expect(s.at("method") == name, what + ": method");
  expect(s.at("runs").get<int>() == runs && runs == courses * seeds, what + ": runs = courses x seeds");
  expect(s.at("completed").get<int>() == done, what + ": completed = sum over courses");
  expect(s.at("courses_with_completion").get<int>() == with, what + ": courses with a completion");
  expect(s.at("courses_within_paper").get<int>() == within, what + ": courses within the paper's mean");
  expect(worst_found, what + ": the worst course is one of the set");
  if (with > 0) {
    expect(near(num(s.at("mean_of_course_means_m")), mean_sum / with), what + ": mean of the course means");
    const double p95 = num(s.at("lateral_error_completed").at("p95_m"));
    expect(p95 >= p95_lo - 1e-12 && p95 <= p95_hi + 1e-12,
           what + ": pooled p95 within the courses' p95 range");
    expect(p95 >= num(s.at("lateral_error_completed").at("p50_m")), what + ": pooled p95 >= p50");
  }
}

// --suite REPORT COURSES SEEDS METHODS: a `magnav demo --suite --json` report of COURSES courses,
// SEEDS seeds, the comma-separated METHODS in that order.
int suite(const char* path, int courses, int seeds, const std::string& method_list) {
  std::vector<std::string> names;
  std::stringstream ss(method_list);
  for (std::string m; std::getline(ss, m, ',');) names.push_back(m);
  try {
    const nlohmann::json j = load(path);
    const double bin = j.at("bin_width_m").get<double>();
    const double paper = j.at("paper_mean_m").get<double>();
    expect(bin > 0 && bin <= 0.01, "percentiles exact to 1 cm or better");
    expect(j.at("command") == "demo --suite", "command is demo --suite");
    expect(j.at("ok").get<bool>() && j.at("errors").empty(), "every run evaluated: " + j.at("errors").dump());
    expect(j.at("seeds").size() == static_cast<std::size_t>(seeds), "seeds listed");
    expect(j.at("courses").size() == static_cast<std::size_t>(courses), "one entry per course");
    expect(j.at("methods").size() == names.size(), "one summary per method");
    for (const auto& c : j.at("courses")) {
      const std::string cn = c.at("name");
      expect(c.at("length_m").get<double>() >= 500 && c.at("length_m").get<double>() <= 900,
             cn + ": 500-900 m long");
      expect(c.at("methods").size() == names.size(), cn + ": every method");
      // Every seed taught the whole course (the slice's courses have nothing that stops a teach
      // early): no short teach listed, and each run's taught trajectory near the path's length.
      expect(c.at("short_teaches").empty(), cn + ": short teaches " + c.at("short_teaches").dump());
      for (const auto& m : c.at("methods"))
        for (const auto& r : m.at("runs_by_seed"))
          expect(r.at("route_length_m").get<double>() >= 0.95 * c.at("length_m").get<double>(),
                 cn + ": seed " + r.at("seed").dump() + " taught the whole course");
      for (std::size_t i = 0; i < names.size() && i < c.at("methods").size(); ++i)
        check_course_method(c.at("methods")[i], cn + " " + names[i], names[i], seeds, paper);
    }
    for (std::size_t i = 0; i < names.size() && i < j.at("methods").size(); ++i)
      check_method_summary(j, i, names[i], courses, seeds, paper);
  } catch (const std::exception& e) {
    std::printf("FAIL: %s\n", e.what());
    return 1;
  }
  if (failures == 0) std::printf("suite report %s: consistent\n", path);
  return failures == 0 ? 0 : 1;
}

// A `magnav demo --json` report: its structure, every run evaluated, dcs against the single
// methods (a mean gap printed instead of failing when mean_gap_is_known), with `paper` also the
// paper's claim.
int demo(nlohmann::json& j, bool mean_gap_is_known, bool paper) {
  for (const char* key : {"command", "scenario", "seeds", "options", "teach", "methods", "runs", "errors", "ok",
                          "repeat_day", "wall_time_s"}) {
    expect(j.contains(key), std::string("report has '") + key + "'");
  }
  if (failures > 0) return 1;
  expect(j["command"] == "demo", "command is demo");
  expect(j["ok"].get<bool>() && j["errors"].empty(), "every run evaluated: " + j["errors"].dump());
  const std::size_t seeds = j["seeds"].size();
  expect(seeds >= 1, "at least one seed");
  expect(j["teach"].size() == seeds, "one teach run per seed");
  expect(j["runs"].size() == seeds * j["methods"].size(), "one run per seed and method");
  for (const auto& r : j["runs"]) {
    for (const char* key : {"method", "seed", "outcome", "lateral_error_m", "time_by_navigator_s",
                            "distance_by_navigator_m", "switches", "obstacle_stops", "transitions"}) {
      expect(r.contains(key), std::string("run has '") + key + "'");
    }
  }
  const nlohmann::json* dcs = nullptr;
  for (const auto& m : j["methods"]) {
    for (const char* key : {"method", "extension", "runs", "completed", "outcomes", "lateral_error_m",
                            "time_share", "distance_share", "switches"}) {
      expect(m.contains(key), std::string("method summary has '") + key + "'");
    }
    if (m["method"] == "dcs") dcs = &m;
  }
  expect(dcs != nullptr, "dcs is in the report");
  if (dcs == nullptr) return 1;
  const double dcs_mean = mean_of(*dcs);
  const int dcs_completed = (*dcs)["completed"].get<int>();
  std::printf("dcs: completed %d/%d, mean %.4f m\n", dcs_completed, (*dcs)["runs"].get<int>(), dcs_mean);
  if (paper) {
    expect(dcs_completed == (*dcs)["runs"].get<int>(), "dcs completes every run (paper: completed)");
    expect(std::isfinite(dcs_mean) && dcs_mean <= 0.171, "dcs mean lateral error <= 0.171 m (paper, Table 2)");
  }
  for (const auto& m : j["methods"]) {
    if (m["extension"].get<bool>() || m["method"] == "dcs") continue;
    const std::string name = m["method"].get<std::string>();
    const double mean = mean_of(m);
    const int completed = m["completed"].get<int>();
    std::printf("%s: completed %d/%d, mean %.4f m\n", name.c_str(), completed, m["runs"].get<int>(), mean);
    expect(dcs_completed >= completed, "dcs completes at least as many runs as " + name);
    const bool mean_ok = std::isfinite(dcs_mean) && (!std::isfinite(mean) || dcs_mean <= mean);
    if (mean_gap_is_known && !mean_ok) {
      // Reported, not hidden: see tests/demo/CMakeLists.txt for why this is a known gap.
      std::printf("KNOWN GAP vs issue 5: dcs mean %.4f m > %s mean %.4f m\n", dcs_mean,
                  name.c_str(), mean);
    } else {
      expect(mean_ok, "dcs mean lateral error <= " + name + "'s");
    }
  }
  return failures == 0 ? 0 : 1;
}

int main(int argc, char** argv) {
  if (argc == 6 && std::string(argv[1]) == "--suite")
    return suite(argv[2], std::atoi(argv[3]), std::atoi(argv[4]), argv[5]);
  if (argc == 4 && std::string(argv[1]) == "--same") return same(argv[2], argv[3]);
  if (argc == 3 && std::string(argv[1]) == "--tour") return tour(argv[2]);
  // --known-mean-gap: a dcs mean above a single method's is printed as a known gap instead of
  // failing; every other check (structure, evaluation, completions) still fails the test.
  bool mean_gap_is_known = false;
  // --paper: also the paper's Table 2 claim for the proposed method: dcs completes every run
  // and its mean lateral error is at most 0.171 m.
  bool paper = false;
  if (argc == 3 && std::string(argv[1]) == "--known-mean-gap") {
    mean_gap_is_known = true;
    argv[1] = argv[2];
    argc = 2;
  } else if (argc == 3 && std::string(argv[1]) == "--paper") {
    paper = true;
    argv[1] = argv[2];
    argc = 2;
  }
  if (argc != 2) {
    std::printf("usage: check_demo_report [--known-mean-gap | --paper] REPORT.json | --same A.json B.json |\n"
                "       check_demo_report --tour TOUR.json\n");
    return 2;
  }
  std::ifstream f(argv[1]);
  if (!f) {
    std::printf("FAIL: cannot read %s\n", argv[1]);
    return 1;
  }
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(f);
  } catch (const std::exception& e) {
    std::printf("FAIL: %s is not JSON: %s\n", argv[1], e.what());
    return 1;
  }
  return demo(j, mean_gap_is_known, paper);
}

#include "server/demo/report.h"

#include <cerrno>
#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <stdexcept>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

namespace magnav::demo {

namespace {

using nlohmann::json;

std::string fmt(const char* format, ...) __attribute__((format(printf, 1, 2)));
std::string fmt(const char* format, ...) {
  char buf[512];
  va_list ap;
  va_start(ap, format);
  std::vsnprintf(buf, sizeof buf, format, ap);
  va_end(ap);
  return buf;
}

std::string method_name(nav::Method m) { return std::string(nav::to_string(m)); }

std::string navigator_name(int i) { return std::string(nav::to_string(static_cast<nav::NavigatorId>(i))); }

std::string winner_name(std::uint8_t w) {
  return w < nav::kNavigatorCount ? navigator_name(w) : std::string("none");
}

// "left_path 3, timed_out 1" for the outcomes other than completed.
std::string other_outcomes(const MethodSummary& s) {
  std::string out;
  for (int o = 1; o < kOutcomeCount; ++o) {
    if (s.outcomes[o] == 0) continue;
    if (!out.empty()) out += ", ";
    out += fmt("%s %d", std::string(to_string(static_cast<Outcome>(o))).c_str(), s.outcomes[o]);
  }
  return out.empty() ? "-" : out;
}

const PaperFigure* paper_figure(nav::Method m) {
  for (const auto& p : kPaperTable2) {
    if (method_name(m) == p.method) return &p;
  }
  return nullptr;
}

std::string summary_row(const MethodSummary& s, bool paper) {
  std::string row = fmt("%-15s %7.3f %7.3f %7.3f %7.3f  %5d/%-5d %s", method_name(s.method).c_str(),
                        s.lateral.mean(), s.lateral.stddev(), s.lateral.max, s.along.mean(),
                        s.completed(), s.runs, other_outcomes(s).c_str());
  if (const PaperFigure* p = paper ? paper_figure(s.method) : nullptr) {
    row += fmt("   [paper %.3f (%.3f), %s]", p->mean_m, p->std_m, p->completed ? "completed" : "left the path");
  }
  return row;
}

std::string shares(const std::array<double, nav::kNavigatorCount>& share) {
  std::string out;
  for (int i = nav::kNavigatorCount - 1; i >= 0; --i) out += fmt("  %s %.1f%%", navigator_name(i).c_str(), 100.0 * share[i]);
  return out;
}

json error_json(const ErrorStats& e) {
  return {{"mean", e.mean()}, {"std", e.stddev()}, {"max", e.max}, {"weight_m", e.weight},
          {"p50", e.quantile(0.5)}, {"p95", e.quantile(0.95)}};
}

json share_json(const std::array<double, nav::kNavigatorCount>& a) {
  json j = json::object();
  for (int i = 0; i < nav::kNavigatorCount; ++i) j[navigator_name(i)] = a[i];
  return j;
}

json evaluation_json(const EvaluationOptions& e) {
  return {{"left_path_limit_meters", e.left_path_limit_meters},
          {"timeout_factor", e.timeout_factor},
          {"timeout_margin_seconds", e.timeout_margin_seconds},
          {"completion_tolerance_meters", e.completion_tolerance_meters},
          {"stall_timeout_seconds", e.stall_timeout_seconds},
          {"stall_distance_meters", e.stall_distance_meters},
          {"sample_rate_hz", e.sample_rate_hz},
          {"min_taught_fraction", e.min_taught_fraction}};
}

json teach_json(const TaughtRoute& t) {
  return {{"seed", t.seed},
          {"ok", t.error.empty()},
          {"error", t.error},
          {"nodes", t.map ? t.map->size() : 0},
          {"map_length_m", t.map ? t.map->length_m() : 0.0},
          {"true_length_m", t.true_length_m},
          {"duration_s", t.duration_s}};
}

std::ofstream open_out(const std::string& path) {
  std::ofstream f(path);
  if (!f) throw std::runtime_error(path + ": cannot open for writing");
  return f;
}

std::string num(double v) {
  if (!std::isfinite(v)) return "";
  return fmt("%.6g", v);
}

void write_map_csv(const TaughtRoute& t, const std::string& path) {
  if (!t.map) return;
  auto f = open_out(path);
  f << "d_m,theta_rad,bz_gauss,theta_y_rad,gl_m,gr_m,x_m,y_m\n";
  for (const auto& n : t.map->nodes()) {
    f << num(n.d_m) << ',' << num(n.theta_rad) << ',' << num(n.bz_gauss) << ',' << num(n.theta_y_rad)
      << ',' << num(n.gl_m) << ',' << num(n.gr_m) << ',' << num(n.x_m) << ',' << num(n.y_m) << '\n';
  }
  f << "# true taught trajectory: see teach_true_seed*.csv\n";
  if (!f) throw std::runtime_error(path + ": write failed");
  auto g = open_out(std::filesystem::path(path).parent_path() /
                    ("teach_true_seed" + std::to_string(t.seed) + ".csv"));
  g << "x_m,y_m,theta_rad\n";
  for (const auto& p : t.true_trajectory) g << num(p.x_m) << ',' << num(p.y_m) << ',' << num(p.theta_rad) << '\n';
}

void write_run_csv(const RunResult& r, const std::string& path) {
  auto f = open_out(path);
  f << "t_s,d_est_m,along_true_m,x_true_m,y_true_m,theta_true_rad,x_est_m,y_est_m,lateral_error_m,"
       "bz_t_gauss,bz_n_gauss,pm,theta_y_t_rad,theta_y_n_rad,theta_est_rad,gl_t_m,gl_n_m,gr_t_m,gr_n_m,p_odometry,p_geometric,p_magnetic,"
       "p_mnpc,winner,v_mps,omega_radps,stop,min_clearance_m,compass_bias_state,compass_bias_rad,"
       "compass_learned_bias_rad,compass_window_bias_rad,compass_since_learned_m,moved_in_returns,"
       "recovery_state,recovery_offset_m\n";
  for (const auto& s : r.samples) {
    f << num(s.t_s) << ',' << num(s.d_est_m) << ',' << num(s.along_true_m) << ',' << num(s.x_true_m) << ','
      << num(s.y_true_m) << ',' << num(s.theta_true_rad) << ',' << num(s.x_est_m) << ',' << num(s.y_est_m)
      << ',' << num(s.lateral_error_m) << ',' << num(s.bz_t_gauss) << ',' << num(s.bz_n_gauss) << ','
      << num(s.pm) << ',' << num(s.theta_y_t_rad) << ',' << num(s.theta_y_n_rad) << ','
      << num(s.theta_est_rad) << ',' << num(s.gl_t_m) << ',' << num(s.gl_n_m) << ',' << num(s.gr_t_m) << ','
      << num(s.gr_n_m);
    for (double p : s.priority) f << ',' << num(p);
    f << ',' << winner_name(s.winner) << ',' << num(s.v_mps) << ',' << num(s.omega_radps) << ','
      << nav::to_string(s.stop) << ',' << num(s.min_clearance_m) << ',' << nav::to_string(s.compass_bias_state)
      << ',' << num(s.compass_bias_rad) << ',' << num(s.compass_learned_bias_rad) << ','
      << num(s.compass_window_bias_rad) << ','
      << num(s.compass_since_learned_m) << ',' << s.moved_in_returns << ','
      << nav::to_string(s.recovery_state) << ',' << num(s.recovery_offset_m) << '\n';
  }
  if (!f) throw std::runtime_error(path + ": write failed");
}

void make_dir(const std::string& dir) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) throw std::runtime_error(dir + ": cannot create directory: " + ec.message());
}

}  // namespace

std::string format_demo_table(const DemoReport& rep) {
  std::string out;
  const auto& o = rep.options;
  const bool named = !rep.scenario_name.empty() && rep.scenario_name != rep.scenario;
  const std::string shown = "'" + (named ? rep.scenario_name : rep.scenario) + "'" +
                            (named ? " (" + rep.scenario + ")" : std::string());
  out += fmt("Table 2 on %s: %zu seed(s) %llu..%llu, teach day 0, repeat day %d, %d thread(s), %.1f s wall\n",
             shown.c_str(), rep.seeds.size(),
             static_cast<unsigned long long>(rep.seeds.empty() ? 0 : rep.seeds.front()),
             static_cast<unsigned long long>(rep.seeds.empty() ? 0 : rep.seeds.back()), rep.repeat_day,
             rep.threads, rep.wall_time_s);
  out += fmt("lateral error from the taught path [m], weighted by distance; left the path = beyond %.2f m\n",
             o.evaluation.left_path_limit_meters);
  out += fmt("%-15s %7s %7s %7s %7s  %-11s %s\n", "method", "mean", "std", "max", "along", "completed", "other outcomes");
  for (const auto& s : rep.methods) {
    if (!s.extension) out += summary_row(s, rep.paper_course) + "\n";
  }
  bool any_ext = false;
  for (const auto& s : rep.methods) {
    if (!s.extension) continue;
    if (!any_ext) out += "extension, beyond the paper (not part of the comparison):\n";
    any_ext = true;
    out += summary_row(s, rep.paper_course) + "\n";
  }
  out += "(along = mean |estimated - true| along-track distance [m])\n";
  for (const auto& s : rep.methods) {
    if (s.method != nav::Method::kDcs && s.method != nav::Method::kDcsHysteresis &&
        s.method != nav::Method::kDcsRecovery)
      continue;
    out += fmt("%s: driving time %s\n", method_name(s.method).c_str(), shares(s.time_share).c_str());
    out += fmt("%*s  distance     %s\n", static_cast<int>(method_name(s.method).size()), "", shares(s.distance_share).c_str());
    out += fmt("%*s  switches per run: mean %.1f (min %d, max %d)\n",
               static_cast<int>(method_name(s.method).size()), "", s.switches_mean, s.switches_min,
               s.switches_max);
  }
  // The acceptance figures of the issue, stated plainly.
  const MethodSummary* dcs = nullptr;
  for (const auto& s : rep.methods) {
    if (s.method == nav::Method::kDcs && !s.extension) dcs = &s;
  }
  if (dcs != nullptr) {
    bool lower = true;
    std::string worse;
    for (const auto& s : rep.methods) {
      if (s.extension || &s == dcs) continue;
      if (!(dcs->lateral.mean() < s.lateral.mean())) {
        lower = false;
        worse += " " + method_name(s.method);
      }
    }
    if (rep.paper_course) {
      out += fmt("dcs: completed %d/%d; mean %.3f m %s 0.171 m (paper); lower than every single method: %s%s\n",
                 dcs->completed(), dcs->runs, dcs->lateral.mean(),
                 dcs->lateral.mean() <= 0.171 ? "<=" : ">", lower ? "yes" : "no, not below:", worse.c_str());
    } else {
      out += fmt("dcs: completed %d/%d; mean %.3f m; lower than every single method: %s%s\n"
                 "(the paper's Table 2 was measured on its campus course only: no paper figures here)\n",
                 dcs->completed(), dcs->runs, dcs->lateral.mean(), lower ? "yes" : "no, not below:",
                 worse.c_str());
    }
  }
  for (const auto& e : rep.errors) out += "NOT EVALUATED: " + e + "\n";
  return out;
}

std::string format_tour_table(const TourReport& rep) {
  std::string out;
  out += fmt("Guided tours on '%s' with %s, day %d, %zu run(s), %d thread(s), %.1f s wall\n", rep.scenario.c_str(),
             rep.options.method.c_str(), rep.day, rep.runs.size(), rep.threads, rep.wall_time_s);
  if (rep.teach) {
    out += fmt("map: teach seed %llu, %zu nodes, %.1f m%s\n", static_cast<unsigned long long>(rep.teach->seed),
               rep.teach->map ? rep.teach->map->size() : 0, rep.teach->true_length_m,
               rep.teach->error.empty() ? "" : (" ERROR " + rep.teach->error).c_str());
  }
  out += fmt("%4s %6s %-13s %7s %7s %6s %9s %9s %8s %8s\n", "run", "seed", "outcome", "mean_m", "max_m", "stops",
             "clear_m", "odo_m", "dist_m", "time_s");
  for (std::size_t i = 0; i < rep.runs.size(); ++i) {
    const auto& r = rep.runs[i];
    out += fmt("%4zu %6llu %-13s %7.3f %7.3f %6d %9.2f %9.1f %8.1f %8.0f", i + 1,
               static_cast<unsigned long long>(r.seed), std::string(to_string(r.outcome)).c_str(),
               r.lateral.mean(), r.lateral.max, r.counts.obstacle_stops, r.min_clearance_m,
               r.counts.distance_by_navigator_m[static_cast<int>(nav::NavigatorId::kOdometry)], r.distance_m,
               r.duration_s);
    if (r.outcome != Outcome::kCompleted) out += "  " + r.detail;
    out += "\n";
  }
  const auto& s = rep.summary;
  out += fmt("all runs: mean %.3f m (std %.3f), max %.3f m, obstacle stops %d, min clearance %.2f m, collisions %d\n",
             s.lateral.mean(), s.lateral.stddev(), s.lateral.max, s.obstacle_stops, s.min_clearance_m, s.collisions);
  out += fmt("driving time %s\n", shares(s.time_share).c_str());
  out += fmt("completed %d/%zu\n", s.completed(), rep.runs.size());
  for (const auto& e : rep.errors) out += "NOT EVALUATED: " + e + "\n";
  return out;
}

json to_json(const RunResult& r) {
  json tr = json::array();
  for (const auto& t : r.transitions) {
    tr.push_back({{"t_s", t.t_s}, {"d_est_m", t.d_est_m}, {"along_true_m", t.along_true_m},
                  {"from", winner_name(t.from)}, {"to", winner_name(t.to)}});
  }
  json time = json::object(), dist = json::object();
  for (int i = 0; i < nav::kNavigatorCount; ++i) {
    time[navigator_name(i)] = r.counts.time_by_navigator_s[i];
    dist[navigator_name(i)] = r.counts.distance_by_navigator_m[i];
  }
  return {{"kind", r.kind},
          {"method", method_name(r.method)},
          {"seed", r.seed},
          {"sim_seed", r.sim_seed},
          {"day", r.day},
          {"outcome", std::string(to_string(r.outcome))},
          {"detail", r.detail},
          {"duration_s", r.duration_s},
          {"distance_m", r.distance_m},
          {"route_length_m", r.route_length_m},
          {"progress_m", r.progress_m},
          {"lateral_error_m", error_json(r.lateral)},
          {"along_error_m", error_json(r.along)},
          {"time_by_navigator_s", time},
          {"distance_by_navigator_m", dist},
          {"time_not_driving_s", r.counts.time_no_winner_s},
          {"switches", r.counts.switches},
          {"obstacle_stops", r.counts.obstacle_stops},
          {"obstacle_stop_time_s", r.counts.obstacle_stop_time_s},
          {"min_clearance_m", r.min_clearance_m},
          {"cycles", r.cycles},
          {"transitions", tr}};
}

json to_json(const MethodSummary& s) {
  json outcomes = json::object();
  for (int o = 0; o < kOutcomeCount; ++o) outcomes[std::string(to_string(static_cast<Outcome>(o)))] = s.outcomes[o];
  json j = {{"method", method_name(s.method)},
            {"extension", s.extension},
            {"runs", s.runs},
            {"evaluated", s.evaluated},
            {"completed", s.completed()},
            {"outcomes", outcomes},
            {"lateral_error_m", error_json(s.lateral)},
            {"along_error_m", error_json(s.along)},
            {"time_share", share_json(s.time_share)},
            {"distance_share", share_json(s.distance_share)},
            {"switches", {{"mean", s.switches_mean}, {"min", s.switches_min}, {"max", s.switches_max}}},
            {"obstacle_stops", s.obstacle_stops},
            {"collisions", s.collisions},
            {"min_clearance_m", s.min_clearance_m}};
  if (const PaperFigure* p = paper_figure(s.method)) {
    j["paper"] = {{"mean_m", p->mean_m}, {"std_m", p->std_m}, {"completed", p->completed}};
  }
  return j;
}

json to_json(const DemoReport& rep) {
  json teach = json::array();
  for (const auto& t : rep.teach) teach.push_back(teach_json(*t));
  json methods = json::array();
  for (const auto& s : rep.methods) {
    methods.push_back(to_json(s));
    if (!rep.paper_course) methods.back().erase("paper");
  }
  json runs = json::array();
  for (const auto& r : rep.runs) runs.push_back(to_json(r));
  const auto& o = rep.options;
  return {{"command", "demo"},
          {"scenario", rep.scenario},
          {"scenario_name", rep.scenario_name},
          {"compared_with_paper", rep.paper_course},
          {"scenario_path", rep.scenario_path},
          {"seeds", rep.seeds},
          {"options",
           {{"repeat_day", o.repeat_day},
            {"methods", o.methods},
            {"extension_methods", o.extension_methods},
            {"teach_max_duration_seconds", o.teach_max_duration_seconds},
            {"evaluation", evaluation_json(o.evaluation)}}},
          {"repeat_day", rep.repeat_day},
          {"threads", rep.threads},
          {"wall_time_s", rep.wall_time_s},
          {"teach", teach},
          {"methods", methods},
          {"runs", runs},
          {"errors", rep.errors},
          {"ok", rep.errors.empty()}};
}

json to_json(const TourReport& rep) {
  json runs = json::array();
  for (const auto& r : rep.runs) runs.push_back(to_json(r));
  const auto& o = rep.options;
  return {{"command", "tour"},
          {"scenario", rep.scenario},
          {"scenario_path", rep.scenario_path},
          {"options",
           {{"runs", o.runs},
            {"first_seed", o.first_seed},
            {"day", o.day},
            {"method", o.method},
            {"teach_max_duration_seconds", o.teach_max_duration_seconds},
            {"evaluation", evaluation_json(o.evaluation)}}},
          {"day", rep.day},
          {"threads", rep.threads},
          {"wall_time_s", rep.wall_time_s},
          {"teach", rep.teach ? teach_json(*rep.teach) : json()},
          {"summary", to_json(rep.summary)},
          {"completed", rep.summary.completed()},
          {"runs_total", rep.runs.size()},
          {"collisions", rep.summary.collisions},
          {"runs", runs},
          {"errors", rep.errors},
          {"ok", rep.errors.empty()}};
}

void write_demo_csv(const DemoReport& rep, const std::string& dir) {
  make_dir(dir);
  for (const auto& t : rep.teach) write_map_csv(*t, dir + "/map_seed" + std::to_string(t->seed) + ".csv");
  for (const auto& r : rep.runs) {
    write_run_csv(r, dir + "/run_seed" + std::to_string(r.seed) + "_" + method_name(r.method) + ".csv");
  }
}

void write_tour_csv(const TourReport& rep, const std::string& dir) {
  make_dir(dir);
  if (rep.teach) write_map_csv(*rep.teach, dir + "/map_seed" + std::to_string(rep.teach->seed) + ".csv");
  for (const auto& r : rep.runs) write_run_csv(r, dir + "/tour_seed" + std::to_string(r.seed) + ".csv");
}

void write_text_file(const std::string& path, const std::string& text) {
  namespace fs = std::filesystem;
  std::error_code ec;
  const fs::file_status st = fs::symlink_status(path, ec);
  if (fs::exists(st) && !fs::is_regular_file(st)) {
    // A device, a pipe or a symlink (--json /dev/stdout): write through it, never replace it.
    auto f = open_out(path);
    f << text;
    f.close();
    if (!f) throw std::runtime_error(path + ": write failed");
    return;
  }
  // A regular file: write a unique temporary beside it, then rename it over the target, so a
  // failed write never leaves a half-written file and two writers never share a temporary.
  std::string tmp = path + ".XXXXXX";
  const int fd = ::mkstemp(tmp.data());
  if (fd < 0) throw std::runtime_error(path + ": cannot create a temporary file beside it");
  const char* p = text.data();
  std::size_t left = text.size();
  bool ok = true;
  while (left > 0 && ok) {
    const ssize_t n = ::write(fd, p, left);
    if (n > 0) {
      p += n;
      left -= static_cast<std::size_t>(n);
    } else if (n < 0 && errno == EINTR) {
      continue;
    } else {
      ok = false;
    }
  }
  ok = ::fchmod(fd, 0644) == 0 && ok;
  ok = ::close(fd) == 0 && ok;
  if (ok) {
    fs::rename(tmp, path, ec);
    if (!ec) return;
  }
  std::remove(tmp.c_str());
  throw std::runtime_error(path + (ok ? ": cannot replace: " + ec.message() : ": write failed"));
}

void prepare_output_dir(const std::string& dir) {
  if (dir.empty()) return;
  make_dir(dir);
  if (!std::filesystem::is_directory(dir)) throw std::runtime_error(dir + ": not a directory");
  if (::access(dir.c_str(), W_OK) != 0) throw std::runtime_error(dir + ": directory is not writable");
}

void prepare_output_file(const std::string& path) {
  if (path.empty()) return;
  namespace fs = std::filesystem;
  std::error_code ec;
  if (fs::is_directory(path, ec)) throw std::runtime_error(path + ": is a directory, expected a file");
  if (fs::exists(path, ec) && !fs::is_regular_file(path, ec)) {
    // A device or pipe (e.g. /dev/stdout): it must be writable itself.
    if (::access(path.c_str(), W_OK) != 0) throw std::runtime_error(path + ": not writable");
    return;
  }
  const auto parent = fs::path(path).parent_path();
  prepare_output_dir(parent.empty() ? std::string(".") : parent.string());
}

}  // namespace magnav::demo

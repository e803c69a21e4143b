// magnav replay: recorded logs through the same navigation core (issue 6).
//   magnav replay --teach TEACH.csv --repeat REPEAT.csv [--repeat ...] [--json FILE]
//   magnav replay --carmen LOG [--carmen ...] [--json FILE]
// Route logs (format v1): the teach log becomes a RouteMap (nav::TeachRecorder), each repeat
// log is localized by nav::Localizer with and without the magnetic correction. CARMEN logs:
// g = (gl, gr) per scan (nav::compute_lateral_distances) and the lateral offset on revisits.
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <fstream>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "nav/compass_check.h"
#include "nav/telemetry.h"
#include "server/cli/commands.h"
#include "server/config/config.h"
#include "server/demo/report.h"
#include "server/drivers/replay/carmen_revisits.h"
#include "server/drivers/replay/route_log_driver.h"
#include "server/drivers/replay/route_replay.h"

namespace magnav::cli {
namespace {

const char* kUsage =
    "usage: magnav replay --teach TEACH.csv --repeat REPEAT.csv [--repeat ...] [options]\n"
    "       magnav replay --carmen LOG [--carmen ...] [options]\n"
    "  --teach FILE      route log v1 (../shared/data/README.md) taught into a route map\n"
    "  --repeat FILE     route log v1 localized against it; where truth_along_m is present,\n"
    "                    prints along-track |error| median/p90/max with and without the\n"
    "                    magnetic correction\n"
    "  --carmen FILE     CARMEN log (FLASER, ROBOTLASER1, RAWLASER1 scans; ODOM): lateral\n"
    "                    distances per scan and lateral-offset error on revisits\n"
    "  --json FILE       also write the figures (and the per-sample trace) as JSON\n"
    "  --config FILE     nav options from this config (default: built-in = config/magnav.json)\n"
    "  --window-range-m R, --window-angle-deg A, --window-frame robot|route|node\n"
    "                    CARMEN windows (default: the config's nav.lateral_window, 6 m, 30 deg,\n"
    "                    node frame: the current scan turned by its heading difference to the\n"
    "                    map scan and laid back by its along-track displacement to it, as the\n"
    "                    core takes it by theta_t - theta_n and d_t - d_n)\n"
    "  --azimuth-clockwise   route logs: theta_y is clockwise, negate it (the compass check\n"
    "                    warns otherwise)\n"
    "exit status: 0 ok, 1 bad input (the message names file and line), 2 usage\n";

nlohmann::json stats_json(const replay::ErrorStats& s) {
  auto num = [](double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); };
  return {{"count", s.count}, {"median_m", num(s.median)}, {"p90_m", num(s.p90)},
          {"max_m", num(s.max)}, {"mean_m", num(s.mean)}};
}

nlohmann::json num_or_null(double v) {
  return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr);
}

void print_stats(const char* what, const replay::ErrorStats& s) {
  if (s.count == 0) {
    std::printf("  %-22s n=0\n", what);
    return;
  }
  std::printf("  %-22s n=%-4zu median %.3f m  p90 %.3f m  max %.3f m\n", what, s.count, s.median,
              s.p90, s.max);
}

int replay_route_logs(const std::string& teach_path, const std::vector<std::string>& repeats,
                      const nav::NavOptions& nav_options, bool azimuth_clockwise,
                      nlohmann::json* out) {
  auto teach = replay::load_route_log(teach_path);
  if (!teach) {
    std::fprintf(stderr, "magnav replay: %s\n", teach.error().c_str());
    return 1;
  }
  if (azimuth_clockwise) replay::flip_azimuth_sense(&teach.value());
  const auto map = replay::teach_route_map(teach.value());
  if (!map) {
    std::fprintf(stderr, "magnav replay: %s\n", map.error().c_str());
    return 1;
  }
  std::printf("teach %s: %zu samples -> route %.2f m, %zu nodes\n", teach_path.c_str(),
              teach->rows.size(), map->length_m(), map->size());
  (*out)["teach"] = {{"file", teach_path},
                     {"samples", teach->rows.size()},
                     {"route_length_m", map->length_m()},
                     {"nodes", map->size()}};
  // The supervisor refuses to teach, import or drive a route whose compass turns against the
  // robot (nav/compass_check.h); replay measures along-track localization, which uses bz only,
  // so it says so and goes on.
  const nav::CompassSense sense = nav::compass_sense(map.value(), nav_options.compass_check);
  const auto sense_error = nav::check_compass_sense(map.value(), nav_options.compass_check);
  std::printf(" compass: d(theta_y)/d(theta) %.2f over %.0f deg of turning%s\n", sense.slope,
              sense.turned_rad * 180.0 / M_PI, sense.determined ? "" : " (too little to judge)");
  if (sense_error) {
    std::printf(" WARNING: %s. The supervisor would refuse this route; the along-track figures "
                "below use bz only and are not affected, the heading estimate is. %s\n",
                sense_error->c_str(),
                azimuth_clockwise ? "(read as clockwise: --azimuth-clockwise)"
                                  : "If the log's theta_y is clockwise, add --azimuth-clockwise.");
  }
  (*out)["teach"]["compass_sense"] = {{"slope", sense.slope},
                                      {"turned_deg", sense.turned_rad * 180.0 / M_PI},
                                      {"determined", sense.determined},
                                      {"ok", !sense_error.has_value()},
                                      {"azimuth_read_clockwise", azimuth_clockwise}};
  replay::RepeatOptions options;
  options.localizer = nav_options.localizer;
  options.bmax_gauss = nav_options.arbiter.bmax_gauss;
  nlohmann::json runs = nlohmann::json::array();
  for (const std::string& path : repeats) {
    auto repeat = replay::load_route_log(path);
    if (!repeat) {
      std::fprintf(stderr, "magnav replay: %s\n", repeat.error().c_str());
      return 1;
    }
    if (azimuth_clockwise) replay::flip_azimuth_sense(&repeat.value());
    const replay::RepeatReport r = replay::replay_repeat(map.value(), repeat.value(), options);
    const replay::RepeatSample& last = r.samples.back();
    std::printf("repeat %s: %zu samples, final d %.2f m (odometry only %.2f m)\n", path.c_str(),
                r.samples.size(), last.d_m, last.odometry_d_m);
    nlohmann::json run = {{"file", path}, {"samples", r.samples.size()},
                          {"has_truth", r.has_truth}};
    if (r.has_truth) {
      std::printf(" along-track |error| against truth_along_m:\n");
      print_stats("magnetic correction", r.magnetic);
      print_stats("odometry only", r.odometry);
      run["along_track_error"] = {{"magnetic", stats_json(r.magnetic)},
                                  {"odometry_only", stats_json(r.odometry)}};
    } else {
      std::printf("  no truth_along_m in this log: no error figures\n");
    }
    nlohmann::json trace = nlohmann::json::array();
    for (const auto& s : r.samples) {
      trace.push_back({{"line", s.line}, {"t_s", s.t_s}, {"d_m", s.d_m},
                       {"d_sigma_m", s.d_sigma_m}, {"confidence", s.confidence},
                       {"theta_rad", s.theta_rad}, {"odometry_d_m", s.odometry_d_m},
                       {"truth_along_m", num_or_null(s.truth_along_m)}});
    }
    run["trace"] = std::move(trace);
    runs.push_back(std::move(run));
  }
  (*out)["repeats"] = std::move(runs);
  return 0;
}

// The summary lines of one CARMEN log's revisits.
void print_carmen_summary(const std::string& path, const replay::CarmenRevisitReport& rep,
                          const replay::CarmenRevisitOptions& options) {
  const nav::LateralFrame frame = options.windows.frame;
  std::printf("carmen %s: %zu scans, %.0f m of path; windows R %.1f m, alpha %.0f deg, %s frame; "
              "left window present in %d scans, right in %d\n",
              path.c_str(), rep.scans_used, rep.path_length_m, options.windows.range_meters,
              options.windows.angle_radians / nav::kDegToRad, nav::to_string(frame).data(),
              rep.left_present_scans, rep.right_present_scans);
  std::printf(" %zu revisits (within %.2f m and %.2f rad of a pose >= %.0f m of travel "
              "earlier): both windows usable %d, one %d, none %d\n",
              rep.revisits.size(), options.revisit_radius_meters, options.revisit_heading_radians,
              options.min_travel_between_meters, rep.both_usable, rep.one_usable, rep.none_usable);
  std::printf(" lateral-offset |error| (estimate - offset from the poses):\n");
  print_stats("both windows usable", rep.both);
  print_stats("one window usable", rep.one);
  print_stats("any window usable", rep.any);
  print_stats("both, paper's rule", rep.both_paper_usable);
  std::printf("   (both present and within %.1f m whatever their front-edge gains; a revisit "
              "without an estimate counts as the whole offset)\n",
              options.usable_difference_meters);
  std::printf(" sign check (+ = left of the earlier path): with the sign flipped the median "
              "error where both are usable would be %.3f m\n",
              rep.both_sign_flipped.median);
}

// The frame check (the current scan's g in each frame, both windows usable): printed, and as JSON.
nlohmann::json frame_check(const replay::CarmenRevisitReport& rep) {
  std::printf(" frame check (the current scan's g in each frame, both windows usable):");
  nlohmann::json by_frame = nlohmann::json::object();
  for (int f = 0; f < nav::kLateralFrameCount; ++f) {
    const auto name = nav::to_string(static_cast<nav::LateralFrame>(f));
    const replay::ErrorStats& e = rep.both_by_frame[f];
    std::printf("%s %s n=%zu median %.3f m p90 %.3f m", f == 0 ? "" : ";", name.data(), e.count,
                e.median, e.p90);
    by_frame[std::string(name)] = stats_json(e);
  }
  std::printf("\n");
  return by_frame;
}

// The front-edge correction off and on, on the same revisits (carmen_revisits.h): printed,
// and as JSON.
nlohmann::json front_edge_check(const replay::CarmenRevisitReport& rep, nav::LateralFrame frame) {
  nlohmann::json by_front_edge = nlohmann::json::object();
  struct CheckSet {
    const char* key;
    const char* what;
    const std::array<replay::ErrorStats, 2>* stats;
  };
  const std::array<CheckSet, 2> sets{
      {{"paper_rule", "revisits both of whose sides pass the paper's rule", &rep.both_by_front_edge},
       {"kept", "revisits both usable with it on", &rep.kept_by_front_edge}}};
  for (const auto& [key, what, stats] : sets) {
    std::printf(" front-edge check (%s frame), %s:", nav::to_string(frame).data(), what);
    nlohmann::json pair = nlohmann::json::object();
    for (int c = 0; c < 2; ++c) {
      const replay::ErrorStats& e = (*stats)[c];
      std::printf("%s correction %s n=%zu median %.3f m p90 %.3f m", c == 0 ? "" : ";",
                  c ? "on" : "off", e.count, e.median, e.p90);
      pair[c ? "on" : "off"] = stats_json(e);
    }
    std::printf("\n");
    by_front_edge[key] = std::move(pair);
  }
  return by_front_edge;
}

nlohmann::json revisits_json(const replay::CarmenRevisitReport& rep) {
  nlohmann::json revisits = nlohmann::json::array();
  for (const auto& v : rep.revisits) {
    revisits.push_back({{"line", rep.scans[v.current].line}, {"map_line", rep.scans[v.map].line},
                        {"distance_m", v.distance_m}, {"along_offset_m", v.along_offset_m},
                        {"heading_difference_rad", v.heading_difference_rad},
                        {"true_offset_m", v.true_offset_m},
                        {"left_offset_m", num_or_null(v.left_offset_m)},
                        {"right_offset_m", num_or_null(v.right_offset_m)},
                        {"estimate_m", num_or_null(v.estimate_m)},
                        {"left_gain", num_or_null(v.now_g.left.gain)},
                        {"right_gain", num_or_null(v.now_g.right.gain)},
                        {"usable_windows", v.usable_windows},
                        {"error_m", num_or_null(v.error_m)}});
  }
  return revisits;
}

// One log's result as JSON; the frame and front-edge checks print their lines on the way.
nlohmann::json carmen_result_json(const std::string& path, const replay::CarmenRevisitReport& rep,
                                  const replay::CarmenRevisitOptions& options) {
  const nav::LateralFrame frame = options.windows.frame;
  nlohmann::json by_frame = frame_check(rep);  // printed first, then the front-edge lines
  nlohmann::json by_front_edge = front_edge_check(rep, frame);
  return {{"file", path},
          {"scans", rep.scans_used},
          {"path_length_m", rep.path_length_m},
          {"window_range_m", options.windows.range_meters},
          {"window_angle_deg", options.windows.angle_radians / nav::kDegToRad},
          {"window_frame", std::string(nav::to_string(frame))},
          {"revisit_count", rep.revisits.size()},
          {"both_usable", rep.both_usable},
          {"one_usable", rep.one_usable},
          {"none_usable", rep.none_usable},
          {"error_both_usable", stats_json(rep.both)},
          {"error_one_usable", stats_json(rep.one)},
          {"error_any_usable", stats_json(rep.any)},
          {"error_both_usable_paper_rule", stats_json(rep.both_paper_usable)},
          {"error_both_usable_sign_flipped", stats_json(rep.both_sign_flipped)},
          {"error_both_usable_by_frame", std::move(by_frame)},
          {"error_both_usable_by_front_edge", std::move(by_front_edge)},
          {"revisits", revisits_json(rep)}};
}

int replay_carmen_logs(const std::vector<std::string>& logs,
                       const replay::CarmenRevisitOptions& options, nlohmann::json* out) {
  nlohmann::json results = nlohmann::json::array();
  for (const std::string& path : logs) {
    const auto log = replay::load_carmen_log(path);
    if (!log) {
      std::fprintf(stderr, "magnav replay: %s\n", log.error().c_str());
      return 1;
    }
    const auto r = replay::evaluate_carmen_revisits(log.value(), options);
    if (!r) {
      std::fprintf(stderr, "magnav replay: %s\n", r.error().c_str());
      return 1;
    }
    print_carmen_summary(path, r.value(), options);
    results.push_back(carmen_result_json(path, r.value(), options));
  }
  (*out)["carmen"] = std::move(results);
  return 0;
}

}  // namespace

namespace {

// The command line of `magnav replay`.
struct ReplayArgs {
  std::string teach, json_path, config_path;
  std::vector<std::string> repeats, carmen;
  std::optional<double> window_range_m, window_angle_rad;
  std::optional<nav::LateralFrame> window_frame;
  bool azimuth_clockwise = false;
};

// One option with its value v into d; the exit status to stop with, or nullopt.
std::optional<int> parse_replay_option(const std::string& a, const std::string& v, ReplayArgs& d) {
  if (a == "--teach") {
    d.teach = v;
  } else if (a == "--repeat") {
    d.repeats.push_back(v);
  } else if (a == "--carmen") {
    d.carmen.push_back(v);
  } else if (a == "--json") {
    d.json_path = v;
  } else if (a == "--config") {
    d.config_path = v;
  } else if (a == "--window-frame") {
    nav::LateralFrame frame{};
    if (nav::parse_lateral_frame(v, &frame)) {
      d.window_frame = frame;
    } else {
      std::fprintf(stderr, "magnav replay: --window-frame: must be robot, route or node, not '%s'\n",
                   v.c_str());
      return 2;
    }
  } else if (a == "--window-range-m" || a == "--window-angle-deg") {
    char* end = nullptr;
    const double x = std::strtod(v.c_str(), &end);
    if (end == v.c_str() || *end != '\0' || !std::isfinite(x) || x <= 0.0) {
      std::fprintf(stderr, "magnav replay: %s: not a positive number: '%s'\n", a.c_str(),
                   v.c_str());
      return 2;
    }
    if (a == "--window-range-m") {
      d.window_range_m = x;
    } else {
      d.window_angle_rad = x * nav::kDegToRad;
    }
  } else {
    std::fprintf(stderr, "magnav replay: unknown option '%s'\n%s", a.c_str(), kUsage);
    return 2;
  }
  return std::nullopt;
}

std::optional<int> parse_replay_args(const Args& args, ReplayArgs* out) {
  ReplayArgs& d = *out;
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    if (a == "--help" || a == "-h") {
      std::fputs(kUsage, stdout);
      return 0;
    }
    if (a == "--azimuth-clockwise") {
      d.azimuth_clockwise = true;
      continue;
    }
    if (i + 1 >= args.size()) {
      std::fprintf(stderr, "magnav replay: %s: missing value or unknown option\n%s", a.c_str(),
                   kUsage);
      return 2;
    }
    if (auto rc = parse_replay_option(a, args[++i], d)) return rc;
  }
  if (d.teach.empty() != d.repeats.empty() || (d.teach.empty() && d.carmen.empty())) {
    std::fprintf(stderr, "magnav replay: give --teach with --repeat, or --carmen\n%s", kUsage);
    return 2;
  }
  return std::nullopt;
}

}  // namespace

int run_replay(const Args& args) {
  ReplayArgs d;
  if (auto rc = parse_replay_args(args, &d)) return *rc;
  try {
    demo::prepare_output_file(d.json_path);  // refused now, not after the replay
  } catch (const std::exception& e) {
    std::fprintf(stderr, "magnav replay: %s\n", e.what());
    return 2;
  }
  nav::NavOptions nav_options;
  if (!d.config_path.empty()) {
    try {
      nav_options = config::load_config_file(d.config_path).nav;
    } catch (const std::exception& e) {
      std::fprintf(stderr, "magnav replay: %s\n", e.what());
      return 1;
    }
  }
  replay::CarmenRevisitOptions carmen_options;
  carmen_options.windows = nav_options.lateral;
  if (d.window_range_m) carmen_options.windows.range_meters = *d.window_range_m;
  if (d.window_angle_rad) carmen_options.windows.angle_radians = *d.window_angle_rad;
  if (d.window_frame) carmen_options.windows.frame = *d.window_frame;
  nlohmann::json out = nlohmann::json::object();
  if (!d.teach.empty()) {
    if (const int rc = replay_route_logs(d.teach, d.repeats, nav_options, d.azimuth_clockwise, &out); rc != 0)
      return rc;
  }
  if (!d.carmen.empty()) {
    if (const int rc = replay_carmen_logs(d.carmen, carmen_options, &out); rc != 0) return rc;
  }
  if (!d.json_path.empty()) {
    std::fflush(stdout);  // the report first, also when --json is /dev/stdout
    try {
      demo::write_text_file(d.json_path, out.dump(2) + "\n");
    } catch (const std::exception& e) {
      std::fprintf(stderr, "magnav replay: %s\n", e.what());
      return 1;
    }
  }
  return 0;
}

}  // namespace magnav::cli

#include "server/drivers/replay/carmen_revisits.h"

#include <cmath>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>
#include <unordered_map>

#include "nav/navigators.h"

namespace magnav::replay {
namespace {

double wrap(double a) { return std::remainder(a, 2.0 * M_PI); }

// Uniform grid of cell size >= the search radius: a query looks at the 3 x 3 cells around it.
class SpatialGrid {
 public:
  explicit SpatialGrid(double cell_m) : cell_m_(cell_m) {}
  void insert(double x, double y, std::size_t index) { cells_[key(cell(x), cell(y))].push_back(index); }
  template <class F>
  void for_each_near(double x, double y, F&& f) const {
    const std::int64_t cx = cell(x), cy = cell(y);
    for (std::int64_t dx = -1; dx <= 1; ++dx) {
      for (std::int64_t dy = -1; dy <= 1; ++dy) {
        const auto it = cells_.find(key(cx + dx, cy + dy));
        if (it == cells_.end()) continue;
        for (std::size_t i : it->second) f(i);
      }
    }
  }

 private:
  std::int64_t cell(double v) const { return static_cast<std::int64_t>(std::floor(v / cell_m_)); }
  static std::uint64_t key(std::int64_t cx, std::int64_t cy) {
    return (static_cast<std::uint64_t>(cx) << 32) ^ (static_cast<std::uint64_t>(cy) & 0xffffffffu);
  }
  double cell_m_;
  std::unordered_map<std::uint64_t, std::vector<std::size_t>> cells_;
};

bool usable(double map_g, double now_g, double limit) {
  if (std::isnan(map_g) || std::isnan(now_g)) return false;
  return limit <= 0.0 || std::fabs(map_g - now_g) <= limit;
}

// The geometric navigator's estimate (nav::lateral_offset): (gl_n - gl_t) / gain and (gr_t - gr_n)
// / gain with the current scan's front-edge gains, averaged where both sides are usable. A side
// is usable when present in both scans, within the limit, and carrying an offset (gain > 0).
// Fills the sides, the estimate and its error against r.true_offset_m.
void estimate_offset(const nav::LateralDistances& map, const nav::LateralDistances& now,
                     double limit, CarmenRevisit& r) {
  const bool left_present = !std::isnan(map.left.g_m) && !std::isnan(now.left.g_m);
  const bool right_present = !std::isnan(map.right.g_m) && !std::isnan(now.right.g_m);
  r.present_windows = (left_present ? 1 : 0) + (right_present ? 1 : 0);
  const bool left_within = usable(map.left.g_m, now.left.g_m, limit);
  const bool right_within = usable(map.right.g_m, now.right.g_m, limit);
  r.paper_usable_windows = (left_within ? 1 : 0) + (right_within ? 1 : 0);
  const bool left = left_within && now.left.gain > 0.0;
  const bool right = right_within && now.right.gain > 0.0;
  r.left_offset_m = left ? (map.left.g_m - now.left.g_m) / now.left.gain : nav::kNaN;
  r.right_offset_m = right ? (now.right.g_m - map.right.g_m) / now.right.gain : nav::kNaN;
  r.usable_windows = (left ? 1 : 0) + (right ? 1 : 0);
  r.estimate_m = nav::lateral_offset(left ? map.left.g_m : nav::kNaN, now.left.g_m,
                                     right ? map.right.g_m : nav::kNaN, now.right.g_m, now.left.gain,
                                     now.right.gain);
  r.error_m = r.estimate_m - r.true_offset_m;
  r.now_g = now;
}

// The |errors| gathered over the revisits, summarized into the report at the end.
struct RevisitErrors {
  std::vector<double> both, one, any, both_present, flipped;
  std::array<std::vector<double>, nav::kLateralFrameCount> by_frame;
  std::array<std::vector<double>, 2> by_front_edge, kept_by_front_edge;
};

// The scan an earlier pass left nearest (by options.map_choice) within the radius and heading.
struct MapMatch {
  std::size_t index = 0;
  double distance_m = 0.0, heading_rad = 0.0;
};

std::optional<MapMatch> find_map_scan(const SpatialGrid& grid, const std::vector<CarmenScanG>& scans,
                                      std::size_t i, const CarmenRevisitOptions& options) {
  const CarmenScanG& now = scans[i];
  std::size_t best = i;
  double best_key = 0.0, best_distance = 0.0, best_heading = 0.0;
  const bool by_along = options.map_choice == CarmenRevisitOptions::MapChoice::kNearestAlongTrack;
  grid.for_each_near(now.pose.x_m, now.pose.y_m, [&](std::size_t j) {
    const nav::Pose2& p = scans[j].pose;
    const double dx = now.pose.x_m - p.x_m, dy = now.pose.y_m - p.y_m;
    const double d = std::hypot(dx, dy);
    const double h = wrap(now.pose.theta_rad - p.theta_rad);
    if (d > options.revisit_radius_meters || std::fabs(h) > options.revisit_heading_radians) return;
    const double along = std::fabs(std::cos(p.theta_rad) * dx + std::sin(p.theta_rad) * dy);
    const double key = by_along ? along : d;
    // Ties go to the earliest.
    if (best == i || key < best_key || (key == best_key && j < best)) {
      best = j;
      best_key = key;
      best_distance = d;
      best_heading = h;
    }
  });
  if (best == i) return std::nullopt;
  return MapMatch{best, best_distance, best_heading};
}

// The chosen frame with the front-edge correction off [0] and on [1], compared on the same
// revisits: those both of whose sides pass the paper's rule (which does not depend on the
// gains; a revisit left without an estimate counts as its whole offset), and those both
// usable with the correction on (a subset: the sides it keeps).
void compare_front_edge(const CarmenRevisit& r, const CarmenRevisit& other, bool on,
                        RevisitErrors& errors) {
  const CarmenRevisit& off_r = on ? other : r;
  const CarmenRevisit& on_r = on ? r : other;
  auto missed = [](const CarmenRevisit& v) {
    return std::isnan(v.estimate_m) ? -v.true_offset_m : v.error_m;
  };
  if (off_r.paper_usable_windows == 2) {
    errors.by_front_edge[0].push_back(missed(off_r));
    errors.by_front_edge[1].push_back(missed(on_r));
  }
  if (on_r.usable_windows == 2) {
    errors.kept_by_front_edge[0].push_back(off_r.error_m);
    errors.kept_by_front_edge[1].push_back(on_r.error_m);
  }
}

// Revisit i of map scan m: the true offset, the estimate in every frame (the revisit keeps the
// one in windows.frame) and with the front-edge correction toggled.
CarmenRevisit evaluate_revisit(const CarmenScanG& now, const CarmenScanG& map, const CarmenScan& source,
                               std::size_t i, const MapMatch& m, const CarmenRevisitOptions& options,
                               RevisitErrors& errors) {
  CarmenRevisit r;
  r.current = i;
  r.map = m.index;
  r.distance_m = m.distance_m;
  r.heading_difference_rad = m.heading_rad;
  const double dx = now.pose.x_m - map.pose.x_m, dy = now.pose.y_m - map.pose.y_m;
  r.true_offset_m = -std::sin(map.pose.theta_rad) * dx + std::cos(map.pose.theta_rad) * dy;
  r.along_offset_m = std::cos(map.pose.theta_rad) * dx + std::sin(map.pose.theta_rad) * dy;
  // The current scan's g in each frame: as stored (robot), turned into the map scan's heading
  // (route: the heading difference plays the navigator's theta_t - theta_n), and also laid back
  // by the along-track displacement (node: it plays d_t - d_n).
  const nav::LidarScan now_scan = to_lidar_scan(source);
  auto g_in = [&](nav::LateralFrame frame, const nav::LateralWindowOptions& windows) {
    return nav::compute_lateral_distances(
        now_scan, windows, frame == nav::LateralFrame::kRobot ? 0.0 : m.heading_rad,
        frame == nav::LateralFrame::kNode ? r.along_offset_m : 0.0);
  };
  std::array<nav::LateralDistances, nav::kLateralFrameCount> now_g{};
  now_g[static_cast<int>(nav::LateralFrame::kRobot)] = now.g;
  now_g[static_cast<int>(nav::LateralFrame::kRoute)] =
      g_in(nav::LateralFrame::kRoute, options.windows);
  now_g[static_cast<int>(nav::LateralFrame::kNode)] =
      g_in(nav::LateralFrame::kNode, options.windows);
  // Estimated in every frame; the revisit keeps the one in windows.frame.
  const CarmenRevisit poses = r;
  for (int f = 0; f < nav::kLateralFrameCount; ++f) {
    CarmenRevisit in_frame = poses;
    estimate_offset(map.g, now_g[f], options.usable_difference_meters, in_frame);
    if (in_frame.usable_windows == 2) errors.by_frame[f].push_back(in_frame.error_m);
    if (f == static_cast<int>(options.windows.frame)) r = in_frame;
  }
  nav::LateralWindowOptions toggled = options.windows;
  toggled.front_edge_correction = !toggled.front_edge_correction;
  CarmenRevisit other = poses;
  estimate_offset(map.g, g_in(options.windows.frame, toggled), options.usable_difference_meters,
                  other);
  compare_front_edge(r, other, options.windows.front_edge_correction, errors);
  return r;
}

// Counts the revisit by its usable windows and gathers its errors.
void count_revisit(const CarmenRevisit& r, const CarmenScanG& map, CarmenRevisitReport& report,
                   RevisitErrors& errors) {
  switch (r.usable_windows) {
    case 2:
      ++report.both_usable;
      errors.both.push_back(r.error_m);
      errors.flipped.push_back(-r.estimate_m - r.true_offset_m);
      break;
    case 1:
      ++report.one_usable;
      errors.one.push_back(r.error_m);
      break;
    default:
      ++report.none_usable;
      break;
  }
  if (r.usable_windows > 0) errors.any.push_back(r.error_m);
  if (r.present_windows == 2) {
    const double e = 0.5 * ((map.g.left.g_m - r.now_g.left.g_m) + (r.now_g.right.g_m - map.g.right.g_m));
    errors.both_present.push_back(e - r.true_offset_m);
  }
}

void summarize(const RevisitErrors& errors, const CarmenRevisitOptions& options,
               CarmenRevisitReport& report) {
  report.both = summarize_abs(errors.both);
  report.one = summarize_abs(errors.one);
  report.any = summarize_abs(errors.any);
  report.both_present = summarize_abs(errors.both_present);
  report.both_sign_flipped = summarize_abs(errors.flipped);
  for (int f = 0; f < nav::kLateralFrameCount; ++f) report.both_by_frame[f] = summarize_abs(errors.by_frame[f]);
  for (int c = 0; c < 2; ++c) {
    report.both_by_front_edge[c] = summarize_abs(errors.by_front_edge[c]);
    report.kept_by_front_edge[c] = summarize_abs(errors.kept_by_front_edge[c]);
  }
  report.both_paper_usable = report.both_by_front_edge[options.windows.front_edge_correction ? 1 : 0];
}

}  // namespace

std::optional<std::string> check_window_geometry(const nav::LidarScan& scan,
                                                 const nav::LateralWindowOptions& windows) {
  if (scan.ranges_m.empty() || !(scan.angle_increment_rad > 0.0)) return "scan has no beams";
  const double first = scan.angle_min_rad;
  const double last =
      scan.angle_min_rad + scan.angle_increment_rad * static_cast<double>(scan.ranges_m.size() - 1);
  const double slack = scan.angle_increment_rad + 1e-9;
  const double half_pi = M_PI / 2.0;
  if (!(windows.angle_radians > 0.0 && windows.angle_radians <= half_pi)) {
    return "window angle must be in (0, 90] deg";
  }
  if (first > -half_pi + slack || last < half_pi - slack) {
    return "the windows [90-alpha, 90] and [-90, -90+alpha] deg are not inside the scan (" +
           std::to_string(first * 180.0 / M_PI) + " .. " + std::to_string(last * 180.0 / M_PI) +
           " deg)";
  }
  return std::nullopt;
}

namespace {

// The scans of options.laser_id with their pose, travel and g (source_scans: the log's scan of
// each); an error naming the line when one has no pose or does not hold the windows.
std::optional<std::string> collect_scans(const CarmenLog& log, const CarmenRevisitOptions& options,
                                         CarmenRevisitReport& report,
                                         std::vector<const CarmenScan*>& source_scans) {
  for (const CarmenScan& s : log.scans) {
    if (s.laser_id != options.laser_id) continue;
    const std::string where = log.source + ":" + std::to_string(s.line) + ": ";
    if (!s.has_pose) return where + s.message + " has no pose (no ODOM line before it)";
    const nav::LidarScan scan = to_lidar_scan(s);
    if (const auto bad = check_window_geometry(scan, options.windows)) return where + *bad;
    CarmenScanG g;
    g.line = s.line;
    g.pose = s.pose;
    if (!report.scans.empty()) {
      const nav::Pose2& p = report.scans.back().pose;
      g.travel_m = report.scans.back().travel_m +
                   std::hypot(s.pose.x_m - p.x_m, s.pose.y_m - p.y_m);
    }
    g.g = nav::compute_lateral_distances(scan, options.windows);
    if (!std::isnan(g.g.left.g_m)) ++report.left_present_scans;
    if (!std::isnan(g.g.right.g_m)) ++report.right_present_scans;
    report.scans.push_back(g);
    source_scans.push_back(&s);
  }
  report.scans_used = report.scans.size();
  report.path_length_m = report.scans.empty() ? 0.0 : report.scans.back().travel_m;
  return std::nullopt;
}

}  // namespace

ParseResult<CarmenRevisitReport> evaluate_carmen_revisits(const CarmenLog& log,
                                                          const CarmenRevisitOptions& options) {
  using Result = ParseResult<CarmenRevisitReport>;
  CarmenRevisitReport report;
  report.source = log.source;
  std::vector<const CarmenScan*> source_scans;  // parallel to report.scans
  if (auto err = collect_scans(log, options, report, source_scans)) return Result::fail(*err);
  // Scans enter the grid once they are min_travel_between behind the current one.
  SpatialGrid grid(std::max(options.revisit_radius_meters, 1e-3));
  std::size_t next_to_insert = 0;
  RevisitErrors errors;
  for (std::size_t i = 0; i < report.scans.size(); ++i) {
    const CarmenScanG& now = report.scans[i];
    while (next_to_insert < i &&
           report.scans[next_to_insert].travel_m <= now.travel_m - options.min_travel_between_meters) {
      grid.insert(report.scans[next_to_insert].pose.x_m, report.scans[next_to_insert].pose.y_m,
                  next_to_insert);
      ++next_to_insert;
    }
    const auto match = find_map_scan(grid, report.scans, i, options);
    if (!match) continue;
    const CarmenScanG& map = report.scans[match->index];
    const CarmenRevisit r = evaluate_revisit(now, map, *source_scans[i], i, *match, options, errors);
    count_revisit(r, map, report, errors);
    report.revisits.push_back(r);
  }
  summarize(errors, options, report);
  return Result::ok(std::move(report));
}

}  // namespace magnav::replay

#pragma once
// Geometric information on real scans (method.md §3, §5): g = (gl, gr) for every scan of a
// CARMEN log with the core's compute_lateral_distances, then for each scan that revisits a
// place the earlier scan's g is the "map" and the lateral offset is estimated as the geometric
// navigator does (gl_n - gl_t and gr_t - gr_n, averaged where both are usable), and compared
// with the true lateral offset from the two (SLAM-corrected) poses. The current scan's g is taken
// in windows.frame as the core takes it (nav/README.md): kRoute turns it by the heading difference
// to the map scan (the core's theta_t - theta_n), kNode (the default) also lays the windows back
// by the along-track displacement to the map scan (the core's d_t - d_n). The poses stand in for
// the localizer here; the lateral offset they give is only compared with, never used. Every
// frame's figure is reported beside the chosen one.
#include <array>
#include <optional>
#include <string>
#include <vector>

#include "nav/lateral_windows.h"
#include "nav/options.h"
#include "server/drivers/replay/carmen_log.h"
#include "server/drivers/replay/error_stats.h"
#include "server/drivers/replay/parse_result.h"

namespace magnav::replay {

struct CarmenRevisitOptions {
  // The paper's windows fit a 180-deg scan (-90..+90 deg): left [60, 90] deg, right [-90, -60].
  // Turned into the route frame, the side the robot turned away from reaches past the scan and is
  // narrower, and a window laid behind the scanner (node frame, the current scan ahead of the map
  // scan) too (nav::compute_lateral_distances falls back to the robot frame where it sees nothing).
  nav::LateralWindowOptions windows;
  int laser_id = 1;                          // front laser
  double revisit_radius_meters = 0.5;        // pose within this of the earlier pose ...
  double revisit_heading_radians = 0.3;      // ... heading within this ...
  double min_travel_between_meters = 10.0;   // ... at least this much travel earlier
  // A side is usable when present in both scans and |difference| <= this (the arbiter's LIDAR
  // reliability rule, method.md §6); 0 or less: presence alone.
  double usable_difference_meters = 1.0;
  // Which earlier scan within the radius is the map. The navigator compares the scan with the
  // node nearest to its along-track position d_t, so by default the candidate whose along-track
  // displacement (on the candidate's heading) is smallest; alternatively the nearest in distance.
  enum class MapChoice { kNearestAlongTrack, kNearestDistance };
  MapChoice map_choice = MapChoice::kNearestAlongTrack;
};

// Why the windows do not fit the scan (bearings outside it by more than one beam), or nullopt.
std::optional<std::string> check_window_geometry(const nav::LidarScan& scan,
                                                 const nav::LateralWindowOptions& windows);

struct CarmenScanG {
  int line = 0;
  nav::Pose2 pose;
  double travel_m = 0.0;  // cumulative path length along the scan poses
  nav::LateralDistances g;  // in the robot frame
};

struct CarmenRevisit {
  std::size_t current = 0;  // index into scans
  std::size_t map = 0;      // the earlier scan used as the map
  double distance_m = 0.0, heading_difference_rad = 0.0;
  double along_offset_m = 0.0;     // current pose in the map pose's frame, x (+ = ahead)
  double true_offset_m = 0.0;      // current pose in the map pose's frame, y (+ = left)
  double left_offset_m = nav::kNaN;   // (gl_n - gl_t) / now_g.left.gain when the left side is usable
  double right_offset_m = nav::kNaN;  // (gr_t - gr_n) / now_g.right.gain when the right side is
  double estimate_m = nav::kNaN;      // mean of the usable sides
  int usable_windows = 0;             // 0, 1 or 2 (present, within the limit, gain > 0)
  int present_windows = 0;            // sides present in both scans (no difference limit)
  int paper_usable_windows = 0;       // present and within the limit (the paper's rule, any gain)
  double error_m = nav::kNaN;         // estimate - true offset
  nav::LateralDistances now_g;        // the current scan's g in the frame used
};

struct CarmenRevisitReport {
  std::string source;
  std::size_t scans_used = 0;
  std::vector<CarmenScanG> scans;
  std::vector<CarmenRevisit> revisits;
  int both_usable = 0, one_usable = 0, none_usable = 0;
  ErrorStats both;         // |error| where both windows are usable
  ErrorStats one;          // where exactly one is
  ErrorStats any;          // where at least one is
  ErrorStats both_present; // where both are present (no difference limit)
  // Where both are usable by the paper's rule (present, within the limit), whatever their
  // front-edge gains: the estimate in use, and the whole true offset where it has none. The
  // revisits `both` leaves out when the correction drops a side are in here.
  ErrorStats both_paper_usable;
  // Sign check of the convention (+ = left of the earlier path): |(-estimate) - true offset|
  // where both are usable. Much larger than `both` when the convention matches the data.
  ErrorStats both_sign_flipped;
  // |error| where both are usable with the current scan's g in each frame, indexed by
  // nav::LateralFrame (the entry of windows.frame equals `both`): what the frame choice is worth.
  std::array<ErrorStats, nav::kLateralFrameCount> both_by_frame{};
  // What the front-edge correction (nav::LateralWindowOptions::front_edge_correction) is worth,
  // in windows.frame, off [0] and on [1] on the same revisits: those both of whose sides pass the
  // paper's rule (the entry of the option in use equals both_paper_usable) ...
  std::array<ErrorStats, 2> both_by_front_edge{};
  // ... and those both usable with it on (the sides it keeps; with it on, equals `both`).
  std::array<ErrorStats, 2> kept_by_front_edge{};
  int left_present_scans = 0, right_present_scans = 0;
  double path_length_m = 0.0;
};

// Error (naming the scan's line) when a scan has no pose or the windows do not fit it.
ParseResult<CarmenRevisitReport> evaluate_carmen_revisits(const CarmenLog& log,
                                                          const CarmenRevisitOptions& options);

}  // namespace magnav::replay

#pragma once
// One experiment run on the simulator, evaluated from ground truth: teach on day 0
// (sim::run_teach), then repeat runs stepping Simulator + NavigationCore. Each run is fully
// determined by its inputs and seed, so runs can execute on any thread in any order.
#include <array>
#include <atomic>
#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "nav/options.h"
#include "nav/route_map.h"
#include "nav/run_counts.h"
#include "nav/telemetry.h"
#include "server/demo/demo_options.h"

namespace magnav::sim {
struct Scenario;
}

namespace magnav::demo {

// A taught route: the map the core uses and the true trajectory errors are measured against.
struct TaughtRoute {
  std::uint64_t seed = 0;
  std::shared_ptr<const nav::RouteMap> map;
  std::vector<nav::Pose2> true_trajectory;
  double true_length_m = 0.0;   // length of the true taught trajectory
  double duration_s = 0.0;
  std::string error;            // empty when the teach run succeeded
};

TaughtRoute teach_route(std::shared_ptr<const sim::Scenario> scenario,
                        const nav::NavOptions& nav_options, std::uint64_t seed,
                        double max_duration_s);

enum class Outcome : std::uint8_t {
  kCompleted = 0,
  kLeftPath,      // |true lateral error| > left_path_limit_meters
  kCollided,      // the simulator reported a collision
  kTimedOut,      // simulated time ran out
  kStalled,       // no true motion for stall_timeout_seconds
  kEndedShort,    // the core stopped at "route end" away from the true end
  kNotEvaluated,  // the run failed (exception, driver error, no ground truth): see error
};
inline constexpr int kOutcomeCount = 7;
std::string_view to_string(Outcome o);

// One decimated row of a run: what the CSV and the database hold.
struct RunSample {
  double t_s = 0.0;
  double d_est_m = 0.0, along_true_m = 0.0;
  double x_true_m = 0.0, y_true_m = 0.0, theta_true_rad = 0.0;
  double x_est_m = 0.0, y_est_m = 0.0;  // the core's dead-reckoned pose mapped into the world
  nav::Pose2 pose_estimate;             // the same, as the core reports it (teach frame)
  std::uint32_t node_index = 0;
  double confidence = 0.0;
  double dgl_m = 0.0, dgr_m = 0.0;
  double lateral_error_m = 0.0;
  double bz_t_gauss = 0.0, bz_n_gauss = 0.0, pm = 0.0;
  double theta_y_t_rad = 0.0, theta_y_n_rad = 0.0, theta_est_rad = 0.0;
  double gl_t_m = 0.0, gl_n_m = 0.0, gr_t_m = 0.0, gr_n_m = 0.0;
  std::array<double, nav::kNavigatorCount> priority{};
  std::uint8_t winner = nav::kNoWinner;
  double v_mps = 0.0, omega_radps = 0.0;
  nav::StopReason stop = nav::StopReason::kNone;
  double min_clearance_m = 0.0;
  // dcs_recovery's own evidence (kOff / NaN / 0 for every other method).
  nav::CompassBiasState compass_bias_state = nav::CompassBiasState::kOff;
  double compass_bias_rad = 0.0, compass_learned_bias_rad = nav::kNaN;
  double compass_window_bias_rad = nav::kNaN;
  double compass_since_learned_m = nav::kNaN;
  int moved_in_returns = 0;
  nav::RecoveryState recovery_state = nav::RecoveryState::kOff;
  double recovery_offset_m = nav::kNaN;  // the candidate offset, from too_far on
};

// A change of the navigator that drives.
struct Transition {
  double t_s = 0.0;
  double d_est_m = 0.0;
  double along_true_m = 0.0;
  std::uint8_t from = nav::kNoWinner;
  std::uint8_t to = nav::kNoWinner;
};

// Running statistics of |lateral error|, weighted by true distance travelled (stops do not count
// twice the same place). Pools exactly across runs.
// A fixed-bin weighted histogram (kBinWidthMeters wide bins from 0, the last bin holding
// everything beyond kBins * kBinWidthMeters) gives exact percentiles to the bin width, per run
// and pooled over runs.
struct ErrorStats {
  static constexpr double kBinWidthMeters = 0.005;
  static constexpr int kBins = 1000;  // 0-5 m
  double weight = 0.0, sum = 0.0, sum_sq = 0.0, max = 0.0;
  std::vector<double> histogram;      // weight per bin; empty until the first weighted add
  void add(double abs_error, double w);
  void merge(const ErrorStats& other);
  double mean() const;
  double stddev() const;
  // The smallest bin upper edge below which a fraction q (0..1) of the weight lies, capped at
  // max: within kBinWidthMeters above the true weighted quantile. NaN without weight.
  double quantile(double q) const;
};

struct RunResult {
  std::string kind;              // "repeat" or "tour"
  nav::Method method = nav::Method::kDcs;
  std::uint64_t seed = 0;        // experiment seed (teach seed for demo, run seed for tour)
  std::uint64_t sim_seed = 0;    // the simulator's seed of this repeat run
  int day = 0;
  Outcome outcome = Outcome::kNotEvaluated;
  std::string detail;            // why it ended, or the error when not evaluated
  double duration_s = 0.0;       // simulated
  double distance_m = 0.0;       // true distance travelled
  double route_length_m = 0.0;   // true taught trajectory
  double progress_m = 0.0;       // true along-track position at the end
  ErrorStats lateral;            // |lateral error| [m]
  ErrorStats along;              // |d_est - true along| [m]
  // Time and distance per navigator, switches, obstacle stops: by the rules of
  // nav/run_counts.h, the same as the server's run statistics.
  nav::RunCounts counts;
  double min_clearance_m = nav::kNaN;  // to any pedestrian; NaN: none met
  long cycles = 0;
  std::vector<RunSample> samples;        // when requested
  std::vector<Transition> transitions;   // always
};

struct RepeatSpec {
  std::shared_ptr<const sim::Scenario> scenario;
  std::shared_ptr<const TaughtRoute> route;
  nav::Method method = nav::Method::kDcs;
  std::uint64_t seed = 0;        // experiment seed
  std::uint64_t sim_seed = 0;
  int day = 3;
  std::string kind = "repeat";
  bool keep_samples = false;
};

// Steps the simulator and the core until the run ends; never throws (failures become
// kNotEvaluated with the reason). progress_m, when given, is advanced by the true distance
// travelled (for a progress bar on another thread).
RunResult run_repeat(const RepeatSpec& spec, const nav::NavOptions& nav_options,
                     const EvaluationOptions& eval, std::atomic<double>* progress_m = nullptr);

// The repeat simulator's seed for an experiment seed: a fixed mix, so that repeat noise differs
// from the teach run's and is the same for every method (common random numbers).
std::uint64_t repeat_sim_seed(std::uint64_t experiment_seed);

}  // namespace magnav::demo

#pragma once
// Extension method `dcs_recovery` (nav/README.md "Compass bias"): the day's compass bias learned
// where the paper's LIDAR rule holds the robot on the taught path, so that the compass steers
// with it taken out where only the compass is left (a landmark-less plaza, people on both sides).
// Pure and fixed size: no heap after construction, no clock (travel is the argument).
#include <array>

#include "nav/options.h"
#include "nav/telemetry.h"
#include "nav/types.h"

namespace magnav::nav {

class CompassBiasEstimator {
 public:
  // Forget everything: no bias learned (the compass is taken as the map's).
  void reset();
  // One cycle. travel_step_m: odometric forward travel [m] (>= 0). innovation_rad: the compass
  // against the map, theta_y,t - theta_y,n [rad], NaN when the magnetometer is stale or judged
  // unreliable. accepted_offset_m: the lateral offset [m] (positive: left) of a scan the paper's
  // LIDAR rule accepted, NaN when it did not. Records a sample every sample_spacing_meters of
  // travel and, when the window is full of samples with both, re-estimates the bias.
  void update(double travel_step_m, double innovation_rad, double accepted_offset_m,
              const CompassBiasOptions& options);
  // The bias to take out of the compass [rad] (theta_y,t - bias is the corrected azimuth): the
  // last window's estimate that passed the checks, faded by exp(-travel since / fade length)
  // when the options set one; 0 before the first.
  double bias_rad() const;
  // Every figure of the last estimate; state says whether it is in use and why not.
  const CompassBiasTelemetry& telemetry() const { return telemetry_; }

 private:
  struct Sample {
    double travel_m = 0.0;
    double innovation_rad = kNaN;
    double offset_m = kNaN;
  };
  void estimate(const CompassBiasOptions& o);
  void publish_bias();

  std::array<Sample, CompassBiasOptions::kMaxSamples> samples_{};
  int count_ = 0;  // recorded samples held (<= kMaxSamples)
  int next_ = 0;   // ring index of the next sample
  double travel_m_ = 0.0;
  double last_sample_travel_m_ = kNaN;
  bool learned_ = false;
  double bias_rad_ = 0.0;
  double learned_travel_m_ = kNaN;
  double fade_length_m_ = 0.0;  // the last update's fade_length_meters (0: held unfaded)
  CompassBiasTelemetry telemetry_{};
};

}  // namespace magnav::nav

#include "nav/compass_bias.h"

#include <algorithm>
#include <cmath>

namespace magnav::nav {

void CompassBiasEstimator::reset() {
  count_ = 0;
  next_ = 0;
  travel_m_ = 0.0;
  last_sample_travel_m_ = kNaN;
  learned_ = false;
  bias_rad_ = 0.0;
  learned_travel_m_ = kNaN;
  fade_length_m_ = 0.0;
  telemetry_ = CompassBiasTelemetry{};
}

double CompassBiasEstimator::bias_rad() const {
  if (!learned_) return 0.0;
  if (!(fade_length_m_ > 0.0)) return bias_rad_;  // 0 (or NaN from code): held unfaded
  const double since = travel_m_ - learned_travel_m_;
  if (!std::isfinite(since)) return 0.0;            // travel beyond doubles: fully faded
  return bias_rad_ * std::exp(-std::max(0.0, since) / fade_length_m_);
}

void CompassBiasEstimator::update(double travel_step_m, double innovation_rad,
                                  double accepted_offset_m, const CompassBiasOptions& o) {
  if (!o.enabled) {
    telemetry_.state = CompassBiasState::kOff;
    return;
  }
  if (telemetry_.state == CompassBiasState::kOff) telemetry_.state = CompassBiasState::kLearning;
  if (travel_step_m > 0.0) travel_m_ += travel_step_m;
  fade_length_m_ = o.fade_length_meters;
  publish_bias();
  if (std::isfinite(last_sample_travel_m_) &&
      travel_m_ - last_sample_travel_m_ < o.sample_spacing_meters) {
    return;
  }
  last_sample_travel_m_ = travel_m_;
  const bool both = std::isfinite(innovation_rad) && std::isfinite(accepted_offset_m);
  samples_[static_cast<std::size_t>(next_)] =
      Sample{travel_m_, both ? innovation_rad : kNaN, both ? accepted_offset_m : kNaN};
  next_ = (next_ + 1) % CompassBiasOptions::kMaxSamples;
  count_ = std::min(count_ + 1, CompassBiasOptions::kMaxSamples);
  estimate(o);
}

// Over the window's samples: the mean innovation less the robot's mean heading against the path,
// which is the slope of the accepted lateral offset over travel (d offset / d s = sin heading).
void CompassBiasEstimator::estimate(const CompassBiasOptions& o) {
  CompassBiasTelemetry& t = telemetry_;
  int n = 0, window = 0;
  double sum_s = 0, sum_y = 0, sum_ss = 0, sum_sy = 0, sum_e = 0, span = 0;
  for (int k = 0; k < count_; ++k) {
    const int i = (next_ - 1 - k + 2 * CompassBiasOptions::kMaxSamples) % CompassBiasOptions::kMaxSamples;
    const Sample& s = samples_[static_cast<std::size_t>(i)];
    const double back = travel_m_ - s.travel_m;  // >= 0, relative for conditioning
    if (back > o.window_meters) break;
    ++window;
    span = back;
    if (!std::isfinite(s.offset_m)) continue;
    ++n;
    sum_s += back;
    sum_y += s.offset_m;
    sum_ss += back * back;
    sum_sy += back * s.offset_m;
    sum_e += s.innovation_rad;
  }
  t.window_samples = window;
  t.samples = n;
  // Coverage: the share of the window's samples that hold both, over a window that reaches back
  // (nearly) its whole length. A sample is taken at the first step at least sample_spacing after
  // the last, so the real spacing is that plus up to one step's travel: counted against
  // window / spacing, a core stepped at 10 Hz (0.06 m at 0.6 m/s) would never reach the fraction.
  if (span < o.min_coverage_fraction * o.window_meters || n < o.min_coverage_fraction * window ||
      n < 3) {
    t.state = learned_ ? CompassBiasState::kHeld : CompassBiasState::kLearning;
    return;
  }
  const double mean_s = sum_s / n, mean_y = sum_y / n;
  const double var_s = sum_ss / n - mean_s * mean_s;
  // back runs backwards in travel: the slope over forward travel is minus the fitted one.
  const double slope = var_s > 0.0 ? -(sum_sy / n - mean_s * mean_y) / var_s : 0.0;
  double sq = 0.0;
  for (int k = 0; k < window; ++k) {
    const int i = (next_ - 1 - k + 2 * CompassBiasOptions::kMaxSamples) % CompassBiasOptions::kMaxSamples;
    const Sample& s = samples_[static_cast<std::size_t>(i)];
    if (!std::isfinite(s.offset_m)) continue;
    const double fitted = mean_y - slope * ((travel_m_ - s.travel_m) - mean_s);
    sq += (s.offset_m - fitted) * (s.offset_m - fitted);
  }
  t.fit_residual_m = std::sqrt(sq / n);
  t.heading_rad = std::asin(std::clamp(slope, -1.0, 1.0));
  t.window_bias_rad = sum_e / n - t.heading_rad;
  if (t.fit_residual_m > o.max_fit_residual_meters) {
    t.state = CompassBiasState::kIrregular;
  } else if (std::abs(t.window_bias_rad) > o.max_bias_radians) {
    t.state = CompassBiasState::kTooLarge;
  } else {
    learned_ = true;
    bias_rad_ = t.window_bias_rad;
    learned_travel_m_ = travel_m_;
    t.state = CompassBiasState::kActive;
  }
  publish_bias();
}

// The applied bias, the learned one and the travel since, as the navigators see them this cycle.
void CompassBiasEstimator::publish_bias() {
  telemetry_.bias_rad = bias_rad();
  telemetry_.learned_bias_rad = learned_ ? bias_rad_ : kNaN;
  telemetry_.travel_since_learned_m = learned_ ? travel_m_ - learned_travel_m_ : kNaN;
}

}  // namespace magnav::nav

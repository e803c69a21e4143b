#include "server/drivers/hokuyo/sensor_clock.h"

#include <algorithm>
#include <cmath>

namespace magnav::drivers::hokuyo {

std::int64_t TimestampUnwrapper::unwrap(std::uint32_t raw) {
  raw &= kRange - 1;
  if (!started_) {
    started_ = true;
    last_raw_ = raw;
    last_ = raw;
    return last_;
  }
  const std::uint32_t forward = (raw - last_raw_) & (kRange - 1);
  if (forward < kRange / 2) {
    if (raw < last_raw_) ++wraps_;
    last_ += forward;
  } else {
    ++backward_steps_;
    last_ -= static_cast<std::int64_t>(kRange - forward);
    if (raw > last_raw_) --wraps_;  // a step back across the wrap point
  }
  last_raw_ = raw;
  return last_;
}

void ClockMapper::add_sync(double t0, double t1, double sensor_s) {
  if (!(t1 >= t0) || !std::isfinite(t0) || !std::isfinite(t1) || !std::isfinite(sensor_s)) return;
  const double rtt = t1 - t0;
  if (have_sync_ && rtt >= sync_rtt_) return;
  have_sync_ = true;
  sync_rtt_ = rtt;
  sync_offset_ = 0.5 * (t0 + t1) - sensor_s;
  sync_sensor_ = sensor_s;
  bias_known_ = false;
}

void ClockMapper::add_arrival(double sensor_s, double host_s) {
  if (!std::isfinite(sensor_s) || !std::isfinite(host_s)) return;
  const double diff = host_s - sensor_s;
  const auto index = static_cast<std::int64_t>(std::floor(sensor_s / opt_.bin_seconds));
  if (!bins_.empty() && bins_.back().index == index) {
    if (diff < bins_.back().diff_s) {
      bins_.back().diff_s = diff;
      bins_.back().sensor_s = sensor_s;
    }
  } else if (bins_.empty() || index > bins_.back().index) {
    // A bin closes: refit on the closed bins (the open one's minimum is not final yet).
    if (!bins_.empty()) refit();
    bins_.push_back(Bin{index, sensor_s, diff});
    while (static_cast<int>(bins_.size()) > opt_.window_bins + 1) bins_.pop_front();
  }
  // A sensor time going back (a restarted sensor) is ignored here; the session resets.
}

void ClockMapper::refit() {
  // Closed bins are all but the last one.
  const std::size_t n = bins_.size();
  if (static_cast<int>(n) < opt_.min_bins_for_drift) return;
  double ms = 0, md = 0;
  for (const Bin& b : bins_) {
    ms += b.sensor_s;
    md += b.diff_s;
  }
  ms /= n;
  md /= n;
  double sxx = 0, sxy = 0;
  for (const Bin& b : bins_) {
    sxx += (b.sensor_s - ms) * (b.sensor_s - ms);
    sxy += (b.sensor_s - ms) * (b.diff_s - md);
  }
  if (sxx <= 0) return;
  fitted_ = true;
  drift_ = sxy / sxx;
  fit_mean_s_ = ms;
  fit_intercept_ = md;
  if (have_sync_ && !bias_known_) {
    bias_ = fit_intercept_ + drift_ * (sync_sensor_ - fit_mean_s_) - sync_offset_;
    bias_known_ = true;
  }
}

double ClockMapper::to_host(double sensor_s) const {
  if (fitted_) {
    const double envelope = fit_intercept_ + drift_ * (sensor_s - fit_mean_s_);
    return sensor_s + envelope - (bias_known_ ? bias_ : 0.0);
  }
  if (have_sync_) return sensor_s + sync_offset_;
  if (!bins_.empty()) {
    double best = bins_.front().diff_s;
    for (const Bin& b : bins_) best = std::min(best, b.diff_s);
    return sensor_s + best;
  }
  return NAN;
}

void ClockMapper::reset() { *this = ClockMapper(opt_); }

}  // namespace magnav::drivers::hokuyo

#pragma once
// The sensor's clock on the host's time line. Pure: every time is an argument.
//
// TimestampUnwrapper: the SCIP timestamp is a 24-bit millisecond counter (wraps every
// 16 777.216 s, about 4 h 40 min). Each new raw value advances the unwrapped time by the
// forward difference modulo 2^24; a step back of less than half the range is taken as a step
// back (counted, not a wrap).
//
// ClockMapper: host = sensor + offset(sensor), offset(s) = a + b (s - s_ref) (b is the drift,
// host seconds gained per sensor second). Two sources:
//  - sync points (TM0/TM1/TM2 at start): host send time t0 and receive time t1 around a sensor
//    time ts give offset (t0 + t1) / 2 - ts with an error of at most (t1 - t0) / 2; the sync
//    with the smallest round trip is kept.
//  - arrival times of scans: arrival - sensor = offset + latency, latency >= 0. Per bin of
//    `bin_seconds` the smallest difference is kept (the lower envelope), and a least-squares
//    line through the last `window_bins` bin minima gives the drift b and an intercept. With a
//    sync point the intercept is anchored to it once (the envelope's constant latency is measured
//    at the first fit and subtracted from then on), so TM's midpoint fixes the offset and the
//    arrivals track the drift; without one, the envelope itself is the offset (the mapped time
//    then includes the smallest transport latency).
#include <cstdint>
#include <deque>

namespace magnav::drivers::hokuyo {

class TimestampUnwrapper {
 public:
  static constexpr std::uint32_t kRange = 1u << 24;
  // Returns the unwrapped time [ms] since the first raw value's epoch (the first value itself).
  std::int64_t unwrap(std::uint32_t raw_ms24);
  void reset() { started_ = false; wraps_ = 0; backward_steps_ = 0; }
  std::uint64_t wraps() const { return wraps_; }
  std::uint64_t backward_steps() const { return backward_steps_; }

 private:
  bool started_ = false;
  std::uint32_t last_raw_ = 0;
  std::int64_t last_ = 0;
  std::uint64_t wraps_ = 0;
  std::uint64_t backward_steps_ = 0;
};

struct ClockMapperOptions {
  double bin_seconds = 1.0;
  int window_bins = 120;
  int min_bins_for_drift = 10;
};

class ClockMapper {
 public:
  explicit ClockMapper(ClockMapperOptions o = {}) : opt_(o) {}

  // A TM1 exchange: host time before sending, host time the reply arrived, the sensor's time.
  void add_sync(double host_send_s, double host_receive_s, double sensor_s);
  // A scan arrived at host_arrival_s carrying sensor time sensor_s.
  void add_arrival(double sensor_s, double host_arrival_s);

  bool ready() const { return have_sync_ || !bins_.empty(); }
  double to_host(double sensor_s) const;
  double offset_s(double sensor_s) const { return to_host(sensor_s) - sensor_s; }
  double drift_ppm() const { return drift_ * 1e6; }
  double sync_round_trip_s() const { return sync_rtt_; }
  void reset();

 private:
  struct Bin {
    std::int64_t index;
    double sensor_s;  // sensor time of the smallest difference
    double diff_s;    // smallest arrival - sensor in the bin
  };
  void refit();

  ClockMapperOptions opt_;
  bool have_sync_ = false;
  double sync_offset_ = 0, sync_sensor_ = 0, sync_rtt_ = 0;
  std::deque<Bin> bins_;
  bool fitted_ = false;
  double fit_mean_s_ = 0, fit_intercept_ = 0, drift_ = 0;
  bool bias_known_ = false;
  double bias_ = 0;  // envelope latency measured against the sync point
};

}  // namespace magnav::drivers::hokuyo

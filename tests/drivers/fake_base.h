#pragma once
// A fake differential-drive base: the reference base-side implementation
// (server/drivers/base/reference/magnav_base.c) driving simulated wheels. Its clock is simulated:
// every telemetry line it produces advances base time by one telemetry period (20 ms) in 1 ms
// ticks, integrating the wheel speeds into encoder ticks and the true pose. Free-running, it runs
// ahead of the host as far as the pty/socket buffers allow; with lockstep_periods it waits for
// the host's next line after that many periods, as a real base would see a host at its rate.
#include <cmath>
#include <cstdint>
#include <map>
#include <string>

#include "magnav_base.h"
#include "tests/drivers/fake_device.h"

namespace magnav::test {

struct FakeBaseOptions {
  double wheel_radius_m = 0.1;
  int ticks_per_rev = 4096;
  int track_mm = 400;
  std::uint32_t watchdog_us = 300000;
  std::uint32_t period_us = 20000;
  std::int32_t start_ticks = 2147483647 - 20000;  // near the int32 wrap
  std::uint32_t start_time_us = 4294967295u - 100000;  // near the 32-bit us wrap
  // > 0: simulated time runs at most this many periods past the last line from the host (a
  // host that commands every cycle never looks late to the base's watchdog); 0: free-running.
  int lockstep_periods = 0;
  // A battery for the B line (the reference's read_battery hook): > 0 sends one every period,
  // 0: the base reports no battery. -1 in a field: not measured.
  std::uint32_t battery_period_us = 0;
  std::int32_t battery_voltage_mv = -1, battery_charge_pct = -1;
};

class FakeBase : public Behaviour {
 public:
  explicit FakeBase(FakeBaseOptions o = {}) : o_(o) {
    cfg_.name = "fake-base";
    cfg_.watchdog_us = o.watchdog_us;
    cfg_.telemetry_period_us = o.period_us;
    cfg_.max_speed_mm_s = 1500;
    cfg_.max_turn_mrad_s = 3000;
    cfg_.track_mm = o.track_mm;
    cfg_.ticks_per_rev_left = cfg_.ticks_per_rev_right = o.ticks_per_rev;
    hooks_.set_wheel_speeds = [](void* u, int32_t l, int32_t r) {
      auto* self = static_cast<FakeBase*>(u);
      self->left_mm_s_ = l;
      self->right_mm_s_ = r;
    };
    hooks_.read_ticks = [](void* u, int32_t* l, int32_t* r) {
      auto* self = static_cast<FakeBase*>(u);
      self->truth_[self->now_us_] = Pose{self->x_, self->y_, self->th_};
      *l = static_cast<int32_t>(static_cast<uint32_t>(self->o_.start_ticks) + static_cast<uint32_t>(static_cast<std::int64_t>(std::floor(self->left_ticks_))));
      *r = static_cast<int32_t>(static_cast<uint32_t>(self->o_.start_ticks) + static_cast<uint32_t>(static_cast<std::int64_t>(std::floor(self->right_ticks_))));
    };
    hooks_.write = [](void* u, const char* b, size_t n) { static_cast<FakeBase*>(u)->out_.append(b, n); };
    hooks_.user = this;
    cfg_.battery_period_us = o.battery_period_us;
    if (o.battery_period_us > 0) {
      hooks_.read_battery = [](void* u, int32_t* mv, int32_t* pct) {
        auto* self = static_cast<FakeBase*>(u);
        *mv = self->o_.battery_voltage_mv;
        *pct = self->o_.battery_charge_pct;
        return 1;
      };
    }
    now_us_ = o.start_time_us;
    magnav_base_init(&base_, &cfg_, &hooks_, now_us_);
  }

  std::string on_input(const std::string& bytes) override {
    magnav_base_feed(&base_, bytes.data(), bytes.size());
    periods_since_input_ = 0;
    return take();
  }
  bool streaming() const override {
    return o_.lockstep_periods <= 0 || periods_since_input_ < o_.lockstep_periods;
  }
  std::string produce() override {
    ++periods_since_input_;
    // One telemetry period of simulated time, in 1 ms steps.
    for (std::uint32_t k = 0; k < o_.period_us / 1000; ++k) {
      step(0.001);
      now_us_ += 1000;
      magnav_base_tick(&base_, now_us_);
    }
    return take();
  }

  // The next B lines report this (only while the test itself calls produce(): scripted links).
  void set_battery(std::int32_t voltage_mv, std::int32_t charge_pct) {
    o_.battery_voltage_mv = voltage_mv;
    o_.battery_charge_pct = charge_pct;
  }

  struct Pose {
    double x_m, y_m, theta_rad;
  };
  // The true pose when the telemetry line stamped base_time_us was made. Read it only after
  // FakeDevice::stop() (the loop thread writes it).
  const Pose* truth_at(std::uint32_t base_time_us) const {
    const auto it = truth_.find(base_time_us);
    return it == truth_.end() ? nullptr : &it->second;
  }

 private:
  std::string take() {
    std::string s;
    s.swap(out_);
    return s;
  }
  void step(double dt) {
    const double l = left_mm_s_ * 1e-3 * dt, r = right_mm_s_ * 1e-3 * dt;
    const double per_m = o_.ticks_per_rev / (2 * M_PI * o_.wheel_radius_m);
    left_ticks_ += l * per_m;
    right_ticks_ += r * per_m;
    left_m_ += l;
    const double d = 0.5 * (l + r), dth = (r - l) / (o_.track_mm * 1e-3);
    x_ += d * std::cos(th_ + 0.5 * dth);
    y_ += d * std::sin(th_ + 0.5 * dth);
    th_ += dth;
  }

  FakeBaseOptions o_;
  magnav_base_config cfg_{};
  magnav_base_hooks hooks_{};
  magnav_base base_{};
  std::uint32_t now_us_ = 0;
  int periods_since_input_ = 0;
  std::int32_t left_mm_s_ = 0, right_mm_s_ = 0;
  double left_ticks_ = 0, right_ticks_ = 0, left_m_ = 0;
  double x_ = 0, y_ = 0, th_ = 0;
  std::string out_;
  std::map<std::uint32_t, Pose> truth_;
};

}  // namespace magnav::test

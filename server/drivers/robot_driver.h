#pragma once
// The one interface between the runtime and a robot: simulated, replayed or real.
// Called from the control-loop thread only.
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "nav/types.h"

namespace magnav::drivers {

// Ground truth, for evaluation and display only; never passed to nav/.
struct TruthObject {
  std::string kind;  // "pedestrian", "vehicle"
  double x_m = 0, y_m = 0, radius_m = 0, heading_rad = 0, length_m = 0, width_m = 0;
};

struct GroundTruth {
  double stamp_s = 0;
  nav::Pose2 pose;                 // true pose of the robot (axle centre), world frame
  double lateral_error_m = nav::kNaN;  // signed distance to the taught trajectory (+ left)
  double along_m = nav::kNaN;          // true along-track position on the taught trajectory
  double min_clearance_m = nav::kNaN;  // to the nearest pedestrian (centre to robot hull)
  bool collided = false;
  std::vector<TruthObject> objects;    // moving things now
};

// What a real base reports of its battery (base link `B` line); NaN where it measures nothing.
struct BatteryState {
  double voltage_v = nav::kNaN;
  double charge_percent = nav::kNaN;  // state of charge, 0..100
};

// One device of a real robot, for the dashboard's device panel (sim and replay have none).
struct DeviceState {
  std::string name;            // "lidar", "magnetometer", "base"
  std::string url;             // serial:/dev/ttyACM0?baud=115200, tcp://host:port
  std::string identity;        // model / firmware as the device reported it
  bool connected = false;      // the handshake succeeded and the stream is open
  bool stale = true;           // no sample within the device's timeout
  double rate_hz = 0;          // samples per second over the last second
  double age_s = nav::kNaN;    // since the last sample [s]
  double clock_offset_s = nav::kNaN;  // host - sensor clock (LIDAR), NaN where unknown
  std::uint64_t samples = 0, bad_messages = 0, reconnects = 0;
  std::string last_error;      // the latest problem (kept after recovery)
  std::string fault;           // non-empty while the device cannot deliver: what the operator sees
  std::optional<BatteryState> battery;  // the base's last report while connected; nullopt: none
};

class RobotDriver {
 public:
  virtual ~RobotDriver() = default;
  // Applies cmd for one control period and returns the sensor snapshot at its end. The pointers
  // in the frame stay valid until the next call. Returns false when the driver has no more data
  // (replay ended) or failed (error() says why).
  virtual bool cycle(const nav::Command& cmd, nav::SensorFrame* frame) = 0;
  virtual double time_s() const = 0;           // the driver's clock [s]
  virtual double period_s() const = 0;         // control period [s]
  virtual std::optional<GroundTruth> truth() const { return std::nullopt; }
  virtual std::string error() const { return {}; }
  // True once cycle() returned false because a recording was played to its end: no more data,
  // which is not a failure (error() then says where it ended).
  virtual bool finished() const { return false; }
  virtual std::string name() const = 0;        // "sim", "replay", ...
  // Real robots: the state of each device, as of the last cycle.
  virtual std::vector<DeviceState> devices() const { return {}; }

  // Input-paced drivers (the real robot, paced by its LIDAR). The runtime then waits in
  // wait_input() for the pacing device's next message instead of sleeping a fixed period, runs the
  // cycle as soon as it is complete, and hands the command it decided from that frame to
  // send_command() at once, so the command leaves within the cycle's compute time of the scan's
  // last byte instead of at the next cycle. cycle() does not send again a command that
  // send_command() already sent.
  virtual bool input_paced() const { return false; }
  // Waits at most timeout_s until the pacing input has a complete message (true) or wake_fd
  // (the runtime's eventfd: a command arrived) is readable or the time is up (false).
  virtual bool wait_input(double timeout_s, int wake_fd) {
    (void)timeout_s;
    (void)wake_fd;
    return false;
  }
  virtual void send_command(const nav::Command& cmd) { (void)cmd; }
};

}  // namespace magnav::drivers

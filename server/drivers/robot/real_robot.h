#pragma once
// The real robot as a RobotDriver: a Hokuyo (SCIP 2.0), a MicroStrain (MIP) and a
// differential-drive base (base link v1), each over its own byte stream, combined into one
// nav::SensorFrame per control cycle. Single-threaded: cycle() sends the command to the base,
// then polls every stream without waiting (a partial message stays in its parser) and takes the
// newest sample of each device.
//
// Faults are states, never a failed cycle: a device silent for longer than its timeout is stale
// (its pointer in the frame stays null, so the core ages its last sample and its navigators
// become ineligible); a disconnected or silent device is closed and reopened with exponential
// backoff; bad bytes are counted by the parsers and skipped. When the base is stale or gone the
// driver commands a stop (S) whatever the runtime asked, and the device's `fault` says why.
// Time comes from the injected HostClock; streams come from the injected Opener.
//
// Paced by the LIDAR (lidar_paces_loop, the default): the runtime waits in wait_input() until a
// whole MD scan has arrived, runs its cycle on it at once and sends the command decided from it
// with send_command() (issue 22: the scan's last byte to the base's V line within the cycle's
// compute time); the next cycle() then does not send it again.
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "nav/types.h"
#include "server/drivers/base/base_link.h"
#include "server/drivers/device_io/device_io.h"
#include "server/drivers/robot_driver.h"

namespace magnav::drivers::robot {

using HostClock = std::function<double()>;
// Opens the stream named by url within timeout_ms (io::open_device in the server; a test's
// socketpair or pty in tests).
using Opener = std::function<io::IoResult(const std::string& url, int timeout_ms, io::FdStream* out)>;
Opener default_opener();

struct DeviceConfig {
  std::string url;
  double stale_timeout_s = 0.2;      // no sample for this long: stale (its navigators ineligible)
  double reopen_silence_s = 1.0;     // connected but silent for this long: closed and reopened
  int open_timeout_ms = 300;         // each read/write of the handshake
  double reconnect_min_s = 0.5;      // backoff after the first failure ...
  double reconnect_max_s = 8.0;      // ... doubling up to this
};

struct RobotConfig {
  std::string name = "robot";
  double control_rate_hz = 40;
  DeviceConfig lidar, magnetometer, base;
  // LIDAR: mounting (the forward offset is the core's nav.lidar_forward_offset_meters, checked
  // equal), the steps to stream (-1: AMIN / AMAX), TM1 exchanges at open.
  double lidar_forward_offset_m = 0;
  double lidar_yaw_rad = 0;          // the sensor's forward axis in the robot frame, CCW
  int lidar_start_step = -1, lidar_end_step = -1, lidar_cluster = 1, lidar_tm_syncs = 5;
  bool lidar_paces_loop = true;      // the control loop runs on each scan's arrival
  // Magnetometer: mounting (x forward; yaw of the device's x in the robot frame, CCW, subtracted
  // from theta_y), stream rate, tilt compensation.
  double magnetometer_forward_offset_m = 0;
  double magnetometer_yaw_rad = 0;
  double magnetometer_rate_hz = 100;
  double magnetometer_max_accel_deviation_g = 0.15;
  // Base: wheel geometry for odometry, track (the core's nav.wheel_base_meters, checked equal).
  base::WheelGeometry wheels{0.1, 0.1, 4096, 4096};
  double track_m = 0.5;
};

class RealRobot : public RobotDriver {
 public:
  RealRobot(RobotConfig config, HostClock clock, Opener opener = default_opener());
  ~RealRobot() override;

  bool cycle(const nav::Command& cmd, nav::SensorFrame* frame) override;
  double time_s() const override { return now_s_; }
  double period_s() const override { return 1.0 / cfg_.control_rate_hz; }
  std::string name() const override { return "robot:" + cfg_.name; }
  std::vector<DeviceState> devices() const override;
  bool input_paced() const override { return cfg_.lidar_paces_loop; }
  bool wait_input(double timeout_s, int wake_fd) override;
  void send_command(const nav::Command& cmd) override;

  // Stops the wheels (S) when the base is connected; used on shutdown.
  void stop_base();
  const RobotConfig& config() const { return cfg_; }

 private:
  struct Lidar;
  struct Mag;
  struct Base;
  struct Slot {
    DeviceState state;
    double next_open_s = 0;       // reopen not before
    double backoff_s = 0;
    double opened_s = 0;          // the silence watch starts at the handshake
    bool ever_opened = false;
    double last_sample_s = -1e300;
    std::vector<double> recent;   // sample host times within the last second (rate)
  };
  void poll_lidar();
  void poll_mag();
  void poll_base();
  void open_lidar();
  void open_mag();
  void open_base();
  void failed(Slot& s, const std::string& why);  // closes, schedules the reopen
  void opened(Slot& s, const std::string& identity);
  void sampled(Slot& s, double host_s);
  void update_state(Slot& s);
  void command_base(const nav::Command& cmd);
  int read_lidar_scans(int max_scans);  // taken into lidar_->scan; -1 when the session failed

  RobotConfig cfg_;
  HostClock clock_;
  Opener opener_;
  double now_s_ = 0;
  Slot lidar_slot_, mag_slot_, base_slot_;
  std::unique_ptr<Lidar> lidar_;
  std::unique_ptr<Mag> mag_;
  std::unique_ptr<Base> base_;
  nav::LidarScan scan_;
  nav::MagnetometerSample mag_sample_;
  nav::OdometrySample odo_;
  bool command_sent_ = false;  // send_command() since the last cycle() ...
  nav::Command sent_;          // ... with this command
};

}  // namespace magnav::drivers::robot

#pragma once
// Deterministic fake devices for RealRobot tests: each device is the far end of a Unix
// socketpair, driven by the test thread itself (no device thread, no timing). A write to a
// socketpair is readable at the other end as soon as write() returns, so a test writes exactly
// the bytes one control cycle should see and then calls cycle(); the injected clock is the
// test's. The handshake replies are produced in advance by feeding the fake behaviours
// (fake_urg.h, fake_mip.h, fake_base.h) the command sequence the sessions send; the sessions
// match replies by echo / ACK, so replies waiting in the buffer are read in order.
#include <fcntl.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <map>
#include <memory>
#include <stdexcept>
#include <string>

#include "server/drivers/base/base_link.h"
#include "server/drivers/hokuyo/scip_messages.h"
#include "server/drivers/microstrain/mip_messages.h"
#include "server/drivers/robot/real_robot.h"
#include "tests/drivers/fake_base.h"
#include "tests/drivers/fake_mip.h"
#include "tests/drivers/fake_urg.h"

namespace magnav::test {

class ScriptedLink {
 public:
  ScriptedLink() {
    int sv[2];
    if (socketpair(AF_UNIX, SOCK_STREAM, 0, sv) != 0) throw std::runtime_error("socketpair");
    host_ = sv[0];
    dev_ = sv[1];
    fcntl(dev_, F_SETFL, fcntl(dev_, F_GETFL) | O_NONBLOCK);
  }
  ~ScriptedLink() {
    unplug();
    if (host_ >= 0) ::close(host_);
  }
  int take_host() {
    const int h = host_;
    host_ = -1;
    return h;
  }
  void write(const std::string& bytes) {
    std::size_t off = 0;
    while (off < bytes.size() && dev_ >= 0) {
      const ssize_t n = ::write(dev_, bytes.data() + off, bytes.size() - off);
      if (n <= 0) throw std::runtime_error("scripted link: the host does not read (buffer full)");
      off += static_cast<std::size_t>(n);
    }
  }
  // What the host wrote so far.
  std::string read() {
    std::string out;
    char buf[4096];
    for (;;) {
      if (dev_ < 0) return out;
      const ssize_t n = ::read(dev_, buf, sizeof buf);
      if (n <= 0) return out;
      out.append(buf, static_cast<std::size_t>(n));
    }
  }
  void unplug() {
    if (dev_ >= 0) ::close(dev_);
    dev_ = -1;
  }
  bool plugged() const { return dev_ >= 0; }
  int device_fd() const { return dev_; }  // the device's end, to poll

 private:
  int host_ = -1, dev_ = -1;
};

inline std::string as_string(const std::vector<std::uint8_t>& v) {
  return std::string(reinterpret_cast<const char*>(v.data()), v.size());
}

// The replies of a fake Hokuyo to ScipSession::open() + start_streaming() over AMIN..AMAX.
inline std::string urg_handshake(FakeUrg& u, int tm_syncs) {
  std::string cmds = "QT\nSCIP2.0\nVV\nPP\nII\n";
  if (tm_syncs > 0) {
    cmds += "TM0\n";
    for (int i = 0; i < tm_syncs; ++i) cmds += "TM1\n";
    cmds += "TM2\n";
  }
  const auto& o = u.options();
  cmds += drivers::hokuyo::md_command(o.amin, o.amax, 1, 0, 0);
  return u.on_input(cmds);
}

// The replies of a fake GX4/GX5 to MipSession::open() at rate_hz.
inline std::string mip_handshake(FakeMip& m, int base_rate_hz, double rate_hz) {
  namespace ms = drivers::microstrain;
  const auto dec = static_cast<std::uint16_t>(std::lround(base_rate_hz / rate_hz));
  std::string cmds = as_string(ms::cmd_set_idle()) + as_string(ms::cmd_get_device_info()) +
                     as_string(ms::cmd_get_imu_base_rate()) +
                     as_string(ms::cmd_imu_message_format({ms::desc::kScaledAccel, ms::desc::kScaledGyro,
                                                           ms::desc::kScaledMag, ms::desc::kInternalTimestamp},
                                                          dec)) +
                     as_string(ms::cmd_data_stream(0x01, true)) + as_string(ms::cmd_resume());
  return m.on_input(cmds);
}

// Three scripted devices and an opener that hands out a fresh link per open of each URL (the
// handshake replies already waiting); `refuse` makes opens of a URL fail (unplugged).
struct ScriptedRobot {
  std::map<std::string, std::unique_ptr<ScriptedLink>> links;
  std::map<std::string, int> opens;
  std::map<std::string, bool> refuse;
  std::function<std::string(const std::string& url)> handshake;

  drivers::robot::Opener opener() {
    return [this](const std::string& url, int, drivers::io::FdStream* out) {
      ++opens[url];
      if (refuse[url]) return drivers::io::IoResult{drivers::io::IoStatus::kError, 0, "No such file or directory"};
      auto link = std::make_unique<ScriptedLink>();
      link->write(handshake(url));
      *out = drivers::io::FdStream(link->take_host());
      links[url] = std::move(link);
      return drivers::io::IoResult{};
    };
  }
  ScriptedLink* link(const std::string& url) {
    auto it = links.find(url);
    return it == links.end() ? nullptr : it->second.get();
  }
};

}  // namespace magnav::test

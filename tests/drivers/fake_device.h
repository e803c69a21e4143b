#pragma once
// Fake devices for driver tests: the device end of a pseudo-terminal (openpty) or of a loopback
// TCP connection, served by one thread with a poll loop. No sleeps: the loop blocks in poll()
// (with a generous timeout) and the host side blocks in its reads.
//
// The device is a `Behaviour`: on_input(bytes) returns the bytes to send back; when streaming()
// is true and the output queue is empty, produce() supplies more (the loop waits for the host to
// drain the pty/socket, so a streaming fake never outruns it). unplug() closes the device end,
// which the host sees as EIO (pty) or EOF (TCP). Behaviour calls happen on the loop thread
// under its mutex; a test reads a behaviour's state only when the loop is idle or stopped.
#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <poll.h>
#include <pty.h>
#include <sys/socket.h>
#include <termios.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <functional>
#include <mutex>
#include <stdexcept>
#include <string>
#include <thread>

namespace magnav::test {

class Behaviour {
 public:
  virtual ~Behaviour() = default;
  virtual std::string on_input(const std::string& bytes) = 0;
  // Bytes already on their way when the host connects (a sensor that was streaming).
  virtual std::string on_connect() { return {}; }
  virtual bool streaming() const { return false; }
  virtual std::string produce() { return {}; }
};

class FakeDevice {
 public:
  enum class Kind { kPty, kTcp };

  FakeDevice(Kind kind, Behaviour* b) : behaviour_(b) {
    if (pipe(wake_) != 0) throw std::runtime_error("pipe");
    if (kind == Kind::kPty) {
      termios raw{};
      cfmakeraw(&raw);
      int master = -1, slave = -1;
      char name[256] = {0};
      if (openpty(&master, &slave, name, &raw, nullptr) != 0) throw std::runtime_error("openpty");
      fcntl(master, F_SETFL, fcntl(master, F_GETFL) | O_NONBLOCK);
      device_fd_ = master;
      keep_slave_ = slave;  // held open until the host opens the path (no hang-up in between)
      url_ = std::string("serial:") + name + "?baud=115200";
      out_ = behaviour_->on_connect();
      path_ = name;
      start_loop();
    } else {
      listen_fd_ = socket(AF_INET, SOCK_STREAM, 0);
      sockaddr_in a{};
      a.sin_family = AF_INET;
      a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
      a.sin_port = 0;
      if (bind(listen_fd_, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0 || listen(listen_fd_, 4) != 0) {
        throw std::runtime_error("bind/listen");
      }
      socklen_t len = sizeof a;
      getsockname(listen_fd_, reinterpret_cast<sockaddr*>(&a), &len);
      port_ = ntohs(a.sin_port);
      url_ = "tcp://127.0.0.1:" + std::to_string(port_);
      start_loop();
    }
  }
  ~FakeDevice() { stop(); }

  const std::string& url() const { return url_; }
  const std::string& path() const { return path_; }
  int port() const { return port_; }

  // Closes the device end now (the host sees EIO/EOF). For TCP, the listener stays: the host may
  // connect again (a reconnect) and the loop serves the new connection.
  void unplug() { request(1); }
  void stop() {
    if (thread_.joinable()) {
      request(2);
      thread_.join();
    }
    for (int* fd : {&device_fd_, &keep_slave_, &listen_fd_, &wake_[0], &wake_[1]}) {
      if (*fd >= 0) close(*fd);
      *fd = -1;
    }
  }
  std::string received() {
    std::lock_guard<std::mutex> l(mu_);
    return received_;
  }

 private:
  void request(char c) {
    const ssize_t n = write(wake_[1], &c, 1);
    (void)n;
  }
  void start_loop() {
    thread_ = std::thread([this] { loop(); });
  }
  void close_device() {
    if (device_fd_ >= 0) close(device_fd_);
    device_fd_ = -1;
    if (keep_slave_ >= 0) close(keep_slave_);
    keep_slave_ = -1;
    out_.clear();
  }
  void loop() {
    for (;;) {
      pollfd p[3];
      int n = 0;
      p[n++] = pollfd{wake_[0], POLLIN, 0};
      const int dev = device_fd_;
      if (dev >= 0) {
        short ev = POLLIN;
        bool want_out;
        {
          std::lock_guard<std::mutex> l(mu_);
          want_out = !out_.empty() || behaviour_->streaming();
        }
        if (want_out) ev |= POLLOUT;
        p[n++] = pollfd{dev, ev, 0};
      }
      if (listen_fd_ >= 0) p[n++] = pollfd{listen_fd_, POLLIN, 0};
      const int r = poll(p, static_cast<nfds_t>(n), 20000);
      if (r <= 0) {
        if (r < 0 && errno == EINTR) continue;
        return;  // 20 s without anything: the test is stuck; let it fail on its side
      }
      if (p[0].revents & POLLIN) {
        char c = 0;
        if (read(wake_[0], &c, 1) == 1) {
          if (c == 2) return;
          if (c == 1) {
            std::lock_guard<std::mutex> l(mu_);
            close_device();
            continue;
          }
        }
      }
      int idx = 1;
      if (dev >= 0) {
        const pollfd& d = p[idx++];
        if (d.revents & POLLIN) {
          char buf[4096];
          const ssize_t got = read(dev, buf, sizeof buf);
          if (got > 0) {
            std::lock_guard<std::mutex> l(mu_);
            const std::string in(buf, static_cast<std::size_t>(got));
            received_ += in;
            out_ += behaviour_->on_input(in);
          } else if (got == 0 || (errno != EAGAIN && errno != EINTR)) {
            // The host closed (TCP EOF; a pty master reads EIO once the slave is closed).
            std::lock_guard<std::mutex> l(mu_);
            if (listen_fd_ >= 0 || keep_slave_ < 0) close_device();
          }
        }
        if ((d.revents & POLLOUT) && device_fd_ >= 0) {
          std::lock_guard<std::mutex> l(mu_);
          if (out_.empty() && behaviour_->streaming()) out_ = behaviour_->produce();
          if (!out_.empty()) {
            ssize_t w = send(device_fd_, out_.data(), out_.size(), MSG_NOSIGNAL);
            if (w < 0 && errno == ENOTSOCK) w = write(device_fd_, out_.data(), out_.size());
            if (w > 0) out_.erase(0, static_cast<std::size_t>(w));
          }
        }
      }
      if (listen_fd_ >= 0 && (p[idx].revents & POLLIN)) {
        const int c = accept(listen_fd_, nullptr, nullptr);
        if (c >= 0) {
          std::lock_guard<std::mutex> l(mu_);
          close_device();
          device_fd_ = c;
          out_ = behaviour_->on_connect();
          fcntl(c, F_SETFL, fcntl(c, F_GETFL) | O_NONBLOCK);
        }
      }
    }
  }

 public:
  // The host has opened the pty path: the fake may let go of its own slave descriptor, so that
  // the host closing its end is seen as a hang-up.
  void host_opened() {
    std::lock_guard<std::mutex> l(mu_);
    if (keep_slave_ >= 0) close(keep_slave_);
    keep_slave_ = -1;
  }

 private:
  Behaviour* behaviour_;
  int device_fd_ = -1, keep_slave_ = -1, listen_fd_ = -1;
  int wake_[2] = {-1, -1};
  int port_ = 0;
  std::string url_, path_;
  std::mutex mu_;
  std::string out_, received_;
  std::thread thread_;
};

}  // namespace magnav::test

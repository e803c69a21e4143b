#include "server/drivers/device_io/device_io.h"

#include <fcntl.h>
#include <netdb.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <termios.h>
#include <unistd.h>

#include <cerrno>
#include <charconv>
#include <cstring>

namespace magnav::drivers::io {
namespace {

IoResult fail(IoStatus s, std::string message) { return IoResult{s, 0, std::move(message)}; }

std::string errno_text(const char* what, int err) {
  return std::string(what) + ": " + std::strerror(err);
}

bool is_disconnect_errno(int err) {
  return err == EIO || err == ECONNRESET || err == EPIPE || err == ENXIO || err == ENODEV ||
         err == ENOTCONN;
}

bool parse_int(std::string_view s, int* out) {
  if (s.empty()) return false;
  int v = 0;
  const auto r = std::from_chars(s.data(), s.data() + s.size(), v);
  if (r.ec != std::errc() || r.ptr != s.data() + s.size()) return false;
  *out = v;
  return true;
}

bool baud_constant(int baud, speed_t* out) {
  switch (baud) {
    case 9600: *out = B9600; return true;
    case 19200: *out = B19200; return true;
    case 38400: *out = B38400; return true;
    case 57600: *out = B57600; return true;
    case 115200: *out = B115200; return true;
    case 230400: *out = B230400; return true;
    case 460800: *out = B460800; return true;
    case 500000: *out = B500000; return true;
    case 921600: *out = B921600; return true;
    case 1000000: *out = B1000000; return true;
    default: return false;
  }
}

}  // namespace

const char* to_string(IoStatus s) {
  switch (s) {
    case IoStatus::kOk: return "ok";
    case IoStatus::kTimeout: return "timeout";
    case IoStatus::kDisconnected: return "disconnected";
    case IoStatus::kError: return "error";
  }
  return "?";
}

bool parse_device_url(std::string_view text, DeviceUrl* out, std::string* error) {
  DeviceUrl url;
  constexpr std::string_view kSerial = "serial:";
  constexpr std::string_view kTcp = "tcp://";
  if (text.substr(0, kSerial.size()) == kSerial) {
    url.kind = DeviceUrl::Kind::kSerial;
    std::string_view rest = text.substr(kSerial.size());
    const auto q = rest.find('?');
    url.path = std::string(rest.substr(0, q));
    if (url.path.empty()) {
      *error = "device URL '" + std::string(text) + "': no tty path after 'serial:'";
      return false;
    }
    if (q != std::string_view::npos) {
      std::string_view query = rest.substr(q + 1);
      constexpr std::string_view kBaud = "baud=";
      if (query.substr(0, kBaud.size()) != kBaud || !parse_int(query.substr(kBaud.size()), &url.baud)) {
        *error = "device URL '" + std::string(text) + "': the only option is baud=N (got '" +
                 std::string(query) + "')";
        return false;
      }
      speed_t unused;
      if (!baud_constant(url.baud, &unused)) {
        *error = "device URL '" + std::string(text) + "': unsupported baud rate " +
                 std::to_string(url.baud);
        return false;
      }
    }
  } else if (text.substr(0, kTcp.size()) == kTcp) {
    url.kind = DeviceUrl::Kind::kTcp;
    std::string_view rest = text.substr(kTcp.size());
    const auto colon = rest.rfind(':');
    if (colon == std::string_view::npos || colon == 0 || !parse_int(rest.substr(colon + 1), &url.port) ||
        url.port <= 0 || url.port > 65535) {
      *error = "device URL '" + std::string(text) + "': expected tcp://HOST:PORT";
      return false;
    }
    url.host = std::string(rest.substr(0, colon));
    if (url.host.size() > 2 && url.host.front() == '[' && url.host.back() == ']') {
      url.host = url.host.substr(1, url.host.size() - 2);
    }
  } else {
    *error = "device URL '" + std::string(text) +
             "': expected serial:/dev/PATH[?baud=N] or tcp://HOST:PORT";
    return false;
  }
  *out = std::move(url);
  return true;
}

FdStream::FdStream(int fd) : fd_(fd) {
  if (fd_ >= 0) {
    const int flags = ::fcntl(fd_, F_GETFL, 0);
    if (flags >= 0) ::fcntl(fd_, F_SETFL, flags | O_NONBLOCK);
  }
}

FdStream::FdStream(FdStream&& o) noexcept : fd_(o.fd_) { o.fd_ = -1; }

FdStream& FdStream::operator=(FdStream&& o) noexcept {
  if (this != &o) {
    close();
    fd_ = o.fd_;
    o.fd_ = -1;
  }
  return *this;
}

FdStream::~FdStream() { close(); }

void FdStream::close() {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
}

IoResult FdStream::read_some(std::uint8_t* buf, std::size_t size, int timeout_ms) {
  if (fd_ < 0) return fail(IoStatus::kDisconnected, "read: the stream is closed");
  for (;;) {
    const ssize_t n = ::read(fd_, buf, size);
    if (n > 0) return IoResult{IoStatus::kOk, static_cast<std::size_t>(n), {}};
    if (n == 0) return fail(IoStatus::kDisconnected, "read: end of stream (device closed)");
    const int err = errno;
    if (err == EINTR) continue;
    if (err != EAGAIN && err != EWOULDBLOCK) {
      return fail(is_disconnect_errno(err) ? IoStatus::kDisconnected : IoStatus::kError,
                  errno_text("read", err));
    }
    pollfd p{fd_, POLLIN, 0};
    const int r = ::poll(&p, 1, timeout_ms);
    if (r == 0) return fail(IoStatus::kTimeout, "read: no bytes within " + std::to_string(timeout_ms) + " ms");
    if (r < 0) {
      if (errno == EINTR) continue;
      return fail(IoStatus::kError, errno_text("poll", errno));
    }
    if ((p.revents & (POLLIN | POLLHUP | POLLERR)) == 0) {
      return fail(IoStatus::kError, "poll: unexpected events on the device");
    }
    // Readable or hung up: the next read() returns the bytes, 0 (EOF) or EIO.
    timeout_ms = 0;
  }
}

IoResult FdStream::write_all(std::string_view bytes, int timeout_ms) {
  if (fd_ < 0) return fail(IoStatus::kDisconnected, "write: the stream is closed");
  std::size_t done = 0;
  while (done < bytes.size()) {
    // send(MSG_NOSIGNAL) on a socket: a peer that closed is EPIPE, not a SIGPIPE that kills the
    // process; a tty is not a socket (ENOTSOCK) and takes write().
    ssize_t n = ::send(fd_, bytes.data() + done, bytes.size() - done, MSG_NOSIGNAL);
    if (n < 0 && errno == ENOTSOCK) n = ::write(fd_, bytes.data() + done, bytes.size() - done);
    if (n > 0) {
      done += static_cast<std::size_t>(n);
      continue;
    }
    const int err = n < 0 ? errno : EAGAIN;
    if (err == EINTR) continue;
    if (err != EAGAIN && err != EWOULDBLOCK) {
      return fail(is_disconnect_errno(err) ? IoStatus::kDisconnected : IoStatus::kError,
                  errno_text("write", err));
    }
    pollfd p{fd_, POLLOUT, 0};
    const int r = ::poll(&p, 1, timeout_ms);
    if (r == 0) return fail(IoStatus::kTimeout, "write: device did not take the bytes in time");
    if (r < 0 && errno != EINTR) return fail(IoStatus::kError, errno_text("poll", errno));
    if (r > 0 && (p.revents & (POLLHUP | POLLERR)) && !(p.revents & POLLOUT)) {
      return fail(IoStatus::kDisconnected, "write: the device hung up");
    }
  }
  return IoResult{IoStatus::kOk, done, {}};
}

IoResult open_serial(const std::string& path, int baud, FdStream* out) {
  speed_t speed;
  if (!baud_constant(baud, &speed)) {
    return fail(IoStatus::kError, "serial " + path + ": unsupported baud rate " + std::to_string(baud));
  }
  const int fd = ::open(path.c_str(), O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) return fail(IoStatus::kError, errno_text(("serial " + path).c_str(), errno));
  FdStream stream(fd);
  termios tio{};
  if (::tcgetattr(fd, &tio) != 0) {
    return fail(IoStatus::kError, errno_text(("serial " + path + ": not a tty").c_str(), errno));
  }
  ::cfmakeraw(&tio);
  tio.c_cflag |= CLOCAL | CREAD;
  tio.c_cflag &= ~static_cast<tcflag_t>(CSTOPB | CRTSCTS);
  tio.c_iflag &= ~static_cast<tcflag_t>(IXON | IXOFF | IXANY);
  // VMIN 1 with O_NONBLOCK: read() gives EAGAIN when there is nothing, and 0 only on a hang-up.
  tio.c_cc[VMIN] = 1;
  tio.c_cc[VTIME] = 0;
  if (::cfsetispeed(&tio, speed) != 0 || ::cfsetospeed(&tio, speed) != 0 ||
      ::tcsetattr(fd, TCSANOW, &tio) != 0) {
    return fail(IoStatus::kError, errno_text(("serial " + path + ": termios").c_str(), errno));
  }
  *out = std::move(stream);
  return IoResult{};
}

IoResult open_tcp(const std::string& host, int port, int timeout_ms, FdStream* out) {
  addrinfo hints{};
  hints.ai_family = AF_UNSPEC;
  hints.ai_socktype = SOCK_STREAM;
  addrinfo* res = nullptr;
  const std::string where = "tcp " + host + ":" + std::to_string(port);
  const int gai = ::getaddrinfo(host.c_str(), std::to_string(port).c_str(), &hints, &res);
  if (gai != 0) return fail(IoStatus::kError, where + ": " + ::gai_strerror(gai));
  std::string last = where + ": no address";
  for (addrinfo* a = res; a; a = a->ai_next) {
    const int fd = ::socket(a->ai_family, a->ai_socktype | SOCK_CLOEXEC, a->ai_protocol);
    if (fd < 0) {
      last = errno_text((where + ": socket").c_str(), errno);
      continue;
    }
    FdStream stream(fd);  // non-blocking from here
    int r = ::connect(fd, a->ai_addr, a->ai_addrlen);
    if (r != 0 && errno == EINPROGRESS) {
      pollfd p{fd, POLLOUT, 0};
      r = ::poll(&p, 1, timeout_ms);
      if (r == 0) {
        last = where + ": connect timed out after " + std::to_string(timeout_ms) + " ms";
        continue;
      }
      int err = 0;
      socklen_t len = sizeof err;
      ::getsockopt(fd, SOL_SOCKET, SO_ERROR, &err, &len);
      if (err != 0) {
        last = errno_text((where + ": connect").c_str(), err);
        continue;
      }
      r = 0;
    } else if (r != 0) {
      last = errno_text((where + ": connect").c_str(), errno);
      continue;
    }
    const int one = 1;
    ::setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
    ::freeaddrinfo(res);
    *out = std::move(stream);
    return IoResult{};
  }
  ::freeaddrinfo(res);
  return fail(IoStatus::kError, last);
}

IoResult open_device(const DeviceUrl& url, int timeout_ms, FdStream* out) {
  if (url.kind == DeviceUrl::Kind::kSerial) return open_serial(url.path, url.baud, out);
  return open_tcp(url.host, url.port, timeout_ms, out);
}

}  // namespace magnav::drivers::io

#pragma once
// Byte streams to devices: a serial tty (termios, raw 8N1) or a TCP connection, as one file
// descriptor with poll-based timeouts. std + POSIX only. Used by the device sessions
// (server/drivers/hokuyo, server/drivers/microstrain); the parsers never see a descriptor.
//
// A DeviceUrl names one device:
//   serial:/dev/ttyACM0?baud=115200     (baud optional, default 115200)
//   tcp://192.168.0.10:10940
// Errors are values (IoResult); nothing here throws. Not thread-safe: one thread per stream.
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

namespace magnav::drivers::io {

struct DeviceUrl {
  enum class Kind { kSerial, kTcp };
  Kind kind = Kind::kSerial;
  std::string path;  // serial: the tty path
  int baud = 115200;  // serial only
  std::string host;  // tcp only
  int port = 0;      // tcp only
};

// Parses a device URL; on failure returns false and says why in *error.
bool parse_device_url(std::string_view text, DeviceUrl* out, std::string* error);

enum class IoStatus {
  kOk,            // bytes moved (or, for open, the stream is open)
  kTimeout,       // nothing within the timeout; the stream is still usable
  kDisconnected,  // EOF, EIO, ECONNRESET, EPIPE, or a hang-up: the device is gone
  kError,         // any other failure (message says which)
};

struct IoResult {
  IoStatus status = IoStatus::kOk;
  std::size_t bytes = 0;
  std::string message;  // empty when kOk
  bool ok() const { return status == IoStatus::kOk; }
};

const char* to_string(IoStatus s);

// An owned, non-blocking file descriptor. Movable, not copyable; closes on destruction.
class FdStream {
 public:
  FdStream() = default;
  explicit FdStream(int fd);  // takes ownership; sets O_NONBLOCK
  FdStream(FdStream&& o) noexcept;
  FdStream& operator=(FdStream&& o) noexcept;
  FdStream(const FdStream&) = delete;
  FdStream& operator=(const FdStream&) = delete;
  ~FdStream();

  bool is_open() const { return fd_ >= 0; }
  int fd() const { return fd_; }
  void close();

  // Waits up to timeout_ms for bytes and reads what is there (at most size). kTimeout with 0
  // bytes when none came; kDisconnected on EOF or EIO (a pty whose master closed, an unplugged
  // USB ACM device, a TCP peer that closed).
  IoResult read_some(std::uint8_t* buf, std::size_t size, int timeout_ms);
  // Writes all bytes, waiting up to timeout_ms in total for the device to take them.
  IoResult write_all(std::string_view bytes, int timeout_ms);

 private:
  int fd_ = -1;
};

// Opens a serial tty raw (8N1, no flow control, no echo; non-blocking) at the given baud rate.
IoResult open_serial(const std::string& path, int baud, FdStream* out);
// Connects to host:port (numeric IPv4/IPv6 or a name) within timeout_ms; TCP_NODELAY set.
IoResult open_tcp(const std::string& host, int port, int timeout_ms, FdStream* out);
// Either of the above, by URL.
IoResult open_device(const DeviceUrl& url, int timeout_ms, FdStream* out);

}  // namespace magnav::drivers::io

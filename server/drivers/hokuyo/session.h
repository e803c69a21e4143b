#pragma once
// A SCIP 2.0 session over one byte stream (serial tty or TCP, server/drivers/device_io). Thin:
// it writes commands, feeds whatever arrives to ScipParser and waits for the response whose echo
// matches; everything protocol-shaped lives in the pure parser and messages.
//
//   open():  QT (and drain: a sensor left streaming by a previous process keeps sending MD
//            scans until QT; those and any half scan are dropped), SCIP2.0 (00 or 0E), VV, PP
//            (SensorParameters), II, then TM0, `tm_syncs` x TM1 (ClockMapper sync), TM2.
//   start_streaming(): MD over the configured steps, unbounded count; the 00 ack.
//   read_scan(): the next MD scan, stamped on the host clock; bad blocks are counted and
//            skipped (last_error says what), a disconnect (EOF/EIO) or silence is returned.
//   reconnect(stream): a new stream to the same sensor (it may still be streaming): the parser
//            and the clock are reset and open() runs again.
// Time is injected (HostClock, seconds on a monotonic host clock). One thread per session.
#include <cstdint>
#include <functional>
#include <string>

#include "server/drivers/device_io/device_io.h"
#include "server/drivers/hokuyo/scan.h"
#include "server/drivers/hokuyo/scip_messages.h"
#include "server/drivers/hokuyo/scip_parser.h"
#include "server/drivers/hokuyo/sensor_clock.h"

namespace magnav::drivers::hokuyo {

using HostClock = std::function<double()>;

struct SessionOptions {
  int read_timeout_ms = 1000;  // silence longer than this is a timeout
  int tm_syncs = 5;            // TM1 exchanges at open (0: no TM, clock from arrivals only)
  int start_step = -1;         // -1: AMIN
  int end_step = -1;           // -1: AMAX
  int cluster = 1;
  // How much of a previous stream request() drops while it waits for its echo.
  int max_skipped_responses = 400;
  ClockMapperOptions clock;
};

struct SessionStatus {
  enum class Code { kOk, kTimeout, kDisconnected, kProtocol };
  Code code = Code::kOk;
  std::string message;
  bool ok() const { return code == Code::kOk; }
};

struct Identity {
  ScipParameters vv, pp, ii;
  SensorParameters params;
};

class ScipSession {
 public:
  ScipSession(io::FdStream stream, HostClock clock, SessionOptions options = {});

  SessionStatus open();
  SessionStatus start_streaming();
  SessionStatus read_scan(Scan* out);
  SessionStatus stop_streaming();  // QT
  SessionStatus reconnect(io::FdStream stream);

  // Sends `command` (with its LF) and waits for the response with the same echo.
  SessionStatus request(const std::string& command, ScipResponse* out);

  const Identity& identity() const { return identity_; }
  const ClockMapper& clock() const { return clock_map_; }
  const ScipParserStats& parser_stats() const { return parser_.stats(); }
  std::uint64_t scans() const { return scans_; }
  std::uint64_t bad_blocks() const { return bad_blocks_; }
  const std::string& last_error() const { return last_error_; }
  // After the handshake: 0 makes every read a poll (a partial message stays in the parser).
  void set_read_timeout_ms(int ms) { opt_.read_timeout_ms = ms; }
  // The stream's descriptor, for a caller that polls it with others (RealRobot::wait_input).
  int fd() const { return stream_.fd(); }

 private:
  SessionStatus read_response(ScipResponse* out);  // the next framed response
  SessionStatus expect_ok(const std::string& command, const char* ok2, ScipResponse* out);
  SessionStatus sync_clock();
  static SessionStatus from_io(const io::IoResult& r);

  io::FdStream stream_;
  HostClock clock_;
  SessionOptions opt_;
  ScipParser parser_;
  Identity identity_;
  TimestampUnwrapper unwrap_;
  ClockMapper clock_map_;
  std::string md_echo_;
  std::uint64_t scans_ = 0;
  std::uint64_t bad_blocks_ = 0;
  std::string last_error_;
  double last_read_s_ = 0;
  RawScan raw_;
};

}  // namespace magnav::drivers::hokuyo

#pragma once
// Storage options. The server fills them from the "storage" section of config/magnav.json
// (config::StorageOptions): the field names are the same.
#include <cstddef>

namespace magnav::db {

struct DbOptions {
  // Decimation of telemetry into run samples (RunRecorder) [Hz]; <= 0 keeps every cycle.
  double sample_rate_hz = 10.0;
  // Capacity of the writer's sample queue [samples]. When it is full, samples are dropped
  // (counted, reported as an event); transitions and events are never dropped.
  std::size_t writer_queue_capacity = 8192;
  // Most sample rows the writer puts in one transaction.
  std::size_t writer_batch_rows = 2048;
  // How long a connection waits for another writer's lock before DbError(kBusy) [s].
  double busy_timeout_seconds = 5.0;
  // Longest time a queued sample waits before the writer commits it [s].
  double writer_max_latency_seconds = 0.2;
};

}  // namespace magnav::db

#pragma once
// The one writer thread of the run tables. Producers hand it samples, transitions and events;
// it writes them in batched transactions on its own connection (synchronous=NORMAL).
//
// Threading and queues (db/README.md "Threading"):
//  - Samples go through a fixed-capacity single-producer ring (lock-free, no allocation): one
//    thread at a time offers samples (the control loop). When the ring is full the sample is
//    dropped and counted; the writer then records a "samples_dropped" warning event. Offering
//    never blocks.
//  - Transitions and events go through a separate mutex-guarded list, never dropped. They are
//    rare (changes only); the push holds the mutex only for a vector push_back, and the writer
//    holds it only to swap the list out, so a producer waits at most that long.
//  - If a batch fails (disk full, I/O error), its items are retried one by one; an item that
//    still fails is counted in Stats::failed_records with the error in Stats::last_error,
//    except a transition or event that failed because the file stayed locked past the busy
//    timeout: it goes back to the queue for the next round. Every item that fails for good is
//    also reported through the failure hook (RunSink::set_failure_hook).
//  - Jobs (RunSink::post: a run's end, a route save) ride on the record list and run on the
//    writer after the batch they came with is committed, outside its transaction.
#include <atomic>
#include <condition_variable>
#include <functional>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <variant>
#include <vector>

#include "db/options.h"
#include "db/run_sink.h"
#include "db/run_types.h"
#include "db/sqlite.h"

namespace magnav::db {

class RunWriter final : public RunSink {
 public:
  struct Stats {
    std::uint64_t samples_offered = 0;
    std::uint64_t samples_written = 0;
    std::uint64_t samples_dropped = 0;   // queue full
    std::uint64_t transitions_written = 0;
    std::uint64_t events_written = 0;
    std::uint64_t batches = 0;           // committed transactions
    std::uint64_t failed_records = 0;    // items that failed even when retried alone (samples
                                         // included)
    double writer_cpu_seconds = 0.0;     // CPU time the writer thread spent writing
    std::string last_error;
  };

  // Opens its connection (DbError when the file is missing or not migrated) and starts the
  // thread.
  RunWriter(const std::string& path, const DbOptions& options);
  // Writes everything queued, then stops the thread.
  ~RunWriter() override;
  RunWriter(const RunWriter&) = delete;
  RunWriter& operator=(const RunWriter&) = delete;

  // Single producer (one thread at a time); never blocks, never allocates. Returns false when
  // the queue is full and the sample was dropped.
  bool offer_sample(const Sample& sample) override;
  // Any thread; never dropped.
  void record_transition(Transition transition) override;
  void record_event(Event event) override;
  void post(std::function<void()> job) override;
  // Blocks until everything queued before the call is committed. Not for the control loop.
  // Called from a job (the writer thread itself) it returns at once: what came before the job
  // is committed already.
  void flush() override;
  std::uint64_t samples_dropped() const override { return dropped_.load(); }
  std::size_t samples_queued() const override { return ring_size(); }
  void set_failure_hook(std::function<void(const std::string&)> hook) override;
  Stats stats() const;

 private:
  using Job = std::function<void()>;
  using Record = std::variant<Transition, Event, Job>;
  void fail(const std::string& what);
  void run();
  // One round of the writer: the drop report added, the jobs taken out, the records and the
  // ring's samples written in batches (write_round), then the jobs run.
  struct Round;
  void drain(std::vector<Record>& records);
  void add_drop_report(std::vector<Record>& records);
  std::vector<Job> take_jobs(std::vector<Record>& records);
  // One transaction of records (null: none this time) and samples; on failure each alone.
  void write_round(std::vector<Record>* records, const std::vector<Sample>& batch,
                   std::vector<Record>& retry);
  void write_one_by_one(std::vector<Record>* records, const std::vector<Sample>& batch,
                        std::vector<Record>& retry, Round& round);
  void reset_statements();
  void run_jobs(std::vector<Job>& jobs);
  void write_record(const Record& r);
  void write_samples(const Sample* s, std::size_t n);
  std::size_t ring_size() const;

  DbOptions options_;
  sql::Connection conn_;
  std::unique_ptr<sql::Statement> insert_sample_, insert_samples_, insert_transition_,
      insert_event_;

  // Sample ring: producer writes tail_, writer writes head_ (monotonic counters).
  std::vector<Sample> ring_;
  std::atomic<std::uint64_t> head_{0};
  std::atomic<std::uint64_t> tail_{0};
  std::atomic<std::uint64_t> dropped_{0};
  std::atomic<std::int64_t> last_run_id_{0};
  std::uint64_t dropped_reported_ = 0;  // writer thread only
  std::function<void(const std::string&)> failure_hook_;  // set before use

  mutable std::mutex mu_;
  std::condition_variable wake_;
  std::condition_variable flushed_;
  std::vector<Record> records_;  // guarded by mu_
  std::uint64_t flush_requested_ = 0;
  std::uint64_t flush_done_ = 0;
  bool stop_ = false;
  Stats stats_;  // guarded by mu_ (except the atomics above)

  std::thread thread_;
};

// Turns the control loop's telemetry into what a run stores: one sample per 1/sample_rate_hz of
// driver time (the first cycle always; a cycle whose time goes backwards restarts the
// decimation), one transition each time the driving navigator changes (every cycle is looked
// at, not only the sampled ones). Control-loop thread only; never blocks, never throws.
class RunRecorder {
 public:
  RunRecorder(RunSink& sink, std::int64_t run_id, double sample_rate_hz);
  // sent: the command the robot was actually sent when it is not the core's (a paused mission
  // sends zero); the sample stores that one.
  void observe(const nav::Telemetry& telemetry, const GroundTruth* truth = nullptr,
               const nav::Command* sent = nullptr);
  void event(Severity severity, std::string code, std::string text, double t_s);
  std::int64_t run_id() const { return run_id_; }
  std::int64_t samples_taken() const { return next_seq_; }  // offered (a dropped one leaves a seq gap)
  std::int64_t transitions() const { return next_transition_; }

 private:
  RunSink& writer_;
  std::int64_t run_id_;
  double period_s_;
  double last_sample_t_ = nav::kNaN;
  std::int64_t next_seq_ = 0;
  std::int64_t next_transition_ = 0;
  bool first_ = true;
  std::uint8_t winner_ = nav::kNoWinner;
};

// Why the driving navigator changed from `from` to t.winner (text of a transition).
std::string transition_reason(std::uint8_t from, const nav::Telemetry& t);

}  // namespace magnav::db

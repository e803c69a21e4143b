#include "db/run_writer.h"

#include <chrono>
#include <ctime>
#include <cmath>
#include <cstdio>
#include <cstring>

#include "db/sample_columns.h"

namespace magnav::db {

namespace {

constexpr std::size_t kSamplesPerInsert = 16;  // multi-row INSERT: fewer statement steps

std::string insert_samples_sql(std::size_t rows) {
  const std::size_t columns = sample_columns().size();
  std::string q = "INSERT INTO run_samples(" + sample_column_list() + ") VALUES";
  for (std::size_t r = 0; r < rows; ++r) {
    q += r ? ",(" : "(";
    for (std::size_t c = 0; c < columns; ++c) q += c ? ",?" : "?";
    q += ")";
  }
  return q;
}

double thread_cpu_seconds() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}
constexpr const char* kInsertTransition =
    "INSERT OR REPLACE INTO run_transitions(run_id, seq, t_s, d_m, from_navigator, to_navigator, "
    "reason) VALUES(?,?,?,?,?,?,?)";
constexpr const char* kInsertEvent =
    "INSERT INTO events(run_id, t_s, severity, code, text) VALUES(?,?,?,?,?)";

}  // namespace

RunWriter::RunWriter(const std::string& path, const DbOptions& options)
    : options_(options),
      conn_(path, sql::Durability::kNormal, options.busy_timeout_seconds, /*create=*/false),
      ring_(options.writer_queue_capacity > 0 ? options.writer_queue_capacity : 1) {
  if (options_.writer_batch_rows == 0) options_.writer_batch_rows = 1;
  insert_sample_ = std::make_unique<sql::Statement>(conn_, insert_samples_sql(1));
  insert_samples_ = std::make_unique<sql::Statement>(conn_, insert_samples_sql(kSamplesPerInsert));
  insert_transition_ = std::make_unique<sql::Statement>(conn_, kInsertTransition);
  insert_event_ = std::make_unique<sql::Statement>(conn_, kInsertEvent);
  thread_ = std::thread([this] { run(); });
}

RunWriter::~RunWriter() {
  {
    std::lock_guard lk(mu_);
    stop_ = true;
  }
  wake_.notify_one();
  thread_.join();
}

std::size_t RunWriter::ring_size() const {
  return static_cast<std::size_t>(tail_.load(std::memory_order_acquire) -
                                  head_.load(std::memory_order_acquire));
}

bool RunWriter::offer_sample(const Sample& sample) {
  const std::uint64_t tail = tail_.load(std::memory_order_relaxed);
  const std::uint64_t head = head_.load(std::memory_order_acquire);
  last_run_id_.store(sample.run_id, std::memory_order_relaxed);
  if (tail - head >= ring_.size()) {
    dropped_.fetch_add(1, std::memory_order_relaxed);
    return false;
  }
  ring_[tail % ring_.size()] = sample;
  tail_.store(tail + 1, std::memory_order_release);
  // Wake the writer once per batch; otherwise it wakes within writer_max_latency_seconds.
  if (tail + 1 - head == options_.writer_batch_rows) wake_.notify_one();
  return true;
}

void RunWriter::record_transition(Transition transition) {
  {
    std::lock_guard lk(mu_);
    records_.emplace_back(std::move(transition));
  }
  wake_.notify_one();
}

void RunWriter::record_event(Event event) {
  {
    std::lock_guard lk(mu_);
    records_.emplace_back(std::move(event));
  }
  wake_.notify_one();
}

void RunWriter::post(std::function<void()> job) {
  {
    std::lock_guard lk(mu_);
    records_.emplace_back(Job(std::move(job)));
  }
  wake_.notify_one();
}

void RunWriter::set_failure_hook(std::function<void(const std::string&)> hook) {
  std::lock_guard lk(mu_);
  failure_hook_ = std::move(hook);
}

void RunWriter::fail(const std::string& what) {
  std::function<void(const std::string&)> hook;
  {
    std::lock_guard lk(mu_);
    hook = failure_hook_;
  }
  if (hook) hook(what);
}

void RunWriter::flush() {
  if (std::this_thread::get_id() == thread_.get_id()) return;  // from a job
  std::unique_lock lk(mu_);
  const std::uint64_t ticket = ++flush_requested_;
  wake_.notify_one();
  flushed_.wait(lk, [&] { return flush_done_ >= ticket; });
}

RunWriter::Stats RunWriter::stats() const {
  std::lock_guard lk(mu_);
  Stats s = stats_;
  s.samples_offered = tail_.load() + dropped_.load();
  s.samples_dropped = dropped_.load();
  return s;
}

void RunWriter::run() {
  const auto latency = std::chrono::duration<double>(
      options_.writer_max_latency_seconds > 0 ? options_.writer_max_latency_seconds : 0.2);
  std::unique_lock lk(mu_);
  for (;;) {
    wake_.wait_for(lk, latency, [&] {
      return stop_ || !records_.empty() || flush_requested_ > flush_done_ ||
             ring_size() >= options_.writer_batch_rows;
    });
    std::vector<Record> records;
    records.swap(records_);
    const std::uint64_t serving = flush_requested_;
    const bool stopping = stop_;
    lk.unlock();
    drain(records);
    lk.lock();
    flush_done_ = serving;
    flushed_.notify_all();
    if (stopping && records_.empty() && ring_size() == 0) break;
  }
}

void RunWriter::write_samples(const Sample* samples, std::size_t n) {
  while (n > 0) {
    const std::size_t rows = n >= kSamplesPerInsert ? kSamplesPerInsert : 1;
    sql::Statement& st = rows > 1 ? *insert_samples_ : *insert_sample_;
    const auto& columns = sample_columns();
    const int width = static_cast<int>(columns.size());
    for (std::size_t r = 0; r < rows; ++r) {
      const int base = static_cast<int>(r) * width;
      for (int c = 0; c < width; ++c) {
        columns[static_cast<std::size_t>(c)].bind(st, base + c + 1, samples[r]);
      }
    }
    st.run();
    st.reset();
    samples += rows;
    n -= rows;
  }
}

void RunWriter::write_record(const Record& r) {
  if (const auto* t = std::get_if<Transition>(&r)) {
    sql::Statement& st = *insert_transition_;
    st.bind(1, t->run_id).bind(2, t->seq).bind(3, t->t_s).bind(4, t->d_m);
    if (auto n = navigator_name(t->from)) st.bind(5, *n); else st.bind_null(5);
    if (auto n = navigator_name(t->to)) st.bind(6, *n); else st.bind_null(6);
    st.bind(7, t->reason);
    st.run();
    st.reset();
  } else if (const auto* ev = std::get_if<Event>(&r)) {
    const Event& e = *ev;
    sql::Statement& st = *insert_event_;
    st.bind(1, e.run_id).bind(2, e.t_s).bind(3, to_string(e.severity)).bind(4, e.code);
    st.bind(5, e.text);
    st.run();
    st.reset();
  }
}

// What one round's transaction wrote, and what failed.
struct RunWriter::Round {
  std::uint64_t transitions = 0, events = 0, samples = 0, failed = 0;
  std::string error;
  void count(const std::vector<Record>& records) {
    for (const Record& r : records) (std::holds_alternative<Transition>(r) ? transitions : events)++;
  }
};

void RunWriter::drain(std::vector<Record>& records) {
  const double cpu0 = thread_cpu_seconds();
  add_drop_report(records);
  std::vector<Job> jobs = take_jobs(records);
  const std::uint64_t end = tail_.load(std::memory_order_acquire);
  std::uint64_t head = head_.load(std::memory_order_relaxed);
  std::vector<Sample> batch;
  std::vector<Record> retry;
  bool records_pending = !records.empty();
  while (records_pending || head < end) {
    const std::uint64_t n = std::min<std::uint64_t>(end - head, options_.writer_batch_rows);
    batch.clear();
    for (std::uint64_t i = 0; i < n; ++i) batch.push_back(ring_[(head + i) % ring_.size()]);
    head += n;
    head_.store(head, std::memory_order_release);  // room for the producer before the commit
    write_round(records_pending ? &records : nullptr, batch, retry);
    records_pending = false;
  }
  run_jobs(jobs);
  const double cpu = thread_cpu_seconds() - cpu0;
  std::lock_guard lk(mu_);
  stats_.writer_cpu_seconds += cpu;
  // Back to the front of the queue, in their order, for the next round.
  records_.insert(records_.begin(), std::make_move_iterator(retry.begin()),
                  std::make_move_iterator(retry.end()));
}

void RunWriter::add_drop_report(std::vector<Record>& records) {
  // The drop report rides with the records so that it is never lost either.
  const std::uint64_t dropped = dropped_.load(std::memory_order_relaxed);
  if (dropped <= dropped_reported_) return;
  Event e;
  const std::int64_t run = last_run_id_.load(std::memory_order_relaxed);
  if (run > 0) e.run_id = run;
  e.severity = Severity::kWarning;
  e.code = "samples_dropped";
  e.text = std::to_string(dropped - dropped_reported_) +
           " telemetry samples dropped: the writer queue (capacity " +
           std::to_string(ring_.size()) + ") was full; " + std::to_string(dropped) +
           " in total";
  records.emplace_back(std::move(e));
  dropped_reported_ = dropped;
}

std::vector<RunWriter::Job> RunWriter::take_jobs(std::vector<Record>& records) {
  // Jobs run after this round's rows are committed (outside a transaction), in their order.
  std::vector<Job> jobs;
  for (Record& r : records) {
    if (auto* j = std::get_if<Job>(&r)) jobs.push_back(std::move(*j));
  }
  std::erase_if(records, [](const Record& r) { return std::holds_alternative<Job>(r); });
  return jobs;
}

void RunWriter::write_round(std::vector<Record>* records, const std::vector<Sample>& batch,
                            std::vector<Record>& retry) {
  Round round;
  try {
    sql::Transaction tx(conn_);
    if (records) {
      for (const Record& r : *records) write_record(r);
    }
    write_samples(batch.data(), batch.size());
    tx.commit();
    round.samples = batch.size();
    if (records) round.count(*records);
  } catch (const DbError& e) {
    reset_statements();
    round.error = e.what();
    write_one_by_one(records, batch, retry, round);
  }
  if (round.failed > 0) {
    fail(std::to_string(round.failed) + " telemetry record(s) of run " +
         std::to_string(last_run_id_.load(std::memory_order_relaxed)) + " not stored: " + round.error);
  }
  std::lock_guard lk(mu_);
  stats_.samples_written += round.samples;
  stats_.transitions_written += round.transitions;
  stats_.events_written += round.events;
  stats_.failed_records += round.failed;
  ++stats_.batches;
  if (!round.error.empty()) stats_.last_error = round.error;
}

void RunWriter::write_one_by_one(std::vector<Record>* records, const std::vector<Sample>& batch,
                                 std::vector<Record>& retry, Round& round) {
  // Retry one by one so that one bad item cannot take the others with it. A record that
  // fails because the file stayed locked (kBusy) goes back to the queue for the next round.
  bool busy = false;
  auto alone = [&](auto&& write) {
    busy = false;
    try {
      sql::Transaction tx(conn_);
      write();
      tx.commit();
      return true;
    } catch (const DbError& again) {
      reset_statements();
      round.error = again.what();
      busy = again.code() == DbErrorCode::kBusy;
      return false;
    }
  };
  if (records) {
    for (Record& r : *records) {
      if (alone([&] { write_record(r); })) {
        (std::holds_alternative<Transition>(r) ? round.transitions : round.events)++;
      } else if (busy) {
        retry.push_back(std::move(r));
      } else {
        ++round.failed;
      }
    }
  }
  if (!batch.empty() && alone([&] { write_samples(batch.data(), batch.size()); })) {
    round.samples = batch.size();
  } else if (!batch.empty()) {
    round.failed += batch.size();  // samples may be lost; they are counted
  }
}

void RunWriter::reset_statements() {
  insert_sample_->reset();
  insert_samples_->reset();
  insert_transition_->reset();
  insert_event_->reset();
}

void RunWriter::run_jobs(std::vector<Job>& jobs) {
  for (Job& job : jobs) {
    try {
      job();
    } catch (const std::exception& e) {
      {
        std::lock_guard lk(mu_);
        ++stats_.failed_records;
        stats_.last_error = e.what();
      }
      fail(e.what());
    }
  }
}

// ---- RunRecorder ---------------------------------------------------------------------------

namespace {

std::string fmt(double v) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.4g", v);
  return buf;
}

std::string name_of(std::uint8_t id) {
  auto n = navigator_name(id);
  return n ? std::string(*n) : std::string("none");
}

}  // namespace

std::string transition_reason(std::uint8_t from, const nav::Telemetry& t) {
  const std::uint8_t to = t.winner;
  if (to == nav::kNoWinner) {
    std::string r = "stop: " + std::string(nav::to_string(t.stop));
    if (t.detail[0] != '\0') {
      r += " (" + std::string(t.detail.data(), strnlen(t.detail.data(), t.detail.size())) + ")";
    }
    return r;
  }
  if (from == nav::kNoWinner) return name_of(to) + " drives";
  const nav::NavigatorTelemetry& f = t.navigators[from];
  const nav::NavigatorTelemetry& n = t.navigators[to];
  if (!f.eligible) {
    std::string r = name_of(from) + " ineligible: " + std::string(nav::to_string(f.why_not));
    if (!std::isnan(f.why_not_value)) {
      r += " (" + fmt(f.why_not_value);
      if (!std::isnan(f.why_not_threshold)) r += " vs threshold " + fmt(f.why_not_threshold);
      r += ")";
    }
    return r;
  }
  if (n.priority > f.priority) {
    return name_of(to) + " eligible with higher priority (" + fmt(n.priority) + " > " +
           fmt(f.priority) + ")";
  }
  return name_of(to) + " chosen by " + std::string(nav::to_string(t.method));
}

RunRecorder::RunRecorder(RunSink& writer, std::int64_t run_id, double sample_rate_hz)
    : writer_(writer),
      run_id_(run_id),
      period_s_(sample_rate_hz > 0.0 ? 1.0 / sample_rate_hz : 0.0) {}

void RunRecorder::observe(const nav::Telemetry& t, const GroundTruth* truth,
                          const nav::Command* sent) {
  if (first_ || t.winner != winner_) {
    if (!(first_ && t.winner == nav::kNoWinner)) {
      Transition tr;
      tr.run_id = run_id_;
      tr.seq = next_transition_++;
      tr.t_s = t.stamp_s;
      tr.d_m = t.d_m;
      tr.from = first_ ? nav::kNoWinner : winner_;
      tr.to = t.winner;
      tr.reason = transition_reason(tr.from, t);
      writer_.record_transition(std::move(tr));
    }
    winner_ = t.winner;
  }
  // Keep a cycle when a period has passed (with a little slack for float stamps), when time went
  // backwards, and on the first and the last (done) cycle.
  const bool due = std::isnan(last_sample_t_) || !(t.stamp_s >= last_sample_t_) ||
                   t.stamp_s - last_sample_t_ >= period_s_ * (1.0 - 1e-3) ||
                   (t.done && t.stamp_s != last_sample_t_);
  first_ = false;
  if (!due) return;
  last_sample_t_ = t.stamp_s;
  Sample s = make_sample(t, truth);
  if (sent) {
    s.v_mps = sent->v_mps;
    s.omega_radps = sent->omega_radps;
  }
  s.run_id = run_id_;
  s.seq = next_seq_++;
  writer_.offer_sample(s);
}

void RunRecorder::event(Severity severity, std::string code, std::string text, double t_s) {
  Event e;
  e.run_id = run_id_;
  e.t_s = t_s;
  e.severity = severity;
  e.code = std::move(code);
  e.text = std::move(text);
  writer_.record_event(std::move(e));
}

}  // namespace magnav::db

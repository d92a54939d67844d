// The job queue (identification of stored runs, batches' model-operator simulations) and its
// workers. JobStore is the only place the jobs' SQL lives (server/src/storage/jobs.cpp);
// WorkerPool (server/src/jobs/) claims jobs and runs them on its own threads, never on the I/O
// threads. Kept behind these narrow types so a
// deployment can move the queue to PostgreSQL (claims by SELECT ... FOR UPDATE SKIP LOCKED) and the
// workers to other hosts without touching the routes or the session code.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <stdexcept>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

#include "rovlab/server/storage.hpp"

namespace rovlab::storage {

struct JobRecord {
  std::int64_t id = 0;
  std::string kind;           // "identify" | "simulate"
  std::string run_id;         // identify: the run; simulate: the run it stored ("" until then)
  std::optional<std::int64_t> batch_id;
  std::string origin;         // "auto" | "api" | "batch"
  std::string options_json;
  std::string status;         // queued | running | done | failed | cancelled
  int attempts = 0, max_attempts = 3;
  std::optional<double> timeout_s;  // unset: the kind's default (kDefaultTimeout)
  double progress = 0;
  std::optional<std::string> error;
  std::optional<std::string> result_json;  // only when asked for (with_result)
  double created_at = 0;
  std::optional<double> started_at, ended_at;
};

struct JobFilter {
  int limit = 50;
  int offset = 0;
  std::optional<std::string> status, run_id;
  std::optional<std::int64_t> batch_id;
};

// a job's time limit when it sets none [s]; and the bounds of one it sets
constexpr double kDefaultTimeout = 600.0;
constexpr double kMinTimeout = 0.01, kMaxTimeout = 86400.0;

// a batch as stored (its status and counts come from its jobs: batch_counts)
struct BatchRecord {
  std::int64_t id = 0;
  std::optional<std::string> name;
  std::string request_json;
  int combinations = 0;
  bool identify = true;
  double created_at = 0;
  std::optional<double> cancelled_at;
};

// a batch's jobs by kind and status, and the sum of their progress
struct BatchCount {
  std::string kind, status;
  int count = 0;
  double progress = 0;
};

// one combination of a batch: its simulate job and, once queued, its identify job; the large
// result documents stay in the database (only the fields of the summary table are read)
struct BatchRow {
  std::int64_t sim_job = 0;
  std::string sim_status;
  std::optional<std::string> sim_error;
  std::string options_json;                  // the simulate job's options (index, parameters, ...)
  std::optional<std::string> run_id;
  std::optional<std::string> summary_json;   // the run's summary (simulate result)
  std::optional<std::int64_t> ident_job;
  std::optional<std::string> ident_status, ident_error;
  std::optional<std::string> model, K_P, K_I, K_D, mse_identified;  // JSON texts of the first model
};

// what became of a cancel request
enum class CancelOutcome { kCancelled, kNotFound, kAlreadyEnded };

// One read-write connection for the queue, serialised by a mutex; its writes are single short
// statements, so they never hold up the run writer for long (WAL, busy timeout).
class JobStore {
 public:
  explicit JobStore(const std::string& path);  // the database must be migrated already

  // run_id "" stores NULL (a simulate job has no run yet)
  std::int64_t enqueue(const std::string& kind, const std::string& run_id, const std::string& options_json,
                       const std::string& origin, int max_attempts, double now_ms,
                       std::optional<double> timeout_s = std::nullopt,
                       std::optional<std::int64_t> batch_id = std::nullopt);
  // the oldest queued job, now running with one more attempt; atomic across threads and processes
  std::optional<JobRecord> claim(double now_ms);
  // false when the job is no longer running (cancelled): the worker should stop
  bool set_progress(std::int64_t id, double progress);
  // stores the result of a running job; false if it was cancelled meanwhile (result dropped)
  bool complete(std::int64_t id, const std::string& result_json, double now_ms);
  // a simulate job's end, in one transaction: the job done with the run it stored, and (with
  // identify options) the run's identification queued in the same batch; false if cancelled
  // (the job then still names the run it stored, and nothing is queued)
  bool complete_simulation(std::int64_t id, const std::string& run_id, const std::string& result_json,
                           const std::optional<std::string>& identify_options, double now_ms);
  // a failed attempt: back to queued while attempts < max_attempts, else failed (permanent: at
  // once); returns the new status ("" if the job was no longer running)
  std::string fail_attempt(std::int64_t id, const std::string& error, bool permanent, double now_ms);
  // at start-up: jobs left running go back to the queue; returns how many
  int requeue_running();
  CancelOutcome cancel(std::int64_t id, double now_ms);

  std::optional<JobRecord> get(std::int64_t id, bool with_result);
  std::vector<JobRecord> list(const JobFilter& f, std::int64_t& total);
  std::vector<JobRecord> for_run(const std::string& run_id, bool with_result);

  // batches: the row and one simulate job per combination (options_json each), one transaction
  std::int64_t create_batch(const std::optional<std::string>& name, const std::string& request_json, bool identify,
                            const std::vector<std::string>& simulate_options, std::optional<double> timeout_s,
                            double now_ms);
  std::optional<BatchRecord> get_batch(std::int64_t id);
  std::vector<BatchRecord> list_batches(int limit, int offset, std::int64_t& total);
  std::vector<BatchCount> batch_counts(std::int64_t id);
  std::vector<BatchRow> batch_rows(std::int64_t id);  // in combination order
  // cancels the batch's queued and running jobs (and marks it); how many were cancelled, or -1
  // if there is no such batch
  int cancel_batch(std::int64_t id, double now_ms);

 private:
  std::mutex mutex_;
  Db db_;
};

}  // namespace rovlab::storage

namespace rovlab::jobs {

struct PoolConfig {
  int workers = 1;             // threads running jobs
  double poll_interval = 0.2;  // [s] between looks at the queue when idle
  int nice = 10;               // the workers' niceness above the I/O threads (Linux)
  // SCHED_IDLE (Linux, no privilege needed): the workers run only when no I/O thread wants the
  // CPU, so a busy pool cannot delay a live session's tick; nice alone still shares the core
  bool sched_idle = true;
};

// Threads that claim and run jobs until stopped. A job that throws or passes its time limit is
// retried up to its max_attempts, then failed with the reason; bad input (an IdentError, a run
// that cannot be read, a scenario the model refuses) fails at once.
class WorkerPool {
 public:
  // writer: where simulate jobs store their runs (null: simulate jobs fail, saying so)
  WorkerPool(storage::JobStore& store, std::string db_path, PoolConfig cfg, storage::Storage* writer = nullptr);
  ~WorkerPool();  // stop()
  WorkerPool(const WorkerPool&) = delete;
  WorkerPool& operator=(const WorkerPool&) = delete;

  void wake();  // a job was queued: look now
  void stop();  // no new claims; waits for the jobs in hand to end

 private:
  void loop(int index);
  // an outcome the store refused (a full disk): kept and written again before the next claim,
  // so a job never stays `running` for good; false while it still cannot be written
  struct Owed {
    std::int64_t job_id = 0;
    std::string error;
    bool permanent = false;
  };
  bool settle(std::vector<Owed>& owed, int index);

  storage::JobStore& store_;
  std::string db_path_;
  storage::Storage* writer_;
  PoolConfig cfg_;
  std::mutex mutex_;
  std::condition_variable cv_;
  bool stop_ = false;
  std::uint64_t wakes_ = 0;
  std::vector<std::thread> threads_;
};

// a simulate job's run could not be stored: the attempt fails with the reason
// "storage: the run could not be stored (<what>)", at once (no retry) unless the database was
// only busy; its batch then ends `failed` with that reason (PROTOCOL.md)
struct RunNotStored : std::runtime_error {
  explicit RunNotStored(storage::Failure f);
  storage::Failure failure;
};
// the reasons a job's storage failure is recorded with start with this
inline constexpr std::string_view kStorageReason = "storage: ";
// "the disk is full", "the database is damaged", ...
std::string describe(storage::Failure f);

// thrown by a job's progress hook once the job is past its time limit: the attempt fails with
// the reason "timed out after N s" and is retried like any other failure
struct JobTimedOut : std::runtime_error {
  using std::runtime_error::runtime_error;
};
// "timed out after 0.05 s"
std::string timeout_reason(double timeout_s);

// the identification job: options (JSON) validated against the run; throws BadJobOptions naming
// the field. Shared by POST /api/jobs (before queueing) and the worker (before running).
struct BadJobOptions : std::runtime_error {
  BadJobOptions(const std::string& at, const std::string& message)
      : std::runtime_error(message), field(at) {}
  std::string field;  // JSON pointer into the request body, e.g. "/window"
};
// checks an identify job's options alone (types, names, ranges); returns them normalised
std::string normalise_identify_options(const std::string& options_json);
// runs one identification; progress(p) returns false to abandon (cancelled); returns ident_json
std::string run_identify_job(storage::StorageReader& reader, const storage::JobRecord& job,
                             const std::function<bool(double)>& progress);

// the simulate job (a batch's combination): options {index, scenario, parameters, identify}
struct SimulationOutcome {
  std::string run_id;
  std::string result_json;                      // {run_id, status, summary, wall_time_s}
  std::optional<std::string> identify_options;  // queue the run's identification with these
};
// runs the scenario with the model operator at full speed and stores the run (operator "model",
// batch_id) through the writer, waiting for it to be written; progress(p) false: abandon
// (cancelled: nullopt)
std::optional<SimulationOutcome> run_simulate_job(storage::Storage& writer, const storage::JobRecord& job,
                                                  const std::function<bool(double)>& progress);

}  // namespace rovlab::jobs

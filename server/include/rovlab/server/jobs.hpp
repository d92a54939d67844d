// The job queue (identification of stored runs) and its workers. JobStore is the only place the
// jobs' SQL lives (server/src/storage/jobs.cpp); WorkerPool (server/src/jobs/) claims jobs and
// runs them on its own threads, never on the I/O threads. Kept behind these narrow types so a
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
#include <thread>
#include <vector>

#include "rovlab/server/storage.hpp"

namespace rovlab::storage {

struct JobRecord {
  std::int64_t id = 0;
  std::string kind;           // "identify"
  std::string run_id;
  std::string origin;         // "auto" | "api"
  std::string options_json;
  std::string status;         // queued | running | done | failed | cancelled
  int attempts = 0, max_attempts = 3;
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
};

// what became of a cancel request
enum class CancelOutcome { kCancelled, kNotFound, kAlreadyEnded };

// One read-write connection for the queue, serialised by a mutex; its writes are single short
// statements, so they never hold up the run writer for long (WAL, busy timeout).
class JobStore {
 public:
  explicit JobStore(const std::string& path);  // the database must be migrated already

  std::int64_t enqueue(const std::string& kind, const std::string& run_id, const std::string& options_json,
                       const std::string& origin, int max_attempts, double now_ms);
  // the oldest queued job, now running with one more attempt; atomic across threads and processes
  std::optional<JobRecord> claim(double now_ms);
  // false when the job is no longer running (cancelled): the worker should stop
  bool set_progress(std::int64_t id, double progress);
  // stores the result of a running job; false if it was cancelled meanwhile (result dropped)
  bool complete(std::int64_t id, const std::string& result_json, double now_ms);
  // a failed attempt: back to queued while attempts < max_attempts, else failed (permanent: at
  // once); returns the new status ("" if the job was no longer running)
  std::string fail_attempt(std::int64_t id, const std::string& error, bool permanent, double now_ms);
  // at start-up: jobs left running go back to the queue; returns how many
  int requeue_running();
  CancelOutcome cancel(std::int64_t id, double now_ms);

  std::optional<JobRecord> get(std::int64_t id, bool with_result);
  std::vector<JobRecord> list(const JobFilter& f, std::int64_t& total);
  std::vector<JobRecord> for_run(const std::string& run_id, bool with_result);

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
};

// Threads that claim and run jobs until stopped. A job that throws is retried up to its
// max_attempts, then failed with the reason; bad input (an IdentError, a run that cannot be
// read) fails at once.
class WorkerPool {
 public:
  WorkerPool(storage::JobStore& store, std::string db_path, PoolConfig cfg);
  ~WorkerPool();  // stop()
  WorkerPool(const WorkerPool&) = delete;
  WorkerPool& operator=(const WorkerPool&) = delete;

  void wake();  // a job was queued: look now
  void stop();  // no new claims; waits for the jobs in hand to end

 private:
  void loop(int index);

  storage::JobStore& store_;
  std::string db_path_;
  PoolConfig cfg_;
  std::mutex mutex_;
  std::condition_variable cv_;
  bool stop_ = false;
  std::uint64_t wakes_ = 0;
  std::vector<std::thread> threads_;
};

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

}  // namespace rovlab::jobs

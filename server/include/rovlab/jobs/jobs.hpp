// The job workers (server/src/jobs/): a pool of threads that claims jobs from the queue
// (rovlab/storage/jobs.hpp) and runs them (identifications of stored runs, batches'
// model-operator simulations) on its own threads, never on the I/O threads.
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <mutex>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

#include "rovlab/storage/jobs.hpp"

namespace rovlab::jobs {

struct PoolConfig {
  int workers = 1;             // threads running jobs
  double poll_interval = 0.2;  // [s] between looks at the queue when idle
  int nice = 10;               // the workers' niceness above the I/O threads (Linux)
  // SCHED_IDLE (Linux, no privilege needed): the workers run only when no I/O thread wants the
  // CPU, so a busy pool cannot delay a live session's tick; nice alone still shares the core
  bool sched_idle = true;
  double lease = storage::kDefaultLease / 1000.0;  // [s] a claim's lease, renewed every third of it
  double sweep_interval = 5.0;  // [s] between the sweeper's looks for leases run out (0: none)
  std::string name;             // the workers' name in the queue (default host:pid); thread i is name/i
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
  // no new claims; waits for the jobs in hand to end, at most `drain` (then each gives its attempt
  // back, queued again uncounted, at its next progress report); idempotent
  void stop(std::chrono::duration<double> drain = std::chrono::duration<double>::max());

 private:
  void loop(int index);
  // the heartbeat (renews the leases of the attempts in hand) and the sweeper
  void maintain();
  // an outcome the store refused (a full disk): kept and written again before the next claim,
  // so a job never stays `running` for good; false while it still cannot be written
  struct Owed {
    storage::Attempt attempt;
    std::string error;
    bool permanent = false;
  };
  bool settle(std::vector<Owed>& owed, int index);

  storage::JobStore& store_;
  std::string db_path_;
  storage::Storage* writer_;
  PoolConfig cfg_;
  std::string name_;
  std::mutex mutex_;
  std::condition_variable cv_;
  bool stop_ = false;
  bool release_ = false;  // past the drain: attempts in hand are given back
  int running_ = 0;       // worker threads not yet returned
  std::uint64_t wakes_ = 0;
  std::vector<std::optional<storage::Attempt>> held_;  // per worker thread, guarded by mutex_
  std::vector<std::thread> threads_;
  std::thread maintainer_;
  std::thread listener_;  // PostgreSQL: wakes the workers on the queue's NOTIFY (storage::JobWakeups)
  void listen();
};

// thrown by a job's progress hook while its pool stops past the drain: the attempt is given back
struct AttemptReleased : std::runtime_error {
  AttemptReleased() : std::runtime_error("the worker is shutting down: attempt given back") {}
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
// an identification's result (ident_json) and its headline (io::identification_headline)
struct IdentifyOutcome {
  std::string result_json, headline_json;
};
// runs one identification; progress(p) returns false to abandon (cancelled: nullopt) or throws
// (JobTimedOut) to fail it; asked before the fit, after it, and from within it at most every 0.2 s
std::optional<IdentifyOutcome> run_identify_job(storage::StorageReader& reader, const storage::JobRecord& job,
                                                const std::function<bool(double)>& progress);

// the simulate job (a batch's combination): options {index, scenario, parameters, identify}
struct SimulationOutcome {
  std::string run_id;
  std::string attempts_prefix;                  // storage::batch_run_prefix: the ids of every attempt's run
  std::string result_json;                      // {run_id, status, summary, wall_time_s}
  std::string headline_json;                    // the job's headline: the run's summary
  std::optional<std::string> identify_options;  // queue the run's identification with these
};
// runs the scenario with the model operator at full speed and stores the run (operator "model",
// batch_id) through the writer, waiting for it to be written; progress(p) false: abandon
// (cancelled: nullopt)
std::optional<SimulationOutcome> run_simulate_job(storage::Storage& writer, const storage::JobRecord& job,
                                                  const std::function<bool(double)>& progress);

}  // namespace rovlab::jobs

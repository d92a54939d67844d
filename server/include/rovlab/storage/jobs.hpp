// The job queue (identification of stored runs, batches' model-operator simulations). JobStore
// is the only place the jobs' SQL lives (server/src/storage/jobs.cpp), on SQLite or PostgreSQL
// (claims by FOR UPDATE SKIP LOCKED); the workers that claim and run the jobs are in
// rovlab/jobs/jobs.hpp, in the server's process or in `rovlab worker` processes on any host.
// A claim is a lease, renewed while its worker lives and taken back by the sweeper when it
// runs out (docs/SCALING.md).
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

#include "rovlab/storage/storage.hpp"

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
  std::optional<double> lease_until;  // running: the attempt's lease [Unix ms] (migration 0008)
  std::optional<std::string> worker;  // who made the last claim (host:pid/thread)
};

// one attempt at a job, as its claim gave it: every write of the attempt names it, so a worker
// whose lease was taken (and the job claimed again) cannot overwrite the newer attempt
struct Attempt {
  std::int64_t id = 0;
  int attempt = 0;
};
inline Attempt held(const JobRecord& j) { return {j.id, j.attempts}; }

struct JobFilter {
  int limit = 50;
  int offset = 0;
  std::optional<std::string> status, run_id;
  std::optional<std::int64_t> batch_id;
};

// a job's time limit when it sets none [s]; and the bounds of one it sets
constexpr double kDefaultTimeout = 600.0;
constexpr double kMinTimeout = 0.01, kMaxTimeout = 86400.0;
// a claim's lease when the worker names none [ms]; the worker renews it every third of it
constexpr double kDefaultLease = 30000.0;
// the sweeper also takes back an attempt past its time limit by this much [ms] (a worker stuck
// inside a fit that never reports progress, while its heartbeat still renews the lease)
constexpr double kTimeLimitGrace = 30000.0;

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
// result documents stay in the database (only the jobs' headlines are read, migration 0007)
struct BatchRow {
  std::int64_t sim_job = 0;
  std::string sim_status;
  std::optional<std::string> sim_error;
  std::string options_json;                  // the simulate job's options (index, parameters, ...)
  std::optional<std::string> run_id;
  std::optional<std::string> summary_json;   // the simulate job's headline: the run's summary
  std::optional<std::int64_t> ident_job;
  std::optional<std::string> ident_status, ident_error;
  // the identify job's headline, io::identification_headline: {model, K_P, K_I, K_D, mse_identified}
  std::optional<std::string> ident_headline_json;
};

// what became of a cancel request
enum class CancelOutcome { kCancelled, kNotFound, kAlreadyEnded };

// The run a batch's simulate job stores: b<batch>-<index>-<job>-<attempt>. The attempt in the id
// keeps a retry from colliding with what a killed attempt stored; the prefix (without the
// attempt) names all of one job's attempts (JobStore::complete_simulation).
std::string batch_run_prefix(std::int64_t batch_id, std::int64_t index, std::int64_t job_id);
std::string batch_run_id(std::int64_t batch_id, std::int64_t index, std::int64_t job_id, int attempt);

// One read-write connection for the queue, serialised by a mutex; its writes are single short
// statements, so they never hold up the run writer for long (SQLite: WAL, busy timeout).
class JobStore {
 public:
  explicit JobStore(const std::string& target);  // the database must be migrated already

  // run_id "" stores NULL (a simulate job has no run yet)
  std::int64_t enqueue(const std::string& kind, const std::string& run_id, const std::string& options_json,
                       const std::string& origin, int max_attempts, double now_ms,
                       std::optional<double> timeout_s = std::nullopt,
                       std::optional<std::int64_t> batch_id = std::nullopt);
  // the oldest queued job, now running with one more attempt, leased to `worker` until
  // now_ms + lease_ms; atomic across threads, processes and hosts
  std::optional<JobRecord> claim(double now_ms, double lease_ms = kDefaultLease, const std::string& worker = "");
  // the attempt's progress, its lease renewed to lease_until; false when the attempt is no longer
  // running (cancelled, or its lease taken): the worker should stop
  bool set_progress(const Attempt& a, double progress, double lease_until);
  // the attempt's lease renewed (its worker's heartbeat); false as set_progress
  bool renew(const Attempt& a, double lease_until);
  // stores the result of a running attempt and its headline (what a listing shows of it: for an
  // identification io::identification_headline); false if it was cancelled or taken back
  // meanwhile (result dropped)
  bool complete(const Attempt& a, const std::string& result_json, double now_ms,
                const std::optional<std::string>& headline_json = std::nullopt);
  // a simulate job's end, in one transaction: the job done with the run it stored, and (with
  // identify options) the run's identification queued in the same batch; false if cancelled
  // (the job then still names the run it stored, and nothing is queued) or taken back. Its
  // headline: the run's summary.
  // attempts_prefix (batch_run_prefix): the ids every attempt of this job gives its run. Done,
  // the runs an earlier attempt stored under it and never recorded (its worker killed between
  // storing and this call) are deleted with the job's end, so a batch's combination has one
  // run however often it was tried; taken back (another attempt holds or ended the job), this
  // attempt's own run is deleted, as it will never be the job's.
  bool complete_simulation(const Attempt& a, const std::string& run_id, const std::string& result_json,
                           const std::optional<std::string>& identify_options, double now_ms,
                           const std::optional<std::string>& headline_json = std::nullopt,
                           const std::string& attempts_prefix = {});
  // a failed attempt: back to queued while attempts < max_attempts, else failed (permanent: at
  // once); returns the new status ("" if the attempt was no longer running)
  std::string fail_attempt(const Attempt& a, const std::string& error, bool permanent, double now_ms);
  // a worker shutting down gives its attempt back: queued again, the attempt not counted; false
  // if it was no longer running
  bool release(const Attempt& a);
  // The sweeper (every server, every few seconds, and at start-up): running attempts whose lease
  // ran out (their worker died or lost the database), or that have none (left by a version
  // without leases), and attempts past their time limit by kTimeLimitGrace, are queued again
  // while attempts are left, else failed with the reason; returns how many were taken back.
  int expire_leases(double now_ms);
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
  std::unique_ptr<Db> db_;
};

}  // namespace rovlab::storage

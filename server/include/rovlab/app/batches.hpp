// Batches (docs/BATCHES.md): model-operator sweeps — scenarios × the values of swept parameters
// — run as `simulate` jobs on the workers, each run stored and (optionally) identified. The
// rules live here: the sweep's expansion and its checks (every combination parsed by the
// scenario parser before anything is queued, an error mapped back to the place in the request
// it came from), a batch's status and progress from its jobs, and its summary table. The routes
// (server/src/net/routes_batches.cpp) only parse HTTP and map the results.
#pragma once

#include <cstdint>
#include <functional>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "rovlab/app/errors.hpp"
#include "rovlab/storage/jobs.hpp"

namespace rovlab::app {

// the largest batch: combinations (runs) per request
constexpr int kMaxBatchRuns = 1000;
// scenarios per request, and values of one swept parameter
constexpr int kMaxBatchScenarios = 50;
constexpr int kMaxSweepValues = 1000;

// A checked request: what the batch will run
struct BatchPlan {
  std::optional<std::string> name;
  nlohmann::json identify;               // normalised identification options, or false
  std::optional<double> timeout;         // each job's time limit [s]
  std::vector<std::string> job_options;  // one simulate job per combination: {index, scenario, parameters, identify}
};

// the request body (POST /api/batches) checked whole and expanded into its combinations (the
// last swept parameter fastest); ServiceError kInvalid naming the field otherwise (codes
// invalid_batch, invalid_document, invalid_option, batch_too_large)
BatchPlan plan_batch(const nlohmann::json& body);

// a batch's state from its jobs
struct BatchProgress {
  std::string status;      // queued | running | done | failed | cancelled
  nlohmann::json counts;   // {"simulate": {queued, running, done, failed, cancelled}, "identify": {...}}
  double progress = 0;     // [0, 1]: ended jobs count whole, running ones by their progress
  nlohmann::json error;    // failed: "job N: <its reason>" (the first job that failed on storage); else null
  bool ended() const { return status == "done" || status == "failed" || status == "cancelled"; }
};
// storage_failure: the first of the batch's failed jobs whose reason is a storage failure, as
// "job N: <reason>" (asked only when every job has ended and some failed). A batch with such a job
// has failed: the runs it could not store are missing from it.
BatchProgress batch_progress(const storage::BatchRecord& b, const std::vector<storage::BatchCount>& counts,
                             const std::function<std::optional<std::string>()>& storage_failure = {});

// the summary table, one row per combination (docs/BATCHES.md), and the same as CSV
nlohmann::json summary_rows(const std::vector<storage::BatchRow>& rows);
std::string rows_csv(const nlohmann::json& rows);

// a batch id in a path: a positive integer (ServiceError kNotFound otherwise)
std::int64_t parse_batch_id(const std::string& text);

// The batch service over the job queue. Each call returns the document the API serves.
class Batches {
 public:
  // wake: tells the workers jobs were queued (may be empty)
  Batches(storage::JobStore& jobs, std::function<void()> wake) : jobs_(jobs), wake_(std::move(wake)) {}

  // plans the request, queues its jobs and returns the batch (POST /api/batches → 201)
  nlohmann::json create(const nlohmann::json& body, double now_ms);
  // newest first: {"batches", "total", "limit", "offset"} (without each batch's request)
  nlohmann::json list(int limit, int offset);
  // the batch with its summary table (kNotFound if there is none)
  nlohmann::json get(std::int64_t id);
  // {"batch", "rows"}, or the rows as CSV
  nlohmann::json results(std::int64_t id);
  std::string results_csv(std::int64_t id);
  // cancels what has not ended; the batch with "cancelled_jobs" (kConflict batch_ended if it had ended)
  nlohmann::json cancel(std::int64_t id, double now_ms);

 private:
  storage::BatchRecord find(std::int64_t id);
  std::optional<std::string> storage_failure(std::int64_t id);
  BatchProgress progress(const storage::BatchRecord& b);
  nlohmann::json document(const storage::BatchRecord& b);

  storage::JobStore& jobs_;
  std::function<void()> wake_;
};

}  // namespace rovlab::app

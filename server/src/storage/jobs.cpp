// The job queue in SQLite or PostgreSQL: all the jobs' SQL, as named, parameterised statements
// (one text for both engines but the claim's).
#include "rovlab/storage/jobs.hpp"

namespace rovlab::storage {

namespace sql {
constexpr const char* kEnqueue =
    "INSERT INTO jobs (kind, run_id, origin, options_json, max_attempts, created_at, timeout_s, batch_id)"
    " VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8) RETURNING id";
#define ROVLAB_JOB_COLUMNS                                                                     \
  "id, kind, run_id, origin, options_json, status, attempts, max_attempts, progress, error," \
  " created_at, started_at, ended_at, batch_id, timeout_s, lease_until, worker"
// one statement: two workers (or two processes) can never claim the same job. SQLite serialises
// writers; on PostgreSQL a claim skips the rows another claim holds locked, so any number of
// workers on any number of hosts claim at once, never the same job and never waiting in line
constexpr const char* kClaim =
    "UPDATE jobs SET status = 'running', attempts = attempts + 1, progress = 0, started_at = ?1,"
    " lease_until = ?2, worker = ?3"
    " WHERE id = (SELECT id FROM jobs WHERE status = 'queued' ORDER BY id LIMIT 1)"
    " AND status = 'queued' RETURNING " ROVLAB_JOB_COLUMNS;
constexpr const char* kClaimPostgres =
    "UPDATE jobs SET status = 'running', attempts = attempts + 1, progress = 0, started_at = ?1,"
    " lease_until = ?2, worker = ?3"
    " WHERE id = (SELECT id FROM jobs WHERE status = 'queued' ORDER BY id LIMIT 1 FOR UPDATE SKIP LOCKED)"
    " RETURNING " ROVLAB_JOB_COLUMNS;
// every write of an attempt: WHERE id = ?1 AND the attempt (?9) still running
#define ROVLAB_HELD " WHERE id = ?1 AND attempts = ?9 AND status = 'running'"
constexpr const char* kProgress = "UPDATE jobs SET progress = ?2, lease_until = ?3" ROVLAB_HELD;
constexpr const char* kRenew = "UPDATE jobs SET lease_until = ?2" ROVLAB_HELD;
constexpr const char* kComplete =
    "UPDATE jobs SET status = 'done', progress = 1, result_json = ?2, error = NULL, ended_at = ?3,"
    " headline_json = ?4, lease_until = NULL" ROVLAB_HELD;
constexpr const char* kFailAttempt =
    "UPDATE jobs SET error = ?2,"
    " status = CASE WHEN ?3 <> 0 OR attempts >= max_attempts THEN 'failed' ELSE 'queued' END,"
    " ended_at = CASE WHEN ?3 <> 0 OR attempts >= max_attempts THEN ?4 ELSE NULL END, progress = 0,"
    " lease_until = NULL" ROVLAB_HELD " RETURNING status";
constexpr const char* kRelease =
    "UPDATE jobs SET status = 'queued', attempts = attempts - 1, progress = 0, lease_until = NULL" ROVLAB_HELD;
// the sweeper: a lease run out (or none: a job left running before 0008), or the time limit
// passed by the grace; the same outcome as a failed attempt
#define ROVLAB_EXPIRED                                                                         \
  " WHERE status = 'running' AND (lease_until IS NULL OR lease_until < ?1"                    \
  " OR started_at + coalesce(timeout_s, ?2) * 1000 + ?3 < ?1)"
constexpr const char* kExpire =
    "UPDATE jobs SET"
    " error = CASE WHEN lease_until IS NOT NULL AND lease_until >= ?1"
    "   THEN 'timed out: its worker did not stop within the time limit'"
    "   ELSE 'its worker stopped answering (its lease ran out)' END,"
    " status = CASE WHEN attempts >= max_attempts THEN 'failed' ELSE 'queued' END,"
    " ended_at = CASE WHEN attempts >= max_attempts THEN ?1 ELSE NULL END, progress = 0, lease_until = NULL"
    ROVLAB_EXPIRED;
#undef ROVLAB_EXPIRED
constexpr const char* kCancel =
    "UPDATE jobs SET status = 'cancelled', ended_at = ?2"
    " WHERE id = ?1 AND status IN ('queued', 'running')";
constexpr const char* kExists = "SELECT count(*) FROM jobs WHERE id = ?1";
constexpr const char* kGet = "SELECT " ROVLAB_JOB_COLUMNS ", result_json FROM jobs WHERE id = ?1";
constexpr const char* kList =
    "SELECT " ROVLAB_JOB_COLUMNS " FROM jobs"
    " WHERE (?1 IS NULL OR status = ?1) AND (?2 IS NULL OR run_id = ?2) AND (?5 IS NULL OR batch_id = ?5)"
    " ORDER BY id DESC LIMIT ?3 OFFSET ?4";
constexpr const char* kCount =
    "SELECT count(*) FROM jobs WHERE (?1 IS NULL OR status = ?1) AND (?2 IS NULL OR run_id = ?2)"
    " AND (?3 IS NULL OR batch_id = ?3)";
// a simulate job's end: done, with the run it stored
constexpr const char* kCompleteSimulation =
    "UPDATE jobs SET status = 'done', progress = 1, run_id = ?2, result_json = ?3, error = NULL,"
    " ended_at = ?4, headline_json = ?5, lease_until = NULL" ROVLAB_HELD;
#undef ROVLAB_HELD
// its run's identification, in the same batch, with the simulate job's time limit
constexpr const char* kEnqueueBatchIdentify =
    "INSERT INTO jobs (kind, run_id, origin, options_json, max_attempts, created_at, timeout_s, batch_id)"
    " SELECT 'identify', ?2, 'batch', ?3, max_attempts, ?4, timeout_s, batch_id FROM jobs WHERE id = ?1";
// cancelled while it stored its run: the run is kept, so the job names it (its row shows it);
// only the attempt that held the job at the cancel
constexpr const char* kNoteCancelledRun =
    "UPDATE jobs SET run_id = ?2 WHERE id = ?1 AND run_id IS NULL AND status = 'cancelled' AND attempts = ?3";
// the run ?2 of one attempt of simulate job ?1 (?3: batch_run_prefix, so only an attempt's run id
// matches), by its primary key
constexpr const char* kDeleteAttemptsRun =
    "DELETE FROM runs WHERE id = ?2 AND batch_id = (SELECT batch_id FROM jobs WHERE id = ?1)"
    " AND substr(id, 1, length(?3)) = ?3";
constexpr const char* kInsertBatch =
    "INSERT INTO batches (name, request_json, combinations, identify, created_at) VALUES (?1, ?2, ?3, ?4, ?5)"
    " RETURNING id";
#define ROVLAB_BATCH_COLUMNS "id, name, request_json, combinations, identify, created_at, cancelled_at"
constexpr const char* kGetBatch = "SELECT " ROVLAB_BATCH_COLUMNS " FROM batches WHERE id = ?1";
constexpr const char* kListBatches =
    "SELECT " ROVLAB_BATCH_COLUMNS " FROM batches ORDER BY id DESC LIMIT ?1 OFFSET ?2";
#undef ROVLAB_BATCH_COLUMNS
constexpr const char* kCountBatches = "SELECT count(*) FROM batches";
constexpr const char* kBatchCounts =
    "SELECT kind, status, count(*), sum(progress) FROM jobs WHERE batch_id = ?1 GROUP BY kind, status"
    " ORDER BY kind, status";
// one row per combination: the simulate job and its run's identification in the batch; their
// headlines, never the (large) result documents (migration 0007)
constexpr const char* kBatchRows =
    "SELECT s.id, s.status, s.error, s.options_json, s.run_id, s.headline_json,"
    " i.id, i.status, i.error, i.headline_json"
    " FROM jobs s LEFT JOIN jobs i ON i.run_id = s.run_id AND i.kind = 'identify' AND i.batch_id = s.batch_id"
    " WHERE s.batch_id = ?1 AND s.kind = 'simulate' ORDER BY s.id, i.id";
constexpr const char* kBatchExists = "SELECT count(*) FROM batches WHERE id = ?1";
constexpr const char* kCancelBatchJobs =
    "UPDATE jobs SET status = 'cancelled', ended_at = ?2 WHERE batch_id = ?1 AND status IN ('queued', 'running')";
constexpr const char* kMarkBatchCancelled =
    "UPDATE batches SET cancelled_at = coalesce(cancelled_at, ?2) WHERE id = ?1";
constexpr const char* kForRun =
    "SELECT " ROVLAB_JOB_COLUMNS ", result_json FROM jobs WHERE run_id = ?1 ORDER BY id";
#undef ROVLAB_JOB_COLUMNS
}  // namespace sql

namespace {
JobRecord read_job(const Stmt& s, bool with_result) {
  JobRecord j;
  j.id = s.int64(0);
  j.kind = s.text(1);
  j.run_id = s.text_or_null(2).value_or("");
  j.origin = s.text(3);
  j.options_json = s.text(4);
  j.status = s.text(5);
  j.attempts = int(s.int64(6));
  j.max_attempts = int(s.int64(7));
  j.progress = s.real(8);
  j.error = s.text_or_null(9);
  j.created_at = s.real(10);
  j.started_at = s.real_or_null(11);
  j.ended_at = s.real_or_null(12);
  if (!s.is_null(13)) j.batch_id = s.int64(13);
  j.timeout_s = s.real_or_null(14);
  j.lease_until = s.real_or_null(15);
  j.worker = s.text_or_null(16);
  if (with_result) j.result_json = s.text_or_null(17);
  return j;
}

BatchRecord read_batch(const Stmt& s) {
  BatchRecord b;
  b.id = s.int64(0);
  b.name = s.text_or_null(1);
  b.request_json = s.text(2);
  b.combinations = int(s.int64(3));
  b.identify = s.int64(4) != 0;
  b.created_at = s.real(5);
  b.cancelled_at = s.real_or_null(6);
  return b;
}

std::optional<std::int64_t> int64_or_null(const Stmt& s, int col) {
  if (s.is_null(col)) return std::nullopt;
  return s.int64(col);
}
}  // namespace

std::string batch_run_prefix(std::int64_t batch_id, std::int64_t index, std::int64_t job_id) {
  return "b" + std::to_string(batch_id) + "-" + std::to_string(index) + "-" + std::to_string(job_id) + "-";
}

std::string batch_run_id(std::int64_t batch_id, std::int64_t index, std::int64_t job_id, int attempt) {
  return batch_run_prefix(batch_id, index, job_id) + std::to_string(attempt);
}

JobStore::JobStore(const std::string& target) : db_(open_db(target)) {}

std::int64_t JobStore::enqueue(const std::string& kind, const std::string& run_id,
                               const std::string& options_json, const std::string& origin,
                               int max_attempts, double now_ms, std::optional<double> timeout_s,
                               std::optional<std::int64_t> batch_id) {
  std::lock_guard lock(mutex_);
  Stmt& s = db_->statement("job_enqueue", sql::kEnqueue);
  s.bind(1, kind)
      .bind(2, run_id.empty() ? std::optional<std::string>() : std::optional<std::string>(run_id))
      .bind(3, origin)
      .bind(4, options_json)
      .bind(5, std::int64_t(max_attempts))
      .bind(6, now_ms)
      .bind(7, timeout_s);
  (batch_id ? s.bind(8, *batch_id) : s.bind_null(8, SqlType::kInteger));
  return returned_id(s);
}

std::optional<JobRecord> JobStore::claim(double now_ms, double lease_ms, const std::string& worker) {
  std::lock_guard lock(mutex_);
  Stmt& s = db_->statement("job_claim", sql::kClaim, sql::kClaimPostgres);
  s.bind_all(now_ms, now_ms + lease_ms, worker);
  std::optional<JobRecord> out;
  if (s.step()) out = read_job(s, false);
  s.run();  // the statement runs to its end: the UPDATE is committed
  return out;
}

bool JobStore::set_progress(const Attempt& a, double progress, double lease_until) {
  std::lock_guard lock(mutex_);
  db_->statement("job_progress", sql::kProgress).bind_all(a.id, progress, lease_until).bind(9, std::int64_t(a.attempt)).run();
  return db_->changes() > 0;
}

bool JobStore::renew(const Attempt& a, double lease_until) {
  std::lock_guard lock(mutex_);
  db_->statement("job_renew", sql::kRenew).bind_all(a.id, lease_until).bind(9, std::int64_t(a.attempt)).run();
  return db_->changes() > 0;
}

bool JobStore::complete(const Attempt& a, const std::string& result_json, double now_ms,
                        const std::optional<std::string>& headline_json) {
  std::lock_guard lock(mutex_);
  db_->statement("job_complete", sql::kComplete)
      .bind_all(a.id, result_json, now_ms, headline_json)
      .bind(9, std::int64_t(a.attempt))
      .run();
  return db_->changes() > 0;
}

bool JobStore::release(const Attempt& a) {
  std::lock_guard lock(mutex_);
  db_->statement("job_release", sql::kRelease).bind(1, a.id).bind(9, std::int64_t(a.attempt)).run();
  return db_->changes() > 0;
}

int JobStore::expire_leases(double now_ms) {
  std::lock_guard lock(mutex_);
  db_->statement("job_expire", sql::kExpire)
      .bind_all(now_ms, kDefaultTimeout, kTimeLimitGrace)
      .run();
  return int(db_->changes());
}

bool JobStore::complete_simulation(const Attempt& a, const std::string& run_id, const std::string& result_json,
                                   const std::optional<std::string>& identify_options, double now_ms,
                                   const std::optional<std::string>& headline_json,
                                   const std::string& attempts_prefix) {
  std::lock_guard lock(mutex_);
  const std::int64_t id = a.id;
  Db::Transaction tx(*db_);
  db_->statement("job_complete_simulation", sql::kCompleteSimulation)
      .bind_all(id, run_id, result_json, now_ms, headline_json)
      .bind(9, std::int64_t(a.attempt))
      .run();
  if (db_->changes() == 0) {  // cancelled or taken back meanwhile: nothing queued
    db_->statement("job_note_cancelled_run", sql::kNoteCancelledRun)
        .bind(1, id)
        .bind(2, run_id)
        .bind(3, std::int64_t(a.attempt))
        .run();
    if (db_->changes() == 0 && !attempts_prefix.empty())  // taken back: never this job's run
      db_->statement("job_delete_attempts_run", sql::kDeleteAttemptsRun).bind_all(id, run_id, attempts_prefix).run();
    tx.commit();
    return false;
  }
  // the runs of the job's earlier attempts, never recorded as its run (their workers killed
  // between storing and this call): attempts 1 .. a.attempt - 1, since this attempt still held
  // the job (a later claim would have made the update above miss). One primary-key delete each;
  // a condition on the batch's runs instead read every run row of the batch at each completion
  if (!attempts_prefix.empty())
    for (int k = 1; k < a.attempt; ++k) {
      const std::string other = attempts_prefix + std::to_string(k);
      if (other == run_id) continue;
      db_->statement("job_delete_attempts_run", sql::kDeleteAttemptsRun).bind_all(id, other, attempts_prefix).run();
    }
  if (identify_options)
    db_->statement("job_enqueue_batch_identify", sql::kEnqueueBatchIdentify)
        .bind_all(id, run_id, *identify_options, now_ms)
        .run();
  tx.commit();
  return true;
}

std::string JobStore::fail_attempt(const Attempt& a, const std::string& error, bool permanent, double now_ms) {
  std::lock_guard lock(mutex_);
  Stmt& s = db_->statement("job_fail", sql::kFailAttempt);
  s.bind_all(a.id, error, std::int64_t(permanent ? 1 : 0), now_ms).bind(9, std::int64_t(a.attempt));
  std::string status;
  if (s.step()) status = s.text(0);
  s.run();
  return status;
}

CancelOutcome JobStore::cancel(std::int64_t id, double now_ms) {
  std::lock_guard lock(mutex_);
  db_->statement("job_cancel", sql::kCancel).bind(1, id).bind(2, now_ms).run();
  if (db_->changes() > 0) return CancelOutcome::kCancelled;
  Stmt& e = db_->statement("job_exists", sql::kExists);
  Released r(e);
  e.bind(1, id);
  return (e.step() && e.int64(0) > 0) ? CancelOutcome::kAlreadyEnded : CancelOutcome::kNotFound;
}

std::optional<JobRecord> JobStore::get(std::int64_t id, bool with_result) {
  std::lock_guard lock(mutex_);
  Stmt& s = db_->statement("job_get", sql::kGet);
  Released r(s);
  s.bind(1, id);
  if (!s.step()) return std::nullopt;
  return read_job(s, with_result);
}

std::vector<JobRecord> JobStore::list(const JobFilter& f, std::int64_t& total) {
  std::lock_guard lock(mutex_);
  Stmt& c = db_->statement("job_count", sql::kCount);
  c.bind(1, f.status).bind(2, f.run_id).bind(3, f.batch_id);
  total = read_count(c);
  Stmt& s = db_->statement("job_list", sql::kList);
  s.bind(1, f.status).bind(2, f.run_id).bind(3, std::int64_t(f.limit)).bind(4, std::int64_t(f.offset));
  s.bind(5, f.batch_id);
  return read_rows(s, [](const Stmt& r) { return read_job(r, false); });
}

std::vector<JobRecord> JobStore::for_run(const std::string& run_id, bool with_result) {
  std::lock_guard lock(mutex_);
  Stmt& s = db_->statement("job_for_run", sql::kForRun);
  s.bind(1, run_id);
  return read_rows(s, [&](const Stmt& r) { return read_job(r, with_result); });
}

// ---- batches ---------------------------------------------------------------------------------

std::int64_t JobStore::create_batch(const std::optional<std::string>& name, const std::string& request_json,
                                    bool identify, const std::vector<std::string>& simulate_options,
                                    std::optional<double> timeout_s, double now_ms) {
  std::lock_guard lock(mutex_);
  Db::Transaction tx(*db_);
  const std::int64_t batch = returned_id(
      db_->statement("batch_insert", sql::kInsertBatch)
          .bind_all(name, request_json, std::int64_t(simulate_options.size()), std::int64_t(identify ? 1 : 0), now_ms));
  for (const auto& options : simulate_options) {
    db_->statement("job_enqueue", sql::kEnqueue)
        .bind(1, std::string("simulate"))
        .bind_null(2, SqlType::kText)
        .bind(3, std::string("batch"))
        .bind(4, options)
        .bind(5, std::int64_t(3))
        .bind(6, now_ms)
        .bind(7, timeout_s)
        .bind(8, batch)
        .run();
  }
  tx.commit();
  return batch;
}

std::optional<BatchRecord> JobStore::get_batch(std::int64_t id) {
  std::lock_guard lock(mutex_);
  Stmt& s = db_->statement("batch_get", sql::kGetBatch);
  Released r(s);
  s.bind(1, id);
  if (!s.step()) return std::nullopt;
  return read_batch(s);
}

std::vector<BatchRecord> JobStore::list_batches(int limit, int offset, std::int64_t& total) {
  std::lock_guard lock(mutex_);
  total = read_count(db_->statement("batch_count", sql::kCountBatches));
  Stmt& s = db_->statement("batch_list", sql::kListBatches);
  s.bind(1, std::int64_t(limit)).bind(2, std::int64_t(offset));
  return read_rows(s, read_batch);
}

std::vector<BatchCount> JobStore::batch_counts(std::int64_t id) {
  std::lock_guard lock(mutex_);
  Stmt& s = db_->statement("batch_counts", sql::kBatchCounts);
  s.bind(1, id);
  return read_rows(s, [](const Stmt& r) { return BatchCount{r.text(0), r.text(1), int(r.int64(2)), r.real(3)}; });
}

std::vector<BatchRow> JobStore::batch_rows(std::int64_t id) {
  std::lock_guard lock(mutex_);
  // one statement: the simulate jobs and the identifications of the same moment
  Stmt& s = db_->statement("batch_rows", sql::kBatchRows);
  Released r(s);
  s.bind(1, id);
  std::vector<BatchRow> out;
  while (s.step()) {
    const std::int64_t sim = s.int64(0);
    if (!out.empty() && out.back().sim_job == sim) continue;  // a second identification: the first counts
    BatchRow row;
    row.sim_job = sim;
    row.sim_status = s.text(1);
    row.sim_error = s.text_or_null(2);
    row.options_json = s.text(3);
    row.run_id = s.text_or_null(4);
    row.summary_json = s.text_or_null(5);
    row.ident_job = int64_or_null(s, 6);
    row.ident_status = s.text_or_null(7);
    row.ident_error = s.text_or_null(8);
    row.ident_headline_json = s.text_or_null(9);
    out.push_back(std::move(row));
  }
  return out;
}

int JobStore::cancel_batch(std::int64_t id, double now_ms) {
  std::lock_guard lock(mutex_);
  Db::Transaction tx(*db_);
  Stmt& e = db_->statement("batch_exists", sql::kBatchExists);
  {
    Released r(e);
    e.bind(1, id);
    if (!e.step() || e.int64(0) == 0) return -1;
  }
  db_->statement("batch_cancel_jobs", sql::kCancelBatchJobs).bind(1, id).bind(2, now_ms).run();
  const int n = db_->changes();
  db_->statement("batch_mark_cancelled", sql::kMarkBatchCancelled).bind(1, id).bind(2, now_ms).run();
  tx.commit();
  return n;
}

}  // namespace rovlab::storage

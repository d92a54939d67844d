// The job queue in SQLite: all the jobs' SQL, as named, parameterised statements.
#include "rovlab/server/jobs.hpp"

#include <sqlite3.h>

namespace rovlab::storage {

namespace sql {
constexpr const char* kEnqueue =
    "INSERT INTO jobs (kind, run_id, origin, options_json, max_attempts, created_at)"
    " VALUES (?1, ?2, ?3, ?4, ?5, ?6)";
#define ROVLAB_JOB_COLUMNS                                                                     \
  "id, kind, run_id, origin, options_json, status, attempts, max_attempts, progress, error," \
  " created_at, started_at, ended_at"
// one statement: two workers (or two processes) can never claim the same job
constexpr const char* kClaim =
    "UPDATE jobs SET status = 'running', attempts = attempts + 1, progress = 0, started_at = ?1"
    " WHERE id = (SELECT id FROM jobs WHERE status = 'queued' ORDER BY id LIMIT 1)"
    " AND status = 'queued' RETURNING " ROVLAB_JOB_COLUMNS;
constexpr const char* kProgress =
    "UPDATE jobs SET progress = ?2 WHERE id = ?1 AND status = 'running'";
constexpr const char* kComplete =
    "UPDATE jobs SET status = 'done', progress = 1, result_json = ?2, error = NULL, ended_at = ?3"
    " WHERE id = ?1 AND status = 'running'";
constexpr const char* kFailAttempt =
    "UPDATE jobs SET error = ?2,"
    " status = CASE WHEN ?3 OR attempts >= max_attempts THEN 'failed' ELSE 'queued' END,"
    " ended_at = CASE WHEN ?3 OR attempts >= max_attempts THEN ?4 ELSE NULL END, progress = 0"
    " WHERE id = ?1 AND status = 'running' RETURNING status";
constexpr const char* kRequeue =
    "UPDATE jobs SET status = 'queued', progress = 0 WHERE status = 'running'";
constexpr const char* kCancel =
    "UPDATE jobs SET status = 'cancelled', ended_at = ?2"
    " WHERE id = ?1 AND status IN ('queued', 'running')";
constexpr const char* kExists = "SELECT count(*) FROM jobs WHERE id = ?1";
constexpr const char* kGet = "SELECT " ROVLAB_JOB_COLUMNS ", result_json FROM jobs WHERE id = ?1";
constexpr const char* kList =
    "SELECT " ROVLAB_JOB_COLUMNS " FROM jobs"
    " WHERE (?1 IS NULL OR status = ?1) AND (?2 IS NULL OR run_id = ?2)"
    " ORDER BY id DESC LIMIT ?3 OFFSET ?4";
constexpr const char* kCount =
    "SELECT count(*) FROM jobs WHERE (?1 IS NULL OR status = ?1) AND (?2 IS NULL OR run_id = ?2)";
constexpr const char* kForRun =
    "SELECT " ROVLAB_JOB_COLUMNS ", result_json FROM jobs WHERE run_id = ?1 ORDER BY id";
#undef ROVLAB_JOB_COLUMNS
}  // namespace sql

namespace {
JobRecord read_job(const Stmt& s, bool with_result) {
  JobRecord j;
  j.id = s.int64(0);
  j.kind = s.text(1);
  j.run_id = s.text(2);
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
  if (with_result) j.result_json = s.text_or_null(13);
  return j;
}
}  // namespace

JobStore::JobStore(const std::string& path) : db_(path) {}

std::int64_t JobStore::enqueue(const std::string& kind, const std::string& run_id,
                               const std::string& options_json, const std::string& origin,
                               int max_attempts, double now_ms) {
  std::lock_guard lock(mutex_);
  db_.statement("job_enqueue", sql::kEnqueue)
      .bind(1, kind)
      .bind(2, run_id)
      .bind(3, origin)
      .bind(4, options_json)
      .bind(5, std::int64_t(max_attempts))
      .bind(6, now_ms)
      .run();
  return sqlite3_last_insert_rowid(db_.handle());
}

std::optional<JobRecord> JobStore::claim(double now_ms) {
  std::lock_guard lock(mutex_);
  Stmt& s = db_.statement("job_claim", sql::kClaim);
  s.bind(1, now_ms);
  std::optional<JobRecord> out;
  if (s.step()) out = read_job(s, false);
  s.run();  // the statement runs to its end: the UPDATE is committed
  return out;
}

bool JobStore::set_progress(std::int64_t id, double progress) {
  std::lock_guard lock(mutex_);
  db_.statement("job_progress", sql::kProgress).bind(1, id).bind(2, progress).run();
  return sqlite3_changes(db_.handle()) > 0;
}

bool JobStore::complete(std::int64_t id, const std::string& result_json, double now_ms) {
  std::lock_guard lock(mutex_);
  db_.statement("job_complete", sql::kComplete).bind(1, id).bind(2, result_json).bind(3, now_ms).run();
  return sqlite3_changes(db_.handle()) > 0;
}

std::string JobStore::fail_attempt(std::int64_t id, const std::string& error, bool permanent, double now_ms) {
  std::lock_guard lock(mutex_);
  Stmt& s = db_.statement("job_fail", sql::kFailAttempt);
  s.bind(1, id).bind(2, error).bind(3, std::int64_t(permanent ? 1 : 0)).bind(4, now_ms);
  std::string status;
  if (s.step()) status = s.text(0);
  s.run();
  return status;
}

int JobStore::requeue_running() {
  std::lock_guard lock(mutex_);
  db_.statement("job_requeue", sql::kRequeue).run();
  return sqlite3_changes(db_.handle());
}

CancelOutcome JobStore::cancel(std::int64_t id, double now_ms) {
  std::lock_guard lock(mutex_);
  db_.statement("job_cancel", sql::kCancel).bind(1, id).bind(2, now_ms).run();
  if (sqlite3_changes(db_.handle()) > 0) return CancelOutcome::kCancelled;
  Stmt& e = db_.statement("job_exists", sql::kExists);
  Released r(e);
  e.bind(1, id);
  return (e.step() && e.int64(0) > 0) ? CancelOutcome::kAlreadyEnded : CancelOutcome::kNotFound;
}

std::optional<JobRecord> JobStore::get(std::int64_t id, bool with_result) {
  std::lock_guard lock(mutex_);
  Stmt& s = db_.statement("job_get", sql::kGet);
  Released r(s);
  s.bind(1, id);
  if (!s.step()) return std::nullopt;
  return read_job(s, with_result);
}

std::vector<JobRecord> JobStore::list(const JobFilter& f, std::int64_t& total) {
  std::lock_guard lock(mutex_);
  Stmt& c = db_.statement("job_count", sql::kCount);
  Released rc(c);
  c.bind(1, f.status).bind(2, f.run_id);
  total = c.step() ? c.int64(0) : 0;
  Stmt& s = db_.statement("job_list", sql::kList);
  Released rs(s);
  s.bind(1, f.status).bind(2, f.run_id).bind(3, std::int64_t(f.limit)).bind(4, std::int64_t(f.offset));
  std::vector<JobRecord> out;
  while (s.step()) out.push_back(read_job(s, false));
  return out;
}

std::vector<JobRecord> JobStore::for_run(const std::string& run_id, bool with_result) {
  std::lock_guard lock(mutex_);
  Stmt& s = db_.statement("job_for_run", sql::kForRun);
  Released r(s);
  s.bind(1, run_id);
  std::vector<JobRecord> out;
  while (s.step()) out.push_back(read_job(s, with_result));
  return out;
}

}  // namespace rovlab::storage

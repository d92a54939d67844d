// Withdrawal and deletion, audited (rovlab/storage/data_rights.hpp; migration 0012). Each is
// one transaction: the deletes and the audit entry commit together or not at all.
#include <set>

#include "rovlab/io/json_parse.hpp"
#include "rovlab/storage/data_rights.hpp"
#include "rovlab/storage/experiments.hpp"

namespace rovlab::storage {

namespace sql {
constexpr const char* kParticipantRow =
    "SELECT id, state FROM participants WHERE experiment_id = ?1 AND code = ?2";
constexpr const char* kExperimentExists = "SELECT count(*) FROM experiments WHERE id = ?1";
// the runs of one participant's trials: matched by experiment and code, so a free run that
// carries the same code (POST /api/sessions with "participant") is never one of them
constexpr const char* kParticipantRuns =
    "SELECT id, status FROM runs WHERE experiment_id = ?1 AND participant = ?2 ORDER BY created_at, id";
constexpr const char* kExperimentRuns =
    "SELECT id, status FROM runs WHERE experiment_id = ?1 ORDER BY created_at, id";
constexpr const char* kRun = "SELECT id, status, experiment_id, participant FROM runs WHERE id = ?1";
constexpr const char* kExperimentParticipants =
    "SELECT id, code FROM participants WHERE experiment_id = ?1 ORDER BY id";
constexpr const char* kSampleCount =
    "SELECT CAST(coalesce(sum(count), 0) AS bigint) FROM run_samples WHERE run_id = ?1";
constexpr const char* kDeleteSamples = "DELETE FROM run_samples WHERE run_id = ?1";
constexpr const char* kDeleteInputs = "DELETE FROM run_inputs WHERE run_id = ?1";
constexpr const char* kDeleteJobs = "DELETE FROM jobs WHERE run_id = ?1";
constexpr const char* kDeleteValidity = "DELETE FROM trial_validity WHERE run_id = ?1";
constexpr const char* kDeleteRun = "DELETE FROM runs WHERE id = ?1";
constexpr const char* kDeleteAnswers = "DELETE FROM questionnaire_answers WHERE participant_id = ?1";
constexpr const char* kDeleteConsent = "DELETE FROM consent_records WHERE participant_id = ?1";
constexpr const char* kDeleteComprehension = "DELETE FROM comprehension_attempts WHERE participant_id = ?1";
constexpr const char* kDeleteParticipant = "DELETE FROM participants WHERE id = ?1";
constexpr const char* kDeleteExperiment = "DELETE FROM experiments WHERE id = ?1";
// the tombstone: code and external id kept (the id cannot enrol again), the credential replaced
// by a secret nobody holds, what the page posted cleared
constexpr const char* kWithdraw =
    "UPDATE participants SET state = 'withdrawn', withdrawn_at = ?2, access_code = ?3, selector = ?4,"
    " params_json = '{}', prechecks_json = NULL WHERE id = ?1";
constexpr const char* kInsertAudit =
    "INSERT INTO audit_log (at, action, \"by\", experiment_id, participant, run_ids_json, counts_json)"
    " VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7) RETURNING id";
constexpr const char* kListAudit =
    "SELECT id, at, action, \"by\", experiment_id, participant, run_ids_json, counts_json FROM audit_log"
    " ORDER BY at DESC, id DESC LIMIT ?1 OFFSET ?2";
constexpr const char* kCountAudit = "SELECT count(*) FROM audit_log";
}  // namespace sql

namespace {

struct RunRow {
  std::string id, status;
};

std::vector<RunRow> run_rows(Stmt& s) {
  return read_rows(s, [](const Stmt& r) { return RunRow{r.text(0), r.text(1)}; });
}

// the first running run among them, if any
std::optional<std::string> live_among(const std::vector<RunRow>& runs) {
  for (const auto& r : runs)
    if (r.status == "running") return r.id;
  return std::nullopt;
}

// the counts every entry carries, zero until something is removed
nlohmann::json zero_counts(std::initializer_list<const char*> keys) {
  nlohmann::json c = nlohmann::json::object();
  for (const char* k : keys) c[k] = 0;
  return c;
}

void add(nlohmann::json& counts, const char* key, std::int64_t n) {
  counts[key] = counts.value(key, std::int64_t(0)) + n;
}

// one run and everything that hangs on it
void remove_run(Db& db, const std::string& id, AuditEntry& e) {
  add(e.counts, "samples", read_count(db.statement("dr_sample_count", sql::kSampleCount).bind(1, id)));
  db.statement("dr_delete_samples", sql::kDeleteSamples).bind(1, id).run();
  db.statement("dr_delete_inputs", sql::kDeleteInputs).bind(1, id).run();
  add(e.counts, "inputs", db.changes());
  db.statement("dr_delete_jobs", sql::kDeleteJobs).bind(1, id).run();
  add(e.counts, "jobs", db.changes());
  db.statement("dr_delete_validity", sql::kDeleteValidity).bind(1, id).run();
  db.statement("dr_delete_run", sql::kDeleteRun).bind(1, id).run();
  add(e.counts, "runs", db.changes());
  e.run_ids.push_back(id);
}

// the participant's own rows besides runs (by their row id: never another participant's)
void remove_participant_rows(Db& db, std::int64_t row_id, AuditEntry& e) {
  db.statement("dr_delete_answers", sql::kDeleteAnswers).bind(1, row_id).run();
  add(e.counts, "answers", db.changes());
  db.statement("dr_delete_consent", sql::kDeleteConsent).bind(1, row_id).run();
  add(e.counts, "consent", db.changes());
  db.statement("dr_delete_comprehension", sql::kDeleteComprehension).bind(1, row_id).run();
  add(e.counts, "comprehension", db.changes());
}

void write_audit(Db& db, AuditEntry& e) {
  nlohmann::json ids = e.run_ids;
  e.id = returned_id(db.statement("dr_insert_audit", sql::kInsertAudit)
                         .bind_all(e.at, e.action, e.by, e.experiment_id, e.participant, ids.dump(), e.counts.dump()));
}

struct ParticipantRow {
  std::int64_t id = 0;
  std::string state;
};

std::optional<ParticipantRow> participant_row(Db& db, const std::string& experiment_id, const std::string& code) {
  Stmt& s = db.statement("dr_participant_row", sql::kParticipantRow).bind_all(experiment_id, code);
  Released r(s);
  if (!s.step()) return std::nullopt;
  return ParticipantRow{s.int64(0), s.text(1)};
}

// a participant's deletion up to (not including) what happens to their row
DeleteOutcome remove_participant_data(Db& db, const std::string& experiment_id, const std::string& code,
                                      std::int64_t row_id, AuditEntry& e) {
  DeleteOutcome out;
  const auto runs = run_rows(db.statement("dr_participant_runs", sql::kParticipantRuns).bind_all(experiment_id, code));
  if (const auto live = live_among(runs)) {
    out.status = DeleteStatus::kRunLive;
    out.live_run = *live;
    return out;
  }
  for (const auto& r : runs) remove_run(db, r.id, e);
  remove_participant_rows(db, row_id, e);
  out.status = DeleteStatus::kDone;
  return out;
}

}  // namespace

DataStore::DataStore(const std::string& target) : db_(open_db(target)) {}

DeleteOutcome DataStore::withdraw(const std::string& experiment_id, const std::string& code,
                                  const std::string& fresh_access_code, double now_ms) {
  std::lock_guard lock(mutex_);
  Db::Transaction tx(*db_);
  DeleteOutcome out;
  const auto p = participant_row(*db_, experiment_id, code);
  if (!p || p->state == "withdrawn") return out;  // kNotFound; rolled back (nothing was written)
  AuditEntry e{0, now_ms, "withdraw", "participant", experiment_id, code, {},
               zero_counts({"runs", "samples", "inputs", "jobs", "answers", "consent", "comprehension"})};
  out = remove_participant_data(*db_, experiment_id, code, p->id, e);
  if (out.status != DeleteStatus::kDone) return out;
  db_->statement("dr_withdraw", sql::kWithdraw)
      .bind_all(p->id, now_ms, fresh_access_code, fresh_access_code.substr(0, kSelectorLength))
      .run();
  write_audit(*db_, e);
  tx.commit();
  out.entry = std::move(e);
  return out;
}

DeleteOutcome DataStore::delete_participant(const std::string& experiment_id, const std::string& code, double now_ms) {
  std::lock_guard lock(mutex_);
  Db::Transaction tx(*db_);
  DeleteOutcome out;
  const auto p = participant_row(*db_, experiment_id, code);
  if (!p) return out;
  if (p->state == "withdrawn") {
    out.status = DeleteStatus::kWithdrawn;
    return out;
  }
  AuditEntry e{0, now_ms, "delete_participant", "admin", experiment_id, code, {},
               zero_counts({"runs", "samples", "inputs", "jobs", "answers", "consent", "comprehension", "participants"})};
  out = remove_participant_data(*db_, experiment_id, code, p->id, e);
  if (out.status != DeleteStatus::kDone) return out;
  db_->statement("dr_delete_participant", sql::kDeleteParticipant).bind(1, p->id).run();
  add(e.counts, "participants", db_->changes());
  write_audit(*db_, e);
  tx.commit();
  out.entry = std::move(e);
  return out;
}

DeleteOutcome DataStore::delete_run(const std::string& run_id, double now_ms) {
  std::lock_guard lock(mutex_);
  Db::Transaction tx(*db_);
  DeleteOutcome out;
  std::optional<std::string> experiment, participant;
  {
    Stmt& s = db_->statement("dr_run", sql::kRun).bind(1, run_id);
    Released r(s);
    if (!s.step()) return out;
    if (s.text(1) == "running") {
      out.status = DeleteStatus::kRunLive;
      out.live_run = run_id;
      return out;
    }
    experiment = s.text_or_null(2);
    participant = s.text_or_null(3);
  }
  AuditEntry e{0, now_ms, "delete_run", "admin", experiment, participant, {},
               zero_counts({"runs", "samples", "inputs", "jobs"})};
  remove_run(*db_, run_id, e);
  write_audit(*db_, e);
  tx.commit();
  out.status = DeleteStatus::kDone;
  out.entry = std::move(e);
  return out;
}

DeleteOutcome DataStore::delete_experiment(const std::string& experiment_id, double now_ms) {
  std::lock_guard lock(mutex_);
  Db::Transaction tx(*db_);
  DeleteOutcome out;
  if (read_count(db_->statement("dr_experiment_exists", sql::kExperimentExists).bind(1, experiment_id)) == 0)
    return out;
  // every run of its trials (runs.experiment_id has no cascade: they go before the experiment)
  const auto runs = run_rows(db_->statement("dr_experiment_runs", sql::kExperimentRuns).bind(1, experiment_id));
  if (const auto live = live_among(runs)) {
    out.status = DeleteStatus::kRunLive;
    out.live_run = *live;
    return out;
  }
  AuditEntry e{0, now_ms, "delete_experiment", "admin", experiment_id, std::nullopt, {},
               zero_counts({"runs", "samples", "inputs", "jobs", "answers", "consent", "comprehension", "participants",
                            "experiments"})};
  for (const auto& r : runs) remove_run(*db_, r.id, e);
  Stmt& ps = db_->statement("dr_experiment_participants", sql::kExperimentParticipants).bind(1, experiment_id);
  const auto people = read_rows(ps, [](const Stmt& r) { return r.int64(0); });
  for (const std::int64_t row : people) {
    remove_participant_rows(*db_, row, e);
    db_->statement("dr_delete_participant", sql::kDeleteParticipant).bind(1, row).run();
    add(e.counts, "participants", db_->changes());
  }
  db_->statement("dr_delete_experiment", sql::kDeleteExperiment).bind(1, experiment_id).run();
  add(e.counts, "experiments", db_->changes());
  write_audit(*db_, e);
  tx.commit();
  out.status = DeleteStatus::kDone;
  out.entry = std::move(e);
  return out;
}

std::vector<AuditEntry> DataStore::audit(int limit, int offset, std::int64_t& total) {
  std::lock_guard lock(mutex_);
  total = read_count(db_->statement("dr_count_audit", sql::kCountAudit));
  Stmt& s = db_->statement("dr_list_audit", sql::kListAudit).bind(1, std::int64_t(limit)).bind(2, std::int64_t(offset));
  return read_rows(s, [](const Stmt& r) {
    AuditEntry e;
    e.id = r.int64(0);
    e.at = r.real(1);
    e.action = r.text(2);
    e.by = r.text(3);
    e.experiment_id = r.text_or_null(4);
    e.participant = r.text_or_null(5);
    const nlohmann::json ids = io::parse_json_or_discarded(r.text(6));
    if (ids.is_array())
      for (const auto& i : ids)
        if (i.is_string()) e.run_ids.push_back(i.get<std::string>());
    const nlohmann::json counts = io::parse_json_or_discarded(r.text(7));
    if (counts.is_object()) e.counts = counts;
    return e;
  });
}

}  // namespace rovlab::storage

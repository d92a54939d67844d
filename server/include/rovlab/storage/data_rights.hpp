// Data rights (issue 15; docs/EXPERIMENTS.md "Data rights and export"): a participant's
// withdrawal, the experimenter's deletion of a participant, a run or an experiment, each
// audited in audit_log (migration 0012), and the reads of an experiment's export.
//
// Every deletion is one transaction in both dialects: the rows it removes (runs and their
// samples, inputs, jobs and validity; the participant's consent, answers and comprehension
// attempts; the participant or the experiment) and its audit entry commit together or not at
// all. A deletion touches only the rows of its participant (runs matched by experiment and code,
// answers by the participant's row id), never another's, and never a free run that happens to
// carry the same code. A run still `running` (a live session records it) stops the deletion
// before anything is removed (kRunLive).
//
// The audit entry says what was removed (the action, who did it, the experiment, the
// participant's code, the run ids and how many rows of each kind), never the removed data.
#pragma once

#include <cstdint>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "rovlab/core/simulation.hpp"
#include "rovlab/storage/storage.hpp"

namespace rovlab::storage {

struct AuditEntry {
  std::int64_t id = 0;
  double at = 0;                         // [Unix ms]
  std::string action;                    // withdraw | delete_participant | delete_run | delete_experiment
  std::string by;                        // participant | admin
  std::optional<std::string> experiment_id, participant;
  std::vector<std::string> run_ids;
  nlohmann::json counts = nlohmann::json::object();  // {"runs": n, "samples": n, ...}
};

enum class DeleteStatus {
  kDone,      // removed and audited
  kNotFound,  // no such participant, run or experiment (nothing changed)
  kRunLive,   // a run it would remove is still running (nothing changed): live_run names it
  kWithdrawn, // the participant withdrew: their data are gone, their tombstone stays (nothing changed)
};

struct DeleteOutcome {
  DeleteStatus status = DeleteStatus::kNotFound;
  std::string live_run;  // kRunLive: the running run
  AuditEntry entry;      // kDone: the audit entry written
};

// One read-write connection for the deletions and the audit log, serialised by a mutex.
class DataStore {
 public:
  explicit DataStore(const std::string& target);  // the database must be migrated already

  // the participant's own withdrawal: their runs (samples, inputs, jobs, validity), consent,
  // answers and comprehension attempts deleted; their row kept as a tombstone (state
  // 'withdrawn', withdrawn_at, code and external id kept, so that the id cannot enrol again)
  // with access code and selector overwritten by fresh_access_code (a new CSPRNG secret nobody
  // holds) and params_json / prechecks_json cleared. Audited by 'participant'.
  DeleteOutcome withdraw(const std::string& experiment_id, const std::string& code,
                         const std::string& fresh_access_code, double now_ms);
  // the experimenter's: everything of the participant, their row included. Audited by 'admin'.
  // A participant who withdrew is kWithdrawn: their tombstone is what keeps their platform id
  // from enrolling again, so it is not the experimenter's to remove (deleting the experiment
  // removes it with everything else).
  DeleteOutcome delete_participant(const std::string& experiment_id, const std::string& code, double now_ms);
  // one run with its samples, inputs, jobs and validity
  DeleteOutcome delete_run(const std::string& run_id, double now_ms);
  // the experiment, its participants and everything of theirs, and every run of its trials
  DeleteOutcome delete_experiment(const std::string& experiment_id, double now_ms);

  // newest first; total is the count without limit/offset
  std::vector<AuditEntry> audit(int limit, int offset, std::int64_t& total);

 private:
  std::mutex mutex_;
  std::unique_ptr<Db> db_;
};

// ---- the export's reads ------------------------------------------------------------------------

struct ExportExperiment {
  std::string id, name, trials_json, study_json, consent_version;
};

struct ExportParticipant {
  std::int64_t row_id = 0;
  std::string code, source, state, params_json, order_json;
  std::optional<std::string> external_id, prechecks_json;
  std::optional<std::int64_t> order_seed, latin_row;
  double created_at = 0;
};

struct ExportRun {
  RunHeader header;
  std::string scenario_json;
  // trial_validity (migration 0011), when it was computed
  std::optional<std::int64_t> valid;
  std::optional<std::string> invalid_reason;
  std::optional<double> sim_seconds, input_activity;
};

struct ExportJob {
  std::int64_t id = 0;
  std::string run_id, kind, status, options_json;
  std::optional<std::string> result_json;
};

struct ExportAnswer {
  std::string participant;  // code
  std::string questionnaire;
  std::optional<std::int64_t> trial_index;
  std::string answers_json, scores_json;
  double at = 0;
};

struct ExportConsent {
  std::string participant;
  double at = 0;
  std::string version, text_sha256;
};

struct ExportComprehension {
  std::string participant;
  std::int64_t answer = 0, correct = 0;
  double at = 0;
};

// A read connection of its own holding one snapshot from open() to its destruction, so that
// every file of one export is of the same moment. Withdrawn participants are left out (their
// data are deleted; their tombstone rows are not data of the study).
class ExportReader {
 public:
  explicit ExportReader(const std::string& target);
  ~ExportReader();
  ExportReader(const ExportReader&) = delete;
  ExportReader& operator=(const ExportReader&) = delete;

  // begins the snapshot; none when there is no such experiment
  std::optional<ExportExperiment> open(const std::string& experiment_id);
  std::vector<ExportParticipant> participants();
  // the runs of the experiment's trials by its exported participants, oldest first
  std::vector<ExportRun> runs();
  // the jobs of those runs, by run then id
  std::vector<ExportJob> jobs();
  std::vector<ExportAnswer> answers();
  std::vector<ExportConsent> consent();
  std::vector<ExportComprehension> comprehension();
  // one run's samples (its chunks joined; DamagedRun when they do not) and inputs
  std::vector<Sample> samples(const std::string& run_id);
  std::vector<InputRecord> inputs(const std::string& run_id);

 private:
  std::unique_ptr<Db> db_;
  std::string experiment_id_;
  bool open_ = false;
};

}  // namespace rovlab::storage

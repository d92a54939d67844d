// Experiments (a named protocol: an ordered list of trials that participants run with their own
// access code) and their report (the paper's Tables 1-3, per participant and over participants).
//
// ExperimentStore is the only place the experiments' SQL lives (server/src/storage/
// experiments.cpp), behind a narrow interface like Storage and JobStore, so a deployment can move
// it to PostgreSQL without touching the routes. The report (server/src/experiments/report.cpp) is
// a pure function of the runs and their identification results: no SQL, no sockets.
#pragma once

#include <cstdint>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "rovlab/server/storage.hpp"

namespace rovlab::storage {

// one trial of an experiment's protocol, resolved when the experiment was created
struct ExperimentTrial {
  int index = 0;               // 0-based position in the protocol
  std::string label;           // the experimenter's name for it ("" if none was given)
  std::string scenario_name;
  std::string camera;          // "inboard" | "external"
  double duration = 0;         // [s]
  nlohmann::json scenario;     // scenario_to_json of what the trial runs (camera, duration applied)
};

struct ExperimentRecord {
  std::string id, name, instructions, consent;
  double break_seconds = 30;   // the pause the participant's page offers between trials [s]
  double created_at = 0;       // [Unix ms]
  std::vector<ExperimentTrial> trials;
  std::int64_t participants = 0;  // how many have joined (filled in by reads)
};

struct ParticipantRecord {
  std::string experiment_id;
  std::string code;            // the experimenter's name for them ("P01"), unique per experiment
  std::string access_code;     // the participant's credential (a CSPRNG secret)
  double created_at = 0;       // [Unix ms]
};

// a run of an experiment's trial, as its trial's status is computed from it
struct TrialRun {
  std::string participant;     // the participant's code
  std::int64_t trial_index = 0;
  std::string run_id, status, camera;
  double created_at = 0;       // [Unix ms]
};

enum class AddParticipant { kAdded, kDuplicateCode, kNoExperiment };

// the length of an access code's selector: the part looked up by SQL (see 0003_experiments.sql)
inline constexpr std::size_t kSelectorLength = 16;

// One read-write connection for the experiments, serialised by a mutex: its writes are rare,
// single short statements (WAL, busy timeout), so they never hold up the run writer for long.
class ExperimentStore {
 public:
  explicit ExperimentStore(const std::string& path);  // the database must be migrated already

  void create(const ExperimentRecord& e);
  // newest first; total is the count without limit/offset
  std::vector<ExperimentRecord> list(int limit, int offset, std::int64_t& total);
  std::optional<ExperimentRecord> get(const std::string& id);

  AddParticipant add_participant(const ParticipantRecord& p);
  // in the order they joined; access codes left empty (lists never carry them)
  std::vector<ParticipantRecord> participants(const std::string& experiment_id);
  // one participant, access code included (the admin hands a lost link out again)
  std::optional<ParticipantRecord> participant(const std::string& experiment_id, const std::string& code);
  // the participants whose access code starts with this selector (kSelectorLength characters),
  // access codes included: the caller compares the whole code in constant time
  std::vector<ParticipantRecord> candidates(const std::string& selector);

  // the runs of an experiment's trials (of one participant, if given), oldest first
  std::vector<TrialRun> trial_runs(const std::string& experiment_id,
                                   const std::optional<std::string>& participant = std::nullopt);

 private:
  std::mutex mutex_;
  Db db_;
};

// ---- trial status --------------------------------------------------------------------------

struct TrialState {
  int index = 0;
  // pending (no run yet) | running | completed | aborted | interrupted | failed
  std::string status = "pending";
  std::optional<std::string> run_id;  // the run the status is of
};

// each trial's status from its runs (of one participant): completed if any run completed (the
// latest completed one), else the status of the latest run, else pending
std::vector<TrialState> trial_states(std::size_t n_trials, const std::vector<TrialRun>& runs);
// the first trial not completed; none when all are
std::optional<int> next_trial(const std::vector<TrialState>& states);

// experiment <-> the JSON kept in experiments.trials_json
nlohmann::json trials_to_json(const std::vector<ExperimentTrial>& trials);
std::vector<ExperimentTrial> trials_from_json(const nlohmann::json& j);

}  // namespace rovlab::storage

namespace rovlab::experiments {

// one identification job of a run, as the report reads it
struct ReportJob {
  std::string domain;                     // "time" | "frequency" (the job's method)
  std::string status;                     // queued | running | done | failed | cancelled
  std::int64_t id = 0;                    // newer jobs have larger ids
  nlohmann::json result;                  // the ident_json document when done, else null
};

struct ReportRun {
  std::string participant;                // the participant's code
  std::string camera;                     // "inboard" | "external"
  std::int64_t trial_index = 0;
  std::string run_id, status;             // only completed runs enter the tables
  std::vector<ReportJob> jobs;
};

// The experiment's report (docs/EXPERIMENTS.md): {"participants": [{"code", "table1",
// "table2", "table3", "jobs", "runs_completed"}], "overall": {"table1", "table2", "table3"},
// "pending_jobs", "failed_jobs"}. `cameras` gives the cameras (and their order) the tables have
// rows for; `participants` the codes (and their order). Per participant, a row is the mean over
// that participant's completed runs with a done job of the row's domain; over participants, the
// mean of the participants' values with their sample standard deviation ("*_sd") and a
// Student-t 95% interval of the mean ("*_ci95"), null with fewer than two.
nlohmann::json report(const std::vector<std::string>& cameras, const std::vector<std::string>& participants,
                      const std::vector<ReportRun>& runs);

// the report as CSV, one value a line: table, participant ("overall" for the overall rows),
// camera, domain, mode, quantity, value, sd, ci95_lo, ci95_hi, unit, runs, participants
std::string report_csv(const nlohmann::json& report);

// the two-sided 95% quantile of Student's t with df degrees of freedom (df >= 1)
double t975(int df);

}  // namespace rovlab::experiments

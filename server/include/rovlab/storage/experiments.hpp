// Experiments (a named protocol: an ordered list of trials that participants run with their own
// access code) and their report (the paper's Tables 1-3, per participant and over participants).
//
// ExperimentStore is the only place the experiments' SQL lives (server/src/storage/
// experiments.cpp), behind a narrow interface like Storage and JobStore, so a deployment can move
// it to PostgreSQL without touching the routes. The rules over these records (trial order, the
// report) are in the app layer: rovlab/app/trials.hpp, rovlab/app/report.hpp.
#pragma once

#include <cstdint>
#include <functional>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "rovlab/storage/storage.hpp"

namespace rovlab::storage {

// one trial of an experiment's protocol, resolved when the experiment was created
struct ExperimentTrial {
  int index = 0;               // 0-based position in the protocol
  std::string label;           // the experimenter's name for it ("" if none was given)
  std::string scenario_name;
  std::string camera;          // "inboard" | "external"
  double duration = 0;         // [s]
  bool practice = false;       // a practice trial: first in every order, not identified, not in the report
  nlohmann::json scenario;     // io::scenario_to_json of what the trial runs (camera, duration applied)
};

struct ExperimentRecord {
  std::string id, name, instructions, consent;
  double break_seconds = 30;   // the pause the participant's page offers between trials [s]
  double created_at = 0;       // [Unix ms]
  std::vector<ExperimentTrial> trials;
  std::int64_t participants = 0;  // how many have joined (filled in by reads)
  std::string consent_version = "1";  // the consent text's version (0011)
  // the normalised study block (app::parse_study; 0011's study_json); null: none (the experiment
  // behaves as before online studies: personal links, protocol order, no gates)
  nlohmann::json study;
};

struct ConsentRecord {
  double at = 0;               // [Unix ms]
  std::string version, text_sha256;
};

struct ParticipantRecord {
  ParticipantRecord() = default;
  ParticipantRecord(std::string experiment, std::string participant_code, std::string access, double created)
      : experiment_id(std::move(experiment)),
        code(std::move(participant_code)),
        access_code(std::move(access)),
        created_at(created) {}
  std::string experiment_id;
  std::string code;            // the experimenter's name for them ("P01"), unique per experiment
  std::string access_code;     // the participant's credential (a CSPRNG secret)
  double created_at = 0;       // [Unix ms]
  // online studies (0011)
  std::int64_t id = 0;                     // the row's id (consent, answers, attempts refer to it)
  std::string source = "personal";         // personal | public
  std::optional<std::string> external_id;  // the recruitment platform's id (public)
  nlohmann::json params = nlohmann::json::object();  // the extra URL parameters {name: value}
  std::string state = "enrolled";          // enrolled | screened_out | consented | in_progress | completed | withdrawn
  std::vector<int> order;                  // protocol indices in this participant's order; empty: protocol order
  std::optional<std::int64_t> order_seed;  // random order
  std::optional<std::int64_t> latin_row;   // latin_square order
  nlohmann::json prechecks;                // null or what the page posted (and the server's judgement)
  std::optional<double> withdrawn_at;      // [Unix ms]
  std::optional<ConsentRecord> consent;    // filled in by reads
};

// one questionnaire answered
struct AnswerRecord {
  std::int64_t id = 0;
  std::string participant;                 // the participant's code (experiment reads)
  std::string questionnaire;
  std::optional<std::int64_t> trial_index; // none for before_trials / after_trials
  nlohmann::json answers, scores;
  double at = 0;                           // [Unix ms]
};

// a completed trial run's validity (0011's trial_validity)
struct ValidityRecord {
  std::string run_id;
  bool valid = true;
  std::optional<std::string> reason;       // too_short | inactive
  double sim_seconds = 0, input_activity = 0;
};

// the outcome of a public enrolment
enum class Enrol { kAdded, kRejoined, kClosed, kFull, kWithdrawn, kNoExperiment };

// a run of an experiment's trial, as its trial's status is computed from it
struct TrialRun {
  std::string participant;     // the participant's code
  std::int64_t trial_index = 0;
  std::string run_id, status, camera;
  double created_at = 0;       // [Unix ms]
};

enum class AddParticipant { kAdded, kDuplicateCode, kNoExperiment };

// the length of an access code's selector: the part looked up by SQL (see 0004_experiments.sql)
inline constexpr std::size_t kSelectorLength = 16;

// One read-write connection for the experiments, serialised by a mutex: its writes are rare,
// single short statements (WAL, busy timeout), so they never hold up the run writer for long.
class ExperimentStore {
 public:
  explicit ExperimentStore(const std::string& target);  // the database must be migrated already

  void create(const ExperimentRecord& e);
  // newest first; total is the count without limit/offset
  std::vector<ExperimentRecord> list(int limit, int offset, std::int64_t& total);
  std::optional<ExperimentRecord> get(const std::string& id);

  // `assign` (if given) fills in the new participant's order from how many participants the
  // experiment has already, under the store's lock (the Latin square's row)
  AddParticipant add_participant(ParticipantRecord& p,
                                 const std::function<void(ParticipantRecord&, std::int64_t)>& assign);
  AddParticipant add_participant(const ParticipantRecord& p) {
    ParticipantRecord copy = p;
    return add_participant(copy, {});
  }
  // a participant by the public link: the same external id again is the same participant
  // (kRejoined, p filled in from the row), else a new one coded S0001, S0002, ... unless closed or
  // the quota of public participants is reached; a withdrawn id may not come back
  Enrol enrol(ParticipantRecord& p, bool open, std::optional<std::int64_t> quota,
              const std::function<void(ParticipantRecord&, std::int64_t)>& assign);
  void set_study(const std::string& experiment_id, const nlohmann::json& study);
  void set_state(std::int64_t participant_id, const std::string& state);
  void set_prechecks(std::int64_t participant_id, const nlohmann::json& prechecks, const std::string& state);
  // the consent record; false when one was recorded already (it stays)
  bool add_consent(std::int64_t participant_id, const ConsentRecord& c);
  // the answer's id; none when that questionnaire (and trial) was answered already
  std::optional<std::int64_t> add_answer(std::int64_t participant_id, const AnswerRecord& a);
  std::vector<AnswerRecord> answers(std::int64_t participant_id);
  std::vector<AnswerRecord> experiment_answers(const std::string& experiment_id);
  // records an attempt; the number of attempts so far
  std::int64_t add_comprehension(std::int64_t participant_id, int answer, bool correct, double at);
  // none: never tried; else whether some attempt was right
  std::optional<bool> comprehension_passed(std::int64_t participant_id);
  // the validity of runs already judged (of the experiment's runs)
  std::vector<ValidityRecord> validity(const std::string& experiment_id);
  void set_validity(const ValidityRecord& v);  // once per run: a second one is ignored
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
  std::unique_ptr<Db> db_;
};

// experiment <-> the JSON kept in experiments.trials_json
nlohmann::json trials_to_json(const std::vector<ExperimentTrial>& trials);
std::vector<ExperimentTrial> trials_from_json(const nlohmann::json& j);

}  // namespace rovlab::storage

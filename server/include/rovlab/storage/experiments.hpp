// Experiments (a named protocol: an ordered list of trials that participants run with their own
// access code) and their report (the paper's Tables 1-3, per participant and over participants).
//
// ExperimentStore is the only place the experiments' SQL lives (server/src/storage/
// experiments.cpp), behind a narrow interface like Storage and JobStore, so a deployment can move
// it to PostgreSQL without touching the routes. The rules over these records (trial order, the
// report) are in the app layer: rovlab/app/trials.hpp, rovlab/app/report.hpp.
#pragma once

#include <cstdint>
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
  nlohmann::json scenario;     // io::scenario_to_json of what the trial runs (camera, duration applied)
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
  std::unique_ptr<Db> db_;
};

// experiment <-> the JSON kept in experiments.trials_json
nlohmann::json trials_to_json(const std::vector<ExperimentTrial>& trials);
std::vector<ExperimentTrial> trials_from_json(const nlohmann::json& j);

}  // namespace rovlab::storage

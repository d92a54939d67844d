// Experiments and participants in SQLite or PostgreSQL (migration 0004): all their SQL, as named,
// parameterised statements; and the trials' status computed from their runs.
#include "rovlab/storage/experiments.hpp"

#include <algorithm>

#include "rovlab/io/json_parse.hpp"

namespace rovlab::storage {

namespace sql {
constexpr const char* kInsertExperiment =
    "INSERT INTO experiments (id, name, instructions, consent, break_seconds, trials_json, created_at)"
    " VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7)";
#define ROVLAB_EXPERIMENT_COLUMNS                                                   \
  "e.id, e.name, e.instructions, e.consent, e.break_seconds, e.trials_json, e.created_at," \
  " (SELECT count(*) FROM participants p WHERE p.experiment_id = e.id)"
constexpr const char* kListExperiments =
    "SELECT " ROVLAB_EXPERIMENT_COLUMNS " FROM experiments e ORDER BY e.created_at DESC, e.id"
    " LIMIT ?1 OFFSET ?2";
constexpr const char* kCountExperiments = "SELECT count(*) FROM experiments";
constexpr const char* kGetExperiment =
    "SELECT " ROVLAB_EXPERIMENT_COLUMNS " FROM experiments e WHERE e.id = ?1";
#undef ROVLAB_EXPERIMENT_COLUMNS
constexpr const char* kExperimentExists = "SELECT count(*) FROM experiments WHERE id = ?1";
// a taken code fails the UNIQUE (experiment_id, code) constraint: no check-then-insert race
constexpr const char* kInsertParticipant =
    "INSERT INTO participants (experiment_id, code, selector, access_code, created_at)"
    " VALUES (?1, ?2, ?3, ?4, ?5)";
constexpr const char* kListParticipants =
    "SELECT experiment_id, code, created_at FROM participants WHERE experiment_id = ?1 ORDER BY id";
constexpr const char* kParticipant =
    "SELECT experiment_id, code, access_code, created_at FROM participants WHERE experiment_id = ?1 AND code = ?2";
constexpr const char* kCandidates =
    "SELECT experiment_id, code, access_code, created_at FROM participants WHERE selector = ?1";
constexpr const char* kTrialRuns =
    "SELECT participant, trial_index, id, status, camera, created_at FROM runs"
    " WHERE experiment_id = ?1 AND (?2 IS NULL OR participant = ?2) AND trial_index IS NOT NULL"
    " ORDER BY created_at, id";
}  // namespace sql

namespace {

ExperimentRecord read_experiment(const Stmt& s) {
  ExperimentRecord e;
  e.id = s.text(0);
  e.name = s.text(1);
  e.instructions = s.text(2);
  e.consent = s.text(3);
  e.break_seconds = s.real(4);
  const nlohmann::json trials = io::parse_json_or_discarded(s.text(5));
  if (trials.is_discarded()) throw Error("experiment " + e.id + ": trials_json is not JSON");
  e.trials = trials_from_json(trials);
  e.created_at = s.real(6);
  e.participants = s.int64(7);
  return e;
}

}  // namespace

nlohmann::json trials_to_json(const std::vector<ExperimentTrial>& trials) {
  nlohmann::json out = nlohmann::json::array();
  for (const auto& t : trials)
    out.push_back({{"index", t.index},
                   {"label", t.label},
                   {"scenario_name", t.scenario_name},
                   {"camera", t.camera},
                   {"duration", t.duration},
                   {"scenario", t.scenario}});
  return out;
}

std::vector<ExperimentTrial> trials_from_json(const nlohmann::json& j) {
  std::vector<ExperimentTrial> out;
  if (!j.is_array()) throw Error("trials_json is not an array");
  for (const auto& t : j) {
    ExperimentTrial x;
    x.index = t.at("index").get<int>();
    x.label = t.value("label", std::string());
    x.scenario_name = t.at("scenario_name").get<std::string>();
    x.camera = t.at("camera").get<std::string>();
    x.duration = t.at("duration").get<double>();
    x.scenario = t.at("scenario");
    out.push_back(std::move(x));
  }
  return out;
}

ExperimentStore::ExperimentStore(const std::string& target) : db_(open_db(target)) {}

void ExperimentStore::create(const ExperimentRecord& e) {
  std::lock_guard lock(mutex_);
  db_->statement("insert_experiment", sql::kInsertExperiment)
      .bind_all(e.id,
                e.name,
                e.instructions,
                e.consent,
                e.break_seconds,
                trials_to_json(e.trials).dump(),
                e.created_at)
      .run();
}

std::vector<ExperimentRecord> ExperimentStore::list(int limit, int offset, std::int64_t& total) {
  std::lock_guard lock(mutex_);
  total = read_count(db_->statement("count_experiments", sql::kCountExperiments));
  Stmt& s = db_->statement("list_experiments", sql::kListExperiments);
  s.bind(1, std::int64_t(limit)).bind(2, std::int64_t(offset));
  return read_rows(s, read_experiment);
}

std::optional<ExperimentRecord> ExperimentStore::get(const std::string& id) {
  std::lock_guard lock(mutex_);
  Stmt& s = db_->statement("get_experiment", sql::kGetExperiment);
  Released rs(s);
  s.bind(1, id);
  if (!s.step()) return std::nullopt;
  return read_experiment(s);
}

AddParticipant ExperimentStore::add_participant(const ParticipantRecord& p) {
  std::lock_guard lock(mutex_);
  {
    Stmt& e = db_->statement("experiment_exists", sql::kExperimentExists);
    Released re(e);
    e.bind(1, p.experiment_id);
    if (!e.step() || e.int64(0) == 0) return AddParticipant::kNoExperiment;
  }
  Stmt& s = db_->statement("insert_participant", sql::kInsertParticipant);
  s.bind(1, p.experiment_id)
      .bind(2, p.code)
      .bind(3, p.access_code.substr(0, kSelectorLength))
      .bind(4, p.access_code)
      .bind(5, p.created_at);
  try {
    s.run();
  } catch (const Error& e) {
    const bool taken = e.unique_violation();
    s.release();
    if (taken) return AddParticipant::kDuplicateCode;
    throw;
  }
  return AddParticipant::kAdded;
}

std::vector<ParticipantRecord> ExperimentStore::participants(const std::string& experiment_id) {
  std::lock_guard lock(mutex_);
  Stmt& s = db_->statement("list_participants", sql::kListParticipants);
  s.bind(1, experiment_id);
  return read_rows(s, [](const Stmt& r) { return ParticipantRecord{r.text(0), r.text(1), std::string(), r.real(2)}; });
}

std::optional<ParticipantRecord> ExperimentStore::participant(const std::string& experiment_id,
                                                             const std::string& code) {
  std::lock_guard lock(mutex_);
  Stmt& s = db_->statement("participant", sql::kParticipant);
  Released rs(s);
  s.bind(1, experiment_id).bind(2, code);
  if (!s.step()) return std::nullopt;
  return ParticipantRecord{s.text(0), s.text(1), s.text(2), s.real(3)};
}

std::vector<ParticipantRecord> ExperimentStore::candidates(const std::string& selector) {
  std::lock_guard lock(mutex_);
  Stmt& s = db_->statement("participant_candidates", sql::kCandidates);
  s.bind(1, selector);
  return read_rows(s, [](const Stmt& r) { return ParticipantRecord{r.text(0), r.text(1), r.text(2), r.real(3)}; });
}

std::vector<TrialRun> ExperimentStore::trial_runs(const std::string& experiment_id,
                                                  const std::optional<std::string>& participant) {
  std::lock_guard lock(mutex_);
  Stmt& s = db_->statement("trial_runs", sql::kTrialRuns);
  Released rs(s);
  s.bind(1, experiment_id).bind(2, participant);
  std::vector<TrialRun> out;
  while (s.step())
    out.push_back({s.text_or_null(0).value_or(std::string()), s.int64(1), s.text(2), s.text(3), s.text(4), s.real(5)});
  return out;
}

}  // namespace rovlab::storage

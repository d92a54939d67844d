// Experiments and participants in SQLite or PostgreSQL (migration 0004): all their SQL, as named,
// parameterised statements; and the trials' status computed from their runs.
#include "rovlab/storage/experiments.hpp"

#include <algorithm>
#include <cstdio>

#include "rovlab/io/json_parse.hpp"

namespace rovlab::storage {

namespace sql {
constexpr const char* kInsertExperiment =
    "INSERT INTO experiments (id, name, instructions, consent, break_seconds, trials_json, created_at,"
    " consent_version, study_json) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9)";
#define ROVLAB_EXPERIMENT_COLUMNS                                                   \
  "e.id, e.name, e.instructions, e.consent, e.break_seconds, e.trials_json, e.created_at," \
  " (SELECT count(*) FROM participants p WHERE p.experiment_id = e.id), e.consent_version, e.study_json"
constexpr const char* kListExperiments =
    "SELECT " ROVLAB_EXPERIMENT_COLUMNS " FROM experiments e ORDER BY e.created_at DESC, e.id"
    " LIMIT ?1 OFFSET ?2";
constexpr const char* kCountExperiments = "SELECT count(*) FROM experiments";
constexpr const char* kGetExperiment =
    "SELECT " ROVLAB_EXPERIMENT_COLUMNS " FROM experiments e WHERE e.id = ?1";
#undef ROVLAB_EXPERIMENT_COLUMNS
constexpr const char* kExperimentExists = "SELECT count(*) FROM experiments WHERE id = ?1";
constexpr const char* kSetStudy = "UPDATE experiments SET study_json = ?2 WHERE id = ?1";
// a taken code fails the UNIQUE (experiment_id, code) constraint: no check-then-insert race
constexpr const char* kInsertParticipant =
    "INSERT INTO participants (experiment_id, code, selector, access_code, created_at, source, external_id,"
    " params_json, state, order_json, order_seed, latin_row)"
    " VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12)";
constexpr const char* kCountParticipants = "SELECT count(*) FROM participants WHERE experiment_id = ?1";
constexpr const char* kCountPublic =
    "SELECT count(*) FROM participants WHERE experiment_id = ?1 AND source = 'public'";
#define ROVLAB_PARTICIPANT_COLUMNS                                                                  \
  "p.experiment_id, p.code, p.access_code, p.created_at, p.id, p.source, p.external_id, p.params_json," \
  " p.state, p.order_json, p.order_seed, p.latin_row, p.prechecks_json, p.withdrawn_at,"             \
  " c.at, c.version, c.text_sha256"                                                                 \
  " FROM participants p LEFT JOIN consent_records c ON c.participant_id = p.id"
constexpr const char* kListParticipants =
    "SELECT " ROVLAB_PARTICIPANT_COLUMNS " WHERE p.experiment_id = ?1 ORDER BY p.id";
constexpr const char* kParticipant =
    "SELECT " ROVLAB_PARTICIPANT_COLUMNS " WHERE p.experiment_id = ?1 AND p.code = ?2";
constexpr const char* kByExternal =
    "SELECT " ROVLAB_PARTICIPANT_COLUMNS " WHERE p.experiment_id = ?1 AND p.external_id = ?2";
constexpr const char* kCandidates = "SELECT " ROVLAB_PARTICIPANT_COLUMNS " WHERE p.selector = ?1";
#undef ROVLAB_PARTICIPANT_COLUMNS
constexpr const char* kSetState = "UPDATE participants SET state = ?2 WHERE id = ?1 AND state <> 'withdrawn'";
constexpr const char* kSetPrechecks =
    "UPDATE participants SET prechecks_json = ?2, state = ?3 WHERE id = ?1 AND state <> 'withdrawn'";
// a second consent keeps the first (the participant's row's key is the record's)
constexpr const char* kInsertConsent =
    "INSERT INTO consent_records (participant_id, at, version, text_sha256) VALUES (?1, ?2, ?3, ?4)"
    " ON CONFLICT (participant_id) DO NOTHING";
constexpr const char* kInsertAnswer =
    "INSERT INTO questionnaire_answers (participant_id, questionnaire, trial_index, answers_json, scores_json, at)"
    " VALUES (?1, ?2, ?3, ?4, ?5, ?6)";
constexpr const char* kInsertAnswerPostgres =
    "INSERT INTO questionnaire_answers (participant_id, questionnaire, trial_index, answers_json, scores_json, at)"
    " VALUES (?1, ?2, ?3, ?4, ?5, ?6) RETURNING id";
constexpr const char* kLastId = "SELECT last_insert_rowid()";
constexpr const char* kAnswers =
    "SELECT a.id, p.code, a.questionnaire, a.trial_index, a.answers_json, a.scores_json, a.at"
    " FROM questionnaire_answers a JOIN participants p ON p.id = a.participant_id"
    " WHERE a.participant_id = ?1 ORDER BY a.id";
constexpr const char* kExperimentAnswers =
    "SELECT a.id, p.code, a.questionnaire, a.trial_index, a.answers_json, a.scores_json, a.at"
    " FROM questionnaire_answers a JOIN participants p ON p.id = a.participant_id"
    " WHERE p.experiment_id = ?1 ORDER BY a.id";
constexpr const char* kInsertAttempt =
    "INSERT INTO comprehension_attempts (participant_id, answer, correct, at) VALUES (?1, ?2, ?3, ?4)";
constexpr const char* kAttempts =
    "SELECT count(*), coalesce(max(correct), 0) FROM comprehension_attempts WHERE participant_id = ?1";
constexpr const char* kValidity =
    "SELECT v.run_id, v.valid, v.reason, v.sim_seconds, v.input_activity FROM trial_validity v"
    " JOIN runs r ON r.id = v.run_id WHERE r.experiment_id = ?1";
constexpr const char* kInsertValidity =
    "INSERT INTO trial_validity (run_id, valid, reason, sim_seconds, input_activity) VALUES (?1, ?2, ?3, ?4, ?5)"
    " ON CONFLICT (run_id) DO NOTHING";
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
  e.consent_version = s.text(8);
  const nlohmann::json study = io::parse_json_or_discarded(s.text(9));
  if (study.is_discarded()) throw Error("experiment " + e.id + ": study_json is not JSON");
  e.study = study.is_object() && !study.empty() ? study : nlohmann::json();
  return e;
}

nlohmann::json json_or(const std::optional<std::string>& text, nlohmann::json fallback) {
  if (!text) return fallback;
  nlohmann::json j = io::parse_json_or_discarded(*text);
  return j.is_discarded() ? fallback : j;
}

ParticipantRecord read_participant(const Stmt& s) {
  ParticipantRecord p;
  p.experiment_id = s.text(0);
  p.code = s.text(1);
  p.access_code = s.text(2);
  p.created_at = s.real(3);
  p.id = s.int64(4);
  p.source = s.text(5);
  p.external_id = s.text_or_null(6);
  p.params = json_or(s.text_or_null(7), nlohmann::json::object());
  p.state = s.text(8);
  const nlohmann::json order = json_or(s.text_or_null(9), nlohmann::json::array());
  if (order.is_array())
    for (const auto& i : order)
      if (i.is_number_integer()) p.order.push_back(i.get<int>());
  p.order_seed = s.int64_or_null(10);
  p.latin_row = s.int64_or_null(11);
  p.prechecks = json_or(s.text_or_null(12), nullptr);
  p.withdrawn_at = s.real_or_null(13);
  if (!s.is_null(14)) p.consent = ConsentRecord{s.real(14), s.text(15), s.text(16)};
  return p;
}

AnswerRecord read_answer(const Stmt& s) {
  AnswerRecord a;
  a.id = s.int64(0);
  a.participant = s.text(1);
  a.questionnaire = s.text(2);
  a.trial_index = s.int64_or_null(3);
  a.answers = json_or(s.text_or_null(4), nlohmann::json::object());
  a.scores = json_or(s.text_or_null(5), nlohmann::json::object());
  a.at = s.real(6);
  return a;
}

nlohmann::json order_json(const std::vector<int>& order) {
  nlohmann::json j = nlohmann::json::array();
  for (int i : order) j.push_back(i);
  return j;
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
                   {"practice", t.practice},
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
    x.practice = t.value("practice", false);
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
                e.created_at,
                e.consent_version,
                e.study.is_object() ? e.study.dump() : std::string("{}"))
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

namespace {
// the INSERT of a participant; false when its code (or external id) is taken
bool insert_participant(Db& db, const ParticipantRecord& p) {
  Stmt& s = db.statement("insert_participant", sql::kInsertParticipant);
  s.bind(1, p.experiment_id)
      .bind(2, p.code)
      .bind(3, p.access_code.substr(0, kSelectorLength))
      .bind(4, p.access_code)
      .bind(5, p.created_at)
      .bind(6, p.source)
      .bind(7, p.external_id)
      .bind(8, p.params.dump())
      .bind(9, p.state)
      .bind(10, order_json(p.order).dump())
      .bind(11, p.order_seed)
      .bind(12, p.latin_row);
  try {
    s.run();
  } catch (const Error& e) {
    const bool taken = e.unique_violation();
    s.release();
    if (taken) return false;
    throw;
  }
  return true;
}

std::int64_t count_of(Db& db, const char* name, const char* text, const std::string& id) {
  Stmt& s = db.statement(name, text);
  Released rs(s);
  s.bind(1, id);
  return s.step() ? s.int64(0) : 0;
}

std::optional<ParticipantRecord> one_participant(Stmt& s) {
  Released rs(s);
  if (!s.step()) return std::nullopt;
  return read_participant(s);
}
}  // namespace

AddParticipant ExperimentStore::add_participant(ParticipantRecord& p,
                                                const std::function<void(ParticipantRecord&, std::int64_t)>& assign) {
  std::lock_guard lock(mutex_);
  if (count_of(*db_, "experiment_exists", sql::kExperimentExists, p.experiment_id) == 0)
    return AddParticipant::kNoExperiment;
  if (assign) assign(p, count_of(*db_, "count_participants", sql::kCountParticipants, p.experiment_id));
  return insert_participant(*db_, p) ? AddParticipant::kAdded : AddParticipant::kDuplicateCode;
}

Enrol ExperimentStore::enrol(ParticipantRecord& p, bool open, std::optional<std::int64_t> quota,
                             const std::function<void(ParticipantRecord&, std::int64_t)>& assign) {
  std::lock_guard lock(mutex_);
  if (count_of(*db_, "experiment_exists", sql::kExperimentExists, p.experiment_id) == 0) return Enrol::kNoExperiment;
  for (int attempt = 0; attempt < 20; ++attempt) {
    {
      Stmt& s = db_->statement("participant_by_external", sql::kByExternal);
      s.bind(1, p.experiment_id).bind(2, p.external_id);
      if (auto found = one_participant(s)) {
        p = std::move(*found);
        return p.state == "withdrawn" ? Enrol::kWithdrawn : Enrol::kRejoined;
      }
    }
    if (!open) return Enrol::kClosed;
    const std::int64_t publics = count_of(*db_, "count_public", sql::kCountPublic, p.experiment_id);
    if (quota && publics >= *quota) return Enrol::kFull;
    char code[24];
    std::snprintf(code, sizeof code, "S%04lld", static_cast<long long>(publics + 1 + attempt));
    p.code = code;
    p.source = "public";
    if (assign) assign(p, count_of(*db_, "count_participants", sql::kCountParticipants, p.experiment_id));
    // a taken code (an experimenter's own S0001) or the same external id enrolled meanwhile by
    // another server: look again
    if (insert_participant(*db_, p)) {
      Stmt& s = db_->statement("participant_by_external", sql::kByExternal);
      s.bind(1, p.experiment_id).bind(2, p.external_id);
      if (auto stored = one_participant(s)) p = std::move(*stored);
      return Enrol::kAdded;
    }
  }
  throw Error("enrolment: no free participant code after 20 attempts");
}

void ExperimentStore::set_study(const std::string& experiment_id, const nlohmann::json& study) {
  std::lock_guard lock(mutex_);
  db_->statement("set_study", sql::kSetStudy).bind_all(experiment_id, study.dump()).run();
}

void ExperimentStore::set_state(std::int64_t participant_id, const std::string& state) {
  std::lock_guard lock(mutex_);
  db_->statement("set_participant_state", sql::kSetState).bind_all(participant_id, state).run();
}

void ExperimentStore::set_prechecks(std::int64_t participant_id, const nlohmann::json& prechecks,
                                    const std::string& state) {
  std::lock_guard lock(mutex_);
  db_->statement("set_prechecks", sql::kSetPrechecks).bind_all(participant_id, prechecks.dump(), state).run();
}

bool ExperimentStore::add_consent(std::int64_t participant_id, const ConsentRecord& c) {
  std::lock_guard lock(mutex_);
  db_->statement("insert_consent", sql::kInsertConsent).bind_all(participant_id, c.at, c.version, c.text_sha256).run();
  return db_->changes() == 1;
}

std::optional<std::int64_t> ExperimentStore::add_answer(std::int64_t participant_id, const AnswerRecord& a) {
  std::lock_guard lock(mutex_);
  const bool pg = db_->dialect() == Dialect::kPostgres;
  Stmt& s = db_->statement("insert_answer", sql::kInsertAnswer, sql::kInsertAnswerPostgres);
  s.bind(1, participant_id)
      .bind(2, a.questionnaire)
      .bind(3, a.trial_index)
      .bind(4, a.answers.dump())
      .bind(5, a.scores.dump())
      .bind(6, a.at);
  std::int64_t id = 0;
  try {
    Released rs(s);
    // once: a second step of a finished SQLite statement would run it again
    const bool row = s.step();
    if (row && pg) id = s.int64(0);
  } catch (const Error& e) {
    if (e.unique_violation()) return std::nullopt;
    throw;
  }
  if (!pg) {
    Stmt& l = db_->statement("last_insert_id", sql::kLastId);
    Released rl(l);
    if (l.step()) id = l.int64(0);
  }
  return id;
}

std::vector<AnswerRecord> ExperimentStore::answers(std::int64_t participant_id) {
  std::lock_guard lock(mutex_);
  Stmt& s = db_->statement("participant_answers", sql::kAnswers);
  s.bind(1, participant_id);
  return read_rows(s, read_answer);
}

std::vector<AnswerRecord> ExperimentStore::experiment_answers(const std::string& experiment_id) {
  std::lock_guard lock(mutex_);
  Stmt& s = db_->statement("experiment_answers", sql::kExperimentAnswers);
  s.bind(1, experiment_id);
  return read_rows(s, read_answer);
}

std::int64_t ExperimentStore::add_comprehension(std::int64_t participant_id, int answer, bool correct, double at) {
  std::lock_guard lock(mutex_);
  db_->statement("insert_attempt", sql::kInsertAttempt)
      .bind_all(participant_id, std::int64_t(answer), std::int64_t(correct ? 1 : 0), at)
      .run();
  Stmt& s = db_->statement("attempts", sql::kAttempts);
  Released rs(s);
  s.bind(1, participant_id);
  return s.step() ? s.int64(0) : 0;
}

std::optional<bool> ExperimentStore::comprehension_passed(std::int64_t participant_id) {
  std::lock_guard lock(mutex_);
  Stmt& s = db_->statement("attempts", sql::kAttempts);
  Released rs(s);
  s.bind(1, participant_id);
  if (!s.step() || s.int64(0) == 0) return std::nullopt;
  return s.int64(1) != 0;
}

std::vector<ValidityRecord> ExperimentStore::validity(const std::string& experiment_id) {
  std::lock_guard lock(mutex_);
  Stmt& s = db_->statement("trial_validity", sql::kValidity);
  s.bind(1, experiment_id);
  return read_rows(s, [](const Stmt& r) {
    return ValidityRecord{r.text(0), r.int64(1) != 0, r.text_or_null(2), r.real_or_null(3).value_or(0),
                          r.real_or_null(4).value_or(0)};
  });
}

void ExperimentStore::set_validity(const ValidityRecord& v) {
  std::lock_guard lock(mutex_);
  db_->statement("insert_validity", sql::kInsertValidity)
      .bind(1, v.run_id)
      .bind(2, std::int64_t(v.valid ? 1 : 0))
      .bind(3, v.reason)
      .bind(4, v.sim_seconds)
      .bind(5, v.input_activity)
      .run();
}

std::vector<ParticipantRecord> ExperimentStore::participants(const std::string& experiment_id) {
  std::lock_guard lock(mutex_);
  Stmt& s = db_->statement("list_participants", sql::kListParticipants);
  s.bind(1, experiment_id);
  auto list = read_rows(s, read_participant);
  for (auto& p : list) p.access_code.clear();
  return list;
}

std::optional<ParticipantRecord> ExperimentStore::participant(const std::string& experiment_id,
                                                             const std::string& code) {
  std::lock_guard lock(mutex_);
  Stmt& s = db_->statement("participant", sql::kParticipant);
  s.bind(1, experiment_id).bind(2, code);
  return one_participant(s);
}

std::vector<ParticipantRecord> ExperimentStore::candidates(const std::string& selector) {
  std::lock_guard lock(mutex_);
  Stmt& s = db_->statement("participant_candidates", sql::kCandidates);
  s.bind(1, selector);
  return read_rows(s, read_participant);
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

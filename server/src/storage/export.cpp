// The reads of an experiment's export (rovlab/storage/data_rights.hpp), all in one read-only
// snapshot of a connection of their own.
#include <iostream>

#include "rovlab/storage/data_rights.hpp"

namespace rovlab::storage {

namespace sql {
constexpr const char* kExperiment =
    "SELECT id, name, trials_json, study_json, consent_version FROM experiments WHERE id = ?1";
// withdrawn participants are tombstones, not data of the study
#define ROVLAB_EXPORTED "p.experiment_id = ?1 AND p.state <> 'withdrawn'"
constexpr const char* kParticipants =
    "SELECT p.id, p.code, p.source, p.state, p.params_json, p.order_json, p.external_id, p.prechecks_json,"
    " p.order_seed, p.latin_row, p.created_at FROM participants p WHERE " ROVLAB_EXPORTED " ORDER BY p.id";
constexpr const char* kRuns =
    "SELECT r.id, r.status, r.scenario_name, r.camera, r.operator, r.participant, r.created_at, r.ended_at,"
    " r.duration, r.summary_json, r.error, r.live_json, r.experiment_id, r.trial_index, r.scenario_json,"
    " v.valid, v.reason, v.sim_seconds, v.input_activity"
    " FROM runs r LEFT JOIN trial_validity v ON v.run_id = r.id"
    " WHERE r.experiment_id = ?1 AND r.trial_index IS NOT NULL AND r.participant IN"
    " (SELECT p.code FROM participants p WHERE " ROVLAB_EXPORTED ")"
    " ORDER BY r.created_at, r.id";
constexpr const char* kJobs =
    "SELECT j.id, j.run_id, j.kind, j.status, j.options_json, j.result_json FROM jobs j JOIN runs r ON r.id = j.run_id"
    " WHERE r.experiment_id = ?1 AND r.trial_index IS NOT NULL AND r.participant IN"
    " (SELECT p.code FROM participants p WHERE " ROVLAB_EXPORTED ")"
    " ORDER BY r.created_at, r.id, j.id";
constexpr const char* kAnswers =
    "SELECT p.code, a.questionnaire, a.trial_index, a.answers_json, a.scores_json, a.at"
    " FROM questionnaire_answers a JOIN participants p ON p.id = a.participant_id WHERE " ROVLAB_EXPORTED
    " ORDER BY p.id, a.at, a.id";
constexpr const char* kConsent =
    "SELECT p.code, c.at, c.version, c.text_sha256 FROM consent_records c JOIN participants p"
    " ON p.id = c.participant_id WHERE " ROVLAB_EXPORTED " ORDER BY p.id";
constexpr const char* kComprehension =
    "SELECT p.code, c.answer, c.correct, c.at FROM comprehension_attempts c JOIN participants p"
    " ON p.id = c.participant_id WHERE " ROVLAB_EXPORTED " ORDER BY p.id, c.at, c.id";
#undef ROVLAB_EXPORTED
constexpr const char* kChunks = "SELECT first_tick, count, data FROM run_samples WHERE run_id = ?1 ORDER BY chunk";
constexpr const char* kInputs =
    "SELECT seq, t_client, t_server, t_sim, surge, sway, yaw, tick FROM run_inputs WHERE run_id = ?1 ORDER BY seq";
}  // namespace sql

ExportReader::ExportReader(const std::string& target) : db_(open_db(target, /*read_only=*/true)) {}

ExportReader::~ExportReader() {
  if (!open_) return;
  try {
    db_->commit();
  } catch (const Error& e) {
    std::cerr << "rovlab: export: ending the read failed: " << e.what() << std::endl;
  }
}

std::optional<ExportExperiment> ExportReader::open(const std::string& experiment_id) {
  if (!open_) {
    db_->begin_read();
    open_ = true;
  }
  experiment_id_ = experiment_id;
  Stmt& s = db_->statement("ex_experiment", sql::kExperiment).bind(1, experiment_id);
  Released r(s);
  if (!s.step()) return std::nullopt;
  return ExportExperiment{s.text(0), s.text(1), s.text(2), s.text(3), s.text(4)};
}

std::vector<ExportParticipant> ExportReader::participants() {
  Stmt& s = db_->statement("ex_participants", sql::kParticipants).bind(1, experiment_id_);
  return read_rows(s, [](const Stmt& r) {
    ExportParticipant p;
    p.row_id = r.int64(0);
    p.code = r.text(1);
    p.source = r.text(2);
    p.state = r.text(3);
    p.params_json = r.text(4);
    p.order_json = r.text(5);
    p.external_id = r.text_or_null(6);
    p.prechecks_json = r.text_or_null(7);
    p.order_seed = r.int64_or_null(8);
    p.latin_row = r.int64_or_null(9);
    p.created_at = r.real(10);
    return p;
  });
}

std::vector<ExportRun> ExportReader::runs() {
  Stmt& s = db_->statement("ex_runs", sql::kRuns).bind(1, experiment_id_);
  return read_rows(s, [](const Stmt& r) {
    ExportRun x;
    RunHeader& h = x.header;
    h.id = r.text(0);
    h.status = r.text(1);
    h.scenario_name = r.text(2);
    h.camera = r.text(3);
    h.operator_kind = r.text(4);
    h.participant = r.text_or_null(5);
    h.created_at = r.real(6);
    h.ended_at = r.real_or_null(7);
    h.duration = r.real(8);
    h.summary_json = r.text_or_null(9);
    h.error = r.text_or_null(10);
    h.live_json = r.text_or_null(11);
    h.experiment_id = r.text_or_null(12);
    h.trial_index = r.int64_or_null(13);
    x.scenario_json = r.text(14);
    x.valid = r.int64_or_null(15);
    x.invalid_reason = r.text_or_null(16);
    x.sim_seconds = r.real_or_null(17);
    x.input_activity = r.real_or_null(18);
    return x;
  });
}

std::vector<ExportJob> ExportReader::jobs() {
  Stmt& s = db_->statement("ex_jobs", sql::kJobs).bind(1, experiment_id_);
  return read_rows(s, [](const Stmt& r) {
    return ExportJob{r.int64(0), r.text(1), r.text(2), r.text(3), r.text(4), r.text_or_null(5)};
  });
}

std::vector<ExportAnswer> ExportReader::answers() {
  Stmt& s = db_->statement("ex_answers", sql::kAnswers).bind(1, experiment_id_);
  return read_rows(s, [](const Stmt& r) {
    return ExportAnswer{r.text(0), r.text(1), r.int64_or_null(2), r.text(3), r.text(4), r.real(5)};
  });
}

std::vector<ExportConsent> ExportReader::consent() {
  Stmt& s = db_->statement("ex_consent", sql::kConsent).bind(1, experiment_id_);
  return read_rows(s, [](const Stmt& r) { return ExportConsent{r.text(0), r.real(1), r.text(2), r.text(3)}; });
}

std::vector<ExportComprehension> ExportReader::comprehension() {
  Stmt& s = db_->statement("ex_comprehension", sql::kComprehension).bind(1, experiment_id_);
  return read_rows(s, [](const Stmt& r) { return ExportComprehension{r.text(0), r.int64(1), r.int64(2), r.real(3)}; });
}

std::vector<Sample> ExportReader::samples(const std::string& run_id) {
  Stmt& c = db_->statement("ex_chunks", sql::kChunks).bind(1, run_id);
  Released rc(c);
  std::vector<Sample> out;
  std::int64_t chunk = 0;
  while (c.step()) {
    const std::int64_t first = c.int64(0), count = c.int64(1);
    if (first != std::int64_t(out.size()))
      throw DamagedRun("run " + run_id + " is damaged: its chunk " + std::to_string(chunk) + " starts at tick " +
                       std::to_string(first) + ", but the samples before it end at tick " +
                       std::to_string(out.size()));
    std::vector<Sample> part;
    try {
      part = decode_samples(c.blob(2));
    } catch (const Error& e) {
      throw DamagedRun("run " + run_id + " is damaged: its chunk " + std::to_string(chunk) + " cannot be decoded (" +
                       e.what() + ")");
    }
    if (std::int64_t(part.size()) != count)
      throw DamagedRun("run " + run_id + " is damaged: its chunk " + std::to_string(chunk) + " holds " +
                       std::to_string(part.size()) + " samples, not the " + std::to_string(count) + " it records");
    out.insert(out.end(), part.begin(), part.end());
    ++chunk;
  }
  return out;
}

std::vector<InputRecord> ExportReader::inputs(const std::string& run_id) {
  Stmt& s = db_->statement("ex_inputs", sql::kInputs).bind(1, run_id);
  return read_rows(s, [](const Stmt& r) {
    InputRecord in;
    in.seq = r.int64(0);
    in.t_client = r.real(1);
    in.t_server = r.real(2);
    in.t_sim = r.real(3);
    in.axes = {r.real(4), r.real(5), r.real(6)};
    in.tick = r.int64_or_null(7);
    return in;
  });
}

}  // namespace rovlab::storage

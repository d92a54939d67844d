// Experiments over REST (docs/EXPERIMENTS.md, PROTOCOL.md): the admin's endpoints (create, list
// and read experiments, add and list participants, the report) and the participant's (their
// trials, a session for the next one). Thin handlers over ExperimentStore, the live registry and
// the report; everything that touches the database runs on the blocking pool.
#include <boost/asio/post.hpp>
#include <charconv>
#include <cmath>
#include <iostream>
#include <map>
#include <set>
#include <sstream>

#include "auth.hpp"
#include "rovlab/core/operator.hpp"
#include "rovlab/io/documents.hpp"
#include "rovlab/app/report.hpp"
#include "rovlab/app/study.hpp"
#include "rovlab/app/trials.hpp"
#include "rovlab/storage/experiments.hpp"
#include "rovlab/jobs/jobs.hpp"
#include "route_util.hpp"
#include "routes_experiments.hpp"

namespace rovlab::net {

using nlohmann::json;

namespace {

// the protocol's limits (docs/EXPERIMENTS.md)
constexpr std::size_t kMaxTrials = 50;
constexpr std::size_t kMaxName = 200;
constexpr std::size_t kMaxText = 20000;     // instructions, consent
constexpr std::size_t kMaxLabel = 100;
constexpr std::size_t kMaxCode = 32;
constexpr double kMaxBreak = 600;           // [s]
constexpr double kMaxTrialDuration = 3600;  // [s]

const char* camera_name(Camera c) { return c == Camera::kInboard ? "inboard" : "external"; }


json parse_body(const std::string& body) {
  const json b = parse_json_body(body);
  if (!b.is_object()) throw HttpError(400, "invalid_document", "the body is a JSON object", "/");
  return b;
}

void only_fields(const json& o, std::initializer_list<const char*> known, const std::string& at) {
  for (const auto& [k, v] : o.items()) {
    bool ok = false;
    for (const char* f : known) ok = ok || k == f;
    if (!ok) throw HttpError(400, "invalid_document", "unknown field '" + k + "'", at + "/" + k);
  }
}

std::string text_field(const json& o, const char* name, const std::string& at, bool required, std::size_t max,
                       bool non_empty) {
  if (!o.contains(name)) {
    if (required) throw HttpError(400, "invalid_document", std::string(name) + " is required", at + "/" + name);
    return {};
  }
  const json& v = o[name];
  if (!v.is_string()) throw HttpError(400, "invalid_document", std::string(name) + " is a string", at + "/" + name);
  const std::string& s = v.get_ref<const std::string&>();
  if (non_empty && s.find_first_not_of(" \t\r\n") == std::string::npos)
    throw HttpError(400, "invalid_document", std::string(name) + " must not be empty", at + "/" + name);
  if (s.size() > max)
    throw HttpError(400, "invalid_document",
                    std::string(name) + " is at most " + std::to_string(max) + " bytes long", at + "/" + name);
  return s;
}

double number_field(const json& o, const char* name, const std::string& at, double fallback, double lo, double hi,
                    bool lo_open) {
  if (!o.contains(name)) return fallback;
  const json& v = o[name];
  const std::string where = at + "/" + name;
  if (!v.is_number()) throw HttpError(400, "invalid_document", std::string(name) + " is a number", where);
  const double x = v.get<double>();
  if (!std::isfinite(x) || (lo_open ? x <= lo : x < lo) || x > hi) {
    std::ostringstream range;
    range << (lo_open ? "(" : "[") << lo << ", " << hi << "]";
    throw HttpError(400, "invalid_document", std::string(name) + " must be in " + range.str(), where);
  }
  return x;
}

// one trial of a protocol, resolved: its scenario document with camera and duration applied,
// parsed and built once here, so that a participant's session cannot fail on it later
storage::ExperimentTrial parse_trial(const json& t, int index) {
  const std::string at = "/trials/" + std::to_string(index);
  if (!t.is_object()) throw HttpError(400, "invalid_document", "a trial is an object", at);
  only_fields(t, {"scenario", "camera", "label", "duration", "practice"}, at);
  const io::Catalog& cat = io::Catalog::builtin();
  if (!t.contains("scenario"))
    throw HttpError(400, "invalid_document", "scenario (a preset name or a scenario document) is required",
                    at + "/scenario");
  const json& sc = t["scenario"];
  json doc;
  bool inline_doc = false;
  if (sc.is_string()) {
    const auto names = cat.scenario_names();
    const std::string name = sc.get<std::string>();
    if (std::find(names.begin(), names.end(), name) == names.end())
      throw HttpError(400, "invalid_document", "no scenario preset named '" + name + "'", at + "/scenario");
    doc = cat.scenario_document(name);
  } else if (sc.is_object()) {
    doc = sc;
    inline_doc = true;
  } else {
    throw HttpError(400, "invalid_document", "scenario is a preset name or a scenario document", at + "/scenario");
  }
  if (t.contains("camera")) {
    const json& c = t["camera"];
    if (!c.is_string() || (c != "inboard" && c != "external"))
      throw HttpError(400, "invalid_document", "camera is \"inboard\" or \"external\"", at + "/camera");
    doc["camera"] = c;
  }
  if (t.contains("duration")) doc["duration"] = number_field(t, "duration", at, 0, 0, kMaxTrialDuration, true);
  storage::ExperimentTrial out;
  out.index = index;
  out.label = text_field(t, "label", at, false, kMaxLabel, false);
  if (t.contains("practice")) {
    if (!t["practice"].is_boolean()) throw HttpError(400, "invalid_document", "practice is true or false", at + "/practice");
    out.practice = t["practice"].get<bool>();
  }
  Scenario s;
  const std::string base = at + "/scenario";
  try {
    s = io::parse_scenario(doc, cat);
  } catch (const io::DocumentError& e) {
    // a preset's own fields are not in the request: the error is the trial's scenario then
    const std::string field = inline_doc ? base + (e.field() == "/" ? std::string() : e.field()) : base;
    throw HttpError(400, "invalid_document", field + ": " + e.reason(), field);
  }
  if (!(s.duration <= kMaxTrialDuration))
    throw HttpError(400, "invalid_document",
                    "a trial lasts at most " + std::to_string(int(kMaxTrialDuration)) + " s (set duration)",
                    t.contains("duration") ? at + "/duration" : base);
  try {
    ExternalOperator op(s.model_operator.delta_max);
    Simulation check(s, &op);  // the checks a live session's construction makes
  } catch (const ModelError& e) {
    throw HttpError(400, "invalid_document", e.what(), base + e.field());
  }
  out.scenario_name = s.name;
  out.camera = camera_name(s.camera);
  out.duration = s.duration;
  out.scenario = io::scenario_to_json(s);
  return out;
}

// POST /api/experiments body -> the record (not yet stored)
storage::ExperimentRecord parse_experiment(const json& b) {
  only_fields(b, {"name", "instructions", "consent", "break_seconds", "trials", "consent_version", "study"}, "");
  storage::ExperimentRecord e;
  e.name = text_field(b, "name", "", true, kMaxName, true);
  e.instructions = text_field(b, "instructions", "", true, kMaxText, false);
  e.consent = text_field(b, "consent", "", false, kMaxText, false);
  e.break_seconds = number_field(b, "break_seconds", "", 30, 0, kMaxBreak, false);
  if (!b.contains("trials"))
    throw HttpError(400, "invalid_document", "trials (1 to " + std::to_string(kMaxTrials) + ") are required",
                    "/trials");
  const json& trials = b["trials"];
  if (!trials.is_array()) throw HttpError(400, "invalid_document", "trials is an array", "/trials");
  if (trials.empty() || trials.size() > kMaxTrials)
    throw HttpError(400, "invalid_document",
                    "an experiment has 1 to " + std::to_string(kMaxTrials) + " trials (this one " +
                        std::to_string(trials.size()) + ")",
                    "/trials");
  for (std::size_t i = 0; i < trials.size(); ++i) e.trials.push_back(parse_trial(trials[i], int(i)));
  if (b.contains("consent_version")) {
    e.consent_version = text_field(b, "consent_version", "", false, 64, true);
    if (e.consent_version.empty())
      throw HttpError(400, "invalid_document", "consent_version is 1 to 64 bytes", "/consent_version");
  }
  if (b.contains("study") && !b["study"].is_null()) {
    std::vector<bool> practice;
    for (const auto& t : e.trials) practice.push_back(t.practice);
    e.study = app::parse_study(b["study"], practice);
    bool real = false;
    for (bool x : practice) real = real || !x;
    if (!real) throw HttpError(400, "invalid_document", "a study needs a trial that is not practice", "/trials");
  }
  return e;
}

json trial_json(const storage::ExperimentTrial& t) {
  return {{"index", t.index},
          {"label", t.label},
          {"scenario_name", t.scenario_name},
          {"camera", t.camera},
          {"duration", t.duration},
          {"practice", t.practice}};
}

bool has_enrolment(const storage::ExperimentRecord& e) {
  return e.study.is_object() && e.study.contains("enrolment") && e.study["enrolment"].is_object();
}

json experiment_json(const storage::ExperimentRecord& e) {
  json trials = json::array();
  for (const auto& t : e.trials) trials.push_back(trial_json(t));
  return {{"id", e.id},
          {"name", e.name},
          {"instructions", e.instructions},
          {"consent", e.consent},
          {"break_seconds", e.break_seconds},
          {"created_at", e.created_at},
          {"trials", trials},
          {"participants", e.participants},
          {"consent_version", e.consent_version},
          {"study", e.study.is_object() ? e.study : app::default_study()},
          {"public_link", has_enrolment(e) ? json("/experiment.html?study=" + e.id) : json(nullptr)}};
}

bool valid_code(const std::string& c) {
  if (c.empty() || c.size() > kMaxCode) return false;
  for (char ch : c)
    if (!(std::isalnum(static_cast<unsigned char>(ch)) || ch == '_' || ch == '-')) return false;
  return true;
}

bool has_study(const storage::ExperimentRecord& e) { return e.study.is_object(); }

bool has_validity_criteria(const storage::ExperimentRecord& e) {
  if (!has_study(e) || !e.study.contains("validity")) return false;
  const json& v = e.study["validity"];
  return v.value("min_seconds", json(nullptr)).is_number() || v.value("min_input_activity", json(nullptr)).is_number();
}

// the validity of the experiment's completed trial runs: those judged already, and the runs given
// that are not yet (judged now from their stored length and inputs, and kept)
std::map<std::string, storage::ValidityRecord> validity_of(const RouterContext& ctx, const storage::ExperimentRecord& e,
                                                           const std::vector<storage::TrialRun>& runs) {
  std::map<std::string, storage::ValidityRecord> out;
  if (!has_study(e)) return out;
  for (auto& v : ctx.experiments->validity(e.id)) out.emplace(v.run_id, std::move(v));
  if (!has_validity_criteria(e)) return out;
  for (const auto& r : runs) {
    if (r.status != "completed" || out.count(r.run_id)) continue;
    double seconds = 0;
    std::vector<std::array<double, 3>> axes;
    std::vector<bool> applied;
    ctx.readers.with([&r, &seconds, &axes, &applied](storage::StorageReader& reader) {
      if (const auto h = reader.get_header(r.run_id)) seconds = h->duration;
      for (const auto& in : reader.inputs(r.run_id)) {
        axes.push_back(in.axes);
        applied.push_back(in.tick.has_value());
      }
    });
    const app::Validity v = app::judge_validity(e.study["validity"], seconds, app::input_activity(axes, applied));
    storage::ValidityRecord rec{r.run_id, v.valid, v.reason, v.sim_seconds, v.input_activity};
    ctx.experiments->set_validity(rec);
    out.emplace(r.run_id, std::move(rec));
  }
  return out;
}

// each trial's state of one participant from their runs: a completed run judged invalid is
// `invalid` and does not settle its trial (it stays next, to be repeated)
std::vector<app::TrialState> judged_states(std::size_t n_trials, std::vector<storage::TrialRun> runs,
                                           const std::map<std::string, storage::ValidityRecord>& validity) {
  for (auto& r : runs) {
    const auto it = validity.find(r.run_id);
    if (r.status == "completed" && it != validity.end() && !it->second.valid) r.status = "invalid";
  }
  return app::trial_states(n_trials, runs);
}

// where a participant is: their trials judged, their order, the questionnaires due
struct Progress {
  std::vector<int> order;
  std::vector<app::TrialState> states;
  std::map<std::string, storage::ValidityRecord> validity;
  std::optional<int> next;
  std::vector<app::Occasion> occasions;
  std::set<std::pair<std::string, int>> answered;
  std::vector<storage::AnswerRecord> answers;
  std::optional<app::Occasion> pending;
  std::optional<bool> comprehension;  // none: no question, or never tried
  std::string state;
  bool any_run = false;
  double last_activity = 0;
};

std::vector<bool> practice_of(const storage::ExperimentRecord& e) {
  std::vector<bool> out;
  for (const auto& t : e.trials) out.push_back(t.practice);
  return out;
}

std::vector<int> order_of(const storage::ExperimentRecord& e, const storage::ParticipantRecord& p) {
  if (p.order.size() == e.trials.size()) return p.order;
  std::vector<int> out;
  for (const auto& t : e.trials) out.push_back(t.index);
  return out;
}

// the participant's derived state (withdrawn and screened_out are kept as stored); stored when
// it changed, so that lists read it from the row
Progress progress_of(const RouterContext& ctx, const storage::ExperimentRecord& e, const storage::ParticipantRecord& p,
                     const std::vector<storage::TrialRun>* given_runs = nullptr,
                     const std::map<std::string, storage::ValidityRecord>* given_validity = nullptr) {
  Progress g;
  std::vector<storage::TrialRun> runs;
  if (given_runs) {
    for (const auto& r : *given_runs)
      if (r.participant == p.code) runs.push_back(r);
  } else {
    runs = ctx.experiments->trial_runs(e.id, p.code);
  }
  g.validity = given_validity ? *given_validity : validity_of(ctx, e, runs);
  g.any_run = !runs.empty();
  g.last_activity = p.created_at;
  for (const auto& r : runs) g.last_activity = std::max(g.last_activity, r.created_at);
  if (p.consent) g.last_activity = std::max(g.last_activity, p.consent->at);
  g.states = judged_states(e.trials.size(), std::move(runs), g.validity);
  g.order = order_of(e, p);
  for (int i : g.order)
    if (g.states[std::size_t(i)].status != "completed") {
      g.next = i;
      break;
    }
  if (has_study(e)) {
    g.answers = ctx.experiments->answers(p.id);
    for (const auto& a : g.answers) {
      g.answered.insert({a.questionnaire, int(a.trial_index.value_or(-1))});
      g.last_activity = std::max(g.last_activity, a.at);
    }
    g.occasions = app::occasions(e.study, g.order, practice_of(e));
    g.pending = app::pending_occasion(g.occasions, g.order, g.states, g.answered);
    if (e.study.value("comprehension", json(nullptr)).is_object())
      g.comprehension = ctx.experiments->comprehension_passed(p.id);
  }
  g.state = p.state;
  if (p.state != "withdrawn" && p.state != "screened_out") {
    bool all_answered = true;
    for (const auto& o : g.occasions) all_answered = all_answered && g.answered.count({o.id, o.trial_index.value_or(-1)});
    if (!g.next && all_answered) g.state = "completed";
    else if (g.any_run) g.state = "in_progress";
    else if (p.consent) g.state = "consented";
    else g.state = "enrolled";
    if (g.state != p.state && p.id != 0) ctx.experiments->set_state(p.id, g.state);
  }
  return g;
}

// the trials of a participant, in protocol order, with where each comes in their order
json trials_view(const storage::ExperimentRecord& e, const Progress& g, bool full) {
  json trials = json::array();
  for (const auto& t : e.trials) {
    json j = full ? trial_json(t) : json({{"index", t.index}, {"practice", t.practice}});
    const auto& st = g.states[std::size_t(t.index)];
    j["status"] = st.status;
    j["run_id"] = st.run_id ? json(*st.run_id) : json(nullptr);
    const auto pos = std::find(g.order.begin(), g.order.end(), t.index);
    j["position"] = int(pos - g.order.begin());
    json reason = nullptr;
    if (st.status == "invalid" && st.run_id) {
      const auto it = g.validity.find(*st.run_id);
      if (it != g.validity.end() && it->second.reason) reason = *it->second.reason;
    }
    j["invalid_reason"] = reason;
    trials.push_back(std::move(j));
  }
  return trials;
}

json consent_json(const std::optional<storage::ConsentRecord>& c) {
  if (!c) return nullptr;
  return {{"at", c->at}, {"version", c->version}, {"text_sha256", c->text_sha256}};
}

// the participant as the admin's lists show them
json participant_admin_json(const storage::ExperimentRecord& e, const storage::ParticipantRecord& p,
                            const Progress& g) {
  if (p.state == "withdrawn")
    return {{"code", p.code}, {"state", p.state}, {"withdrawn_at", p.withdrawn_at ? json(*p.withdrawn_at) : json(nullptr)},
            {"created_at", p.created_at}, {"source", p.source}};
  return {{"code", p.code},
          {"created_at", p.created_at},
          {"source", p.source},
          {"external_id", p.external_id ? json(*p.external_id) : json(nullptr)},
          {"params", p.params},
          {"state", g.state},
          {"order", g.order},
          {"order_seed", p.order_seed ? json(*p.order_seed) : json(nullptr)},
          {"latin_row", p.latin_row ? json(*p.latin_row) : json(nullptr)},
          {"consent", consent_json(p.consent)},
          {"prechecks", p.prechecks},
          {"next", g.next ? json(*g.next) : json(nullptr)},
          {"trials", trials_view(e, g, false)}};
}

// a new participant's order, by the study's rule (protocol order without a study)
std::function<void(storage::ParticipantRecord&, std::int64_t)> order_rule(const storage::ExperimentRecord& e) {
  if (!has_study(e)) return {};
  const std::string kind = e.study.value("order", "fixed");
  std::vector<bool> practice = practice_of(e);
  return [kind, practice](storage::ParticipantRecord& p, std::int64_t assigned) {
    std::uint64_t seed = 0;
    if (kind == "random") seed = std::stoull(live::random_hex(8), nullptr, 16);  // the kernel's CSPRNG
    const app::TrialOrder o = app::make_order(kind, practice, seed, assigned);
    p.order = o.order;
    p.order_seed = o.seed;
    if (o.latin_row) p.latin_row = *o.latin_row;
  };
}

storage::ExperimentRecord experiment_or_404(storage::ExperimentStore& store, const std::string& id) {
  auto e = store.get(id);
  if (!e) throw HttpError(404, "not_found", "no experiment '" + id + "'");
  return std::move(*e);
}

// GET /api/experiments/{id}/report
json build_report(const RouterContext& ctx, const storage::ExperimentRecord& e) {
  std::vector<std::string> cameras;
  for (const char* c : {"external", "inboard"})  // the paper's column order
    for (const auto& t : e.trials)
      if (t.camera == c) {
        cameras.push_back(c);
        break;
      }
  std::vector<std::string> codes;
  const auto people = ctx.experiments->participants(e.id);
  for (const auto& p : people)
    if (p.state != "withdrawn") codes.push_back(p.code);
  // each participant's trial counts once, with the run its status is of (the completed one): two
  // sessions of the same trial started together cannot both enter the tables. Practice trials
  // and runs judged invalid are left out (online studies).
  const auto all = ctx.experiments->trial_runs(e.id);
  const auto validity = validity_of(ctx, e, all);
  std::set<std::string> settled;
  for (const auto& code : codes) {
    std::vector<storage::TrialRun> mine;
    for (const auto& r : all)
      if (r.participant == code) mine.push_back(r);
    for (const auto& st : judged_states(e.trials.size(), mine, validity))
      if (st.run_id && st.status != "invalid" && !e.trials[std::size_t(st.index)].practice) settled.insert(*st.run_id);
  }
  std::vector<app::ReportRun> runs;
  for (const auto& r : all) {
    if (!settled.count(r.run_id)) continue;
    app::ReportRun rr;
    rr.participant = r.participant;
    rr.camera = r.camera;
    rr.trial_index = r.trial_index;
    rr.run_id = r.run_id;
    rr.status = r.status;
    if (r.status == "completed" && ctx.jobs) {
      for (const auto& j : ctx.jobs->for_run(r.run_id, true)) {
        if (j.kind != "identify") continue;
        const json opts = io::parse_json_or_discarded(j.options_json);
        app::ReportJob rj;
        rj.id = j.id;
        rj.status = j.status;
        rj.domain = opts.is_object() ? opts.value("method", "both") : "both";
        if (j.result_json) {
          rj.result = io::parse_json_or_discarded(*j.result_json);
          if (rj.result.is_discarded()) rj.result = nullptr;
        }
        if (rj.domain == "both") {
          // one job with both fits stands for each domain
          app::ReportJob time = rj;
          time.domain = "time";
          rr.jobs.push_back(std::move(time));
          rj.domain = "frequency";
        }
        rr.jobs.push_back(std::move(rj));
      }
    }
    runs.push_back(std::move(rr));
  }
  json rep = app::report(cameras, codes, runs);
  // NASA-TLX per camera: the after_each_trial answers joined to their trial's camera
  std::vector<app::TlxAnswer> tlx;
  if (has_study(e)) {
    std::set<std::string> after_each;
    for (const auto& q : e.study["questionnaires"])
      if (q["kind"] == "nasa_tlx" && q["when"] == "after_each_trial") after_each.insert(q["id"].get<std::string>());
    const std::set<std::string> counted(codes.begin(), codes.end());
    for (const auto& a : ctx.experiments->experiment_answers(e.id)) {
      if (!after_each.count(a.questionnaire) || !a.trial_index || !counted.count(a.participant)) continue;
      if (*a.trial_index < 0 || std::size_t(*a.trial_index) >= e.trials.size()) continue;
      const auto& trial = e.trials[std::size_t(*a.trial_index)];
      if (trial.practice) continue;
      app::TlxAnswer t;
      t.participant = a.participant;
      t.camera = trial.camera;
      t.raw = a.scores.value("raw_tlx", json(nullptr)).is_number() ? std::optional<double>(a.scores["raw_tlx"].get<double>())
                                                                  : std::nullopt;
      if (a.scores.value("weighted_tlx", json(nullptr)).is_number()) t.weighted = a.scores["weighted_tlx"].get<double>();
      for (const auto& sc : app::tlx_scales())
        if (a.answers.value(sc, json(nullptr)).is_number()) t.subscales[sc] = a.answers[sc].get<double>();
      tlx.push_back(std::move(t));
    }
  }
  bool has_tlx = false;
  if (has_study(e))
    for (const auto& q : e.study["questionnaires"])
      has_tlx = has_tlx || (q["kind"] == "nasa_tlx" && q["when"] == "after_each_trial");
  if (has_tlx) {
    app::add_tlx(rep, cameras, codes, tlx);
  } else {  // no NASA-TLX after the trials: no rows (and none in the CSV)
    rep["tlx"] = json::array();
    rep["overall"]["tlx"] = json::array();
    for (auto& part : rep["participants"]) part["tlx"] = json::array();
  }
  rep["experiment"] = experiment_json(e);
  return rep;
}

// the participant of the request's access code: 401 without one, 403 when it is none's
storage::ParticipantRecord participant_or_403(const RouterContext& ctx, const std::string& credential) {
  if (credential.empty())
    throw HttpError(401, "unauthorized",
                    "the participant endpoints need the header Authorization: Bearer <access code> (the code of "
                    "the participant's link)");
  auto p = participant_of(*ctx.experiments, credential);
  if (!p) throw HttpError(403, "forbidden", "this credential is no participant's access code");
  if (p->state == "screened_out")
    throw HttpError(403, "forbidden", "this participant did not pass the study's pre-checks (screened out)");
  if (p->state == "withdrawn") throw HttpError(403, "forbidden", "this participant withdrew from the study");
  return std::move(*p);
}

// the study's pre-check thresholds (the defaults without a study)
json prechecks_of(const storage::ExperimentRecord& e) {
  return has_study(e) ? e.study["prechecks"] : app::default_study()["prechecks"];
}

json opt_field(const json& o, const char* k) { return o.is_object() ? o.value(k, json(nullptr)) : json(nullptr); }

// the consent gate: a study's consent text must be agreed to (with its version and hash) first
void require_consent(const storage::ExperimentRecord& e, const storage::ParticipantRecord& p) {
  if (has_study(e) && !e.consent.empty() && !p.consent)
    throw HttpError(409, "consent_required",
                    "consent first: POST /api/participant/consent with the consent text's version and SHA-256");
}

// GET /api/experiments/{id}/monitor
json monitor_json(const RouterContext& ctx, const storage::ExperimentRecord& e) {
  const auto people = ctx.experiments->participants(e.id);
  const auto all = ctx.experiments->trial_runs(e.id);
  const auto validity = validity_of(ctx, e, all);
  const double now = live::unix_ms();
  json counts = {{"enrolled", 0}, {"screened_out", 0}, {"consented", 0}, {"in_progress", 0}, {"completed", 0},
                 {"withdrawn", 0}};
  std::vector<app::MonitorPerson> monitored;
  json list = json::array();
  for (const auto& p : people) {
    if (p.state == "withdrawn") {
      counts["withdrawn"] = counts["withdrawn"].get<std::int64_t>() + 1;
      list.push_back({{"code", p.code}, {"source", p.source}, {"state", p.state}, {"position", nullptr},
                      {"last_activity", p.withdrawn_at ? json(*p.withdrawn_at) : json(nullptr)}});
      continue;
    }
    const Progress g = progress_of(ctx, e, p, &all, &validity);
    if (counts.contains(g.state)) counts[g.state] = counts[g.state].get<std::int64_t>() + 1;
    app::MonitorPerson m;
    m.state = g.state;
    m.states = g.states;
    m.last_activity = g.last_activity;
    double last_started_at = -1;
    for (const auto& r : all) {
      if (r.participant != p.code) continue;
      m.started.insert(int(r.trial_index));
      if (r.created_at >= last_started_at) {
        last_started_at = r.created_at;
        m.last_started = int(r.trial_index);
      }
    }
    monitored.push_back(std::move(m));
    json position = nullptr;
    if (g.next) position = int(std::find(g.order.begin(), g.order.end(), *g.next) - g.order.begin());
    list.push_back({{"code", p.code}, {"source", p.source}, {"state", g.state}, {"position", position},
                    {"last_activity", g.last_activity}});
  }
  const auto per = app::monitor_trials(e.trials.size(), monitored, now);
  json trials = json::array();
  for (const auto& t : e.trials) {
    const app::MonitorTrial& pt = per[std::size_t(t.index)];
    trials.push_back({{"index", t.index}, {"label", t.label}, {"practice", t.practice}, {"started", pt.started},
                      {"completed", pt.completed}, {"invalid", pt.invalid}, {"aborted", pt.aborted},
                      {"dropped_out", pt.dropped_out}});
  }
  return {{"counts", counts}, {"trials", trials}, {"participants", list}, {"at", now}};
}

// the public face of a study: 404 when the experiment has no enrolment
json study_face(const RouterContext& ctx, const storage::ExperimentRecord& e) {
  if (!has_enrolment(e)) throw HttpError(404, "not_found", "no study '" + e.id + "' (no public enrolment)");
  const json& en = e.study["enrolment"];
  std::int64_t publics = 0;
  for (const auto& p : ctx.experiments->participants(e.id)) publics += p.source == "public";
  const bool full = en["quota"].is_number() && publics >= en["quota"].get<std::int64_t>();
  return {{"id", e.id},
          {"name", e.name},
          {"open", en["open"]},
          {"full", full},
          {"id_param", en["id_param"]},
          {"extra_params", en["extra_params"]},
          {"prechecks", e.study["prechecks"]},
          {"consent_version", e.consent_version}};
}

bool valid_external_id(const std::string& v) {
  if (v.empty() || v.size() > app::kMaxExternalId) return false;
  for (char c : v)
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-' || c == '.')) return false;
  return true;
}

// POST /api/studies/{id}/enrol
HttpResponse enrol(const RouterContext& ctx, const std::string& id, const std::string& body) {
  const auto e = experiment_or_404(*ctx.experiments, id);
  if (!has_enrolment(e)) throw HttpError(404, "not_found", "no study '" + id + "' (no public enrolment)");
  const json b = parse_body(body);
  only_fields(b, {"params"}, "");
  if (!b.contains("params") || !b["params"].is_object())
    throw HttpError(400, "invalid_document", "params is an object of the URL's parameters", "/params");
  const json& params = b["params"];
  const json& en = e.study["enrolment"];
  const std::string id_param = en["id_param"];
  const std::string at = "/params/" + id_param;
  if (!params.contains(id_param)) throw HttpError(400, "invalid_document", id_param + " is required", at);
  if (!params[id_param].is_string() || !valid_external_id(params[id_param].get<std::string>()))
    throw HttpError(400, "invalid_document",
                    id_param + " is 1 to " + std::to_string(app::kMaxExternalId) + " letters, digits, '_', '-' or '.'",
                    at);
  storage::ParticipantRecord p;
  p.experiment_id = id;
  p.external_id = params[id_param].get<std::string>();
  p.params = json::object();
  for (const auto& name : en["extra_params"]) {
    const std::string k = name;
    if (!params.contains(k)) continue;
    const json& v = params[k];
    if (!v.is_string() || v.get_ref<const std::string&>().size() > 256)
      throw HttpError(400, "invalid_document", k + " is a string of at most 256 bytes", "/params/" + k);
    p.params[k] = v;
  }
  p.access_code = live::random_hex(32);
  p.created_at = live::unix_ms();
  const std::optional<std::int64_t> quota =
      en["quota"].is_number() ? std::optional<std::int64_t>(en["quota"].get<std::int64_t>()) : std::nullopt;
  const storage::Enrol outcome = ctx.experiments->enrol(p, en["open"].get<bool>(), quota, order_rule(e));
  switch (outcome) {
    case storage::Enrol::kNoExperiment: throw HttpError(404, "not_found", "no study '" + id + "'");
    case storage::Enrol::kClosed:
      throw HttpError(409, "enrolment_closed", "this study is closed: it takes no new participants");
    case storage::Enrol::kFull:
      throw HttpError(409, "quota_full", "this study has all the participants it needs (its quota is reached)");
    case storage::Enrol::kWithdrawn:
      throw HttpError(403, "forbidden", "withdrawn: this participant withdrew from the study and may not take part again",
                      at);
    case storage::Enrol::kAdded:
    case storage::Enrol::kRejoined: break;
  }
  const bool rejoined = outcome == storage::Enrol::kRejoined;
  return json_response(rejoined ? 200 : 201, json({{"code", p.code},
                                                   {"access_code", p.access_code},
                                                   {"link", "/experiment.html?access=" + p.access_code},
                                                   {"rejoined", rejoined},
                                                   {"state", p.state}})
                                                 .dump());
}

json occasion_json(const storage::ExperimentRecord& e, const app::Occasion& o, bool with_items) {
  json j = {{"id", o.id}, {"when", o.when}, {"trial_index", o.trial_index ? json(*o.trial_index) : json(nullptr)}};
  if (with_items)
    for (const auto& q : e.study["questionnaires"])
      if (q["id"] == o.id) {
        j["kind"] = q["kind"];
        j["title"] = q.value("title", json(nullptr));
        j["items"] = q["items"];
      }
  return j;
}

json participant_view(const storage::ExperimentRecord& e, const storage::ParticipantRecord& p, const Progress& g) {
  json questionnaires = json::array();
  for (const auto& o : g.occasions) {
    json j = occasion_json(e, o, false);
    j["answered"] = g.answered.count({o.id, o.trial_index.value_or(-1)}) > 0;
    questionnaires.push_back(std::move(j));
  }
  const json study = has_study(e) ? e.study : app::default_study();
  json completion = nullptr;
  if (g.state == "completed" && has_study(e))
    completion = {{"url", study.value("completion_url", json(nullptr))}, {"code", study.value("completion_code", json(nullptr))}};
  return {{"code", p.code},
          {"source", p.source},
          {"external_id", p.external_id ? json(*p.external_id) : json(nullptr)},
          {"params", p.params},
          {"state", g.state},
          {"order", g.order},
          {"order_seed", p.order_seed ? json(*p.order_seed) : json(nullptr)},
          {"latin_row", p.latin_row ? json(*p.latin_row) : json(nullptr)},
          {"consent", consent_json(p.consent)},
          {"prechecks", p.prechecks},
          {"experiment",
           {{"id", e.id},
            {"name", e.name},
            {"instructions", e.instructions},
            {"consent", e.consent},
            {"consent_version", e.consent_version},
            {"consent_sha256", app::sha256_hex(e.consent)},
            {"break_seconds", e.break_seconds},
            {"study", app::public_study(study)}}},
          {"trials", trials_view(e, g, true)},
          {"next", g.next ? json(*g.next) : json(nullptr)},
          {"questionnaires", questionnaires},
          {"pending_questionnaire", g.pending ? occasion_json(e, *g.pending, true) : json(nullptr)},
          {"comprehension_passed", g.comprehension ? json(*g.comprehension) : json(nullptr)},
          {"completion", completion}};
}

}  // namespace

bool route_experiments(const RouterContext& ctx, HttpRequest& req, const Target& t,
                       const std::vector<std::string>& seg, const Router::Reply& reply) {
  const std::size_t n = seg.size();
  const bool admin_route = n >= 2 && n <= 5 && seg[1] == "experiments";
  const bool participant_route = n >= 2 && seg[1] == "participant";
  const bool studies_route = n >= 3 && n <= 4 && seg[1] == "studies";
  if (!admin_route && !participant_route && !studies_route) return false;
  if (!ctx.experiments) {
    reply(error_response(503, "experiments_unavailable", "this server keeps no experiments"));
    return true;
  }
  // on the blocking pool, every exception mapped to its error document
  auto run = [&ctx, reply](auto fn) { on_blocking(ctx, std::move(fn), reply); };
  auto method = [&](std::initializer_list<const char*> allowed) { require_method(req, allowed); };

  try {
    // the public link's (no credential): GET /api/studies/{id}, POST /api/studies/{id}/enrol
    if (studies_route) {
      if (n == 3) {
        method({"GET"});
        no_query(t);
        run([&ctx, id = seg[2]] {
          auto e = ctx.experiments->get(id);
          if (!e) throw HttpError(404, "not_found", "no study '" + id + "'");
          return json_response(200, study_face(ctx, *e).dump());
        });
        return true;
      }
      if (seg[3] != "enrol") throw HttpError(404, "not_found", "no such API route: " + t.path);
      method({"POST"});
      no_query(t);
      run([&ctx, id = seg[2], body = std::move(req.body)] { return enrol(ctx, id, body); });
      return true;
    }
    if (participant_route) {
      const std::string credential(bearer(req).value_or(std::string_view()));
      // GET /api/participant
      if (n == 2) {
        method({"GET"});
        no_query(t);
        run([&ctx, credential] {
          const auto p = participant_or_403(ctx, credential);
          const auto e = experiment_or_404(*ctx.experiments, p.experiment_id);
          return json_response(200, participant_view(e, p, progress_of(ctx, e, p)).dump());
        });
        return true;
      }
      // GET /api/participant/ping: the round-trip check
      if (n == 3 && seg[2] == "ping") {
        method({"GET"});
        run([&ctx, credential] {
          participant_or_403(ctx, credential);
          return json_response(200, json({{"t", live::unix_ms()}}).dump());
        });
        return true;
      }
      // POST /api/participant/prechecks
      if (n == 3 && seg[2] == "prechecks") {
        method({"POST"});
        no_query(t);
        run([&ctx, credential, body = std::move(req.body)] {
          const auto p = participant_or_403(ctx, credential);
          const auto e = experiment_or_404(*ctx.experiments, p.experiment_id);
          const json b = parse_body(body);
          only_fields(b, {"passed", "checks", "user_agent"}, "");
          if (b.contains("passed") && !b["passed"].is_boolean())
            throw HttpError(400, "invalid_document", "passed is true or false", "/passed");
          if (!b.contains("checks") || !b["checks"].is_object())
            throw HttpError(400, "invalid_document", "checks is an object of what the page measured", "/checks");
          for (const auto& c : b["checks"].items())
            if (!c.value().is_object())
              throw HttpError(400, "invalid_document", "a check is an object {\"ok\", \"value\"}", "/checks/" + c.key());
          const std::string ua = text_field(b, "user_agent", "", false, 1000, false);
          const Progress g = progress_of(ctx, e, p);
          if (g.any_run)
            throw HttpError(409, "conflict", "the pre-checks come before the trials: this participant has started");
          const auto reasons = app::judge_prechecks(prechecks_of(e), b["checks"]);
          const bool passed = reasons.empty();
          const std::string state = passed ? g.state : "screened_out";
          json record = {{"passed", passed},
                         {"client_passed", b.value("passed", json(nullptr))},
                         {"reasons", reasons},
                         {"checks", b["checks"]},
                         {"user_agent", ua},
                         {"at", live::unix_ms()}};
          ctx.experiments->set_prechecks(p.id, record, state);
          const json study = has_study(e) ? e.study : app::default_study();
          return json_response(200, json({{"state", state},
                                          {"passed", passed},
                                          {"reasons", reasons},
                                          {"redirect", passed ? json(nullptr) : opt_field(study, "screened_out_url")},
                                          {"code", passed ? json(nullptr) : opt_field(study, "screened_out_code")}})
                                        .dump());
        });
        return true;
      }
      // POST /api/participant/consent
      if (n == 3 && seg[2] == "consent") {
        method({"POST"});
        no_query(t);
        run([&ctx, credential, body = std::move(req.body)] {
          const auto p = participant_or_403(ctx, credential);
          const auto e = experiment_or_404(*ctx.experiments, p.experiment_id);
          const json b = parse_body(body);
          only_fields(b, {"version", "text_sha256"}, "");
          const std::string version = text_field(b, "version", "", true, 64, false);
          const std::string hash = text_field(b, "text_sha256", "", true, 64, false);
          if (version != e.consent_version || hash != app::sha256_hex(e.consent))
            throw HttpError(409, "consent_changed",
                            "the consent text changed (its version is " + e.consent_version +
                                "): reload the page and read it again",
                            version != e.consent_version ? "/version" : "/text_sha256");
          storage::ConsentRecord c{live::unix_ms(), version, hash};
          const bool added = ctx.experiments->add_consent(p.id, c);
          if (!added) c = *ctx.experiments->participant(e.id, p.code)->consent;
          else if (p.state == "enrolled") ctx.experiments->set_state(p.id, "consented");
          return json_response(added ? 201 : 200, consent_json(c).dump());
        });
        return true;
      }
      // POST /api/participant/comprehension
      if (n == 3 && seg[2] == "comprehension") {
        method({"POST"});
        no_query(t);
        run([&ctx, credential, body = std::move(req.body)] {
          const auto p = participant_or_403(ctx, credential);
          const auto e = experiment_or_404(*ctx.experiments, p.experiment_id);
          const json q = has_study(e) ? e.study.value("comprehension", json(nullptr)) : json(nullptr);
          if (!q.is_object()) throw HttpError(404, "not_found", "this experiment asks no comprehension question");
          require_consent(e, p);
          const json b = parse_body(body);
          only_fields(b, {"answer"}, "");
          const std::int64_t choices = std::int64_t(q["choices"].size());
          if (!b.contains("answer") || !b["answer"].is_number_integer() || b["answer"].get<std::int64_t>() < 0 ||
              b["answer"].get<std::int64_t>() >= choices)
            throw HttpError(400, "invalid_document",
                            "answer is the index of a choice, 0 to " + std::to_string(choices - 1), "/answer");
          const int answer = b["answer"].get<int>();
          const bool correct = answer == q["answer"].get<int>();
          const std::int64_t attempts = ctx.experiments->add_comprehension(p.id, answer, correct, live::unix_ms());
          return json_response(200, json({{"correct", correct}, {"attempts", attempts}}).dump());
        });
        return true;
      }
      // POST /api/participant/questionnaires/{qid}
      if (n == 4 && seg[2] == "questionnaires") {
        method({"POST"});
        no_query(t);
        run([&ctx, credential, qid = seg[3], body = std::move(req.body)] {
          const auto p = participant_or_403(ctx, credential);
          const auto e = experiment_or_404(*ctx.experiments, p.experiment_id);
          const json* q = nullptr;
          if (has_study(e))
            for (const auto& x : e.study["questionnaires"])
              if (x["id"] == qid) q = &x;
          if (!q) throw HttpError(404, "not_found", "this experiment has no questionnaire '" + qid + "'");
          require_consent(e, p);
          const json b = parse_body(body);
          only_fields(b, {"trial_index", "answers"}, "");
          std::optional<int> trial;
          if (b.contains("trial_index") && !b["trial_index"].is_null()) {
            if (!b["trial_index"].is_number_integer())
              throw HttpError(400, "invalid_document", "trial_index is a trial's index or null", "/trial_index");
            trial = b["trial_index"].get<int>();
          }
          if (!b.contains("answers")) throw HttpError(400, "invalid_document", "answers are required", "/answers");
          const Progress g = progress_of(ctx, e, p);
          const app::Occasion* occasion = nullptr;
          for (const auto& o : g.occasions)
            if (o.id == qid && o.trial_index == trial) occasion = &o;
          if (!occasion)
            throw HttpError(400, "invalid_document",
                            trial ? "questionnaire '" + qid + "' is not asked after trial " + std::to_string(*trial)
                                  : "questionnaire '" + qid + "' is asked after a trial: give its trial_index",
                            "/trial_index");
          if (!app::occasion_due(*occasion, g.order, g.states))
            throw HttpError(409, "questionnaire_not_due",
                            trial ? "trial " + std::to_string(*trial) + " is not completed yet"
                                  : "questionnaire '" + qid + "' comes after every trial is completed",
                            "/trial_index");
          const json scores = app::check_answers(*q, b["answers"]);
          storage::AnswerRecord a;
          a.questionnaire = qid;
          if (trial) a.trial_index = *trial;
          a.answers = b["answers"];
          a.scores = scores;
          a.at = live::unix_ms();
          const auto id = ctx.experiments->add_answer(p.id, a);
          if (!id)
            throw HttpError(409, "already_answered",
                            "questionnaire '" + qid + "' was answered already" +
                                (trial ? " for trial " + std::to_string(*trial) : std::string()));
          return json_response(201, json({{"id", *id},
                                          {"questionnaire", qid},
                                          {"trial_index", trial ? json(*trial) : json(nullptr)},
                                          {"answers", a.answers},
                                          {"scores", scores},
                                          {"at", a.at}})
                                        .dump());
        });
        return true;
      }
      // POST /api/participant/trials/{index}/session
      if (n == 5 && seg[2] == "trials" && seg[4] == "session") {
        method({"POST"});
        no_query(t);
        live::Services& svc = ctx.services;
        if (svc.registry.closed()) throw HttpError(503, "shutting_down", "the server is shutting down");
        run([&ctx, &svc, credential, index_text = seg[3], body = std::move(req.body)]() -> HttpResponse {
          const auto p = participant_or_403(ctx, credential);
          if (body.find_first_not_of(" \t\r\n") != std::string::npos) only_fields(parse_body(body), {}, "");
          const auto e = experiment_or_404(*ctx.experiments, p.experiment_id);
          int index = -1;
          const auto r = std::from_chars(index_text.data(), index_text.data() + index_text.size(), index);
          if (r.ec != std::errc() || r.ptr != index_text.data() + index_text.size() || index < 0 ||
              std::size_t(index) >= e.trials.size())
            throw HttpError(404, "not_found",
                            "no trial '" + index_text + "': this experiment's trials are 0 to " +
                                std::to_string(e.trials.size() - 1));
          const Progress g = progress_of(ctx, e, p);
          const auto& states = g.states;
          const auto next = g.next;
          if (!next)
            throw HttpError(409, "trial_out_of_order", "every trial of this experiment is completed already");
          if (index != *next)
            throw HttpError(409, "trial_out_of_order",
                            "trial " + std::to_string(index) + " is not next: trial " + std::to_string(*next) +
                                " comes first (trials run in order; an aborted or invalid one is repeated)");
          require_consent(e, p);
          if (g.pending)
            throw HttpError(409, "questionnaire_pending",
                            "questionnaire '" + g.pending->id + "' is due first (POST /api/participant/questionnaires/" +
                                g.pending->id + ")");
          if (g.comprehension != true && has_study(e) && e.study.value("comprehension", json(nullptr)).is_object() &&
              !e.trials[std::size_t(index)].practice) {
            bool first_real = true;
            for (int i : g.order) {
              if (i == index) break;
              if (!e.trials[std::size_t(i)].practice) first_real = false;
            }
            if (first_real)
              throw HttpError(409, "comprehension_required",
                              "answer the comprehension question rightly before the first real trial");
          }
          if (states[std::size_t(index)].status == "running")
            throw HttpError(409, "trial_running",
                            "trial " + std::to_string(index) +
                                " is being run in another session; it can be started again once that one ends");
          const auto& trial = e.trials[std::size_t(index)];
          storage::RunLink link;
          link.experiment_id = e.id;
          link.trial_index = index;
          link.practice = trial.practice;
          HttpResponse opened = open_session(svc, trial.scenario, "", p.code, std::move(link));
          if (p.id != 0 && g.state != "in_progress") ctx.experiments->set_state(p.id, "in_progress");
          return opened;
        });
        return true;
      }
      throw HttpError(404, "not_found", "no such API route: " + t.path);
    }

    // the admin's: /api/experiments, /api/experiments/{id}, .../participants, .../report
    require_admin(ctx, req, "the experiment endpoints");
    if (n == 2) {
      if (req.method == "POST") {
        no_query(t);
        run([&ctx, body = std::move(req.body)] {
          storage::ExperimentRecord e = parse_experiment(parse_body(body));
          e.id = live::make_id();
          e.created_at = live::unix_ms();
          ctx.experiments->create(e);
          return json_response(201, experiment_json(e).dump());
        });
        return true;
      }
      method({"GET", "POST"});
      int limit = 50, offset = 0;
      for (const auto& [k, v] : t.query) {
        if (k == "limit") limit = int_param(k, v, 1, 1000);
        else if (k == "offset") offset = int_param(k, v, 0, 1 << 30);
        else throw HttpError(400, "invalid_parameter", "unknown query parameter '" + k + "'", k);
      }
      run([&ctx, limit, offset] {
        std::int64_t total = 0;
        json list = json::array();
        for (const auto& e : ctx.experiments->list(limit, offset, total)) list.push_back(experiment_json(e));
        return json_response(200, json({{"experiments", list}, {"total", total}, {"limit", limit},
                                        {"offset", offset}}).dump());
      });
      return true;
    }
    const std::string id = seg[2];
    if (n == 3) {
      method({"GET"});
      no_query(t);
      run([&ctx, id] { return json_response(200, experiment_json(experiment_or_404(*ctx.experiments, id)).dump()); });
      return true;
    }
    if (n == 5 && seg[3] == "participants") {
      // GET /api/experiments/{id}/participants/{code}: with the access code, to hand a lost link out again
      method({"GET"});
      no_query(t);
      run([&ctx, id, code = seg[4]] {
        const auto e = experiment_or_404(*ctx.experiments, id);
        const auto p = ctx.experiments->participant(id, code);
        if (!p) throw HttpError(404, "not_found", "no participant '" + code + "' in experiment '" + id + "'");
        json one = participant_admin_json(e, *p, progress_of(ctx, e, *p));
        if (p->state != "withdrawn") {
          one["access_code"] = p->access_code;
          one["link"] = "/experiment.html?access=" + p->access_code;
        }
        return json_response(200, one.dump());
      });
      return true;
    }
    if (n == 5) throw HttpError(404, "not_found", "no such API route: " + t.path);
    if (seg[3] == "participants") {
      if (req.method == "POST") {
        no_query(t);
        run([&ctx, id, body = std::move(req.body)] {
          const json b = parse_body(body);
          only_fields(b, {"code"}, "");
          if (!b.contains("code")) throw HttpError(400, "invalid_document", "code is required", "/code");
          if (!b["code"].is_string() || !valid_code(b["code"].get<std::string>()))
            throw HttpError(400, "invalid_document",
                            "code is 1 to " + std::to_string(kMaxCode) + " letters, digits, '_' or '-'", "/code");
          storage::ParticipantRecord p;
          p.experiment_id = id;
          p.code = b["code"].get<std::string>();
          p.access_code = live::random_hex(32);  // 256 bits from the kernel's CSPRNG
          p.created_at = live::unix_ms();
          const auto e = ctx.experiments->get(id);
          if (!e) throw HttpError(404, "not_found", "no experiment '" + id + "'");
          switch (ctx.experiments->add_participant(p, order_rule(*e))) {
            case storage::AddParticipant::kNoExperiment:
              throw HttpError(404, "not_found", "no experiment '" + id + "'");
            case storage::AddParticipant::kDuplicateCode:
              throw HttpError(409, "duplicate_participant",
                              "the code '" + p.code + "' is taken in this experiment already", "/code");
            case storage::AddParticipant::kAdded:
              break;
          }
          return json_response(201, json({{"code", p.code},
                                          {"access_code", p.access_code},
                                          {"link", "/experiment.html?access=" + p.access_code},
                                          {"created_at", p.created_at},
                                          {"source", p.source},
                                          {"order", order_of(*e, p)},
                                          {"order_seed", p.order_seed ? json(*p.order_seed) : json(nullptr)},
                                          {"latin_row", p.latin_row ? json(*p.latin_row) : json(nullptr)}})
                                        .dump());
        });
        return true;
      }
      method({"GET", "POST"});
      no_query(t);
      run([&ctx, id] {
        const auto e = experiment_or_404(*ctx.experiments, id);
        json list = json::array();
        const auto all = ctx.experiments->trial_runs(id);
        const auto validity = validity_of(ctx, e, all);
        for (const auto& p : ctx.experiments->participants(id))
          list.push_back(participant_admin_json(e, p, progress_of(ctx, e, p, &all, &validity)));
        return json_response(200, json({{"participants", list}}).dump());
      });
      return true;
    }
    // PATCH /api/experiments/{id}/study: open or close the enrolment, change its quota
    if (seg[3] == "study") {
      method({"PATCH"});
      no_query(t);
      run([&ctx, id, body = std::move(req.body)] {
        auto e = experiment_or_404(*ctx.experiments, id);
        e.study = app::patch_enrolment(e.study, parse_body(body));
        ctx.experiments->set_study(id, e.study);
        return json_response(200, experiment_json(e).dump());
      });
      return true;
    }
    if (seg[3] == "monitor") {
      method({"GET"});
      no_query(t);
      run([&ctx, id] { return json_response(200, monitor_json(ctx, experiment_or_404(*ctx.experiments, id)).dump()); });
      return true;
    }
    if (seg[3] == "report") {
      method({"GET"});
      bool csv = false;
      for (const auto& [k, v] : t.query) {
        if (k != "format") throw HttpError(400, "invalid_parameter", "unknown query parameter '" + k + "'", k);
        if (v != "json" && v != "csv") throw HttpError(400, "invalid_parameter", "format is json or csv", k);
        csv = v == "csv";
      }
      run([&ctx, id, csv] {
        const json rep = build_report(ctx, experiment_or_404(*ctx.experiments, id));
        if (!csv) return json_response(200, rep.dump());
        HttpResponse r;
        r.content_type = "text/csv; charset=utf-8";
        r.body = app::report_csv(rep);
        r.headers.emplace_back("Content-Disposition", "attachment; filename=\"experiment-" + id + "-report.csv\"");
        return r;
      });
      return true;
    }
    throw HttpError(404, "not_found", "no such API route: " + t.path);
  } catch (...) {
    reply(error_for(std::current_exception()));
    return true;
  }
}

}  // namespace rovlab::net

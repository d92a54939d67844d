// Experiments over REST (docs/EXPERIMENTS.md, PROTOCOL.md): the admin's endpoints (create, list
// and read experiments, add and list participants, the report) and the participant's (their
// trials, a session for the next one). Thin handlers over ExperimentStore, the live registry and
// the report; everything that touches the database runs on the blocking pool.
#include <boost/asio/post.hpp>
#include <charconv>
#include <cmath>
#include <iostream>
#include <set>
#include <sstream>

#include "auth.hpp"
#include "rovlab/core/operator.hpp"
#include "rovlab/io/documents.hpp"
#include "rovlab/app/report.hpp"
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
  only_fields(t, {"scenario", "camera", "label", "duration"}, at);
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
  only_fields(b, {"name", "instructions", "consent", "break_seconds", "trials"}, "");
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
  return e;
}

json trial_json(const storage::ExperimentTrial& t) {
  return {{"index", t.index},
          {"label", t.label},
          {"scenario_name", t.scenario_name},
          {"camera", t.camera},
          {"duration", t.duration}};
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
          {"participants", e.participants}};
}

bool valid_code(const std::string& c) {
  if (c.empty() || c.size() > kMaxCode) return false;
  for (char ch : c)
    if (!(std::isalnum(static_cast<unsigned char>(ch)) || ch == '_' || ch == '-')) return false;
  return true;
}

// {"index", "status", "run_id"} of each trial of one participant
std::vector<app::TrialState> states_of(storage::ExperimentStore& store, const storage::ExperimentRecord& e,
                                           const std::string& code) {
  return app::trial_states(e.trials.size(), store.trial_runs(e.id, code));
}

json states_json(const std::vector<app::TrialState>& states) {
  json out = json::array();
  for (const auto& s : states)
    out.push_back({{"index", s.index}, {"status", s.status}, {"run_id", s.run_id ? json(*s.run_id) : json(nullptr)}});
  return out;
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
  for (const auto& p : ctx.experiments->participants(e.id)) codes.push_back(p.code);
  // each participant's trial counts once, with the run its status is of (the completed one): two
  // sessions of the same trial started together cannot both enter the tables
  const auto all = ctx.experiments->trial_runs(e.id);
  std::set<std::string> settled;
  for (const auto& code : codes) {
    std::vector<storage::TrialRun> mine;
    for (const auto& r : all)
      if (r.participant == code) mine.push_back(r);
    for (const auto& s : app::trial_states(e.trials.size(), mine))
      if (s.run_id) settled.insert(*s.run_id);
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
  return std::move(*p);
}

json participant_view(const storage::ExperimentRecord& e, const storage::ParticipantRecord& p,
                      const std::vector<app::TrialState>& states) {
  json trials = json::array();
  for (const auto& t : e.trials) {
    json j = trial_json(t);
    const auto& s = states[std::size_t(t.index)];
    j["status"] = s.status;
    j["run_id"] = s.run_id ? json(*s.run_id) : json(nullptr);
    trials.push_back(std::move(j));
  }
  const auto next = app::next_trial(states);
  return {{"code", p.code},
          {"experiment",
           {{"id", e.id},
            {"name", e.name},
            {"instructions", e.instructions},
            {"consent", e.consent},
            {"break_seconds", e.break_seconds}}},
          {"trials", trials},
          {"next", next ? json(*next) : json(nullptr)}};
}

}  // namespace

bool route_experiments(const RouterContext& ctx, HttpRequest& req, const Target& t,
                       const std::vector<std::string>& seg, const Router::Reply& reply) {
  const std::size_t n = seg.size();
  const bool admin_route = n >= 2 && n <= 5 && seg[1] == "experiments";
  const bool participant_route = n >= 2 && seg[1] == "participant";
  if (!admin_route && !participant_route) return false;
  if (!ctx.experiments) {
    reply(error_response(503, "experiments_unavailable", "this server keeps no experiments"));
    return true;
  }
  // on the blocking pool, every exception mapped to its error document
  auto run = [&ctx, reply](auto fn) { on_blocking(ctx, std::move(fn), reply); };
  auto method = [&](std::initializer_list<const char*> allowed) { require_method(req, allowed); };

  try {
    if (participant_route) {
      const std::string credential(bearer(req).value_or(std::string_view()));
      // GET /api/participant
      if (n == 2) {
        method({"GET"});
        no_query(t);
        run([&ctx, credential] {
          const auto p = participant_or_403(ctx, credential);
          const auto e = experiment_or_404(*ctx.experiments, p.experiment_id);
          return json_response(200, participant_view(e, p, states_of(*ctx.experiments, e, p.code)).dump());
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
          const auto states = states_of(*ctx.experiments, e, p.code);
          const auto next = app::next_trial(states);
          if (!next)
            throw HttpError(409, "trial_out_of_order", "every trial of this experiment is completed already");
          if (index != *next)
            throw HttpError(409, "trial_out_of_order",
                            "trial " + std::to_string(index) + " is not next: trial " + std::to_string(*next) +
                                " comes first (trials run in order; an aborted one is repeated)");
          if (states[std::size_t(index)].status == "running")
            throw HttpError(409, "trial_running",
                            "trial " + std::to_string(index) +
                                " is being run in another session; it can be started again once that one ends");
          const auto& trial = e.trials[std::size_t(index)];
          storage::RunLink link;
          link.experiment_id = e.id;
          link.trial_index = index;
          return open_session(svc, trial.scenario, "", p.code, std::move(link));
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
        return json_response(200, json({{"code", p->code},
                                        {"access_code", p->access_code},
                                        {"link", "/experiment.html?access=" + p->access_code},
                                        {"created_at", p->created_at},
                                        {"trials", states_json(states_of(*ctx.experiments, e, p->code))}})
                                      .dump());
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
          switch (ctx.experiments->add_participant(p)) {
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
                                          {"created_at", p.created_at}})
                                        .dump());
        });
        return true;
      }
      method({"GET", "POST"});
      no_query(t);
      run([&ctx, id] {
        const auto e = experiment_or_404(*ctx.experiments, id);
        json list = json::array();
        for (const auto& p : ctx.experiments->participants(id))
          list.push_back({{"code", p.code},
                          {"created_at", p.created_at},
                          {"trials", states_json(states_of(*ctx.experiments, e, p.code))}});
        return json_response(200, json({{"participants", list}}).dump());
      });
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

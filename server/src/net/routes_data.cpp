// Data rights and export over REST (issue 15; docs/EXPERIMENTS.md "Data rights and export",
// PROTOCOL.md): a participant's withdrawal, the experimenter's deletion of a participant, a run
// or an experiment, the audit log, and the experiment's export zip. Thin handlers over
// storage::DataStore, storage::ExportReader and app::export_experiment; everything that touches
// the database runs on the blocking pool.
#include <chrono>
#include <condition_variable>
#include <mutex>
#include <set>

#include "auth.hpp"
#include "rovlab/app/export.hpp"
#include "rovlab/app/study.hpp"
#include "rovlab/storage/experiments.hpp"
#include "rovlab/storage/data_rights.hpp"
#include "route_util.hpp"
#include "routes_data.hpp"

namespace rovlab::net {

using nlohmann::json;

namespace {

// the live sessions of this server that record (or would record) one participant's trials
std::vector<std::shared_ptr<live::LiveSession>> sessions_of(live::Registry& registry, const std::string& experiment_id,
                                                            const std::string& code) {
  std::vector<std::shared_ptr<live::LiveSession>> out;
  for (auto& s : registry.all())
    if (s->participant() == code && s->link().experiment_id == experiment_id) out.push_back(s);
  return out;
}

// aborts the sessions and waits (at most `bound`) until each has stored its end
void abort_and_wait(const std::vector<std::shared_ptr<live::LiveSession>>& sessions, std::chrono::seconds bound) {
  struct Wait {
    std::mutex m;
    std::condition_variable cv;
    std::size_t left = 0;
  };
  auto w = std::make_shared<Wait>();
  w->left = sessions.size();
  for (const auto& s : sessions)
    s->abort([w](const live::EndResult&) {
      std::lock_guard lock(w->m);
      --w->left;
      w->cv.notify_all();
    });
  std::unique_lock lock(w->m);
  w->cv.wait_for(lock, bound, [&] { return w->left == 0; });
}

json counts_of(const storage::AuditEntry& e) { return e.counts; }

json audit_json(const storage::AuditEntry& e) {
  return {{"id", e.id},
          {"at", e.at},
          {"action", e.action},
          {"by", e.by},
          {"experiment_id", e.experiment_id ? json(*e.experiment_id) : json(nullptr)},
          {"participant", e.participant ? json(*e.participant) : json(nullptr)},
          {"run_ids", e.run_ids},
          {"counts", e.counts}};
}

HttpError run_live(const std::string& run_id, const std::string& what) {
  return HttpError(409, "run_live",
                   "run '" + run_id + "' is live (its session is running): " + what +
                       " once it has ended (stopped, completed or aborted)");
}

// the body of a withdrawal or a DELETE: nothing, or an empty object
void empty_body(const std::string& body) {
  if (body.find_first_not_of(" \t\r\n") == std::string::npos) return;
  const json b = parse_json_body(body);
  if (!b.is_object()) throw HttpError(400, "invalid_document", "the body is an empty JSON object (or none)", "/");
  for (const auto& item : b.items())
    throw HttpError(400, "invalid_document", "unknown field '" + item.key() + "'", "/" + item.key());
}

// a DELETE of one participant, the experimenter's: a session of theirs that is running stops
// it (409 run_live); one opened but not started (no run yet) is aborted first, so it cannot
// start a run for a participant who is gone
HttpResponse delete_participant(const RouterContext& ctx, const std::string& id, const std::string& code) {
  auto sessions = sessions_of(ctx.services.registry, id, code);
  for (const auto& s : sessions)
    if (s->state() != live::State::kReady) throw run_live(s->id(), "delete the participant");
  abort_and_wait(sessions, std::chrono::seconds(10));
  const auto out = ctx.data->delete_participant(id, code, live::unix_ms());
  switch (out.status) {
    case storage::DeleteStatus::kNotFound:
      throw HttpError(404, "not_found", "no participant '" + code + "' in experiment '" + id + "'");
    case storage::DeleteStatus::kRunLive: throw run_live(out.live_run, "delete the participant");
    case storage::DeleteStatus::kWithdrawn:
      throw HttpError(409, "conflict",
                      "participant '" + code +
                          "' withdrew: their data are deleted already, and their row stays so that their platform id "
                          "cannot enrol again (deleting the experiment removes it)");
    case storage::DeleteStatus::kDone: break;
  }
  return json_response(200, json({{"deleted", counts_of(out.entry)}, {"audit", audit_json(out.entry)}}).dump());
}

HttpResponse delete_experiment(const RouterContext& ctx, const std::string& id) {
  std::vector<std::shared_ptr<live::LiveSession>> ready;
  for (auto& s : ctx.services.registry.all()) {
    if (s->link().experiment_id != id) continue;
    if (s->state() != live::State::kReady) throw run_live(s->id(), "delete the experiment");
    ready.push_back(s);
  }
  abort_and_wait(ready, std::chrono::seconds(10));
  const auto out = ctx.data->delete_experiment(id, live::unix_ms());
  switch (out.status) {
    case storage::DeleteStatus::kWithdrawn:  // (not an outcome of this deletion)
    case storage::DeleteStatus::kNotFound: throw HttpError(404, "not_found", "no experiment '" + id + "'");
    case storage::DeleteStatus::kRunLive: throw run_live(out.live_run, "delete the experiment");
    case storage::DeleteStatus::kDone: break;
  }
  return json_response(200, json({{"deleted", counts_of(out.entry)}, {"audit", audit_json(out.entry)}}).dump());
}

HttpResponse delete_run(const RouterContext& ctx, const std::string& run_id) {
  // a run keeps its session's id: a session of this server still holding it is live
  if (const auto s = ctx.services.registry.find(run_id); s && s->state() != live::State::kReady)
    throw run_live(run_id, "delete it");
  const auto out = ctx.data->delete_run(run_id, live::unix_ms());
  switch (out.status) {
    case storage::DeleteStatus::kWithdrawn:  // (not an outcome of this deletion)
    case storage::DeleteStatus::kNotFound: throw HttpError(404, "not_found", "no run '" + run_id + "'");
    case storage::DeleteStatus::kRunLive: throw run_live(out.live_run, "delete it");
    case storage::DeleteStatus::kDone: break;
  }
  return json_response(200, json({{"deleted", counts_of(out.entry)}, {"audit", audit_json(out.entry)}}).dump());
}

// the participant's own withdrawal: their open sessions are aborted (stored) first, then
// everything of theirs is deleted and their access code replaced in one transaction
HttpResponse withdraw(const RouterContext& ctx, const std::string& credential) {
  if (credential.empty())
    throw HttpError(401, "unauthorized",
                    "withdrawal needs the header Authorization: Bearer <access code> (the code of the participant's "
                    "link)");
  const auto p = participant_of(*ctx.experiments, credential);
  if (!p) throw HttpError(403, "forbidden", "this credential is no participant's access code");
  abort_and_wait(sessions_of(ctx.services.registry, p->experiment_id, p->code), std::chrono::seconds(10));
  const auto out = ctx.data->withdraw(p->experiment_id, p->code, live::make_token(), live::unix_ms());
  switch (out.status) {
    case storage::DeleteStatus::kNotFound:
    case storage::DeleteStatus::kWithdrawn:
      throw HttpError(403, "forbidden", "this participant has withdrawn already");
    case storage::DeleteStatus::kRunLive:
      // a run of theirs another server is recording (several servers on one database)
      throw run_live(out.live_run, "withdraw again");
    case storage::DeleteStatus::kDone: break;
  }
  // a session opened in the moment before the code was replaced never starts a run
  for (const auto& s : sessions_of(ctx.services.registry, p->experiment_id, p->code)) s->abort([](const live::EndResult&) {});
  return json_response(200, json({{"withdrawn", true}, {"deleted", counts_of(out.entry)}}).dump());
}

// The completed trial runs not judged yet against the study's validity criteria are judged now
// and kept (0011's trial_validity is computed once, when a trial's status is first needed: the
// same rule as routes_experiments.cpp's validity_of, which its pages trigger), so the export's
// valid / invalid columns never depend on whether someone looked at the participant first.
void judge_unjudged(const RouterContext& ctx, const std::string& id) {
  const auto e = ctx.experiments->get(id);
  if (!e || !e->study.is_object() || !e->study.contains("validity")) return;
  const json& criteria = e->study["validity"];
  if (!criteria.value("min_seconds", json(nullptr)).is_number() &&
      !criteria.value("min_input_activity", json(nullptr)).is_number())
    return;
  std::set<std::string> judged;
  for (const auto& v : ctx.experiments->validity(id)) judged.insert(v.run_id);
  for (const auto& r : ctx.experiments->trial_runs(id)) {
    if (r.status != "completed" || judged.count(r.run_id)) continue;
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
    const app::Validity v = app::judge_validity(criteria, seconds, app::input_activity(axes, applied));
    ctx.experiments->set_validity({r.run_id, v.valid, v.reason, v.sim_seconds, v.input_activity});
  }
}

HttpResponse export_zip(const RouterContext& ctx, const std::string& id) {
  judge_unjudged(ctx, id);
  storage::ExportReader reader(ctx.services.storage.path());
  std::optional<app::ExportArchive> a;
  try {
    a = app::export_experiment(reader, id, live::unix_ms());
  } catch (const std::length_error& e) {
    throw HttpError(413, "export_too_large", std::string(e.what()) + "; export fewer runs (delete some) or ask the operator");
  }
  if (!a) throw HttpError(404, "not_found", "no experiment '" + id + "'");
  HttpResponse r;
  r.content_type = "application/zip";
  r.body = std::move(a->zip);
  r.headers.emplace_back("Content-Disposition", "attachment; filename=\"" + a->filename + "\"");
  return r;
}

}  // namespace

bool route_data(const RouterContext& ctx, HttpRequest& req, const Target& t, const std::vector<std::string>& seg,
                const Router::Reply& reply) {
  const std::size_t n = seg.size();
  const bool get = req.method == "GET" || req.method == "HEAD";
  const bool withdraw_route = n == 3 && seg[1] == "participant" && seg[2] == "withdraw";
  const bool audit_route = n == 2 && seg[1] == "audit";
  const bool export_route = n == 4 && seg[1] == "experiments" && seg[3] == "export";
  // the resources that gain DELETE: everything but GET of them stays where it was
  const bool experiment_route = n == 3 && seg[1] == "experiments" && !get;
  const bool participant_route = n == 5 && seg[1] == "experiments" && seg[3] == "participants" && !get;
  const bool run_route = n == 3 && seg[1] == "runs" && !get;
  if (!withdraw_route && !audit_route && !export_route && !experiment_route && !participant_route && !run_route)
    return false;
  auto run = [&ctx, reply](auto fn) { on_blocking(ctx, std::move(fn), reply); };
  try {
    if (!ctx.data || !ctx.experiments)
      throw HttpError(503, "experiments_unavailable", "this server keeps no experiments");
    if (withdraw_route) {
      require_method(req, {"POST"});
      no_query(t);
      const std::string credential(bearer(req).value_or(std::string_view()));
      run([&ctx, credential, body = std::move(req.body)] {
        empty_body(body);
        return withdraw(ctx, credential);
      });
      return true;
    }
    if (audit_route) {
      require_method(req, {"GET"});
      require_admin(ctx, req, "the audit log");
      int limit = 100, offset = 0;
      for (const auto& [k, v] : t.query) {
        if (k == "limit") limit = int_param(k, v, 1, 1000);
        else if (k == "offset") offset = int_param(k, v, 0, 1 << 30);
        else throw HttpError(400, "invalid_parameter", "unknown query parameter '" + k + "'", k);
      }
      run([&ctx, limit, offset] {
        std::int64_t total = 0;
        json entries = json::array();
        for (const auto& e : ctx.data->audit(limit, offset, total)) entries.push_back(audit_json(e));
        return json_response(
            200, json({{"entries", entries}, {"total", total}, {"limit", limit}, {"offset", offset}}).dump());
      });
      return true;
    }
    if (export_route) {
      require_method(req, {"GET"});
      require_admin(ctx, req, "the export");
      no_query(t);
      run([&ctx, id = seg[2]] { return export_zip(ctx, id); });
      return true;
    }
    // DELETE /api/experiments/{id}, /api/experiments/{id}/participants/{code}, /api/runs/{id}
    require_method(req, {"GET", "DELETE"});
    require_admin(ctx, req, run_route ? "deleting a run" : "the experiment endpoints");
    no_query(t);
    empty_body(req.body);
    if (experiment_route) run([&ctx, id = seg[2]] { return delete_experiment(ctx, id); });
    else if (participant_route) run([&ctx, id = seg[2], code = seg[4]] { return delete_participant(ctx, id, code); });
    else run([&ctx, id = seg[2]] { return delete_run(ctx, id); });
    return true;
  } catch (...) {
    reply(error_for(std::current_exception()));
    return true;
  }
}

}  // namespace rovlab::net

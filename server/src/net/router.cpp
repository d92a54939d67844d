// The REST API of PROTOCOL.md. Cheap answers (health, catalog, live-session snapshots) are made
// on the calling I/O thread; anything that reads the database or builds a simulation is posted
// to the blocking pool and answered from there.
#include <boost/asio/post.hpp>
#include <charconv>
#include <fstream>
#include <iostream>
#include <sstream>

#include "rovlab/app/access.hpp"
#include "rovlab/app/runs.hpp"
#include "rovlab/io/documents.hpp"
#include "rovlab/net/errors.hpp"
#include "rovlab/net/routes_jobs.hpp"
#include "rovlab/net/router.hpp"
#include "rovlab/net/static_files.hpp"
#include "rovlab/io/run_io.hpp"
#include "auth.hpp"
#include "route_util.hpp"
#include "routes_data.hpp"
#include "routes_experiments.hpp"

namespace rovlab::net {

using nlohmann::json;

std::string error_body(const std::string& code, const std::string& message, const std::string& field) {
  json e = {{"code", code}, {"message", message}};
  if (!field.empty()) e["field"] = field;
  // never throws on a message that echoes bytes which are not UTF-8 (they become U+FFFD)
  return json({{"error", std::move(e)}}).dump(-1, ' ', false, json::error_handler_t::replace);
}

ErrorAnswer answer_for(const std::exception& e) {
  ErrorAnswer a;
  if (const auto* d = dynamic_cast<const storage::DamagedRun*>(&e)) {
    std::cerr << "rovlab: " << d->what() << std::endl;
    // the message names the run and the missing ticks, nothing of the database's own text
    return {500, "run_damaged", d->what()};
  }
  if (const auto* se = dynamic_cast<const storage::Error*>(&e)) {
    std::cerr << "rovlab: storage error: " << se->what() << std::endl;
    switch (se->failure()) {
      case storage::Failure::kFull:
        return {503, "storage_full",
                "the server's disk is full: nothing can be stored until space is freed; try again later"};
      case storage::Failure::kIo:
      case storage::Failure::kReadOnly:
      case storage::Failure::kBusy:
        return {503, "storage_unavailable", "the server's database cannot be used right now; try again later"};
      case storage::Failure::kCorrupt:
        return {500, "storage_corrupt",
                "the server's database is damaged; the operator must restore it from a backup"};
      case storage::Failure::kOther: break;
    }
    return a;
  }
  std::cerr << "rovlab: internal error: " << e.what() << std::endl;
  return a;
}

HttpResponse json_response(int status, const std::string& body) {
  HttpResponse r;
  r.status = status;
  r.body = body;
  return r;
}

HttpResponse error_response(int status, const std::string& code, const std::string& message,
                            const std::string& field) {
  return json_response(status, error_body(code, message, field));
}

Target parse_target(std::string_view target) {
  Target t;
  const auto q = target.find('?');
  const auto path = url_decode(target.substr(0, q));
  if (!path) throw HttpError(400, "invalid_parameter", "the path has a malformed %-escape");
  t.path = *path;
  if (q == std::string_view::npos) return t;
  std::string_view rest = target.substr(q + 1);
  while (!rest.empty()) {
    const auto amp = rest.find('&');
    const std::string_view pair = rest.substr(0, amp);
    rest = amp == std::string_view::npos ? std::string_view() : rest.substr(amp + 1);
    if (pair.empty()) continue;
    const auto eq = pair.find('=');
    const auto k = url_decode(pair.substr(0, eq), true);
    const auto v = url_decode(eq == std::string_view::npos ? std::string_view() : pair.substr(eq + 1), true);
    if (!k || !v) throw HttpError(400, "invalid_parameter", "the query has a malformed %-escape");
    t.query.emplace_back(*k, *v);
  }
  return t;
}

namespace {

// path segments of "/api/runs/abc" -> {"api", "runs", "abc"}
std::vector<std::string> segments(const std::string& path) {
  std::vector<std::string> out;
  std::size_t pos = 0;
  while (pos < path.size()) {
    const std::size_t next = std::min(path.find('/', pos), path.size());
    if (next > pos) out.push_back(path.substr(pos, next - pos));
    pos = next + 1;
  }
  return out;
}

const char* camera_name(Camera c) { return c == Camera::kInboard ? "inboard" : "external"; }

json session_snapshot(const live::LiveSession& s) {
  return {{"id", s.id()},
          {"state", live::to_string(s.state())},
          {"scenario_name", s.scenario().name},
          {"camera", camera_name(s.scenario().camera)},
          {"t_sim", s.t_sim()},
          {"duration", s.scenario().duration},
          {"created_at", s.created_at()}};
}

// a session another server sharing the database holds (migration 0009), as the list shows it
json remote_snapshot(const storage::RemoteLiveRun& r) {
  const json doc = json::parse(r.scenario_json, nullptr, false);
  return {{"id", r.id},
          {"state", "running"},
          {"scenario_name", r.scenario_name},
          {"camera", r.camera},
          {"t_sim", r.duration},
          {"duration", doc.is_object() ? doc.value("duration", json(nullptr)) : json(nullptr)},
          {"created_at", r.created_at},
          {"server", r.server ? json(*r.server) : json(nullptr)}};
}

// this server's --instance name, as a session's "server" (null: unnamed)
json own_server(const live::Services& svc) {
  return svc.config.instance_name.empty() ? json(nullptr) : json(svc.config.instance_name);
}

// GET /api/sessions: this server's sessions; with `shared` (several servers on one PostgreSQL
// database) each with its server's name, and the other servers' running sessions after them
std::string sessions_document(const live::Services& svc, storage::StorageReaders* shared) {
  const json own = own_server(svc);
  json list = json::array();
  for (const auto& s : svc.registry.all()) {
    json j = session_snapshot(*s);
    if (shared) j["server"] = own;
    list.push_back(std::move(j));
  }
  if (shared) {
    const auto remote = shared->with([&](storage::StorageReader& r) {
      return r.live_elsewhere(svc.storage.instance(), live::unix_ms() - storage::kInstanceStale);
    });
    for (const auto& r : remote) list.push_back(remote_snapshot(r));
  }
  return json({{"sessions", list}}).dump();
}

std::string api_doc_type(std::string_view name) {
  return name.ends_with(".yaml") ? "application/yaml" : "application/json";
}

}  // namespace

// "time_scale" of POST /api/sessions: the session clock at k x real time, 1 <= k <= 20, for the
// admin only (scripted operators; a person cannot steer a faster clock); 1 when absent
static double session_time_scale(const json& body, bool admin) {
  if (!body.contains("time_scale")) return 1.0;
  if (!admin)
    throw HttpError(403, "forbidden",
                    "/time_scale: a session clock faster than real time is for the admin only (header "
                    "Authorization: Bearer <admin key>); participants' sessions run in real time",
                    "/time_scale");
  const json& k = body["time_scale"];
  if (!k.is_number() || !(k.get<double>() >= 1.0 && k.get<double>() <= kMaxTimeScale))
    throw HttpError(400, "invalid_document",
                    "/time_scale: the session clock's speed-up is a number in [1, " +
                        std::to_string(int(kMaxTimeScale)) + "] (simulated seconds per wall second)",
                    "/time_scale");
  return k.get<double>();
}

HttpResponse open_session(live::Services& svc, const json& doc, const std::string& field,
                          std::optional<std::string> participant, storage::RunLink link, double time_scale) {
  Scenario s;
  try {
    s = io::parse_scenario(doc, io::Catalog::builtin());
  } catch (const io::DocumentError& e) {
    // the pointer is into the scenario document, which is at `field` of the request
    const std::string at = field.empty() ? e.field() : field + (e.field() == "/" ? std::string() : e.field());
    throw HttpError(400, "invalid_document", at + ": " + e.reason(), at);
  }
  // the run's row is written when the session starts: the database must take writes now, or
  // the session would be lost (a small real write through the writer, waited for)
  if (const auto f = svc.storage.probe_write(std::chrono::seconds(5)))
    throw HttpError(503, "storage_unavailable",
                    *f == storage::Failure::kFull
                        ? "the server's disk is full: a session's run cannot be stored; try again later"
                        : "the server's database cannot take writes right now (" +
                              std::string(storage::to_string(*f)) + "); try again later");
  std::shared_ptr<live::LiveSession> session;
  try {
    session = std::make_shared<live::LiveSession>(svc, live::make_session_id(svc.config), live::make_token(), std::move(s),
                                                  std::move(participant), std::move(link), time_scale);
  } catch (const ModelError& e) {
    throw HttpError(400, "invalid_document", e.what(), field + e.field());
  }
  if (!svc.registry.insert(session)) {
    if (svc.registry.closed()) throw HttpError(503, "shutting_down", "the server is shutting down");
    throw HttpError(503, "server_full",
                    "the server has its maximum of " + std::to_string(svc.config.limits.max_sessions) +
                        " live sessions; try again later");
  }
  session->open();
  return json_response(201, json({{"id", session->id()},
                                  {"token", session->token()},
                                  {"ws_url", svc.config.public_url + "/ws/sessions/" + session->id() + "?token=" + session->token()},
                                  {"state", "ready"},
                                  {"time_scale", session->time_scale()},
                                  {"scenario", session->view()}})
                                .dump());
}

void Router::handle(HttpRequest req, Reply reply) {
  // runs fn on the blocking pool, mapping every exception to its error document
  auto blocking = [this](auto fn, Reply rep) { on_blocking(ctx_, std::move(fn), std::move(rep)); };

  Target t;
  try {
    t = parse_target(req.target);
  } catch (const HttpError& e) {
    return reply(error_response(e.status(), e.code(), e.what(), e.field()));
  }
  const std::vector<std::string> seg = segments(t.path);

  // static files: everything outside /api and /ws
  if (seg.empty() || (seg[0] != "api" && seg[0] != "ws")) {
    return guarded(
        [&]() -> HttpResponse {
          require_method(req, {"GET"});
          const auto file = resolve_static(ctx_.web_root, req.target);
          if (!file) throw HttpError(404, "not_found", "no such file: " + t.path);
          // read, hashed and gzipped once per file version (path, mtime, size), then from memory
          static StaticCache cache;
          const auto entry = cache.get(*file);
          if (!entry) throw HttpError(404, "not_found", "no such file: " + t.path);
          StaticAnswer a = static_answer(*entry, t.path, req.if_none_match, req.accept_encoding);
          HttpResponse r;
          r.status = a.status;
          r.content_type = std::move(a.content_type);
          r.body = std::move(a.body);
          r.headers = std::move(a.headers);  // Cache-Control replaces the server's no-store
          return r;
        },
        reply);
  }
  if (seg[0] == "ws")
    return reply(error_response(400, "invalid_parameter",
                                "this URL takes a WebSocket upgrade (GET with Upgrade: websocket)"));

  auto& svc = ctx_.services;
  const std::size_t n = seg.size();

  // GET /api/health: the database's write health besides; while writes fail, each request
  // tries a small write (on the pool), so health turns ok again once they succeed
  if (n == 2 && seg[1] == "health") {
    auto answer = [&svc, version = ctx_.version](const storage::WriteHealth& h) {
      json db = {{"status", h.status},
                 {"failed_writes", h.failed_writes},
                 {"consecutive_failures", h.consecutive_failures},
                 {"last_failure", h.last_failure ? json(storage::to_string(*h.last_failure)) : json(nullptr)},
                 {"last_failure_at", h.last_failure_at ? json(*h.last_failure_at) : json(nullptr)}};
      return json_response(200, json({{"status", h.status == "ok" ? "ok" : "degraded"},
                                      {"version", version},
                                      {"sessions", svc.registry.size()},
                                      {"database", std::move(db)}})
                                    .dump());
    };
    try {
      require_method(req, {"GET"});
      no_query(t);
    } catch (...) {
      return reply(error_for(std::current_exception()));
    }
    // one read of the health per answer: the status and the figures come from the same snapshot
    if (const storage::WriteHealth h = svc.storage.health(); h.status == "ok") return reply(answer(h));
    return blocking(
        [&svc, answer] {
          svc.storage.probe_write(std::chrono::seconds(2));
          return answer(svc.storage.health());
        },
        std::move(reply));
  }

  // the API documents: /api/openapi.yaml, /api/run.schema.json, /api/ws/<message>.schema.json
  if ((n == 2 && (seg[1].ends_with(".yaml") || seg[1].ends_with(".json"))) ||
      (n == 3 && seg[1] == "ws" && seg[2].ends_with(".json"))) {
    return guarded(
        [&] {
          require_method(req, {"GET"});
          const auto files = n == 2 ? embedded_api_docs() : embedded_ws_schemas();
          const std::string& name = seg[n - 1];
          for (const auto& f : files) {
            if (f.name == name) {
              HttpResponse r;
              r.content_type = api_doc_type(f.name);
              r.body = std::string(f.contents);
              return r;
            }
          }
          throw HttpError(404, "not_found", "no such API document: " + t.path);
        },
        reply);
  }

  // GET /api/vehicles, /api/vehicles/{name}, /api/scenarios, /api/scenarios/{name}
  if ((n == 2 || n == 3) && (seg[1] == "vehicles" || seg[1] == "scenarios")) {
    return guarded(
        [&] {
          require_method(req, {"GET"});
          no_query(t);
          const io::Catalog& cat = io::Catalog::builtin();
          const bool vehicles = seg[1] == "vehicles";
          const auto names = vehicles ? cat.vehicle_names() : cat.scenario_names();
          if (n == 3) {
            if (std::find(names.begin(), names.end(), seg[2]) == names.end())
              throw HttpError(404, "not_found", "no " + std::string(vehicles ? "vehicle" : "scenario") +
                                                    " named '" + seg[2] + "'");
            return json_response(200, (vehicles ? cat.vehicle_document(seg[2])
                                                 : cat.scenario_document(seg[2])).dump());
          }
          json list = json::array();
          for (const auto& name : names) {
            const json& d = vehicles ? cat.vehicle_document(name) : cat.scenario_document(name);
            json item = {{"name", name}, {"description", d.value("description", std::string())}};
            if (!vehicles) {
              item["camera"] = d.value("camera", std::string("inboard"));
              item["mission"] = d.contains("mission") && d["mission"].is_object()
                                    ? d["mission"].value("type", std::string())
                                    : std::string();
              item["duration"] = d.value("duration", 0.0);
            }
            list.push_back(std::move(item));
          }
          return json_response(200, json({{vehicles ? "vehicles" : "scenarios", list}}).dump());
        },
        reply);
  }

  // /api/sessions
  if (n == 2 && seg[1] == "sessions") {
    if (req.method == "POST") {
      if (svc.registry.closed())
        return reply(error_response(503, "shutting_down", "the server is shutting down"));
      if (svc.registry.size() >= svc.config.limits.max_sessions)
        return reply(error_response(503, "server_full",
                                    "the server has its maximum of " +
                                        std::to_string(svc.config.limits.max_sessions) +
                                        " live sessions; try again later"));
      // a run labelled with a participant code is research data: only the admin key may label a
      // free run (a participant's own runs are started with their access code, /api/participant)
      const bool admin = is_admin(ctx_, req);
      return blocking(
          [&svc, admin, body = std::move(req.body), query = t.query]() -> HttpResponse {
            no_query(Target{"", query});
            const json b = parse_json_body(body);
            if (!b.is_object()) throw HttpError(400, "invalid_document", "the body is a JSON object", "/");
            for (const auto& [k, v] : b.items())
              if (k != "scenario" && k != "camera" && k != "participant" && k != "time_scale")
                throw HttpError(400, "invalid_document", "unknown field '" + k + "'", "/" + k);
            const double time_scale = session_time_scale(b, admin);
            const io::Catalog& cat = io::Catalog::builtin();
            json doc;
            bool inline_doc = false;
            const json sc = b.value("scenario", json(cat.default_scenario()));
            if (sc.is_string()) {
              const auto names = cat.scenario_names();
              const std::string name = sc.get<std::string>();
              if (std::find(names.begin(), names.end(), name) == names.end())
                throw HttpError(400, "invalid_document", "no scenario preset named '" + name + "'",
                                "/scenario");
              doc = cat.scenario_document(name);
            } else if (sc.is_object()) {
              doc = sc;
              inline_doc = true;
            } else {
              throw HttpError(400, "invalid_document",
                              "scenario is a preset name or a scenario document", "/scenario");
            }
            if (b.contains("camera")) {
              const json& c = b["camera"];
              if (!c.is_string() || (c != "inboard" && c != "external"))
                throw HttpError(400, "invalid_document", "camera is \"inboard\" or \"external\"", "/camera");
              doc["camera"] = c;
            }
            std::optional<std::string> participant;
            if (b.contains("participant")) {
              if (!admin)
                throw HttpError(403, "forbidden",
                                "participant: only the admin key (Authorization: Bearer <admin key>) labels a run "
                                "with a participant code; a participant runs their trials with their access code "
                                "(POST /api/participant/trials/{index}/session)",
                                "/participant");
              const json& p = b["participant"];
              bool ok = p.is_string() && !p.get_ref<const std::string&>().empty() &&
                        p.get_ref<const std::string&>().size() <= 64;
              if (ok)
                for (char ch : p.get_ref<const std::string&>())
                  ok = ok && (std::isalnum(static_cast<unsigned char>(ch)) || ch == '-' || ch == '_' || ch == '.');
              if (!ok)
                throw HttpError(400, "invalid_document",
                                "participant is a code of 1 to 64 letters, digits, '-', '_' or '.'",
                                "/participant");
              participant = p.get<std::string>();
            }
            return open_session(svc, doc, inline_doc ? "/scenario" : "", participant, {}, time_scale);
          },
          std::move(reply));
    }
    // several servers on one PostgreSQL database: the others' live sessions too (from their
    // runs), each with the name of the server that holds it
    const bool shared = storage::is_postgres(svc.storage.path());
    if (!shared)
      return guarded(
          [&] {
            require_method(req, {"GET", "POST"});
            no_query(t);
            return json_response(200, sessions_document(svc, nullptr));
          },
          reply);
    try {
      require_method(req, {"GET", "POST"});
    } catch (...) {
      return reply(error_for(std::current_exception()));
    }
    return blocking(
        [&svc, &readers = ctx_.readers, query = t.query]() -> HttpResponse {
          no_query(Target{"", query});
          return json_response(200, sessions_document(svc, &readers));
        },
        std::move(reply));
  }
  if (n == 3 && seg[1] == "sessions") {
    try {
      require_method(req, {"GET", "DELETE"});
      no_query(t);
      const auto s = svc.registry.find(seg[2]);
      if (!s && storage::is_postgres(svc.storage.path())) {
        // held by another server on the database, perhaps: it answers from its run
        return blocking(
            [&svc, &readers = ctx_.readers, id = seg[2], del = req.method == "DELETE"]() -> HttpResponse {
              const auto remote = readers.with([&](storage::StorageReader& r) {
                return r.live_elsewhere(svc.storage.instance(), live::unix_ms() - storage::kInstanceStale, id);
              });
              if (remote.empty()) throw HttpError(404, "not_found", "no live session '" + id + "'");
              const auto& r = remote.front();
              if (del)
                throw HttpError(421, "other_server",
                                "session '" + id + "' is held by another server (" + r.server.value_or("unnamed") +
                                "); send the DELETE to it (the host of the session's ws_url)");
              return json_response(200, remote_snapshot(r).dump());
            },
            std::move(reply));
      }
      if (!s) throw HttpError(404, "not_found", "no live session '" + seg[2] + "'");
      if (req.method != "DELETE") {
        json doc = session_snapshot(*s);
        // several servers on one database: which one holds it, as the list and a remote look-up say
        if (storage::is_postgres(svc.storage.path())) doc["server"] = own_server(svc);
        return reply(json_response(200, doc.dump()));
      }
      constexpr std::string_view kBearer = "Bearer ";
      if (!req.authorization.starts_with(kBearer))
        throw HttpError(401, "unauthorized", "DELETE needs the header Authorization: Bearer <token>");
      if (!live::token_equal(std::string_view(req.authorization).substr(kBearer.size()), s->token()))
        throw HttpError(401, "unauthorized", "the token does not match this session");
      s->abort([reply, id = s->id()](const live::EndResult& r) {
        reply(json_response(200, json({{"id", id},
                                       {"run_id", r.run_id ? json(*r.run_id) : json(nullptr)},
                                       {"status", r.status}})
                                     .dump()));
      });
      return;
    } catch (...) {
      return reply(error_for(std::current_exception()));
    }
  }

  // /api/jobs... (routes_jobs.cpp)
  if (route_jobs(ctx_, req, t, seg, reply)) return;
  if (route_batches(ctx_, req, t, seg, reply)) return;  // /api/batches... (routes_batches.cpp)

  // withdrawal, the DELETEs, the audit log, the export (routes_data.cpp): before the experiment
  // and run routes, which keep their GETs
  if (route_data(ctx_, req, t, seg, reply)) return;

  // /api/experiments..., /api/participant... (routes_experiments.cpp)
  if (route_experiments(ctx_, req, t, seg, reply)) return;

  // /api/runs...
  if (n >= 2 && seg[1] == "runs" && n <= 4) {
    try {
      require_method(req, {"GET"});
    } catch (...) {
      return reply(error_for(std::current_exception()));
    }
    storage::StorageReaders& readers = ctx_.readers;
    if (n == 2) {
      storage::RunFilter f;
      try {
        require_admin(ctx_, req, "the runs list");
        for (const auto& [k, v] : t.query) {
          if (k == "limit") f.limit = int_param(k, v, 1, 1000);
          else if (k == "offset") f.offset = int_param(k, v, 0, 1 << 30);
          else if (k == "status") {
            if (v != "running" && v != "completed" && v != "aborted" && v != "interrupted" && v != "failed")
              throw HttpError(400, "invalid_parameter",
                              "status is running, completed, aborted, interrupted or failed", k);
            f.status = v;
          } else if (k == "camera") {
            if (v != "inboard" && v != "external")
              throw HttpError(400, "invalid_parameter", "camera is inboard or external", k);
            f.camera = v;
          } else if (k == "scenario") {
            f.scenario = v;
          } else if (k == "experiment") {
            f.experiment = v;
          } else if (k == "participant") {
            f.participant = v;
          } else {
            throw HttpError(400, "invalid_parameter", "unknown query parameter '" + k + "'", k);
          }
        }
      } catch (const HttpError& e) {
        return reply(error_response(e.status(), e.code(), e.what(), e.field()));
      }
      return blocking(
          [&readers, f] {
            return readers.with([&](storage::StorageReader& r) {
              std::int64_t total = 0;
              const auto runs = r.list_runs(f, total);
              json list = json::array();
              for (const auto& h : runs) list.push_back(app::run_header_json(h));
              return json_response(200, json({{"runs", list}, {"total", total}}).dump());
            });
          },
          std::move(reply));
    }
    const std::string id = seg[2];
    const std::string what = n == 4 ? seg[3] : std::string();
    if (n == 4 && what != "samples.csv" && what != "inputs")
      return reply(error_response(404, "not_found", "no such resource: " + t.path));
    if (!t.query.empty())
      return reply(error_response(400, "invalid_parameter",
                                  "unknown query parameter '" + t.query[0].first + "'", t.query[0].first));
    // the admin reads every run; a participant's access code, that participant's runs; a live
    // session's token, that session's run. Which it is needs the run: decided on the pool.
    const bool admin = is_admin(ctx_, req);
    const auto credential = bearer(req);
    if (!admin && !credential)
      return reply(error_response(401, "unauthorized",
                                  "a run needs the header Authorization: Bearer <credential>: the admin key, the "
                                  "access code of the participant who ran it, or the token of its session"));
    return blocking(
        [&readers, id, what, jobs = ctx_.jobs, experiments = ctx_.experiments, admin,
         credential = std::string(credential.value_or(std::string_view()))]() -> HttpResponse {
          return readers.with([&](storage::StorageReader& r) -> HttpResponse {
            if (!admin) {
              const auto h = r.get_header(id);
              if (!h) throw HttpError(404, "not_found", "no run '" + id + "'");
              const bool mine = app::may_read_run(*h, credential, [&]() -> std::optional<storage::ParticipantRecord> {
                if (!experiments) return std::nullopt;
                return app::participant_of(*experiments, credential);
              });
              if (!mine)
                throw HttpError(403, "forbidden",
                                "this credential does not reach run '" + id +
                                    "' (a participant reads their own runs, a session token its own run)");
            }
            if (what == "inputs") {
              if (!r.get_header(id)) throw HttpError(404, "not_found", "no run '" + id + "'");
              return json_response(200, json({{"inputs", app::run_inputs_json(r.inputs(id))}}).dump());
            }
            const auto run = r.get_run(id);
            if (!run) throw HttpError(404, "not_found", "no run '" + id + "'");
            if (what == "samples.csv") {
              HttpResponse resp;
              resp.content_type = "text/csv; charset=utf-8";
              resp.body = io::run_to_csv(app::run_data(*run));
              resp.headers.emplace_back("Content-Disposition",
                                        "attachment; filename=\"run-" + id + ".csv\"");
              return resp;
            }
            json doc = app::run_document(*run, r.inputs(id));
            if (jobs) doc["identification"] = run_identification(*jobs, id);
            return json_response(200, doc.dump());
          });
        },
        std::move(reply));
  }

  reply(error_response(404, "not_found", "no such API route: " + t.path));
}

}  // namespace rovlab::net

// POST/GET /api/jobs, GET/DELETE /api/jobs/{id}: thin handlers over JobStore. Everything that
// touches the database runs on the blocking pool, never on an I/O thread.
#include <boost/asio/post.hpp>
#include <charconv>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <iostream>

#include "rovlab/app/job_options.hpp"
#include "rovlab/core/clock.hpp"
#include "rovlab/io/json_parse.hpp"
#include "rovlab/net/errors.hpp"
#include "rovlab/net/routes_jobs.hpp"
#include "route_util.hpp"

namespace rovlab::net {

using nlohmann::json;

namespace {

json opt_num(const std::optional<double>& v) { return v ? json(*v) : json(nullptr); }

json job_json(const storage::JobRecord& j, bool with_result) {
  json out = {{"id", j.id},
              {"kind", j.kind},
              {"run_id", j.run_id.empty() ? json(nullptr) : json(j.run_id)},
              {"origin", j.origin},
              {"status", j.status},
              {"options", io::parsed_or_null(j.options_json)},
              {"progress", j.progress},
              {"attempts", j.attempts},
              {"max_attempts", j.max_attempts},
              {"timeout_s", j.timeout_s.value_or(storage::kDefaultTimeout)},
              {"batch_id", j.batch_id ? json(*j.batch_id) : json(nullptr)},
              {"error", j.error ? json(*j.error) : json(nullptr)},
              {"created_at", j.created_at},
              {"started_at", opt_num(j.started_at)},
              {"ended_at", opt_num(j.ended_at)}};
  if (with_result) out["result"] = io::parsed_or_null(j.result_json);
  return out;
}

std::int64_t job_id(const std::string& s) {
  std::int64_t v = 0;
  const auto r = std::from_chars(s.data(), s.data() + s.size(), v);
  if (r.ec != std::errc() || r.ptr != s.data() + s.size() || v <= 0)
    throw HttpError(404, "not_found", "no job '" + s + "' (job ids are positive integers)");
  return v;
}

std::int64_t batch_param(const std::string& v) {
  std::int64_t out = 0;
  const auto r = std::from_chars(v.data(), v.data() + v.size(), out);
  if (r.ec != std::errc() || r.ptr != v.data() + v.size() || out <= 0)
    throw HttpError(400, "invalid_parameter", "batch is a batch id (a positive integer)", "batch");
  return out;
}

// POST /api/jobs
HttpResponse create_job(const RouterContext& ctx, const std::string& body) {
  const json b = parse_json_body(body);
  if (!b.is_object()) throw HttpError(400, "invalid_document", "the body is a JSON object", "/");
  if (!b.contains("run_id") || !b["run_id"].is_string() || b["run_id"].get_ref<const std::string&>().empty())
    throw HttpError(400, "invalid_document", "run_id (the id of a stored run) is required", "/run_id");
  const std::string run_id = b["run_id"].get<std::string>();
  json options = b;
  options.erase("run_id");
  // the time limit is the queue's, not the identification's
  std::optional<double> timeout;
  if (b.contains("timeout_s")) timeout = app::parse_timeout(b["timeout_s"], "/timeout_s");
  options.erase("timeout_s");
  std::string normalised;
  try {
    normalised = jobs::normalise_identify_options(options.dump());
  } catch (const jobs::BadJobOptions& e) {
    throw HttpError(400, "invalid_option", e.what(), e.field);
  }
  const auto header = ctx.readers.with([&](storage::StorageReader& r) { return r.get_header(run_id); });
  if (!header) throw HttpError(404, "unknown_run", "no stored run '" + run_id + "'", "/run_id");
  if (header->status == "running")
    throw HttpError(409, "run_not_ended", "the run '" + run_id + "' is still running; identify it once it ends",
                    "/run_id");
  const json n = io::parse_json(normalised);
  const double start = n.value("window_start", 0.0);
  if (start >= header->duration)
    throw HttpError(400, "invalid_option",
                    "window_start is past the run's end (" + std::to_string(header->duration) + " s)",
                    "/window_start");
  if (n.contains("window") && start + n["window"].get<double>() > header->duration + 1e-6)
    throw HttpError(400, "invalid_option",
                    "the window (window_start + window) must fit in the run's " +
                        std::to_string(header->duration) + " s",
                    "/window");
  const std::int64_t id = ctx.jobs->enqueue("identify", run_id, normalised, "api", 3, wall_clock_ms(), timeout);
  if (ctx.wake_workers) ctx.wake_workers();
  const auto job = ctx.jobs->get(id, true);
  if (!job) throw std::runtime_error("a queued job vanished");
  return json_response(201, job_json(*job, true).dump());
}

// the fields the run page reads (web/README.md), from the first fitted model of an ident_json
// result (time: the output-error fit; frequency: the complex-spectrum fit), added beside it
// {"x": a, "y": b, "psi": c} (ident_json's per-mode objects) -> [a, b, c], the run page's arrays
json modes_array(const json& m) {
  if (!m.is_object()) return json(nullptr);
  return json::array({m.value("x", json(nullptr)), m.value("y", json(nullptr)), m.value("psi", json(nullptr))});
}

void add_web_summary(json& r) {
  if (!r.is_object() || !r.contains("models") || !r["models"].is_array() || r["models"].empty()) return;
  const json& m = r["models"][0];
  const json pid = m.value("pid", json::object());
  const json metrics = m.value("metrics", json::object());
  const json req = r.value("request", json::object());
  r["model"] = m.value("label", "");
  r["K_P"] = modes_array(pid.value("K_P", json(nullptr)));
  r["K_I"] = modes_array(pid.value("K_I", json(nullptr)));
  r["K_D"] = modes_array(pid.value("K_D", json(nullptr)));
  r["T_hat_d"] = req.value("video_delay", json(nullptr));
  r["T_hat_dh"] = pid.value("T_dh", json(nullptr));
  if (req.contains("window") && req["window"].is_array() && req["window"].size() == 2)
    r["window"] = {{"t0", req["window"][0]}, {"t1", req["window"][1]}};
  r["mse"] = {{"identified", modes_array(metrics.value("mse_identified", json(nullptr)))},
              {"non_identified", modes_array(metrics.value("mse_non_identified", json(nullptr)))}};
  r["vaf"] = modes_array(metrics.value("vaf_percent", json(nullptr)));
}

}  // namespace

bool admit_job_request(const RouterContext& ctx, const HttpRequest& req, const Router::Reply& reply) {
  if (!ctx.jobs) {
    reply(error_response(503, "jobs_unavailable", "this server runs no job queue"));
    return false;
  }
  if (ctx.admin_key.empty()) return true;
  constexpr std::string_view kBearer = "Bearer ";
  if (!req.authorization.starts_with(kBearer)) {
    reply(error_response(401, "unauthorized",
                         "the job and batch endpoints need the header Authorization: Bearer <admin key> (printed "
                         "at the server's first start, or set by --admin-key / ROVLAB_ADMIN_KEY)"));
    return false;
  }
  if (!live::token_equal(std::string_view(req.authorization).substr(kBearer.size()), ctx.admin_key)) {
    reply(error_response(403, "forbidden", "the admin key does not match this server's"));
    return false;
  }
  return true;
}

json run_identification(storage::JobStore& jobs, const std::string& run_id) {
  json out = json::array();
  for (const auto& j : jobs.for_run(run_id, true)) {
    if (j.kind != "identify") continue;  // a batch's simulate job that stored the run
    const json opts = io::parsed_or_null(j.options_json);
    json result = io::parsed_or_null(j.result_json);
    add_web_summary(result);
    json e = {{"job_id", j.id},
              {"domain", opts.is_object() ? opts.value("method", "both") : "both"},
              {"status", j.status},
              {"progress", j.progress},
              {"attempts", j.attempts},
              {"error", j.error ? json(*j.error) : json(nullptr)},
              {"result", std::move(result)}};
    out.push_back(std::move(e));
  }
  return out;
}

bool route_jobs(const RouterContext& ctx, HttpRequest& req, const Target& t, const std::vector<std::string>& seg,
                const Router::Reply& reply) {
  if (seg.size() < 2 || seg[1] != "jobs" || seg.size() > 3) return false;
  if (!admit_job_request(ctx, req, reply)) return true;
  // on the blocking pool, every exception mapped to its error document
  auto run = [&ctx, reply](auto fn) { on_blocking(ctx, std::move(fn), reply); };
  // the method check's 405 (with this resource's Allow) replied at once
  auto method_ok = [&](std::initializer_list<const char*> allowed) {
    try {
      require_method(req, allowed);
      return true;
    } catch (...) {
      reply(error_for(std::current_exception()));
      return false;
    }
  };

  if (seg.size() == 2) {
    if (req.method == "POST") {
      if (!t.query.empty()) {
        reply(error_response(400, "invalid_parameter", "unknown query parameter '" + t.query[0].first + "'",
                             t.query[0].first));
        return true;
      }
      run([&ctx, body = std::move(req.body)] { return create_job(ctx, body); });
      return true;
    }
    if (!method_ok({"GET", "POST"})) return true;
    storage::JobFilter f;
    try {
      for (const auto& [k, v] : t.query) {
        if (k == "limit") f.limit = int_param(k, v, 1, 1000);
        else if (k == "offset") f.offset = int_param(k, v, 0, 1 << 30);
        else if (k == "status") {
          if (v != "queued" && v != "running" && v != "done" && v != "failed" && v != "cancelled")
            throw HttpError(400, "invalid_parameter", "status is queued, running, done, failed or cancelled", k);
          f.status = v;
        } else if (k == "run_id") {
          f.run_id = v;
        } else if (k == "batch") {
          f.batch_id = batch_param(v);
        } else {
          throw HttpError(400, "invalid_parameter", "unknown query parameter '" + k + "'", k);
        }
      }
    } catch (...) {
      reply(error_for(std::current_exception()));
      return true;
    }
    run([&ctx, f] {
      std::int64_t total = 0;
      json list = json::array();
      for (const auto& j : ctx.jobs->list(f, total)) list.push_back(job_json(j, false));
      return json_response(200, json({{"jobs", list}, {"total", total}, {"limit", f.limit}, {"offset", f.offset}}).dump());
    });
    return true;
  }

  // /api/jobs/{id}
  if (!method_ok({"GET", "DELETE"})) return true;
  if (!t.query.empty()) {
    reply(error_response(400, "invalid_parameter", "unknown query parameter '" + t.query[0].first + "'",
                         t.query[0].first));
    return true;
  }
  run([&ctx, id_text = seg[2], del = req.method == "DELETE"]() -> HttpResponse {
    const std::int64_t id = job_id(id_text);
    if (del) {
      const auto outcome = ctx.jobs->cancel(id, wall_clock_ms());
      if (outcome == storage::CancelOutcome::kNotFound) throw HttpError(404, "not_found", "no job " + id_text);
      if (outcome == storage::CancelOutcome::kAlreadyEnded) {
        const auto j = ctx.jobs->get(id, false);
        throw HttpError(409, "job_ended",
                        "job " + id_text + " has already ended (" + (j ? j->status : std::string("?")) +
                            "); only queued or running jobs can be cancelled");
      }
    }
    const auto j = ctx.jobs->get(id, !del);
    if (!j) throw HttpError(404, "not_found", "no job " + id_text);
    return json_response(200, job_json(*j, !del).dump());
  });
  return true;
}

}  // namespace rovlab::net

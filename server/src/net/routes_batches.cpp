// POST/GET /api/batches, GET /api/batches/{id}, GET /api/batches/{id}/results,
// POST /api/batches/{id}/cancel: model-operator sweeps run as `simulate` jobs on the workers.
// Thin: the rules (the sweep's expansion and checks, a batch's status) are app::Batches
// (server/src/app/batches.cpp); here the HTTP is parsed and the results mapped.
#include "rovlab/app/batches.hpp"
#include "rovlab/core/clock.hpp"
#include "rovlab/net/routes_jobs.hpp"
#include "route_util.hpp"

namespace rovlab::net {

using nlohmann::json;

bool route_batches(const RouterContext& ctx, HttpRequest& req, const Target& t, const std::vector<std::string>& seg,
                   const Router::Reply& reply) {
  if (seg.size() < 2 || seg[1] != "batches" || seg.size() > 4) return false;
  if (!admit_job_request(ctx, req, reply)) return true;
  auto batches = [&ctx] { return app::Batches(*ctx.jobs, ctx.wake_workers); };
  try {
    // /api/batches
    if (seg.size() == 2) {
      require_method(req, {"GET", "POST"});
      if (req.method == "POST") {
        no_query(t);
        on_blocking(ctx, [batches, body = std::move(req.body)] {
          return json_response(201, batches().create(parse_json_body(body), wall_clock_ms()).dump());
        }, reply);
        return true;
      }
      int limit = 50, offset = 0;
      for (const auto& [k, v] : t.query) {
        if (k == "limit") limit = int_param(k, v, 1, 1000);
        else if (k == "offset") offset = int_param(k, v, 0, 1 << 30);
        else throw HttpError(400, "invalid_parameter", "unknown query parameter '" + k + "'", k);
      }
      on_blocking(ctx, [batches, limit, offset] { return json_response(200, batches().list(limit, offset).dump()); },
                  reply);
      return true;
    }
    // /api/batches/{id}[/results|/cancel]
    const std::string what = seg.size() == 4 ? seg[3] : std::string();
    if (seg.size() == 4 && what != "results" && what != "cancel")
      throw HttpError(404, "not_found", "no such resource: " + t.path);
    require_method(req, {what == "cancel" ? "POST" : "GET"});
    std::string format = "json";
    for (const auto& [k, v] : t.query) {
      if (what == "results" && k == "format") {
        if (v != "csv" && v != "json") throw HttpError(400, "invalid_parameter", "format is csv or json", k);
        format = v;
      } else {
        throw HttpError(400, "invalid_parameter", "unknown query parameter '" + k + "'", k);
      }
    }
    on_blocking(ctx, [batches, id_text = seg[2], what, format]() -> HttpResponse {
      const std::int64_t id = app::parse_batch_id(id_text);
      if (what == "cancel") return json_response(200, batches().cancel(id, wall_clock_ms()).dump());
      if (what != "results") return json_response(200, batches().get(id).dump());
      if (format == "json") return json_response(200, batches().results(id).dump());
      HttpResponse r;
      r.content_type = "text/csv; charset=utf-8";
      r.body = batches().results_csv(id);
      r.headers.emplace_back("Content-Disposition", "attachment; filename=\"batch-" + id_text + ".csv\"");
      return r;
    }, reply);
  } catch (...) {
    reply(error_for(std::current_exception()));
  }
  return true;
}

}  // namespace rovlab::net

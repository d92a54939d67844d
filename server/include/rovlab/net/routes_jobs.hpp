// The job routes (/api/jobs...) and the identification entries of a run's document; the router
// hands them over (server/src/net/routes_jobs.cpp).
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "rovlab/jobs/jobs.hpp"
#include "rovlab/net/router.hpp"

namespace rovlab::net {

// /api/jobs, /api/jobs/{id}: handles the request and returns true if the path is one of them
bool route_jobs(const RouterContext& ctx, HttpRequest& req, const Target& t,
                const std::vector<std::string>& seg, const Router::Reply& reply);

// /api/batches, /api/batches/{id}, /api/batches/{id}/results, /api/batches/{id}/cancel
// (server/src/net/routes_batches.cpp)
bool route_batches(const RouterContext& ctx, HttpRequest& req, const Target& t,
                   const std::vector<std::string>& seg, const Router::Reply& reply);

// what the job and batch endpoints need: a job queue (else 503 jobs_unavailable) and the admin
// key (constant-time comparison: 401 without it, 403 with another). True if the request may go
// on, else the error has been replied
bool admit_job_request(const RouterContext& ctx, const HttpRequest& req, const Router::Reply& reply);

// GET /api/runs/{id}'s "identification": one entry per identification job of the run
// {job_id, domain, status, progress, attempts, error, result}; result is the ident_json document
// plus the fields the run page reads (web/README.md: K_P, K_I, K_D, T_hat_d, T_hat_dh, window
// {t0, t1}, mse {identified, non_identified}, vaf) of its first model ("model" names it)
nlohmann::json run_identification(storage::JobStore& jobs, const std::string& run_id);

}  // namespace rovlab::net

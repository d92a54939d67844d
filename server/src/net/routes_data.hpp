// The data-rights and export routes (routes_data.cpp): POST /api/participant/withdraw, DELETE
// /api/experiments/{id}, DELETE /api/experiments/{id}/participants/{code}, DELETE
// /api/runs/{id}, GET /api/audit, GET /api/experiments/{id}/export.
#pragma once

#include <string>
#include <vector>

#include "rovlab/net/router.hpp"

namespace rovlab::net {

// handles the request and returns true if it is one of them (a GET of an experiment, a
// participant or a run is not: those stay with their own routes)
bool route_data(const RouterContext& ctx, HttpRequest& req, const Target& t, const std::vector<std::string>& seg,
                const Router::Reply& reply);

}  // namespace rovlab::net

// The experiment routes (/api/experiments..., /api/participant...) and the one path that opens
// a live session, shared by POST /api/sessions (router.cpp) and a participant's trial.
#pragma once

#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "rovlab/net/router.hpp"
#include "rovlab/storage/experiments.hpp"

namespace rovlab::net {

// /api/experiments..., /api/participant...: handles the request and returns true if the path is
// one of them
bool route_experiments(const RouterContext& ctx, HttpRequest& req, const Target& t,
                       const std::vector<std::string>& seg, const Router::Reply& reply);

// builds the session of a scenario document, registers and opens it; the 201 response of POST
// /api/sessions. `field` prefixes the pointers of errors in the document ("/scenario" for an
// inline document of the request; "" for a preset's). Throws HttpError (400 a bad document, 503
// full or shutting down). Builds a simulation: call it from the blocking pool. time_scale: the
// session clock's speed-up (1 real time; > 1 only for the admin's sessions, never a trial's).
HttpResponse open_session(live::Services& svc, const nlohmann::json& scenario_doc, const std::string& field,
                          std::optional<std::string> participant, storage::RunLink link = {},
                          double time_scale = 1.0);

// judges the experiment's completed trial runs not yet judged against its study's validity
// criteria, and keeps the verdicts (0011's trial_validity; the pages do it when they first need
// a trial's status, the export before it reads, so its columns never depend on who looked first)
void judge_trial_validity(const RouterContext& ctx, const storage::ExperimentRecord& e);

// the largest session clock speed-up POST /api/sessions accepts ("time_scale") [-]
inline constexpr double kMaxTimeScale = 20.0;

}  // namespace rovlab::net

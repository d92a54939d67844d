// Helpers of the identification tests: synthetic runs of the model operator with known parameters.
#pragma once

#include <gtest/gtest.h>

#include <memory>
#include <string>

#include "rovlab/core/ident/identify.hpp"
#include "test_util.hpp"

namespace rovlab::test {

struct Synthetic {
  std::shared_ptr<const Scenario> scenario;
  ident::PreparedRun run;
  ident::PidParams truth;
};

// a preset run with the model operator after `patch` (a JSON merge patch of the scenario document)
inline Synthetic synthetic(const std::string& preset_name, const nlohmann::json& patch = nlohmann::json::object(),
                           double remnant_std = 0.0, std::uint64_t remnant_seed = 7) {
  Scenario s = preset_patched(preset_name, patch);
  s.model_operator.remnant_std = remnant_std;
  s.model_operator.remnant_seed = remnant_seed;
  auto sc = std::make_shared<const Scenario>(s);
  ModelOperator op(sc->model_operator, sc->controller.h);
  Simulation sim(*sc, &op);
  sim.run();
  Synthetic out{sc, ident::prepare_run(sim.record(), ident::setup_from_scenario(sc)),
                ident::pid_from_operator(sc->model_operator, sc->video_delay)};
  return out;
}

// the feedback-only operator (no cruise feed-forward) on the random path: the PID carries the
// tracking, so every gain shapes the run
inline nlohmann::json feedback_only() { return {{"operator", {{"feedforward", false}}}}; }

inline double rel(double a, double b) { return std::abs(a / b - 1.0); }

// the kind of the IdentError `call` throws (its message in *message when asked); if it throws
// none, a test failure saying `accepted`
template <class F>
ident::IdentError::Kind error_kind(F&& call, std::string* message, const char* accepted) {
  try {
    call();
  } catch (const ident::IdentError& e) {
    if (message) *message = e.what();
    return e.kind();
  }
  ADD_FAILURE() << accepted;
  return ident::IdentError::Kind::kBadOption;
}

}  // namespace rovlab::test

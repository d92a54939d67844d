// The scripted people of the in-process person tests (ident_person_test.cpp: recovery, intervals,
// structures; ident_person_flags_test.cpp: the flags): an operator that is NOT the fitted model -
// its own reaction delay, a neuromuscular lag before the stick, a coloured remnant, full-stick
// "keyboard" input, a mode left alone or a heading held - run in-process on a preset, and the
// options the server's job uses for a person's run.
#pragma once

#include <cmath>
#include <memory>
#include <optional>
#include <random>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "ident_test_util.hpp"

namespace rovlab::ident::person {

// a scripted person: the model operator's law with its own delay and remnant, then a
// neuromuscular lag, then an optional keyboard quantiser (full stick or nothing), and modes the
// person leaves alone
struct PersonSpec {
  double T_dh = 0.35;        // reaction delay [s]; the person predicts it (T^ = T_d + T_dh)
  double remnant = 0.2;      // first-order Gauss-Markov remnant sd [deg]
  double remnant_tc = 0.5;   // its time constant [s]
  int lag = 0;               // 0 none, 1 first order, 2 second order
  double T_n = 0.12, omega_nm = 8.0, zeta_nm = 0.5;
  bool keyboard = false;     // delta in {-max, 0, +max}
  unsigned idle_modes = 0;   // modes whose stick stays at zero
  bool hold_heading = false; // yaw: K_P of psi on (initial heading - seen heading), the path's ignored
  double gain_scale = 1.0;   // K_P of the person relative to the preset's
};

class Person final : public Operator {
 public:
  Person(const ModelOperatorParams& p, const PersonSpec& s, double h)
      : law_(p, h), spec_(s), lag_(lag_params(s), h), max_(p.delta_max), h_(h), rng_(p.remnant_seed) {}
  Vec3 deflection(const OperatorContext& ctx) override {
    Vec3 u = law_.deflection(ctx);
    if (spec_.hold_heading) {
      // the heading seen T_d + T_dh ago held at where it started
      Vec6 eta, eta_dot;
      ctx.history->at(std::max(0.0, ctx.t - ctx.video_delay - spec_.T_dh), eta, eta_dot);
      Vec6 eta0, eta0_dot;
      ctx.history->at(0.0, eta0, eta0_dot);
      // and a remnant of its own (1.5 deg, 0.5 s), so that the stick moves
      const double a = std::exp(-h_ / 0.5);
      yaw_remnant_ = a * yaw_remnant_ + std::sqrt(1 - a * a) * 1.5 * normal_(rng_);
      u(2) = law_.params().K_P(2) * (eta0(kYaw) - eta(kYaw)) / kDeg + yaw_remnant_;
    }
    Vec3 d = lag_.step(u);
    for (int i = 0; i < 3; ++i) {
      if (spec_.keyboard) d(i) = std::abs(d(i)) > 1.0 ? std::copysign(max_, d(i)) : 0.0;
      if (spec_.idle_modes & mode_bit(i)) d(i) = 0.0;
    }
    return d.cwiseMax(-max_).cwiseMin(max_);
  }

 private:
  static PidParams lag_params(const PersonSpec& s) {
    PidParams p;
    p.lag = s.lag, p.T_n = s.T_n, p.omega_nm = s.omega_nm, p.zeta_nm = s.zeta_nm;
    return p;
  }
  ModelOperator law_;
  PersonSpec spec_;
  NeuromuscularLag lag_;
  double max_, h_;
  std::mt19937_64 rng_;
  std::normal_distribution<double> normal_{0.0, 1.0};
  double yaw_remnant_ = 0.0;
};

struct PersonRun {
  std::shared_ptr<const Scenario> scenario;
  PreparedRun run;
  PidParams truth;  // the PID part and the delays of the person
};

inline PersonRun person_run(const std::string& preset, const PersonSpec& spec, std::uint64_t seed = 7,
                     const nlohmann::json& patch = nlohmann::json::object()) {
  Scenario s = test::preset_patched(preset, patch);
  ModelOperatorParams op = s.model_operator;
  op.T_dh = spec.T_dh;
  op.T_hat_d = s.video_delay;
  op.T_hat_dh = spec.T_dh;
  op.K_P *= spec.gain_scale;
  op.remnant_std = spec.remnant;
  op.remnant_time_constant = spec.remnant_tc;
  op.remnant_seed = seed;
  auto sc = std::make_shared<const Scenario>(s);
  Person person(op, spec, sc->controller.h);
  Simulation sim(*sc, &person);
  sim.run();
  PersonRun out{sc, prepare_run(sim.record(), setup_from_scenario(sc)), pid_from_operator(op, sc->video_delay)};
  return out;
}

// what the server's job does for a person's run: delays estimated, g estimated, the model
// operator's parameters only as the start
inline IdentifyOptions person_options(const PersonRun& pr, Method m = Method::kTime) {
  IdentifyOptions o;
  o.base = pid_from_operator(pr.scenario->model_operator, pr.scenario->video_delay);
  o.person = true;
  o.estimate_delays = true;
  o.estimate_feedforward_gain = false;
  o.method = m;
  return o;
}

// what a test changes of those options (unset: as the job has them)
struct OptionChanges {
  std::optional<Method> method = std::nullopt;
  std::optional<double> window = std::nullopt;
  std::optional<Structure> structure = std::nullopt;
};
inline IdentifyOptions person_options(const PersonRun& pr, const OptionChanges& c) {
  IdentifyOptions o = person_options(pr, c.method.value_or(Method::kTime));
  if (c.window) o.window = *c.window;
  if (c.structure) o.structure = *c.structure;
  return o;
}

inline const ParamEstimate& param(const std::vector<ParamEstimate>& ps, const std::string& name) {
  for (const auto& p : ps)
    if (p.name == name) return p;
  throw std::runtime_error("no parameter " + name);
}

inline std::set<std::string> codes(const IdentificationResult& r, const std::string& mode = "*") {
  std::set<std::string> c;
  for (const auto& f : r.flags)
    if (mode == "*" || f.mode == mode) c.insert(f.code);
  return c;
}

inline std::string flags_text(const IdentificationResult& r) {
  std::string s;
  for (const auto& f : r.flags) s += f.code + " [" + f.fit + "/" + f.mode + "/" + f.param + "] " + f.message + "\n";
  return s;
}

inline const std::string kModes[3] = {"x", "y", "psi"};
// The recovery bounds below hold on a random path whose components are periodic in the 300 s run
// (grid 1/300 Hz: the path the presets gave before the fixed-spectrum grid). On the default grid
// (1/400 Hz; kDefaultPaths below) the time-domain delay and K_P hold too
// (TotalDelayOnTheDefaultRandomPath), but the spectrum fit's delay interval is 0.31 s wide, BIC
// prefers the PID for the second-order lag person (by 8) and the first-order lag's T_dh + T_n
// comes back 0.08 s short (core/IDENTIFICATION.md, "Known gaps"): open work of issue 12, not
// something these tests may hide by widening their bounds.
inline const nlohmann::json kFeedbackOnly = {
    {"operator", {{"feedforward", false}}}, {"duration", 300.0}, {"mission", {{"grid_hz", 1.0 / 300.0}}}};
// The default random path: the preset's grid 1/400 Hz, run for the preset's 400 s and cut at 300 s
// (not periodic in the run). The person (T_dh 0.35 s, remnant 0.2 deg, seed 11) and the
// six people of IntervalsOfKPCoverAPersonsGainsOverSeeds: the total delay within 0.05 s and K_P
// within 15 %. Before the prediction-error stage held the delay at its output-error estimate
// unless the whitened data reject it, that stage drifted it along the flat delay/K_D ridge:
// 0.967 s against 0.850 s for the person, +0.31 s for one remnant seed of 12
// (core/IDENTIFICATION.md, "Known gaps")
inline const nlohmann::json kDefaultPaths[2] = {{{"operator", {{"feedforward", false}}}},
                                         {{"operator", {{"feedforward", false}}}, {"duration", 300.0}}};

// psi flagged `code` and withheld, x not flagged it
inline void expect_psi_flagged(const IdentificationResult& r, const std::string& code) {
  EXPECT_TRUE(codes(r, "psi").count(code)) << code << "\n" << flags_text(r);
  EXPECT_FALSE(codes(r, "x").count(code)) << code << "\n" << flags_text(r);
  EXPECT_TRUE(r.withheld_modes & mode_bit(2)) << code;
}

// a person's run whose psi the data withheld: psi is no unknown of the fit (x and y are fitted,
// no psi parameter; call through ASSERT_NO_FATAL_FAILURE)
inline void expect_psi_left_out(const IdentificationResult& r) {
  EXPECT_EQ(r.fitted_modes, mode_bit(0) | mode_bit(1));
  ASSERT_TRUE(r.time);
  for (const auto& p : r.time->params) EXPECT_EQ(p.name.find("_psi"), std::string::npos) << p.name;
}

}  // namespace rovlab::ident::person

// Identification of person-like operators (issue 12): runs made in-process by an operator that is
// NOT the fitted model - its own reaction delay, a neuromuscular lag before the stick, a coloured
// remnant, full-stick "keyboard" input, a mode left alone - then identified as a person's run is
// (delays estimated in both domains, the structures compared). Asserts recovery bounds and that
// every flag fires on the run built to trigger it and not on a clean one.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <set>

#include "ident_test_util.hpp"

namespace rovlab::ident {
namespace {

using test::rel;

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

PersonRun person_run(const std::string& preset, const PersonSpec& spec, std::uint64_t seed = 7,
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
IdentifyOptions person_options(const PersonRun& pr, Method m = Method::kTime) {
  IdentifyOptions o;
  o.base = pid_from_operator(pr.scenario->model_operator, pr.scenario->video_delay);
  o.person = true;
  o.estimate_delays = true;
  o.estimate_feedforward_gain = false;
  o.method = m;
  return o;
}

const ParamEstimate& param(const std::vector<ParamEstimate>& ps, const std::string& name) {
  for (const auto& p : ps)
    if (p.name == name) return p;
  throw std::runtime_error("no parameter " + name);
}

std::set<std::string> codes(const IdentificationResult& r, const std::string& mode = "*") {
  std::set<std::string> c;
  for (const auto& f : r.flags)
    if (mode == "*" || f.mode == mode) c.insert(f.code);
  return c;
}

std::string flags_text(const IdentificationResult& r) {
  std::string s;
  for (const auto& f : r.flags) s += f.code + " [" + f.fit + "/" + f.mode + "/" + f.param + "] " + f.message + "\n";
  return s;
}

const std::string kModes[3] = {"x", "y", "psi"};
// The recovery bounds below hold on a random path whose components are periodic in the 300 s run
// (grid 1/300 Hz: the path the presets gave before the fixed-spectrum grid). On the default grid
// (1/400 Hz; kDefaultPaths below) the time-domain delay and K_P hold too
// (TotalDelayOnTheDefaultRandomPath), but the spectrum fit's delay interval is 0.31 s wide, BIC
// prefers the PID for the second-order lag person (by 8) and the first-order lag's T_dh + T_n
// comes back 0.08 s short (core/IDENTIFICATION.md, "Known gaps"): open work of issue 12, not
// something these tests may hide by widening their bounds.
const nlohmann::json kFeedbackOnly = {
    {"operator", {{"feedforward", false}}}, {"duration", 300.0}, {"mission", {{"grid_hz", 1.0 / 300.0}}}};
// The default random path: the preset's grid 1/400 Hz, run for the preset's 400 s and cut at 300 s
// (not periodic in the run). The person (T_dh 0.35 s, remnant 0.2 deg, seed 11) and the
// six people of IntervalsOfKPCoverAPersonsGainsOverSeeds: the total delay within 0.05 s and K_P
// within 15 %. Before the prediction-error stage held the delay at its output-error estimate
// unless the whitened data reject it, that stage drifted it along the flat delay/K_D ridge:
// 0.967 s against 0.850 s for the person, +0.31 s for one remnant seed of 12
// (core/IDENTIFICATION.md, "Known gaps")
const nlohmann::json kDefaultPaths[2] = {{{"operator", {{"feedforward", false}}}},
                                         {{"operator", {{"feedforward", false}}}, {"duration", 300.0}}};

TEST(IdentPerson, DelayOfAPersonIsEstimatedInBothDomainsNotBorrowed) {
  // a person slower than the model operator (T_dh 0.35 s against the scenario's 0.2 s), coloured
  // remnant; the job's defaults for a person: both domains estimate the delay
  PersonSpec spec;
  const PersonRun pr = person_run("paper_random_external", spec, 11, kFeedbackOnly);
  const IdentificationResult r = identify(pr.run, person_options(pr, Method::kBoth));
  ASSERT_TRUE(r.time && r.frequency_complex);
  if (std::getenv("ROVLAB_DEBUG"))
    for (const auto* ps : {&r.time->params, &r.frequency_complex->params})
      for (const auto& p : *ps)
        std::printf("%s %.4f se %.4f seed %.4f\n", p.name.c_str(), p.value, p.se, p.seed);
  EXPECT_TRUE(r.estimate_delays);
  const double total = pr.scenario->video_delay + spec.T_dh;
  EXPECT_NEAR(pr.scenario->video_delay + r.time->pid.T_dh, total, 0.05);
  EXPECT_NEAR(pr.scenario->video_delay + r.frequency_complex->pid.T_dh, total, 0.05);
  for (int i = 0; i < 3; ++i) {
    EXPECT_LT(rel(r.time->pid.K_P(i), pr.truth.K_P(i)), 0.15) << kModes[i];
    EXPECT_LT(rel(r.frequency_complex->pid.K_P(i), pr.truth.K_P(i)), 0.15) << kModes[i];
  }
  // the frequency fit has intervals now, and the delay among its parameters
  const auto& tdh = param(r.frequency_complex->params, "T_dh");
  EXPECT_GT(tdh.se, 0.0);
  EXPECT_LT(tdh.hi95 - tdh.lo95, 0.3);
  EXPECT_GT(param(r.frequency_complex->params, "K_P_x").se, 0.0);
  // a clean person run: nothing withheld, no data flag
  for (const auto& f : r.flags) EXPECT_FALSE(f.withheld) << flags_text(r);
  for (const char* c : {"no_input", "mode_not_excited", "reference_not_followed", "input_clamped", "delay_at_bound", "negative_vaf",
                        "zero_width_interval", "singular_information", "delays_assumed", "window_too_short"})
    EXPECT_EQ(codes(r).count(c), 0u) << c << "\n" << flags_text(r);
}

TEST(IdentPerson, BorrowingTheModelOperatorsDelayIsFlagged) {
  PersonSpec spec;
  const PersonRun pr = person_run("paper_random_external", spec, 12, kFeedbackOnly);
  IdentifyOptions o = person_options(pr);
  o.estimate_delays = false;
  const IdentificationResult r = identify(pr.run, o);
  EXPECT_EQ(codes(r).count("delays_assumed"), 1u) << flags_text(r);
}

TEST(IdentPerson, IntervalsOfKPCoverAPersonsGainsOverSeeds) {
  // six people differing in remnant and delay (0.15-0.45 s), PID-only fit with the delay
  // estimated: K_P within 15 %; the total delay within 0.05 s for at least five of the six and its
  // interval covering the truth for at least five (the linear plant leaves out the vehicle's own
  // lag, which the delay absorbs: up to +0.09 s seen); the 95 % intervals of K_P covering the
  // truth in at least 85 % of the 18 cases
  int covered = 0, total = 0, delay_close = 0, delay_covered = 0;
  for (int k = 0; k < 6; ++k) {
    PersonSpec spec;
    spec.T_dh = 0.15 + 0.06 * k;
    spec.remnant = 0.12 + 0.03 * k;
    const PersonRun pr = person_run("paper_random_external", spec, 40 + std::uint64_t(k), kFeedbackOnly);
    const IdentificationResult r = identify(pr.run, person_options(pr));
    ASSERT_TRUE(r.time);
    delay_close += std::abs(r.time->pid.T_dh - spec.T_dh) < 0.05;
    const auto& d = param(r.time->params, "T_dh");
    delay_covered += d.lo95 <= spec.T_dh && spec.T_dh <= d.hi95;
    for (int i = 0; i < 3; ++i) {
      EXPECT_LT(rel(r.time->pid.K_P(i), pr.truth.K_P(i)), 0.15) << "person " << k << " " << kModes[i];
      const auto& e = param(r.time->params, "K_P_" + kModes[i]);
      covered += e.lo95 <= pr.truth.K_P(i) && pr.truth.K_P(i) <= e.hi95;
      ++total;
    }
  }
  EXPECT_GE(covered, int(std::ceil(0.85 * total))) << covered << " of " << total;
  EXPECT_GE(delay_close, 5);
  EXPECT_GE(delay_covered, 5);
}

TEST(IdentPerson, TheJackknifeDoneAfterTheFitGivesWhatTheFitWithItGives) {
  // identify() fits a person's PID and reduced PID without the jackknife and widens only the one
  // it keeps (widen_by_jackknife): the same estimates, intervals, marks and warnings as the fit
  // that ran it itself, for the PID and for a reduced PID
  PersonSpec spec;
  spec.remnant = 0.6;
  spec.remnant_tc = 1.5;
  const PersonRun pr = person_run("paper_random_external", spec, 44, kFeedbackOnly);
  for (unsigned fixed : {0u, mode_bit(0)}) {
    TimeDomainOptions o;
    o.base = pid_from_operator(pr.scenario->model_operator, pr.scenario->video_delay);
    o.estimate_delays = true;
    o.fixed_derivative = fixed;
    o.jackknife_blocks = kPersonJackknifeBlocks;
    const TimeDomainResult direct = identify_time_domain(pr.run, o);
    TimeDomainOptions plain = o;
    plain.jackknife_blocks = 0;
    TimeDomainResult later = identify_time_domain(pr.run, plain);
    widen_by_jackknife(pr.run, o, later);
    ASSERT_EQ(direct.params.size(), later.params.size());
    int wide = 0;
    for (std::size_t k = 0; k < direct.params.size(); ++k) {
      const ParamEstimate &a = direct.params[k], &b = later.params[k];
      EXPECT_EQ(a.value, b.value) << a.name;
      EXPECT_NEAR(a.se, b.se, 1e-12 * (1 + a.se)) << a.name;
      EXPECT_NEAR(a.lo95, b.lo95, 1e-9 * (1 + std::abs(a.lo95))) << a.name;
      EXPECT_EQ(a.jackknife, b.jackknife) << a.name;
      EXPECT_EQ(a.poorly_determined, b.poorly_determined) << a.name;
      wide += b.jackknife;
    }
    EXPECT_GE(wide, 3) << fixed;
    std::multiset<std::string> wa(direct.warnings.begin(), direct.warnings.end()),
        wb(later.warnings.begin(), later.warnings.end());
    EXPECT_EQ(wa, wb) << fixed;
    // the options must describe the fit
    TimeDomainOptions other = o;
    other.fixed_derivative = fixed ^ mode_bit(1);
    EXPECT_THROW(widen_by_jackknife(pr.run, other, later), std::invalid_argument);
  }
}

TEST(IdentPerson, APersonsIntervalsAreTheBlockJackknifesWhereItIsWider) {
  // the same fit with and without the jackknife (a person's run, or not): the same estimates;
  // with a large slow remnant the jackknife's intervals are the wider ones for several
  // parameters, and never narrower than the Jacobian's
  PersonSpec spec;
  spec.remnant = 0.6;
  spec.remnant_tc = 1.5;
  const PersonRun pr = person_run("paper_random_external", spec, 44, kFeedbackOnly);
  IdentifyOptions as_person = person_options(pr);
  IdentifyOptions as_model = as_person;
  as_model.person = false;
  const IdentificationResult jk = identify(pr.run, as_person), plain = identify(pr.run, as_model);
  ASSERT_TRUE(jk.time && plain.time);
  ASSERT_EQ(jk.time->params.size(), plain.time->params.size());
  int from_jackknife = 0;
  for (std::size_t k = 0; k < jk.time->params.size(); ++k) {
    const ParamEstimate &a = jk.time->params[k], &b = plain.time->params[k];
    EXPECT_EQ(a.value, b.value) << a.name;
    EXPECT_FALSE(b.jackknife) << b.name;
    EXPECT_GE(a.se, b.se * (1 - 1e-12)) << a.name;
    if (a.jackknife) {
      ++from_jackknife;
      EXPECT_GT(a.se, b.se) << a.name;
      EXPECT_NEAR(a.hi95 - a.lo95, 2 * 1.96 * a.se, 1e-9 * (1 + a.se)) << a.name;
    }
  }
  EXPECT_GE(from_jackknife, 3) << "measured: K_P_x, K_D_x, three K_I";

  // no remnant: the blocks move the estimate only by the linear plant's mismatch, and the
  // intervals stay tight (measured: K_P_x +/- 8e-5)
  PersonSpec clean;
  clean.remnant = 0.0;
  const PersonRun exact = person_run("paper_random_external", clean, 44, kFeedbackOnly);
  const IdentificationResult r = identify(exact.run, person_options(exact));
  ASSERT_TRUE(r.time);
  for (const char* m : {"K_P_x", "K_P_y", "K_P_psi"}) {
    const auto& p = param(r.time->params, m);
    EXPECT_LT(1.96 * p.se, 0.01 * p.value) << m;
  }
}

TEST(IdentPerson, TheLagStructureExplainsALaggedPersonBest) {
  // a person with a slow second-order neuromuscular lag (4 rad/s, damping 0.6): the structure
  // comparison prefers a lag structure by BIC and every structure recovers K_P. In the 0.3 Hz band
  // a second-order lag looks much like a delay, so omega_nm, zeta_nm and T_dh trade off: their
  // intervals must say so (cover the truth, or be flagged poorly determined)
  PersonSpec spec;
  spec.lag = 2;
  spec.omega_nm = 4.0;
  spec.zeta_nm = 0.6;
  spec.T_dh = 0.25;
  spec.remnant = 0.2;
  const PersonRun pr = person_run("paper_random_external", spec, 21, kFeedbackOnly);
  IdentifyOptions o = person_options(pr);
  o.structure = Structure::kAuto;
  const IdentificationResult r = identify(pr.run, o);
  ASSERT_EQ(r.structures.size(), 3u);
  EXPECT_EQ(r.structures[0].structure, Structure::kPid);
  const auto best = std::find_if(r.structures.begin(), r.structures.end(), [](const auto& s) { return s.best; });
  ASSERT_NE(best, r.structures.end());
  EXPECT_NE(best->structure, Structure::kPid) << r.structures[0].bic << " " << r.structures[1].bic << " "
                                              << r.structures[2].bic;
  for (const auto& st : r.structures)
    for (int i = 0; i < 3; ++i)
      EXPECT_LT(rel(st.fit.pid.K_P(i), pr.truth.K_P(i)), 0.15) << structure_name(st.structure) << " " << kModes[i];
  const auto& lag2 = r.structures[2];
  for (const auto& [name, truth] : {std::pair<std::string, double>{"omega_nm", spec.omega_nm},
                                    {"zeta_nm", spec.zeta_nm}, {"T_dh", spec.T_dh}}) {
    const auto& e = param(lag2.fit.params, name);
    EXPECT_TRUE((e.lo95 <= truth && truth <= e.hi95) || e.poorly_determined || e.at_bound)
        << name << " " << e.value << " [" << e.lo95 << ", " << e.hi95 << "]";
  }
  if (std::getenv("ROVLAB_DEBUG"))
    for (const auto& st : r.structures)
      std::printf("%s bic %.1f T_dh %.3f T_n %.3f w %.2f z %.2f KP %.3f %.3f %.3f\n", structure_name(st.structure),
                  st.bic, st.fit.pid.T_dh, st.fit.pid.T_n, st.fit.pid.omega_nm, st.fit.pid.zeta_nm, st.fit.pid.K_P(0),
                  st.fit.pid.K_P(1), st.fit.pid.K_P(2));
  // the headline is the paper's PID (Table 1)
  EXPECT_EQ(r.time->pid.lag, 0);
  EXPECT_EQ(r.models[0].pid.lag, 0);
}

TEST(IdentPerson, AFirstOrderLagIsRecovered) {
  PersonSpec spec;
  spec.lag = 1;
  spec.T_n = 0.2;
  spec.T_dh = 0.25;
  spec.remnant = 0.25;
  const PersonRun pr = person_run("paper_random_external", spec, 22, kFeedbackOnly);
  IdentifyOptions o = person_options(pr);
  o.structure = Structure::kPidLag1;
  const IdentificationResult r = identify(pr.run, o);
  ASSERT_TRUE(r.time);
  EXPECT_EQ(r.time->pid.lag, 1);
  // the lag and the delay trade off along a ridge; their sum, the low-frequency delay, is sharp
  EXPECT_NEAR(r.time->pid.T_n, spec.T_n, 0.1);
  EXPECT_NEAR(r.time->pid.T_dh + r.time->pid.T_n, spec.T_dh + spec.T_n, 0.05);
  for (int i = 0; i < 3; ++i) EXPECT_LT(rel(r.time->pid.K_P(i), pr.truth.K_P(i)), 0.15) << kModes[i];
  EXPECT_GT(param(r.time->params, "T_n").se, 0.0);
}

TEST(IdentPerson, AKeyboardRunIsFlaggedNotFailed) {
  // full stick or nothing, as a held key: the equation error has (almost) no unclamped tick; the
  // job ends with a result whose modes are flagged input_clamped and withheld
  PersonSpec spec;
  spec.keyboard = true;
  spec.remnant = 0.3;
  const PersonRun pr = person_run("paper_random_external", spec, 5, {{"duration", 60.0}});
  IdentifyOptions o = person_options(pr, Method::kBoth);
  o.window = 60.0;
  IdentificationResult r;
  ASSERT_NO_THROW(r = identify(pr.run, o));
  const auto c = codes(r);
  EXPECT_TRUE(c.count("input_clamped")) << flags_text(r);
  EXPECT_TRUE(c.count("window_too_short") == 0) << flags_text(r);
  EXPECT_NE(r.withheld_modes, 0u);
}

TEST(IdentPerson, AModeLeftAloneIsFlaggedNoInputAndAShortWindowToo) {
  PersonSpec spec;
  spec.idle_modes = mode_bit(2);
  const PersonRun pr = person_run("paper_random_external", spec, 6, {{"duration", 45.0}});
  IdentifyOptions o = person_options(pr);
  o.window = 45.0;
  const IdentificationResult r = identify(pr.run, o);
  EXPECT_TRUE(codes(r, "psi").count("no_input")) << flags_text(r);
  EXPECT_FALSE(codes(r, "x").count("no_input")) << flags_text(r);
  EXPECT_TRUE(r.withheld_modes & mode_bit(2));
  EXPECT_FALSE(r.withheld_modes & mode_bit(0));
  EXPECT_TRUE(codes(r).count("window_too_short")) << flags_text(r);
}

TEST(IdentPerson, NoInputAtAllIsNotACleanResult) {
  // nobody at the stick: the current still moves the vehicle. Every mode is flagged no_input and
  // withheld; nothing reads as a result with zero standard errors
  PersonSpec spec;
  spec.idle_modes = kAllModes;
  const PersonRun pr = person_run("paper_random_external", spec, 6, {{"duration", 120.0}});
  IdentifyOptions o = person_options(pr);
  o.window = 100.0;
  IdentificationResult r;
  try {
    r = identify(pr.run, o);
  } catch (const IdentError& e) {
    SUCCEED() << "refused with a reason: " << e.what();
    return;
  }
  EXPECT_EQ(r.withheld_modes, kAllModes) << flags_text(r);
  for (int i = 0; i < 3; ++i) EXPECT_TRUE(codes(r, kModes[i]).count("no_input")) << flags_text(r);
}

TEST(IdentPerson, AModeTheRunNeverExcitedIsFlagged) {
  // a random path whose heading never moves (no yaw excursion), and a steady person holding the
  // heading barely touches the yaw stick
  PersonSpec spec;
  spec.remnant = 0.05;
  const PersonRun pr = person_run("paper_random_external", spec, 8,
                                  {{"duration", 120.0}, {"mission", {{"amplitude_psi_deg", 0.001}}}});
  IdentifyOptions o = person_options(pr);
  o.window = 100.0;
  const IdentificationResult r = identify(pr.run, o);
  EXPECT_TRUE(codes(r, "psi").count("mode_not_excited")) << flags_text(r);
  EXPECT_FALSE(codes(r, "x").count("mode_not_excited")) << flags_text(r);
  EXPECT_TRUE(r.withheld_modes & mode_bit(2));
  // the withheld mode is no unknown of the fit: no psi parameter, so no zero-width interval, no
  // singular information matrix and no stalled search from directions the data do not determine;
  // its metrics are not a model's (NaN, null in the JSON)
  EXPECT_EQ(r.fitted_modes, mode_bit(0) | mode_bit(1));
  ASSERT_TRUE(r.time);
  for (const auto& p : r.time->params) EXPECT_EQ(p.name.find("_psi"), std::string::npos) << p.name;
  EXPECT_TRUE(r.time->converged);
  for (const char* c : {"zero_width_interval", "singular_information", "not_converged"})
    EXPECT_FALSE(codes(r).count(c)) << c << ": " << flags_text(r);
  ASSERT_FALSE(r.models.empty());
  EXPECT_TRUE(std::isnan(r.models[0].metrics.mse_identified(2)));
  EXPECT_TRUE(std::isfinite(r.models[0].metrics.mse_identified(0)));
}

TEST(IdentPerson, AHeadingHeldWhileThePathTurnsIsFlaggedNotFollowed) {
  // the path of marks turns the intended heading at each mark; a person who holds the heading
  // steers yaw (against the disturbances) by a rule the PID on the path does not describe: psi is
  // flagged reference_not_followed and left out of the fit, x and y stay; the person who tracks
  // the heading is not flagged
  PersonSpec held;
  held.hold_heading = true;
  const nlohmann::json patch = {{"duration", 150.0}};
  const PersonRun pr = person_run("paper_marks_external", held, 5, patch);
  IdentifyOptions o = person_options(pr);
  o.window = 140.0;
  const IdentificationResult r = identify(pr.run, o);
  EXPECT_TRUE(codes(r, "psi").count("reference_not_followed")) << flags_text(r);
  EXPECT_FALSE(codes(r, "psi").count("mode_not_excited")) << flags_text(r);
  EXPECT_FALSE(codes(r, "x").count("reference_not_followed")) << flags_text(r);
  EXPECT_FALSE(codes(r, "y").count("reference_not_followed")) << flags_text(r);
  EXPECT_TRUE(r.withheld_modes & mode_bit(2));
  EXPECT_EQ(r.fitted_modes, mode_bit(0) | mode_bit(1));
  ASSERT_TRUE(r.time);
  for (const auto& p : r.time->params) EXPECT_EQ(p.name.find("_psi"), std::string::npos) << p.name;

  const PersonRun tracked = person_run("paper_marks_external", PersonSpec{}, 5, patch);
  IdentifyOptions ot = person_options(tracked);
  ot.window = 140.0;
  const IdentificationResult rt = identify(tracked.run, ot);
  EXPECT_FALSE(codes(rt).count("reference_not_followed")) << flags_text(rt);
  EXPECT_EQ(rt.fitted_modes, kAllModes);
}

TEST(IdentPerson, TotalDelayOnTheDefaultRandomPath) {
  for (const auto& path : kDefaultPaths) {
    const double dur = path.value("duration", 400.0);
    PersonSpec spec;
    const PersonRun pr = person_run("paper_random_external", spec, 11, path);
    const IdentificationResult r = identify(pr.run, person_options(pr));
    ASSERT_TRUE(r.time);
    EXPECT_NEAR(r.time->pid.T_dh, spec.T_dh, 0.05) << dur << " s run";
    for (int i = 0; i < 3; ++i) EXPECT_LT(rel(r.time->pid.K_P(i), pr.truth.K_P(i)), 0.15) << dur << " s " << kModes[i];
    int delay_close = 0, delay_covered = 0;
    for (int k = 0; k < 6; ++k) {
      PersonSpec sk;
      sk.T_dh = 0.15 + 0.06 * k;
      sk.remnant = 0.12 + 0.03 * k;
      const PersonRun pk = person_run("paper_random_external", sk, 40 + std::uint64_t(k), path);
      const IdentificationResult rk = identify(pk.run, person_options(pk));
      ASSERT_TRUE(rk.time);
      delay_close += std::abs(rk.time->pid.T_dh - sk.T_dh) < 0.05;
      const auto& d = param(rk.time->params, "T_dh");
      delay_covered += d.lo95 <= sk.T_dh && sk.T_dh <= d.hi95;
      for (int i = 0; i < 3; ++i)
        EXPECT_LT(rel(rk.time->pid.K_P(i), pk.truth.K_P(i)), 0.15) << dur << " s, person " << k << " " << kModes[i];
    }
    EXPECT_GE(delay_close, 5) << dur << " s run";
    EXPECT_GE(delay_covered, 5) << dur << " s run";
  }
}

TEST(IdentPerson, ADelayOnItsBoundIsFlagged) {
  // the search bound below the person's delay: T_dh ends on it and says so
  PersonSpec spec;
  const PersonRun pr = person_run("paper_random_external", spec, 9, kFeedbackOnly);
  IdentifyOptions o = person_options(pr);
  o.bounds.T_dh_hi = 0.1;
  const IdentificationResult r = identify(pr.run, o);
  bool found = false;
  for (const auto& f : r.flags) found = found || (f.code == "delay_at_bound" && f.param == "T_dh" && f.withheld);
  EXPECT_TRUE(found) << flags_text(r);
}


// A derivative gain on its search bound is the remnant's, not the person's: through the vehicle's
// rate in e_dot a slow remnant pulls K_D (negative here) and drags K_P with it. The bounds are
// narrowed so that the remnant reaches them on this short in-process run (the synthetic people of
// scripts/person-validation reach +/-5 by themselves: core/IDENTIFICATION.md, "A person's run")
TEST(IdentPerson, ADerivativeGainOnItsBoundIsHeldAtZeroAndTheReducedPidReported) {
  PersonSpec spec;
  spec.remnant = 1.0;
  spec.remnant_tc = 1.5;
  auto run_with = [&](const nlohmann::json& op) {
    nlohmann::json patch = kDefaultPaths[1];
    patch["operator"].update(op);
    return person_run("paper_random_external", spec, 51, patch);
  };
  auto options = [](const PersonRun& pr, double kd_bound) {
    IdentifyOptions o = person_options(pr, Method::kBoth);
    o.estimate_feedforward_gain = true;
    o.bounds.K_D_lo = Vec3::Constant(-kd_bound);
    o.bounds.K_D_hi = Vec3::Constant(kd_bound);
    return o;
  };
  auto held = [](const IdentificationResult& r, const std::string& fit, int i) {
    for (const auto& f : r.flags)
      if (f.code == "derivative_fixed" && f.fit == fit && f.mode == kModes[i])
        return f.withheld && f.param == "K_D_" + kModes[i];
    return false;
  };
  auto has_param = [](const std::vector<ParamEstimate>& ps, const std::string& name) {
    return std::any_of(ps.begin(), ps.end(), [&](const ParamEstimate& e) { return e.name == name; });
  };

  // a person without a derivative term: the time-domain K_D of x and y end on -0.2
  {
    const PersonRun pr = run_with({{"K_D", {0.0, 0.0, 0.0}}});
    IdentifyOptions o = options(pr, 0.2);
    o.reduce_derivative = false;
    const IdentificationResult full = identify(pr.run, o);
    ASSERT_TRUE(full.time);
    EXPECT_EQ(derivatives_on_bound(full.time->params) & 3u, 3u) << flags_text(full);
    o.reduce_derivative = true;
    const IdentificationResult r = identify(pr.run, o);
    ASSERT_TRUE(r.time);
    EXPECT_EQ(r.time->fixed_derivative & 3u, 3u) << flags_text(r);
    EXPECT_LE(r.time->bic, full.time->bic);
    EXPECT_GT(r.time->evaluations, full.time->evaluations) << "both fits are counted";
    for (int i : {0, 1}) {
      EXPECT_TRUE(held(r, "time", i)) << kModes[i] << "\n" << flags_text(r);
      EXPECT_EQ(r.time->pid.K_D(i), 0.0);
      EXPECT_EQ(r.models[0].pid.K_D(i), 0.0);
      EXPECT_FALSE(has_param(r.time->params, "K_D_" + kModes[i]));
      EXPECT_TRUE(has_param(r.time->params, "K_P_" + kModes[i]));
      EXPECT_LT(rel(r.time->pid.K_P(i), pr.truth.K_P(i)), 0.15) << kModes[i];
    }
    // a model operator's run is never reduced: its K_D stays on the bound, flagged and withheld
    IdentifyOptions model = o;
    model.person = false;
    const IdentificationResult m = identify(pr.run, model);
    ASSERT_TRUE(m.time);
    EXPECT_EQ(m.time->fixed_derivative, 0u);
    EXPECT_FALSE(codes(m).count("derivative_fixed")) << flags_text(m);
    EXPECT_TRUE(codes(m, "x").count("param_at_bound")) << flags_text(m);
  }
  // the preset's derivative gains: the spectrum fit's K_D end on the bound, and both spectrum
  // fits are reported without them
  {
    const PersonRun pr = run_with(nlohmann::json::object());
    const IdentificationResult r = identify(pr.run, options(pr, 0.2));
    ASSERT_TRUE(r.frequency_complex && r.frequency_magnitude);
    const unsigned d = r.frequency_complex->fixed_derivative;
    EXPECT_NE(d, 0u) << flags_text(r);
    for (int i = 0; i < 3; ++i) {
      if (!(d & mode_bit(i))) continue;
      EXPECT_TRUE(held(r, "frequency_complex", i) && held(r, "frequency_magnitude", i)) << flags_text(r);
      EXPECT_EQ(r.frequency_complex->pid.K_D(i), 0.0);
      EXPECT_EQ(r.frequency_magnitude->pid.K_D(i), 0.0);
      EXPECT_FALSE(has_param(r.frequency_magnitude->params, "K_D_" + kModes[i]));
    }
  }
  // a person whose derivative gain matters (three times the preset's, a small remnant), bounded
  // below it: holding K_D at 0 explains the run worse (higher BIC), so the full fit stands
  {
    spec.remnant = 0.05;
    const PersonRun pr = run_with({{"K_D", {1.5, 1.5, 0.3}}});
    const IdentificationResult r = identify(pr.run, options(pr, 0.3));
    ASSERT_TRUE(r.time);
    EXPECT_NE(derivatives_on_bound(r.time->params), 0u) << flags_text(r);
    EXPECT_EQ(r.time->fixed_derivative, 0u) << flags_text(r);
    EXPECT_FALSE(std::any_of(r.flags.begin(), r.flags.end(),
                             [](const Flag& f) { return f.code == "derivative_fixed" && f.fit == "time"; }))
        << flags_text(r);
  }
}

}  // namespace
}  // namespace rovlab::ident

// Identification of person-like operators (issue 12): runs made in-process by an operator that is
// NOT the fitted model (ident_person_util.hpp), identified as a person's run is (delays estimated
// in both domains, the structures compared): recovery bounds, intervals, the lag structures and
// the reduced PID. The flags each such run must raise: ident_person_flags_test.cpp.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <set>
#include <string>

#include "ident_person_util.hpp"

namespace rovlab::ident {
namespace {

using namespace person;
using test::rel;

// six people differing in remnant and delay (0.15-0.45 s) on `path`, each fitted as the job fits
// a person's run: K_P within 15 % of the truth (a failure names `label`, the person and the mode);
// counted into n, the people whose delay is within 0.05 s and whose delay interval covers the
// truth, and the intervals of K_P that cover it (of 18). Through ASSERT_NO_FATAL_FAILURE.
struct SixPeople {
  int delay_close = 0, delay_covered = 0, kp_covered = 0, kp_total = 0;
};
void six_people(const nlohmann::json& path, const std::string& label, SixPeople& n) {
  for (int k = 0; k < 6; ++k) {
    PersonSpec spec;
    spec.T_dh = 0.15 + 0.06 * k;
    spec.remnant = 0.12 + 0.03 * k;
    const PersonRun pr = person_run("paper_random_external", spec, 40 + std::uint64_t(k), path);
    const IdentificationResult r = identify(pr.run, person_options(pr));
    ASSERT_TRUE(r.time);
    n.delay_close += std::abs(r.time->pid.T_dh - spec.T_dh) < 0.05;
    const auto& d = param(r.time->params, "T_dh");
    n.delay_covered += d.lo95 <= spec.T_dh && spec.T_dh <= d.hi95;
    for (int i = 0; i < 3; ++i) {
      EXPECT_LT(rel(r.time->pid.K_P(i), pr.truth.K_P(i)), 0.15) << label << "person " << k << " " << kModes[i];
      const auto& e = param(r.time->params, "K_P_" + kModes[i]);
      n.kp_covered += e.lo95 <= pr.truth.K_P(i) && pr.truth.K_P(i) <= e.hi95;
      ++n.kp_total;
    }
  }
}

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

TEST(IdentPerson, IntervalsOfKPCoverAPersonsGainsOverSeeds) {
  // six people differing in remnant and delay (0.15-0.45 s), PID-only fit with the delay
  // estimated: K_P within 15 %; the total delay within 0.05 s for at least five of the six and its
  // interval covering the truth for at least five (the linear plant leaves out the vehicle's own
  // lag, which the delay absorbs: up to +0.09 s seen); the 95 % intervals of K_P covering the
  // truth in at least 85 % of the 18 cases
  SixPeople n;
  ASSERT_NO_FATAL_FAILURE(six_people(kFeedbackOnly, "", n));
  EXPECT_GE(n.kp_covered, int(std::ceil(0.85 * n.kp_total))) << n.kp_covered << " of " << n.kp_total;
  EXPECT_GE(n.delay_close, 5);
  EXPECT_GE(n.delay_covered, 5);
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
  // the same fit with and without the jackknife (a person's prediction-error stage, band-limited
  // to 0.3 Hz as identify() fits it): the same estimates; with a large slow remnant the
  // jackknife's intervals are the wider ones for several parameters, and never narrower than the
  // Jacobian's
  PersonSpec spec;
  spec.remnant = 0.6;
  spec.remnant_tc = 1.5;
  const PersonRun pr = person_run("paper_random_external", spec, 44, kFeedbackOnly);
  TimeDomainOptions o;
  o.base = pid_from_operator(pr.scenario->model_operator, pr.scenario->video_delay);
  o.estimate_delays = true;
  o.pe_band_hz = IdentifyOptions{}.band_hz;
  o.jackknife_blocks = kPersonJackknifeBlocks;
  TimeDomainOptions no_jackknife = o;
  no_jackknife.jackknife_blocks = 0;
  const TimeDomainResult jk = identify_time_domain(pr.run, o), plain = identify_time_domain(pr.run, no_jackknife);
  ASSERT_EQ(jk.params.size(), plain.params.size());
  int from_jackknife = 0;
  for (std::size_t k = 0; k < jk.params.size(); ++k) {
    const ParamEstimate &a = jk.params[k], &b = plain.params[k];
    EXPECT_EQ(a.value, b.value) << a.name;
    EXPECT_FALSE(b.jackknife) << b.name;
    EXPECT_GE(a.se, b.se * (1 - 1e-12)) << a.name;
    if (a.jackknife) {
      ++from_jackknife;
      EXPECT_GT(a.se, b.se) << a.name;
      EXPECT_NEAR(a.hi95 - a.lo95, 2 * 1.96 * a.se, 1e-9 * (1 + a.se)) << a.name;
    }
  }
  EXPECT_GE(from_jackknife, 3);
  // identify() fits a person's run band-limited and a model operator's over the whole band: the
  // jackknife leaves the estimates as they are, so what differs is the band
  IdentifyOptions as_person = person_options(pr);
  as_person.structure = Structure::kPid;
  IdentifyOptions as_model = as_person;
  as_model.person = false;
  const IdentificationResult person = identify(pr.run, as_person), model = identify(pr.run, as_model);
  ASSERT_TRUE(person.time && model.time);
  EXPECT_GT(std::abs(person.time->pid.K_D(0) - model.time->pid.K_D(0)), 0.01);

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
  const PersonSpec spec{.T_dh = 0.25, .remnant = 0.2, .lag = 2, .omega_nm = 4.0, .zeta_nm = 0.6};
  const PersonRun pr = person_run("paper_random_external", spec, 21, kFeedbackOnly);
  const IdentificationResult r = identify(pr.run, person_options(pr, {.structure = Structure::kAuto}));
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
  const PersonSpec spec{.T_dh = 0.25, .remnant = 0.25, .lag = 1, .T_n = 0.2};
  const PersonRun pr = person_run("paper_random_external", spec, 22, kFeedbackOnly);
  const IdentificationResult r = identify(pr.run, person_options(pr, {.structure = Structure::kPidLag1}));
  ASSERT_TRUE(r.time);
  EXPECT_EQ(r.time->pid.lag, 1);
  // the lag and the delay trade off along a ridge; their sum, the low-frequency delay, is sharp
  EXPECT_NEAR(r.time->pid.T_n, spec.T_n, 0.1);
  EXPECT_NEAR(r.time->pid.T_dh + r.time->pid.T_n, spec.T_dh + spec.T_n, 0.05);
  for (int i = 0; i < 3; ++i) EXPECT_LT(rel(r.time->pid.K_P(i), pr.truth.K_P(i)), 0.15) << kModes[i];
  EXPECT_GT(param(r.time->params, "T_n").se, 0.0);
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
    SixPeople n;
    ASSERT_NO_FATAL_FAILURE(six_people(path, std::to_string(int(dur)) + " s, ", n));
    EXPECT_GE(n.delay_close, 5) << dur << " s run";
    EXPECT_GE(n.delay_covered, 5) << dur << " s run";
  }
}

// The spectrum fit's delay of a person (issue 12, session 11): the complex fit weighted by each
// bin's local residual power (FrequencyOptions::noise_weighted, on for a person's run). The six
// people of six_people on the default random path (not periodic in the window) and on the
// periodic one: each delay within 0.1 s, at least five of six within 0.05 s, and the delay's
// interval covering the truth for at least five. The unweighted (output-error) complex fit gave
// 4 of 6 within 0.05 s on the default path and 0.744 s for a true 0.45 s on the periodic one.
TEST(IdentPerson, FrequencyDelayOfSixPeopleFromTheNoiseWeightedFit) {
  for (const auto& path : {kDefaultPaths[1], kFeedbackOnly}) {
    int close = 0, covered = 0;
    for (int k = 0; k < 6; ++k) {
      PersonSpec spec;
      spec.T_dh = 0.15 + 0.06 * k;
      spec.remnant = 0.12 + 0.03 * k;
      const PersonRun pr = person_run("paper_random_external", spec, 40 + std::uint64_t(k), path);
      const IdentificationResult r = identify(pr.run, person_options(pr, Method::kFrequency));
      ASSERT_TRUE(r.frequency_complex);
      const FrequencyResult& f = *r.frequency_complex;
      EXPECT_TRUE(f.noise_weighted);
      EXPECT_NEAR(f.pid.T_dh, spec.T_dh, 0.1) << path.dump() << " person " << k;
      close += std::abs(f.pid.T_dh - spec.T_dh) < 0.05;
      const auto& d = param(f.params, "T_dh");
      covered += d.lo95 <= spec.T_dh && spec.T_dh <= d.hi95;
      for (int i = 0; i < 3; ++i)
        EXPECT_LT(rel(f.pid.K_P(i), pr.truth.K_P(i)), 0.15) << path.dump() << " person " << k << " " << kModes[i];
    }
    EXPECT_GE(close, 5) << path.dump();
    EXPECT_GE(covered, 5) << path.dump();
  }
}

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

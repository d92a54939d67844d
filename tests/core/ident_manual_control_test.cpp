// Manual-control analysis (issue 14, core/src/ident/manual_control.cpp): a run with a multisine
// target per mode and a synthetic precision-model operator of known parameters
// (manual_control_util.hpp); the describing function against the operator's true discrete one,
// the fitted precision models against the truth, the crossover against the true open loop, the
// crossover model on the model operator, and the errors.
#include <gtest/gtest.h>

#include <cstdio>

#include "ident_test_util.hpp"
#include "manual_control_util.hpp"
#include "rovlab/core/ident/frequency_domain.hpp"
#include "rovlab/core/ident/manual_control.hpp"

namespace rovlab::ident {
namespace {

using test::rel;
using namespace test::mc;
using cd = std::complex<double>;

const char* const kName[3] = {"x", "y", "psi"};

// the band: 2..77 bins of 1/70 Hz = 0.18..6.9 rad/s. omega_nm = 7.5 rad/s lies just past the
// highest forcing frequency, where the neuromuscular term already lifts |H_p| by ~40% and turns
// its phase by ~70 deg: that (with the lead's phase, which saturates at 90 deg well below) is
// what resolves omega_nm and zeta from tau; a forcing that stopped at 0.5 Hz would leave omega_nm
// to the delay (both only turn the phase there).
struct Fixture {
  ForcingDesign design;
  PrecisionTruth truth;
  ForcedRun run;
  ManualControlResult result;
};

const Fixture& remnant_run() {
  static const Fixture f = [] {
    Fixture x;
    x.truth.remnant_std = 0.5;
    PrecisionOperator op(x.truth, 0.1);
    x.run = forced_run(x.design, op);
    x.result = analyse_manual_control(x.run.run, forcing_spec(x.design));
    return x;
  }();
  return f;
}

const Fixture& clean_run() {
  static const Fixture f = [] {
    Fixture x;
    PrecisionOperator op(x.truth, 0.1);
    x.run = forced_run(x.design, op);
    x.result = analyse_manual_control(x.run.run, forcing_spec(x.design));
    return x;
  }();
  return f;
}

void print(const ManualControlResult& r) {
  for (const ModeAnalysis& m : r.modes) {
    std::printf("mode %s: crossover %d w_c %.4f +/- %.4f PM %.2f +/- %.2f linear share %.3f var_u %.3f\n",
                kName[m.mode], int(m.crossover_found), m.omega_c, m.omega_c_se, m.phase_margin, m.phase_margin_se,
                m.linear_share, m.variance_u);
    for (const FittedModel& fm : m.models) {
      std::printf("  %s/%s ok %d vaf %.2f cost %.4g bic %.1f (%s)\n", fm.model.c_str(), fm.domain.c_str(), int(fm.ok),
                  fm.vaf, fm.cost, fm.bic, fm.message.c_str());
      for (const FittedParam& p : fm.params)
        std::printf("    %-8s %9.4f se %.4f [%.4f, %.4f]%s\n", p.name.c_str(), p.value, p.se, p.lo, p.hi,
                    p.at_bound ? " AT BOUND" : "");
    }
    for (const std::string& w : m.warnings) std::printf("  warning: %s\n", w.c_str());
  }
  for (const std::string& w : r.warnings) std::printf("warning: %s\n", w.c_str());
  std::printf("elapsed %.3f s\n", r.elapsed_s);
}

TEST(ManualControl, TheDescribingFunctionMatchesTheOperatorsOwnWithinItsCircles) {
  const Fixture& f = remnant_run();
  print(f.result);
  EXPECT_LT(f.run.max_abs_delta, 25.0) << "the stick nears its clamp: the operator is no longer linear";
  ASSERT_EQ(f.result.modes.size(), 3u);
  int inside = 0, total = 0;
  for (const ModeAnalysis& m : f.result.modes) {
    ASSERT_EQ(m.points.size(), std::size_t(f.design.per_mode));
    for (const FrfPoint& p : m.points) {
      const cd H = true_describing_function(f.truth, m.mode, 0.1, p.omega);
      const double d = std::abs(p.H_p - H);
      std::printf("%s k %2d w %.3f |H| %.3f meas %.3f ang %.1f meas %.1f miss %.4f radius %.4f coh %.3f\n", kName[m.mode],
                  p.k, p.omega, std::abs(H), std::abs(p.H_p), std::arg(H) / kDeg, std::arg(p.H_p) / kDeg, d,
                  p.H_p_radius, p.coherence);
      inside += d <= p.H_p_radius ? 1 : 0;
      ++total;
      // the circles must mean something: no wider than half the describing function
      EXPECT_LT(p.H_p_radius, 0.5 * std::abs(H)) << kName[m.mode] << " k " << p.k;
    }
  }
  EXPECT_GE(double(inside), 0.9 * double(total)) << inside << " of " << total << " inside their 95% circles";
}

TEST(ManualControl, WithoutRemnantTheDescribingFunctionIsTheOperatorsOwnToTheLeadsSampling) {
  const Fixture& f = clean_run();
  for (const ModeAnalysis& m : f.result.modes)
    for (const FrfPoint& p : m.points) {
      const cd H = true_describing_function(f.truth, m.mode, 0.1, p.omega);
      // What is left is not noise (switching the current's and cable's random parts off changes
      // nothing): the operator's lead reads the vehicle's continuous rate, and the rate's samples
      // are not j w times the pose's, because the held stick shapes the motion between samples.
      // That part of e_dot is the vehicle's share |H_ol| of the error times about w h / 2 (the
      // hold's half-tick): 2.4% at psi's top bin (6.9 rad/s, |H_ol| 0.15), 0.1% at the lowest.
      const double allowed = 0.003 + 0.5 * std::abs(p.H_ol) * p.omega * 0.1;
      EXPECT_LT(std::abs(p.H_p - H), allowed * std::abs(H)) << kName[m.mode] << " k " << p.k;
      EXPECT_GT(p.coherence, 0.99);
    }
}

TEST(ManualControl, ThePrecisionModelsRecoverTheOperatorsParameters) {
  const Fixture& f = remnant_run();
  for (const ModeAnalysis& m : f.result.modes)
    for (const char* domain : {"frequency", "time"}) {
      const FittedModel* fm = find_model(m, "precision", domain);
      ASSERT_NE(fm, nullptr) << kName[m.mode] << " " << domain;
      const auto check = [&](const char* name, double truth) {
        EXPECT_LT(rel(param(*fm, name).value, truth), 0.10)
            << kName[m.mode] << " " << domain << " " << name << " " << param(*fm, name).value << " truth " << truth;
      };
      check("K_p", f.truth.K_p(m.mode));
      check("T_L", f.truth.T_L(m.mode));
      check("tau", f.truth.T);
      check("omega_nm", f.truth.omega_nm);
      EXPECT_GT(fm->vaf, 50.0);
    }
}

// the true open loop: the true describing function times the controlled element measured on the
// remnant-free run (here, not by the analysis: the DFT over the whole window at the bin P k,
// Y the vehicle's x, y or psi [deg] against its deflection), log-polar interpolated between the
// mode's bins (the controlled element is smooth: an integrator and the inner loop's lag), on a
// grid of 400 points per bin interval; the lowest crossing of |H_ol| = 1
struct TrueCrossover {
  double omega_c = 0, phase_margin = 0;
};
TrueCrossover true_crossover(const Fixture& clean, int mode) {
  const ForcingSpec fs = forcing_spec(clean.design);
  const PreparedRun& run = clean.run.run;
  const int N = int(std::lround(fs.measurement_time / run.h)) * fs.periods;
  const int n0 = int(std::lround(fs.start / run.h));
  std::vector<double> w, lmag, ph;
  for (int k : fs.target_k[mode]) {
    cd Y = 0, U = 0;
    for (int n = 0; n < N; ++n) {
      const Sample& smp = run.samples[std::size_t(n0 + n)];
      const double y = mode == 0 ? smp.eta(kX) : mode == 1 ? smp.eta(kY) : smp.eta(kYaw) / kDeg;
      const cd tw = std::polar(1.0, -2.0 * kPi * double(k * fs.periods) * double(n) / double(N));
      Y += y * tw, U += smp.delta(mode) * tw;
    }
    w.push_back(2 * kPi * double(k) / fs.measurement_time);
    lmag.push_back(std::log(std::abs(Y / U)));
    const double a = std::arg(Y / U);
    ph.push_back(ph.empty() ? a : ph.back() + std::remainder(a - ph.back(), 2 * kPi));
  }
  double prev_mag = 0, prev_w = 0, prev_ph = 0;
  double ph_unwrap = 0;
  bool first = true;
  for (std::size_t i = 0; i + 1 < w.size(); ++i)
    for (int j = 0; j < 400; ++j) {
      const double s = double(j) / 400.0;
      const double lw = std::log(w[i]) + s * (std::log(w[i + 1]) - std::log(w[i]));
      const double om = std::exp(lw);
      const cd Hp = true_describing_function(clean.truth, mode, run.h, om);
      const double mag = std::log(std::abs(Hp)) + lmag[i] + s * (lmag[i + 1] - lmag[i]);
      const double a = std::arg(Hp) + ph[i] + s * (ph[i + 1] - ph[i]);
      ph_unwrap = first ? a : ph_unwrap + std::remainder(a - ph_unwrap, 2 * kPi);
      if (!first && prev_mag >= 0 && mag < 0) {
        const double t = prev_mag / (prev_mag - mag);
        return {std::exp(std::log(prev_w) + t * (lw - std::log(prev_w))),
                180.0 + (prev_ph + t * (ph_unwrap - prev_ph)) / kDeg};
      }
      prev_mag = mag, prev_w = om, prev_ph = ph_unwrap, first = false;
    }
  return {};
}

TEST(ManualControl, TheCrossoverAndPhaseMarginAreTheTrueOpenLoops) {
  const Fixture& f = remnant_run();
  const Fixture& clean = clean_run();
  for (const ModeAnalysis& m : f.result.modes) {
    const TrueCrossover t = true_crossover(clean, m.mode);
    std::printf("%s: w_c %.4f (true %.4f), PM %.2f (true %.2f) deg\n", kName[m.mode], m.omega_c, t.omega_c,
                m.phase_margin, t.phase_margin);
    ASSERT_TRUE(m.crossover_found) << kName[m.mode];
    ASSERT_GT(t.omega_c, 0.0) << kName[m.mode];
    EXPECT_LT(rel(m.omega_c, t.omega_c), 0.05) << kName[m.mode];
    EXPECT_LT(rel(m.phase_margin, t.phase_margin), 0.05) << kName[m.mode];
    EXPECT_GT(m.omega_c_se, 0.0);
    EXPECT_GT(m.phase_margin_se, 0.0);
    EXPECT_LT(m.omega_c_se, 0.1 * m.omega_c);
  }
}

// rovlab's model operator made crossover-like. The controlled element here is nearly a pure
// integrator: the references integrate Gamma delta and the inner loop follows them within
// ~0.07 s (measured H_c = Gamma e^(-0.05..0.09 jw) / (jw) over 0.2-7 rad/s), so McRuer's
// operator for it is a gain: no feed-forward, no integral, no derivative, and then
// H_ol ~ K_P Gamma e^(-(0.7 + 0.07) jw) / (jw), the crossover model with w_c ~ K_P Gamma. (A lead
// K_D / K_P of 1 s makes psi's loop unstable: its |H_ol| levels off at K_D Gamma = 0.9 above
// 1 rad/s, where the delay turns the phase past -180 deg.)
TEST(ManualControl, TheCrossoverModelOfACrossoverLikeModelOperatorHasTheMeasuredCrossover) {
  ForcingDesign d;
  Scenario s = *forcing_scenario(d);
  ModelOperatorParams& p = s.model_operator;
  p.K_P = Vec3(12.0, 9.0, 1.2);
  p.K_I.setZero();
  p.K_D.setZero();
  p.feedforward = false;
  p.remnant_std = 0.3;
  auto sc = std::make_shared<const Scenario>(s);
  ModelOperator op(sc->model_operator, sc->controller.h);
  Simulation sim(*sc, &op);
  sim.run();
  const PreparedRun run = prepare_run(sim.record(), setup_from_scenario(sc));
  const ManualControlResult r = analyse_manual_control(run, forcing_spec(d));
  print(r);
  ASSERT_EQ(r.modes.size(), 3u);
  for (const ModeAnalysis& m : r.modes) {
    ASSERT_TRUE(m.crossover_found) << kName[m.mode];
    const FittedModel* cm = find_model(m, "crossover", "frequency");
    ASSERT_NE(cm, nullptr);
    const double wc = param(*cm, "omega_c").value;
    EXPECT_LT(rel(wc, m.omega_c), 0.10) << kName[m.mode] << " model " << wc << " measured " << m.omega_c;
    // and near K_P Gamma, the crossover this operator was tuned to
    EXPECT_LT(rel(wc, p.K_P(m.mode) * p.gamma(m.mode)), 0.10) << kName[m.mode];
    // the effective delay: the operator's 0.7 s and the controlled element's ~0.07 s
    const double tau_e = param(*cm, "tau_e").value;
    EXPECT_GT(tau_e, 0.7) << kName[m.mode];
    EXPECT_LT(tau_e, 0.9) << kName[m.mode];
  }

  // cross-check: the PID the existing frequency-domain identification fits to this run, as a
  // describing function (K_P + K_I / (jw) + K_D jw) e^(-jwT), against the measured H_p
  FrequencyOptions fo;
  fo.base = pid_from_operator(sc->model_operator, sc->video_delay);
  fo.window_start = d.run_in;
  fo.window_end = d.run_in + d.periods * d.T_m;
  fo.band_hz = 1.2;
  fo.plot_hz = 1.2;
  const FrequencyResult fr = identify_frequency_domain(run, fo);
  const double T = sc->video_delay + p.T_dh;
  for (const ModeAnalysis& m : r.modes) {
    double worst = 0;
    for (const FrfPoint& pt : m.points) {
      const cd jw(0.0, pt.omega);
      const cd H = (fr.pid.K_P(m.mode) + fr.pid.K_I(m.mode) / jw + fr.pid.K_D(m.mode) * jw) * std::exp(-jw * T);
      worst = std::max(worst, std::abs(H - pt.H_p) / std::abs(pt.H_p));
    }
    std::printf("%s: PID fit K_P %.3f K_I %.4f K_D %.3f; its H_pid against the FRF: worst relative miss %.3f\n",
                kName[m.mode], fr.pid.K_P(m.mode), fr.pid.K_I(m.mode), fr.pid.K_D(m.mode), worst);
  }
}

TEST(ManualControl, BadWindowsAndForcingsAreIdentErrors) {
  const Fixture& f = clean_run();
  const PreparedRun& run = f.run.run;
  const ForcingSpec good = forcing_spec(f.design);
  using K = IdentError::Kind;
  std::string msg;
  ForcingSpec late = good;
  late.start = good.start + good.measurement_time;  // the last period runs past the end
  EXPECT_EQ(test::error_kind([&] { analyse_manual_control(run, late); }, &msg, "a window past the run"), K::kWindow);
  EXPECT_NE(msg.find("outside the run"), std::string::npos) << msg;
  ForcingSpec early = good;
  early.start = -1.0;
  EXPECT_EQ(test::error_kind([&] { analyse_manual_control(run, early); }, &msg, "a window before the run"), K::kWindow);
  ForcingSpec one = good;
  one.periods = 1;
  EXPECT_EQ(test::error_kind([&] { analyse_manual_control(run, one); }, &msg, "one period"), K::kBadOption);
  EXPECT_NE(msg.find("at least 2"), std::string::npos) << msg;
  ForcingSpec none = good;
  none.target_k[1].clear();
  ManualControlOptions only_y;
  only_y.modes = mode_bit(1);
  EXPECT_EQ(test::error_kind([&] { analyse_manual_control(run, none, only_y); }, &msg, "no forcing in y"),
            K::kBadOption);
  EXPECT_NE(msg.find("no forcing"), std::string::npos) << msg;
  ForcingSpec nyquist = good;
  nyquist.target_k[0].push_back(int(good.measurement_time / run.h) / 2);
  EXPECT_EQ(test::error_kind([&] { analyse_manual_control(run, nyquist); }, &msg, "a bin at Nyquist"), K::kBadOption);
  ForcingSpec twice = good;
  twice.disturbance_k[0].push_back(good.target_k[0].front());
  EXPECT_EQ(test::error_kind([&] { analyse_manual_control(run, twice); }, &msg, "a bin twice"), K::kBadOption);
  ForcingSpec odd = good;
  odd.measurement_time = 70.05;
  EXPECT_EQ(test::error_kind([&] { analyse_manual_control(run, odd); }, &msg, "a fractional period"), K::kBadOption);
  // few periods: analysed, with a warning and wider circles (F(2, 4) against F(2, 6))
  ForcingSpec three = good;
  three.periods = 3;
  const ManualControlResult r3 = analyse_manual_control(run, three);
  ASSERT_FALSE(r3.warnings.empty());
  EXPECT_NE(r3.warnings.front().find("only 3 periods"), std::string::npos) << r3.warnings.front();
}

TEST(ManualControl, TheRemnantIsReadBetweenTheForcingBins) {
  const Fixture& noisy = remnant_run();
  const Fixture& clean = clean_run();
  for (std::size_t i = 0; i < 3; ++i) {
    const ModeAnalysis& mn = noisy.result.modes[i];
    const ModeAnalysis& mc = clean.result.modes[i];
    ASSERT_FALSE(mn.remnant.empty());
    ASSERT_EQ(mn.remnant.size(), mc.remnant.size());
    double pn = 0, pc = 0;
    for (std::size_t j = 0; j < mn.remnant.size(); ++j) pn += mn.remnant[j].power, pc += mc.remnant[j].power;
    // the remnant's 0.5 deg (variance 0.25 deg^2) puts most of its power between the bins; the
    // clean run has only the drift there
    EXPECT_GT(pn, 0.05) << kName[i];
    EXPECT_LT(pc, 0.1 * pn) << kName[i];
    EXPECT_GT(mc.linear_share, mn.linear_share) << kName[i];
    EXPECT_GT(mn.linear_share, 0.8) << kName[i];
    EXPECT_LE(mc.linear_share, 1.0 + 1e-9) << kName[i];
  }
}

TEST(ManualControl, ThePrecisionModelIsTheAnalyticOne) {
  // K_p (T_L jw + 1) / (T_I jw + 1) e^(-tau jw) w_nm^2 / ((jw)^2 + 2 zeta w_nm jw + w_nm^2) at w = w_nm:
  // the second-order term is 1 / (2 zeta j) there
  const double w = 8.0;
  const cd H = precision_model(2.0, 0.5, 0.25, 0.3, w, 0.4, w);
  const cd expect = 2.0 * cd(1.0, 4.0) / cd(1.0, 2.0) * std::exp(cd(0.0, -2.4)) / cd(0.0, 0.8);
  EXPECT_LT(std::abs(H - expect), 1e-12);
  EXPECT_LT(std::abs(precision_model(2.0, 0.5, 0.0, 0.0, 0.0, 0.4, 1.0) - cd(2.0, 1.0)), 1e-12);
  EXPECT_LT(std::abs(crossover_model(2.0, 0.0, 4.0) - cd(0.0, -0.5)), 1e-12);
}

}  // namespace
}  // namespace rovlab::ident

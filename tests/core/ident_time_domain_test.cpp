// Tests of core/src/ident/time_domain.cpp: output-error identification in the time domain.
#include <gtest/gtest.h>

#include <cmath>

#include "ident_test_util.hpp"

namespace rovlab::ident {
namespace {

using test::feedback_only;
using test::rel;
using test::synthetic;

const ParamEstimate& param(const TimeDomainResult& r, const std::string& name) {
  for (const auto& p : r.params)
    if (p.name == name) return p;
  throw std::logic_error(name);
}

TEST(IdentTimeDomain, NoiseFreeNonlinearPlantRecoversTable1Within1Percent) {
  const auto syn = synthetic("paper_marks_external", {{"duration", 300.0}});
  TimeDomainOptions o;
  o.base = syn.truth;
  o.plant = Plant::kNonlinear;
  const TimeDomainResult r = identify_time_domain(syn.run, o);
  EXPECT_TRUE(r.converged) << r.status;
  for (int i = 0; i < 3; ++i) {
    EXPECT_LT(rel(r.pid.K_P(i), syn.truth.K_P(i)), 0.01) << i;
    EXPECT_LT(rel(r.pid.K_D(i), syn.truth.K_D(i)), 0.01) << i;
  }
}

TEST(IdentTimeDomain, NoiseFreeLinearPlantRecoversGainsAndAFractionalDelay) {
  // the fast linear plant on a run made by the full nested loop, with T_dh = 0.23 s estimated
  const auto syn = synthetic("paper_random_inboard",
                             {{"duration", 300.0}, {"operator", {{"feedforward", false}, {"T_dh", 0.23}, {"T_hat_dh", 0.23}}}});
  TimeDomainOptions o;
  o.base = syn.truth;
  o.base.T_dh = 0.4;
  o.base.T_hat = 0.9;
  o.estimate_delays = true;
  const TimeDomainResult r = identify_time_domain(syn.run, o);
  EXPECT_NEAR(r.pid.T_dh, 0.23, 0.02);
  for (int i = 0; i < 3; ++i) {
    EXPECT_LT(rel(r.pid.K_P(i), syn.truth.K_P(i)), 0.01) << i;
    EXPECT_LT(rel(r.pid.K_D(i), syn.truth.K_D(i)), 0.01) << i;
  }
}

TEST(IdentTimeDomain, EstimatesTheFeedForwardShareAsAParameter) {
  // a person's g is unknown: fitted with the gains, bounded to [0, 1], reported as parameter "g"
  for (const double remnant : {0.0, 0.2}) {
    const auto syn = synthetic("paper_marks_external", {{"duration", 300.0}}, remnant);
    TimeDomainOptions o;
    o.base = syn.truth;
    o.base.feedforward_gain = 1.0;
    o.estimate_feedforward_gain = true;
    const TimeDomainResult r = identify_time_domain(syn.run, o);
    EXPECT_TRUE(r.converged) << r.status;
    ASSERT_EQ(r.params.size(), 10u);
    const auto& g = param(r, "g");
    EXPECT_DOUBLE_EQ(r.pid.feedforward_gain, g.value);
    if (remnant == 0.0) {
      // noise-free: exact, and the gains with it
      EXPECT_NEAR(g.value, 0.9, 1e-3);
      for (int i = 0; i < 3; ++i) EXPECT_LT(rel(r.pid.K_P(i), syn.truth.K_P(i)), 0.01) << i;
    } else {
      // with a 0.2 deg remnant (seed 7) g = 0.891 [0.883, 0.899]: within 2%, but its interval
      // just misses the truth (it scales the whole cruise, so it is sharply determined and
      // sensitive to what the linear plant leaves out); K_P within 10% (+3.7%, +6.8%, +1.2%)
      EXPECT_NEAR(g.value, 0.9, 0.018) << g.lo95 << " " << g.hi95;
      for (int i = 0; i < 3; ++i) EXPECT_LT(rel(r.pid.K_P(i), syn.truth.K_P(i)), 0.10) << i;
    }
  }
}

TEST(IdentTimeDomain, WithRemnantNoiseKPWithin5PercentAndTheIntervalsCoverTheTruth) {
  // a remnant of about 7% of the command variance (0.41 deg, first order with 0.5 s: 6%, 7.5%
  // and 8% of the x, y, psi deflection variance), ten seeds, the random path with the PID doing
  // the tracking. K_P of every mode comes back within 5%, and the reported 95% intervals of K_P
  // and K_D cover the truth in at least 90% of the 60 cases (seeds 10-29 give 111 of 120).
  // K_D is not within 5% at this remnant level and no estimator could put it there: its relative
  // standard error is ~60% (x), ~45% (y), ~10% (psi) on this run (core/IDENTIFICATION.md); the
  // intervals say so, and covering the truth is what they must do. The output-error fit alone
  // covers only ~70% (its Jacobian interval ignores the coloured residual); the prediction-error
  // stage with its least-squares AR noise model is what makes the intervals honest.
  const int seeds = 10;
  int covered = 0, total = 0;
  const std::string names[3] = {"x", "y", "psi"};
  for (int k = 0; k < seeds; ++k) {
    const auto syn = synthetic("paper_random_external", feedback_only(), 0.41, 100 + std::uint64_t(k));
    TimeDomainOptions o;
    o.base = syn.truth;
    const TimeDomainResult r = identify_time_domain(syn.run, o);
    EXPECT_TRUE(r.converged) << r.status;
    EXPECT_TRUE(r.prewhitened);
    for (int i = 0; i < 3; ++i) {
      EXPECT_LT(rel(r.pid.K_P(i), syn.truth.K_P(i)), 0.05) << "seed " << k << " mode " << names[i];
      for (const char* g : {"K_P_", "K_D_"}) {
        const auto& e = param(r, g + names[i]);
        const double truth = g[2] == 'P' ? syn.truth.K_P(i) : syn.truth.K_D(i);
        covered += e.lo95 <= truth && truth <= e.hi95;
        ++total;
      }
    }
  }
  EXPECT_GE(covered, int(std::ceil(0.9 * total))) << covered << " of " << total;
}

TEST(IdentTimeDomain, FlagsTheGainsTheDataDoNotDetermine) {
  // the paper's path of marks with the cruise feed-forward and a small remnant: the x, y PID acts
  // on millimetre errors, so K_D of x and y are poorly determined over 250 s, and said to be
  const auto syn = synthetic("paper_marks_external", nlohmann::json::object(), 0.2);
  TimeDomainOptions o;
  o.base = syn.truth;
  const TimeDomainResult r = identify_time_domain(syn.run, o);
  EXPECT_TRUE(param(r, "K_D_x").poorly_determined);
  EXPECT_FALSE(param(r, "K_P_psi").poorly_determined);
  bool warned = false;
  for (const auto& w : r.warnings) warned = warned || w.find("K_D_x is poorly determined") != std::string::npos;
  EXPECT_TRUE(warned);
}

TEST(IdentTimeDomain, ReportsAnOptimisationThatDoesNotConverge) {
  const auto syn = synthetic("paper_random_external", feedback_only(), 0.41);
  TimeDomainOptions o;
  o.base = syn.truth;
  o.optim.starts = 1;
  o.optim.local_evals = 12;
  const TimeDomainResult r = identify_time_domain(syn.run, o);
  EXPECT_FALSE(r.converged);
  bool warned = false;
  for (const auto& w : r.warnings) warned = warned || w.find("did not converge") != std::string::npos;
  EXPECT_TRUE(warned);
  EXPECT_EQ(r.params.size(), 9u);  // the best point is still reported, marked as such
}

TEST(IdentTimeDomain, PerModeFitAgreesWithTheJointFitForTheExternalCamera) {
  const auto syn = synthetic("paper_random_external", {{"duration", 300.0}, {"operator", {{"feedforward", false}}}});
  TimeDomainOptions o;
  o.base = syn.truth;
  o.coupling = Coupling::kPerMode;
  const TimeDomainResult r = identify_time_domain(syn.run, o);
  for (int i = 0; i < 3; ++i) EXPECT_LT(rel(r.pid.K_P(i), syn.truth.K_P(i)), 0.01) << i;
}

TEST(IdentTimeDomain, LayoutPacksAndUnpacks) {
  ParamLayout l;
  l.modes = mode_bit(0) | mode_bit(2);
  l.delay = true;
  l.video_delay = 0.5;
  PidParams p;
  p.K_P = Vec3(1, 2, 3);
  p.K_I = Vec3(4, 5, 6);
  p.K_D = Vec3(7, 8, 9);
  p.T_dh = 0.25;
  EXPECT_EQ(l.size(), 7);
  const PidParams q = l.unpack(l.pack(p), PidParams{});
  EXPECT_EQ(q.K_P(0), 1);
  EXPECT_EQ(q.K_D(2), 9);
  EXPECT_EQ(q.K_P(1), 0);  // not in the layout: the base's
  EXPECT_DOUBLE_EQ(q.T_hat, 0.75);  // tied: T^ = T_d + T_dh
  EXPECT_EQ(l.names()[3], "K_P_psi");
}

TEST(IdentTimeDomain, CorrelatedResidualsWidenTheIntervals) {
  // one parameter (a mean), residuals white or AR(1) with a = 0.9: the AR sandwich widens the
  // interval by about sqrt((1 + a) / (1 - a)) = 4.4 for the correlated series
  const int T = 4000;
  Rng rng(3);
  Eigen::VectorXd white(T), ar(T);
  double x = 0;
  for (int t = 0; t < T; ++t) {
    white(t) = rng.normal();
    x = 0.9 * x + rng.normal();
    ar(t) = x;
  }
  const Eigen::MatrixXd J = Eigen::MatrixXd::Ones(T, 1);
  const double se_white = std::sqrt(ls_covariance(J, white, true, T)(0, 0));
  const double se_white_classic = std::sqrt(ls_covariance(J, white, false, T)(0, 0));
  const double ratio = std::sqrt(ls_covariance(J, ar, true, T)(0, 0)) / std::sqrt(ls_covariance(J, ar, false, T)(0, 0));
  EXPECT_NEAR(se_white / se_white_classic, 1.0, 0.1);
  EXPECT_NEAR(ratio, std::sqrt(1.9 / 0.1), 0.8);
}

}  // namespace
}  // namespace rovlab::ident

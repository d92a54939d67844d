// Tests of core/src/ident/equation_error.cpp: the linear least-squares seed.
#include <gtest/gtest.h>

#include "ident_test_util.hpp"

namespace rovlab::ident {
namespace {

using test::rel;
using test::synthetic;

TEST(IdentEquationError, RecoversTheOperatorOfANoiseFreeRunExactly) {
  // the perception rebuilt from the record is the model operator's own: the regression is exact
  const auto syn = synthetic("paper_marks_external");
  EquationErrorOptions o;
  o.base = syn.truth;
  const EquationErrorResult r = equation_error(syn.run, o);
  for (int i = 0; i < 3; ++i) {
    EXPECT_LT(rel(r.pid.K_P(i), syn.truth.K_P(i)), 1e-6);
    EXPECT_LT(rel(r.pid.K_I(i), syn.truth.K_I(i)), 1e-5);
    EXPECT_LT(rel(r.pid.K_D(i), syn.truth.K_D(i)), 1e-5);
    EXPECT_GT(r.fit(i), 0.999999);
  }
}

TEST(IdentEquationError, AHeldDerivativeLeavesEDotOutOfThatModesRegression) {
  // EquationErrorOptions::fixed_derivative: K_D of x is exactly 0 and x's other gains absorb what
  // e_dot explained; y and psi are the exact regression as before
  const auto syn = synthetic("paper_marks_external");
  EquationErrorOptions o;
  o.base = syn.truth;
  o.fixed_derivative = mode_bit(0);
  const EquationErrorResult r = equation_error(syn.run, o);
  EXPECT_EQ(r.pid.K_D(0), 0.0);
  EXPECT_GT(rel(r.pid.K_P(0), syn.truth.K_P(0)) + rel(r.pid.K_I(0), syn.truth.K_I(0)), 1e-4);
  EXPECT_LT(r.fit(0), 0.999999);
  for (int i : {1, 2}) {
    EXPECT_LT(rel(r.pid.K_P(i), syn.truth.K_P(i)), 1e-6);
    EXPECT_LT(rel(r.pid.K_D(i), syn.truth.K_D(i)), 1e-5);
  }
  // the seed of a reduced fit is the reduced regression
  TimeDomainOptions to;
  to.fixed_derivative = mode_bit(2);
  EXPECT_EQ(seed_options(to).fixed_derivative, mode_bit(2));
}

TEST(IdentEquationError, EstimatesTheFeedForwardShareWithTheGains) {
  // the paper preset feeds 90% of the cruise forward; assumed 1, estimated from the record
  const auto syn = synthetic("paper_marks_external");
  ASSERT_DOUBLE_EQ(syn.truth.feedforward_gain, 0.9);
  EquationErrorOptions o;
  o.base = syn.truth;
  o.base.feedforward_gain = 1.0;
  const EquationErrorResult wrong = equation_error(syn.run, o);
  o.estimate_feedforward_gain = true;
  const EquationErrorResult r = equation_error(syn.run, o);
  EXPECT_NEAR(r.pid.feedforward_gain, 0.9, 1e-6);
  for (int i = 0; i < 3; ++i) EXPECT_LT(rel(r.pid.K_P(i), syn.truth.K_P(i)), 1e-5) << i;
  EXPECT_GT(rel(wrong.pid.K_P(0), syn.truth.K_P(0)), 0.02);  // the wrong g shows in the x gain
  // bounded: a share past [g_min, g_max] is held at the bound
  o.g_max = 0.8;
  EXPECT_DOUBLE_EQ(equation_error(syn.run, o).pid.feedforward_gain, 0.8);
}

TEST(IdentEquationError, FindsAFractionalReactionDelay) {
  // T_dh = 0.23 s is not a multiple of the 0.1 s data period; fractional delays keep it unbiased
  const auto syn = synthetic("paper_random_external", {{"operator", {{"T_dh", 0.23}, {"T_hat_dh", 0.23}}}});
  EquationErrorOptions o;
  o.base = syn.truth;
  o.base.T_dh = 0.5;  // a wrong guess the scan must leave
  o.estimate_delay = true;
  const EquationErrorResult r = equation_error(syn.run, o);
  EXPECT_NEAR(r.pid.T_dh, 0.23, 0.02);
  EXPECT_NEAR(r.pid.T_hat, 0.73, 0.02);
  EXPECT_LT(rel(r.pid.K_P(0), syn.truth.K_P(0)), 0.01);
}

TEST(IdentEquationError, LeavesOutTheTicksAtTheJoysticksLimit) {
  // a travel of 9.5 deg: the 9.1 deg cruise plus corrections saturates now and then
  const auto syn = synthetic("paper_marks_external", {{"operator", {{"delta_max", 9.15}}}});
  EquationErrorOptions o;
  o.base = syn.truth;
  const EquationErrorResult r = equation_error(syn.run, o);
  EXPECT_GT(r.clamped, 0);
  EXPECT_LT(rel(r.pid.K_P(2), syn.truth.K_P(2)), 1e-6);
}

TEST(IdentEquationError, RefusesAWindowWithTooFewTicks) {
  const auto syn = synthetic("paper_marks_external", {{"duration", 30.0}});
  EquationErrorOptions o;
  o.window_start = 10.0;
  o.window_end = 10.5;
  EXPECT_THROW(equation_error(syn.run, o), IdentError);
}

}  // namespace
}  // namespace rovlab::ident

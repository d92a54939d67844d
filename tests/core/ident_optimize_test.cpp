// Tests of core/src/ident/optimize.cpp: bounded multi-start + local minimisation over NLopt.
#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>

#include "rovlab/core/ident/optimize.hpp"

namespace rovlab::ident {
namespace {

TEST(IdentOptimize, FindsABoundedMinimumOfParametersOfVerySizes) {
  // a valley with minimum at (1.33, 0.0117, -0.18): scales of 1, 0.01 and 0.1
  const VecX target = (VecX(3) << 1.33, 0.0117, -0.18).finished();
  const VecX scale = (VecX(3) << 1.0, 0.01, 0.1).finished();
  Objective f = [&](const VecX& x) { return ((x - target).cwiseQuotient(scale)).squaredNorm(); };
  const VecX lo = (VecX(3) << 0, -0.5, -5).finished(), hi = (VecX(3) << 10, 0.5, 5).finished();
  const OptimResult r = minimize(f, (VecX(3) << 3, 0.1, 1).finished(), lo, hi);
  EXPECT_TRUE(r.converged) << r.message;
  EXPECT_LT(((r.x - target).cwiseQuotient(scale)).norm(), 1e-3);
  EXPECT_EQ(int(r.minima.size()), OptimOptions{}.starts);
}

TEST(IdentOptimize, KeepsToTheBounds) {
  Objective f = [](const VecX& x) { return (x(0) + 3.0) * (x(0) + 3.0); };  // minimum outside
  const OptimResult r = minimize(f, VecX::Constant(1, 1.0), VecX::Constant(1, 0.0), VecX::Constant(1, 2.0));
  EXPECT_NEAR(r.x(0), 0.0, 1e-6);
}

TEST(IdentOptimize, MultiStartEscapesAPoorStartsBasin) {
  // a double well: shallow minimum near x = -1 (cost 1), the true one near x = 2 (cost 0)
  Objective f = [](const VecX& x) {
    const double a = x(0) + 1.0, b = x(0) - 2.0;
    return std::min(a * a + 1.0, 3.0 * b * b);
  };
  OptimOptions one;
  one.starts = 1;
  const VecX lo = VecX::Constant(1, -4.0), hi = VecX::Constant(1, 4.0), poor = VecX::Constant(1, -1.5);
  const OptimResult stuck = minimize(f, poor, lo, hi, one);
  EXPECT_NEAR(stuck.x(0), -1.0, 1e-3);  // the local minimum of the start's basin
  OptimOptions many;
  many.starts = 8;
  const OptimResult r = minimize(f, poor, lo, hi, many);
  EXPECT_NEAR(r.x(0), 2.0, 1e-3);
  EXPECT_NE(r.chosen, 0);  // not the seed's basin
  EXPECT_GT(r.minima[0].cost, r.cost + 0.5);
}

TEST(IdentOptimize, ReportsABudgetThatRunsOutWithItsBestPoint) {
  Objective rosen = [](const VecX& x) {
    return 100 * std::pow(x(1) - x(0) * x(0), 2) + std::pow(1 - x(0), 2);
  };
  OptimOptions o;
  o.starts = 1;
  o.local_evals = 8;
  const OptimResult r = minimize(rosen, (VecX(2) << -1.5, 2).finished(), VecX::Constant(2, -3), VecX::Constant(2, 3), o);
  EXPECT_FALSE(r.converged);
  EXPECT_NE(r.message.find("did not converge"), std::string::npos) << r.message;
  EXPECT_LE(r.cost, rosen((VecX(2) << -1.5, 2).finished()));  // its best point, no worse than the start
}

TEST(IdentOptimize, RethrowsTheObjectivesException) {
  Objective f = [](const VecX&) -> double { throw std::runtime_error("diverged"); };
  EXPECT_THROW(minimize(f, VecX::Zero(1), VecX::Constant(1, -1), VecX::Constant(1, 1)), std::runtime_error);
  EXPECT_THROW(minimize(f, VecX::Zero(1), VecX::Constant(1, 1), VecX::Constant(1, -1)), std::invalid_argument);
}

// a caller's interrupt (a job's time limit, a cancel) is asked before every evaluation, and its
// exception stops the search there: no evaluation after it, rethrown to the caller
TEST(IdentOptimize, AnInterruptIsAskedBeforeEveryEvaluationAndItsExceptionStopsTheSearch) {
  struct Stop {};
  int evaluations = 0, asked = 0;
  Objective f = [&](const VecX& x) { return ++evaluations, (x.array() - 0.3).square().sum(); };
  Residuals r = [&](const VecX& x, VecX& out) { ++evaluations, out = x.array() - 0.3; };
  const VecX lo = VecX::Constant(2, -1), hi = VecX::Constant(2, 1);
  OptimOptions o;
  o.interrupt = [&] { ++asked; };
  const OptimResult free_run = minimize(f, VecX::Zero(2), lo, hi, o);
  EXPECT_EQ(asked, evaluations);
  EXPECT_EQ(free_run.evaluations, evaluations);
  evaluations = asked = 0;
  const OptimResult free_lsq = minimize_least_squares(r, VecX::Zero(2), lo, hi, o);
  EXPECT_EQ(asked, evaluations);
  EXPECT_EQ(free_lsq.evaluations, evaluations);
  // stopped half-way: no evaluation after the one it refused, whichever stage it falls in
  for (const bool lsq : {false, true}) {
    const int stop_at = (lsq ? free_lsq : free_run).evaluations / 2 + 1;
    ASSERT_GT(stop_at, 3);
    o.interrupt = [&] {
      if (++asked == stop_at) throw Stop{};
    };
    evaluations = asked = 0;
    if (lsq) EXPECT_THROW(minimize_least_squares(r, VecX::Zero(2), lo, hi, o), Stop);
    else EXPECT_THROW(minimize(f, VecX::Zero(2), lo, hi, o), Stop);
    EXPECT_EQ(evaluations, stop_at - 1) << (lsq ? "least squares" : "minimize");
  }
}

// Rosenbrock as least squares: r = (10 (x1 - x0^2), 1 - x0), minimum 0 at (1, 1)
const Residuals kRosenbrock = [](const VecX& x, VecX& r) {
  r.resize(2);
  r << 10.0 * (x(1) - x(0) * x(0)), 1.0 - x(0);
};

TEST(IdentOptimize, LeastSquaresConvergesInAFewEvaluations) {
  OptimOptions o;
  o.starts = 1;
  const OptimResult r = minimize_least_squares(kRosenbrock, (VecX(2) << -1.2, 1).finished(), VecX::Constant(2, -3),
                                               VecX::Constant(2, 3), o);
  EXPECT_TRUE(r.converged) << r.message;
  EXPECT_NEAR(r.x(0), 1.0, 1e-4);
  EXPECT_NEAR(r.x(1), 1.0, 1e-4);
  EXPECT_LT(r.evaluations, 150);  // a derivative-free search needs several hundred here
}

TEST(IdentOptimize, LeastSquaresKeepsToTheBounds) {
  // the minimum (1, 1) outside the box x0 <= 0.5: the bounded optimum sits on the bound
  OptimOptions o;
  o.starts = 1;
  const OptimResult r = minimize_least_squares(kRosenbrock, (VecX(2) << -1.2, 1).finished(), VecX::Constant(2, -3),
                                               (VecX(2) << 0.5, 3).finished(), o);
  EXPECT_TRUE(r.converged) << r.message;
  EXPECT_NEAR(r.x(0), 0.5, 1e-4);
  EXPECT_NEAR(r.x(1), 0.25, 1e-3);
}

TEST(IdentOptimize, LeastSquaresReportsABudgetThatRunsOut) {
  OptimOptions o;
  o.starts = 1;
  o.local_evals = 7;
  const VecX x0 = (VecX(2) << -1.2, 1).finished();
  const OptimResult r = minimize_least_squares(kRosenbrock, x0, VecX::Constant(2, -3), VecX::Constant(2, 3), o);
  EXPECT_FALSE(r.converged);
  EXPECT_NE(r.message.find("did not converge"), std::string::npos) << r.message;
  VecX r0;
  kRosenbrock(x0, r0);
  EXPECT_LE(r.cost, r0.squaredNorm());
  EXPECT_LE(r.evaluations, 7);
}

TEST(IdentOptimize, LeastSquaresMultiStartKeepsEveryMinimum) {
  // two basins: cost 1 at x = -1 (x < 1), cost 0 at x = 3 (x >= 1)
  const Residuals f = [](const VecX& x, VecX& r) {
    r.resize(2);
    if (x(0) < 1.0) r << x(0) + 1.0, 1.0;
    else r << x(0) - 3.0, 0.0;
  };
  OptimOptions o;
  o.starts = 6;
  o.seed = 5;
  const OptimResult r = minimize_least_squares(f, VecX::Constant(1, -2.0), VecX::Constant(1, -4.0),
                                               VecX::Constant(1, 4.0), o);
  EXPECT_EQ(int(r.minima.size()), 6);
  EXPECT_NEAR(r.minima[0].x(0), -1.0, 1e-3);  // the start's basin
  EXPECT_NEAR(r.x(0), 3.0, 1e-3);            // the better one, from another start
  EXPECT_NE(r.chosen, 0);
}

}  // namespace
}  // namespace rovlab::ident

// Tests of core/src/error_model.cpp: the controlled-ROV error model (15)-(20) against the
// nested loop it summarises.
#include "rovlab/core/error_model.hpp"

#include <gtest/gtest.h>

#include "rovlab/core/kinematics.hpp"
#include "test_util.hpp"

namespace rovlab {
namespace {

TEST(ErrorModel, ContractionFactorsAreThoseOfSeventeenAndEighteen) {
  const auto m = test::default_vehicle();
  ControllerParams p;
  const ControlledRovModel digital(m->M_inv(), p);
  EXPECT_TRUE(digital.velocity_factor().isApprox(Vec6::Constant(1 - 0.1 * 12)));
  EXPECT_TRUE(digital.path_factor().isApprox(Vec6::Constant(0.9)));
  const ControlledRovModel printed(m->M_inv(), p, ControlledRovModel::Form::kPrinted);
  // (17) as printed: I - h M^-1 K_v, e.g. surge 1 - 0.1 * 12 / 19.86
  EXPECT_NEAR(printed.velocity_factor()(kX), 1 - 1.2 / 19.86, 1e-12);
}

TEST(ErrorModel, StepMatchesTheEquations) {
  const auto m = test::default_vehicle();
  ControllerParams p;
  const ControlledRovModel model(m->M_inv(), p);
  ErrorState s;
  s.nu_tilde << 0.1, 0, 0, 0, 0, 0.05;
  s.eta_tilde << 0.5, -0.2, 0, 0, 0, 0.1;
  Vec6 eta = Vec6::Zero();
  eta(kYaw) = 0.4;
  const Mat6 J = kinematics_J(eta);
  Vec6 tau_c = Vec6::Zero();
  tau_c(kX) = 2;
  Vec6 nu_c = Vec6::Zero();
  nu_c(kY) = 0.05;
  const ErrorState n = model.step(s, J, tau_c, nu_c);
  EXPECT_TRUE(n.nu_tilde.isApprox(-0.2 * s.nu_tilde + 0.1 * m->M_inv() * tau_c));
  EXPECT_TRUE(n.eta_tilde.isApprox(0.9 * s.eta_tilde + 0.1 * J * (s.nu_tilde + nu_c)));
}

TEST(ErrorModel, PredictsTheNestedLoopPathErrorDecay) {
  // the error model, started from the nested loop's state, tracks its path error for 30 steps
  const auto m = test::default_vehicle();
  ControllerParams p;
  p.disturbance_observer = false;
  const ControlledRovModel model(m->M_inv(), p);
  InnerController c(*m, p);
  Vec6 eta;
  eta << 0.5, -0.3, 5.2, 0, 0, 0.2;
  Vec6 nu = Vec6::Zero();
  Vec6 eta_r = Vec6::Zero();
  eta_r(kZ) = 5;
  const InnerReference ref{eta_r, Vec6::Zero(), eta_r, Vec6::Zero()};
  ControlOutput out = c.compute(eta, nu, ref);
  ErrorState s{out.nu_tilde, out.eta_tilde};
  for (int n = 0; n < 30; ++n) {
    const Mat6 J = kinematics_J(eta);
    // the nested loop on its sampled-data model
    const Vec6 nu_next = nu + 0.1 * (m->G(eta, nu) + m->M_inv() * out.tau);
    eta = eta + 0.1 * J * nu;
    nu = nu_next;
    out = c.compute(eta, nu, ref);
    s = model.step(s, J, Vec6::Zero(), Vec6::Zero());
    EXPECT_TRUE(out.eta_tilde.isApprox(s.eta_tilde, 1e-8)) << "step " << n;
  }
}

TEST(ErrorModel, PathStepFollowsTheReference) {
  const auto m = test::default_vehicle();
  const ControlledRovModel model(m->M_inv(), ControllerParams{});
  EXPECT_NEAR(model.path_step(kX, 1.0, 0.0, 0.0), 0.9, 1e-12);
  EXPECT_NEAR(model.path_step(kX, 0.0, 0.0, 0.03), 0.03, 1e-12);
}

}  // namespace
}  // namespace rovlab

// Tests of core/src/controller.cpp: the bounds (13)-(14), the contraction of (17)-(18) on the
// sampled-data model and on the RK4 truth plant, disturbance rejection, the printed correction.
#include "rovlab/core/controller.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "rovlab/core/kinematics.hpp"
#include "test_util.hpp"

namespace rovlab {
namespace {

ControllerParams table1(bool observer = false) {
  ControllerParams p;  // K_p = I, K_v = 12 I, h = 0.1 s
  p.disturbance_observer = observer;
  return p;
}

void rk4(const VehicleModel& m, Vec6& eta, Vec6& nu, const Vec6& tau, const Vec3& v_c, double h, int sub) {
  for (int k = 0; k < sub; ++k) test::rk4_step(m, eta, nu, tau, v_c, h / sub);
}

InnerReference fixed(const Vec6& eta_r) { return {eta_r, Vec6::Zero(), eta_r, Vec6::Zero()}; }

Vec6 offset_pose() {
  Vec6 eta;
  eta << 0.6, -0.4, 5.3, 0.05, -0.04, 0.3;
  return eta;
}

TEST(Controller, TheReferencesLeadIsLimitedInThePlaneAndInYaw) {
  const Vec3 eta(1.0, 2.0, 0.1);
  // within the bounds: untouched
  EXPECT_EQ(limit_reference_lead(Vec3(1.3, 2.4, 0.2), eta, 1.0, 0.5), Vec3(1.3, 2.4, 0.2));
  // 3-4-5 in the plane pulled back to 1 m along the same direction; yaw pulled back to 0.5 rad
  const Vec3 r = limit_reference_lead(Vec3(4.0, 6.0, -1.0), eta, 1.0, 0.5);
  EXPECT_NEAR(r(0), 1.6, 1e-12);
  EXPECT_NEAR(r(1), 2.8, 1e-12);
  EXPECT_NEAR(r(2), 0.1 - 0.5, 1e-12);
  // the plane and yaw are limited independently
  const Vec3 only_yaw = limit_reference_lead(Vec3(1.0, 2.0, 3.0), eta, 1.0, 0.5);
  EXPECT_EQ(only_yaw(0), 1.0);
  EXPECT_EQ(only_yaw(1), 2.0);
  EXPECT_NEAR(only_yaw(2), 0.6, 1e-12);
}

TEST(Controller, RejectsGainsOutsideTheBounds) {
  // refused with the field and the bound's equation in the message
  auto expect_refused = [](const ControllerParams& q, const std::string& field, const std::string& equation) {
    try {
      validate_controller(q);
      FAIL();
    } catch (const ModelError& e) {
      EXPECT_EQ(e.field(), field);
      EXPECT_NE(std::string(e.what()).find(equation), std::string::npos) << e.what();
    }
  };
  ControllerParams p = table1();
  p.K_v(2) = 20.0;  // 2/h = 20: (14) needs K_v < 2/h
  expect_refused(p, "/controller/K_v/2", "(14)");
  p = table1();
  p.K_p(0) = -0.1;
  expect_refused(p, "/controller/K_p/0", "(13)");
  p = table1();
  p.h = 0.2;  // now 2/h = 10 < K_v = 12
  EXPECT_THROW(validate_controller(p), ModelError);
  EXPECT_NO_THROW(validate_controller(table1()));
}

TEST(Controller, VelocityErrorContractsExactlyAsIMinusHKvOnTheSampledDataModel) {
  // plant = the Euler model (4)-(5) itself: the law must give nu~+ = (I - h K_v) nu~ exactly
  const auto m = test::default_vehicle();
  InnerController c(*m, table1());
  Vec6 eta = offset_pose(), nu;
  nu << 0.2, -0.1, 0.05, 0.1, -0.05, 0.2;
  Vec6 eta_r = Vec6::Zero();
  eta_r(kZ) = 5.0;
  Vec6 prev_nu_tilde;
  for (int n = 0; n < 12; ++n) {
    const ControlOutput out = c.compute(eta, nu, fixed(eta_r));
    if (n > 0) {
      for (int i = 0; i < 6; ++i)
        EXPECT_NEAR(out.nu_tilde(i), (1 - 0.1 * 12) * prev_nu_tilde(i), 1e-10 * (1 + std::abs(prev_nu_tilde(i))))
            << "step " << n << " dof " << i;
    }
    prev_nu_tilde = out.nu_tilde;
    // Euler step (4)-(5)
    const Vec6 nu_next = nu + 0.1 * (m->G(eta, nu) + m->M_inv() * out.tau);
    eta = eta + 0.1 * kinematics_J(eta) * nu;
    nu = nu_next;
  }
}

TEST(Controller, PathErrorFollowsEighteenOnTheSampledDataModel) {
  const auto m = test::default_vehicle();
  InnerController c(*m, table1());
  Vec6 eta = offset_pose(), nu = Vec6::Zero();
  Vec6 eta_r = Vec6::Zero();
  eta_r(kZ) = 5.0;
  ControlOutput prev = c.compute(eta, nu, fixed(eta_r));
  Mat6 J_prev = kinematics_J(eta);
  for (int n = 0; n < 40; ++n) {
    const Vec6 nu_next = nu + 0.1 * (m->G(eta, nu) + m->M_inv() * prev.tau);
    eta = eta + 0.1 * kinematics_J(eta) * nu;
    nu = nu_next;
    const ControlOutput out = c.compute(eta, nu, fixed(eta_r));
    // (18) with the coupling term: eta~+ = (I - h K_p) eta~ + h J nu~
    const Vec6 expected = 0.9 * prev.eta_tilde + 0.1 * J_prev * prev.nu_tilde;
    EXPECT_TRUE(out.eta_tilde.isApprox(expected, 1e-9)) << "step " << n;
    prev = out;
    J_prev = kinematics_J(eta);
  }
  EXPECT_LT(prev.eta_tilde.norm(), 0.9 * 0.05);  // 0.9^40 = 1.5 % of the start, plus transients
}

TEST(Controller, PathErrorContractsNearNinePercentPerStepOnTheTruthPlant) {
  // RK4 truth plant with sub-steps: after the velocity transient, eta~ shrinks by about
  // (1 - h K_p) = 0.9 per step; tolerance 3 % for the digitisation error eps of (8)-(9)
  const auto m = test::default_vehicle();
  InnerController c(*m, table1(true));
  Vec6 eta = offset_pose(), nu = Vec6::Zero();
  Vec6 eta_r = Vec6::Zero();
  eta_r(kZ) = 5.0;
  std::vector<double> norms;
  for (int n = 0; n < 60; ++n) {
    const ControlOutput out = c.compute(eta, nu, fixed(eta_r));
    const Allocation a = m->allocate(out.tau);
    c.applied(a.tau_applied);
    norms.push_back(out.eta_tilde.head<3>().norm());
    rk4(*m, eta, nu, a.tau_applied, Vec3::Zero(), 0.1, 4);
  }
  for (int n = 10; n < 50; ++n) EXPECT_NEAR(norms[n + 1] / norms[n], 0.9, 0.03) << "step " << n;
}

// inner-loop error |eta - eta_r| (x, y) on the paper's path under constant current and cable tug
double final_inner_error(bool observer) {
  nlohmann::json patch = {
      {"controller", {{"disturbance_observer", observer}}},
      {"disturbances",
       {{"current", {{"constant_ned", {0.1, -0.05, 0.0}}, {"sigma", 0.0}}},
        {"cable", {{"constant_body", {-3.0, 2.0, 1.0, 0.0, 0.0, 0.2}}, {"sigma", 0.0}}}}}};
  Scenario s = test::preset_patched("paper_marks_external", patch);
  ModelOperator op(s.model_operator, s.controller.h);
  Simulation sim(s, &op);
  sim.run();
  // the last 10 s: holding the last mark, 10 s after the final straight run ended
  double worst = 0;
  const auto& rec = sim.record();
  for (std::size_t i = rec.size() - 100; i < rec.size(); ++i)
    worst = std::max(worst, (rec[i].eta.head<2>() - rec[i].eta_r.head<2>()).norm());
  return worst;
}

TEST(Controller, TracksThePathOfMarksWithNullSteadyErrorUnderCurrentAndTug) {
  const double with_observer = final_inner_error(true);
  const double without = final_inner_error(false);
  EXPECT_LT(with_observer, 1e-4) << "the observer should cancel constant perturbations";
  // the plain law leaves a steady error (about 2 cm here): nu~ = M^-1 tau_c / K_v, K_p eta~ = J nu~
  EXPECT_GT(without, 1e-2);
}

TEST(Controller, PrintedCorrectionIsGuardedAndClampsToTheDeadbeatLaw) {
  // with Table 1's gains, (b^T b - 4 h^2 c)/6 is negative for a tracking step: the guarded root is
  // zero and the correction -b/(2h^2) makes nu~+ = 0 on the sampled-data model
  const auto m = test::default_vehicle();
  ControllerParams p = table1();
  p.correction = ControllerParams::Correction::kPrinted;
  InnerController c(*m, p);
  Vec6 eta = offset_pose(), nu = Vec6::Zero();
  Vec6 eta_r = Vec6::Zero();
  eta_r(kZ) = 5.0;
  InnerReference ref{eta_r, Vec6::Zero(), eta_r, Vec6::Zero()};
  ref.eta_r_dot(kX) = 0.3;
  ref.eta_r_next = eta_r + 0.1 * ref.eta_r_dot;
  ref.eta_r_dot_next = ref.eta_r_dot;
  const ControlOutput out = c.compute(eta, nu, ref);
  ASSERT_TRUE(out.tau.allFinite());
  EXPECT_TRUE(out.clamped_sqrt);
  EXPECT_EQ(c.clamped_count(), 1);
  const Vec6 nu_next = nu + 0.1 * (m->G(eta, nu) + m->M_inv() * out.tau);
  const Vec6 eta_next = eta + 0.1 * kinematics_J(eta) * nu;
  const InnerReference ref_next{ref.eta_r_next, ref.eta_r_dot, ref.eta_r_next + 0.1 * ref.eta_r_dot, ref.eta_r_dot};
  const ControlOutput next = c.compute(eta_next, nu_next, ref_next);
  EXPECT_LT(next.nu_tilde.norm(), 1e-9);
}

TEST(Controller, PrintedCorrectionRunsThePaperScenarioStably) {
  Scenario s = test::preset_patched("paper_marks_inboard", {{"controller", {{"correction", "printed"}}}});
  ModelOperator op(s.model_operator, s.controller.h);
  Simulation sim(s, &op);
  const Summary sum = sim.run();
  EXPECT_FALSE(sum.failed) << sum.error;
  EXPECT_EQ(sum.marks_reached, sum.marks_total);
  EXPECT_GT(sum.clamped_sqrt, sum.ticks / 2);  // the discriminant is mostly negative: reported
}

}  // namespace
}  // namespace rovlab

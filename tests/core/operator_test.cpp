// Tests of core/src/operator.cpp: delayed perception (exact and fractional), the model operator's
// PID and prediction, camera frames, the external operator.
#include "rovlab/core/operator.hpp"

#include <gtest/gtest.h>

#include "test_util.hpp"

namespace rovlab {
namespace {

// a path that stays at x0 until t_step, then at x1 (sampled at 0.01 s)
IntendedPath step_path(double x0, double x1, double t_step, double duration = 10) {
  std::vector<PathPoint> s(std::size_t(duration / 0.01) + 1);
  for (std::size_t i = 0; i < s.size(); ++i) s[i].pose(0) = double(i) * 0.01 < t_step ? x0 : x1;
  return IntendedPath(0.01, std::move(s), 5.0);
}

ModelOperatorParams p_only(double T_dh, double T_hat_d, double T_hat_dh) {
  ModelOperatorParams p;
  p.K_P = Vec3(1, 1, 1);
  p.K_I.setZero();
  p.K_D.setZero();
  p.feedforward = false;
  p.T_dh = T_dh;
  p.T_hat_d = T_hat_d;
  p.T_hat_dh = T_hat_dh;
  return p;
}

// deflection history of the operator while the seen x steps from 0 to x_after at t = 2 s
std::vector<double> respond(ModelOperator& op, const IntendedPath& path, double x_after, Camera cam = Camera::kExternal) {
  StateHistory hist(0.1, 200);
  std::vector<double> out;
  for (int n = 0; n < 60; ++n) {
    Vec6 eta = Vec6::Zero();
    if (n >= 20) eta(kX) = x_after;
    hist.push(eta, Vec6::Zero());
    OperatorContext ctx{n * 0.1, n, cam, 0.5, &path, &hist};
    out.push_back(op.deflection(ctx)(0));
  }
  return out;
}

TEST(StateHistory, ExactAtSamplesInterpolatedBetweenClampedOutside) {
  StateHistory h(0.1, 8);
  for (int n = 0; n < 20; ++n) {
    Vec6 e = Vec6::Constant(n);
    h.push(e, 2 * e);
  }
  Vec6 eta, rate;
  h.at(1.5, eta, rate);
  EXPECT_EQ(eta(0), 15);
  h.at(1.55, eta, rate);
  EXPECT_NEAR(eta(0), 15.5, 1e-12);
  EXPECT_NEAR(rate(0), 31, 1e-12);
  h.at(0.0, eta, rate);  // older than the ring holds: the oldest kept sample
  EXPECT_EQ(eta(0), 12);
  h.at(99, eta, rate);
  EXPECT_EQ(eta(0), 19);
}

TEST(ModelOperator, AStepInTheSeenPoseReachesTheJoystickExactlyTdPlusTdhLater) {
  const IntendedPath path = step_path(0, 0, 100);
  ModelOperator op(p_only(0.2, 0.5, 0.2), 0.1);
  const auto d = respond(op, path, -1.0);  // vehicle jumps back 1 m at t = 2.0: e_x = +1
  for (int n = 0; n < 27; ++n) EXPECT_EQ(d[std::size_t(n)], 0.0) << n;
  for (int n = 27; n < 60; ++n) EXPECT_EQ(d[std::size_t(n)], 1.0) << n;  // t = 2.0 + 0.5 + 0.2
}

TEST(ModelOperator, AStepInTheIntendedPathReachesTheJoystickTHatLater) {
  const IntendedPath path = step_path(0, 2, 2.0);
  ModelOperator op(p_only(0.2, 0.3, 0.1), 0.1);
  const auto d = respond(op, path, 0.0);
  EXPECT_EQ(d[23], 0.0);
  EXPECT_EQ(d[24], 2.0);  // T^ = 0.4 s
}

TEST(ModelOperator, FractionalDelaysAreInterpolated) {
  const IntendedPath path = step_path(0, 0, 100);
  ModelOperator op(p_only(0.25, 0.5, 0.25), 0.1);
  const auto d = respond(op, path, -1.0);
  EXPECT_EQ(d[26], 0.0);
  EXPECT_NEAR(d[27], 0.5, 1e-12);  // t - T = 1.95 s: halfway through the step
  EXPECT_EQ(d[28], 1.0);
}

TEST(ModelOperator, DeflectionIsClampedToTheJoystickTravel) {
  const IntendedPath path = step_path(0, 0, 100);
  ModelOperatorParams p = p_only(0.2, 0.5, 0.2);
  p.K_P = Vec3(100, 100, 100);
  ModelOperator op(p, 0.1);
  const auto d = respond(op, path, -1.0);
  EXPECT_EQ(d.back(), p.delta_max);
}

TEST(PerceivedError, InboardCameraUsesTheSeenBodyAxes) {
  // facing east (psi = 90 deg), a mark 1 m to the north is 1 m to port: body y = -1
  std::vector<PathPoint> s(2);
  s[0].pose = Vec3(1, 0, kPi / 2);
  s[1] = s[0];
  const IntendedPath path(0.01, s, 5);
  StateHistory hist(0.1, 4);
  Vec6 eta = Vec6::Zero();
  eta(kYaw) = kPi / 2;
  hist.push(eta, Vec6::Zero());
  const PerceivedError in = perceived_error(Camera::kInboard, path, hist, 0, 0, 0);
  EXPECT_TRUE(in.e.isApprox(Vec3(0, -1, 0), 1e-12)) << in.e.transpose();
  const PerceivedError ex = perceived_error(Camera::kExternal, path, hist, 0, 0, 0);
  EXPECT_TRUE(ex.e.isApprox(Vec3(1, 0, 0), 1e-12));
}

TEST(ModelOperator, PredictionWithTHatEqualTLowersTrackingError) {
  auto mse = [](double t_hat_d, double t_hat_dh) {
    // an operator who feeds the whole cruise forward (g = 1): with a partial feed-forward the bias of
    // an unpredicted error, v T along the track, would stand in for the missing cruise instead
    Scenario s = test::preset_patched(
        "paper_marks_external", {{"operator", {{"T_hat_d", t_hat_d}, {"T_hat_dh", t_hat_dh}, {"feedforward_gain", 1.0}}}});
    ModelOperator op(s.model_operator, s.controller.h);
    Simulation sim(s, &op);
    const Summary sum = sim.run();
    EXPECT_FALSE(sum.failed);
    return sum.mse(0) + sum.mse(1);
  };
  const double predicted = mse(0.5, 0.2);  // T^ = T
  const double naive = mse(0.0, 0.0);
  EXPECT_LT(predicted, 0.5 * naive) << "predicted " << predicted << " m^2, no prediction " << naive << " m^2";
}

TEST(ExternalOperator, HoldsClampsAndScalesTheLatestSample) {
  ExternalOperator op(30.0);
  OperatorContext ctx;
  op.set_axes(Vec3(0.5, -2.0, std::nan("")));
  EXPECT_EQ(op.deflection(ctx), Vec3(15.0, -30.0, 0.0));
  EXPECT_EQ(op.deflection(ctx), Vec3(15.0, -30.0, 0.0));  // held until the next sample
}

TEST(ModelOperator, RejectsBadParameters) {
  ModelOperatorParams p;
  p.T_dh = -0.1;
  EXPECT_THROW(validate_operator(p), ModelError);
  p = ModelOperatorParams{};
  p.K_D(1) = std::numeric_limits<double>::infinity();
  try {
    validate_operator(p);
    FAIL();
  } catch (const ModelError& e) {
    EXPECT_EQ(e.field(), "/operator/K_D/1");
  }
  // a negative K_P steers away from the path; a huge gain makes a bang-bang operator
  auto field_of = [](const ModelOperatorParams& q) -> std::string {
    try {
      validate_operator(q);
    } catch (const ModelError& e) {
      return e.field();
    }
    return "";
  };
  p = ModelOperatorParams{};
  p.K_P(2) = -0.5;
  EXPECT_EQ(field_of(p), "/operator/K_P/2");
  p = ModelOperatorParams{};
  p.K_P(0) = 1e9;
  EXPECT_EQ(field_of(p), "/operator/K_P/0");
  p = ModelOperatorParams{};
  p.K_I(1) = -kMaxOperatorGain - 1;
  EXPECT_EQ(field_of(p), "/operator/K_I/1");
  // Table 1's negative K_D_psi and gains at the limit are fine
  p = ModelOperatorParams{};
  p.K_D(2) = -kMaxOperatorGain;
  p.K_P(1) = kMaxOperatorGain;
  EXPECT_EQ(field_of(p), "");
}

}  // namespace
}  // namespace rovlab

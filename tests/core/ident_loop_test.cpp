// Tests of core/src/ident/loop.cpp: the closed loops identification fits.
#include <gtest/gtest.h>

#include <random>
#include <utility>

#include "ident_test_util.hpp"

namespace rovlab::ident {
namespace {

using test::feedback_only;
using test::synthetic;

// MSE between the run and a model trajectory: x, y [m^2], psi [deg^2]
Vec3 mse(const PreparedRun& run, const LoopData& d) {
  Vec3 s = Vec3::Zero();
  for (int n = 0; n < run.size(); ++n) {
    Vec3 e = run.pose(n) - d.pose[std::size_t(n)];
    e(2) /= kDeg;
    s += e.cwiseProduct(e);
  }
  return s / run.size();
}

TEST(IdentLoop, NonlinearLoopReplaysTheRunExactly) {
  // same scenario, same disturbances, the same operator: the run itself
  const auto syn = synthetic("paper_marks_external", {{"duration", 120.0}});
  LoopData d;
  NonlinearLoop(syn.run).simulate(syn.truth, d);
  EXPECT_LT(mse(syn.run, d).maxCoeff(), 1e-20);
}

TEST(IdentLoop, NonlinearLoopCalledAgainGivesWhatANewOneGives) {
  // one Simulation, reset for every call: a call after others with other gains (a longer and a
  // shorter one) is the call a new loop would make
  const auto syn = synthetic("paper_marks_external", {{"duration", 60.0}});
  PidParams other = syn.truth;
  other.K_P *= 1.7;
  other.T_dh += 0.15;
  LoopData fresh, again;
  NonlinearLoop(syn.run).simulate(other, fresh);
  NonlinearLoop loop(syn.run);
  loop.simulate(syn.truth, again);
  loop.simulate(other, again, 200);
  loop.simulate(other, again);
  ASSERT_EQ(fresh.pose.size(), again.pose.size());
  for (std::size_t n = 0; n < fresh.pose.size(); ++n) {
    ASSERT_EQ(fresh.pose[n], again.pose[n]) << "tick " << n;
    ASSERT_EQ(fresh.delta[n], again.delta[n]) << "tick " << n;
  }
  loop.simulate(syn.truth, again);
  EXPECT_LT(mse(syn.run, again).maxCoeff(), 1e-20) << "and the truth still replays the run exactly";
}

TEST(IdentLoop, LinearPlantIsAFaithfulSurrogateOfTheNestedLoop) {
  // the operator carries the whole tracking (random path, no feed-forward): the tracking error is
  // of the order of a metre, the linear loop's mismatch to the nested loop is of the order of 0.1 mm
  const auto syn = synthetic("paper_random_external", feedback_only());
  LoopData d;
  LinearLoop(syn.run).simulate(syn.truth, d);
  const Vec3 m = mse(syn.run, d);
  EXPECT_LT(m(0), 1e-6);
  EXPECT_LT(m(1), 1e-6);
  EXPECT_LT(m(2), 1e-4);
  // and the same with the inboard camera, where body rates couple the modes
  const auto inb = synthetic("paper_random_inboard", feedback_only());
  LinearLoop(inb.run).simulate(inb.truth, d);
  EXPECT_LT(mse(inb.run, d).maxCoeff(), 1e-4);
}

TEST(IdentLoop, ALoopDataReusedAcrossPredictionsAndLoopsSimulatesAsAFreshOne) {
  // LoopData keeps the path per tick for the loop and prediction T^ it was read for: another T^,
  // another loop of another run, and back, each give what a fresh LoopData gives
  const auto marks = synthetic("paper_marks_inboard", {{"duration", 60.0}});
  const auto random = synthetic("paper_random_external", {{"duration", 60.0}});
  const LinearLoop on_marks(marks.run), on_random(random.run), filtered(marks.run, ReferenceFilter{0.3, -1.0});
  PidParams later = marks.truth;
  later.T_hat += 0.2;
  LoopData reused;
  const auto same_as_fresh = [&](const LinearLoop& loop, const PidParams& p, const char* what) {
    loop.simulate(p, reused);
    LoopData fresh;
    loop.simulate(p, fresh);
    ASSERT_EQ(reused.pose.size(), fresh.pose.size()) << what;
    for (std::size_t n = 0; n < fresh.pose.size(); ++n) {
      ASSERT_EQ(reused.pose[n], fresh.pose[n]) << what << " tick " << n;
      ASSERT_EQ(reused.delta[n], fresh.delta[n]) << what << " tick " << n;
    }
  };
  ASSERT_EQ(marks.truth.T_hat, random.truth.T_hat);  // the next step changes only the loop
  same_as_fresh(on_marks, marks.truth, "first");
  same_as_fresh(on_random, random.truth, "another loop and run, the same T^ and lead");
  same_as_fresh(on_random, later, "another T^");
  same_as_fresh(filtered, later, "another lead");
  same_as_fresh(on_marks, marks.truth, "back");
}

TEST(IdentLoop, ModesNotSimulatedFollowTheRecording) {
  const auto syn = synthetic("paper_marks_inboard", {{"duration", 60.0}});
  PidParams wrong = syn.truth;
  wrong.K_P *= 3.0;
  LoopData d;
  LinearLoop loop(syn.run);
  loop.simulate(wrong, d, mode_bit(0));  // x simulated with a wrong gain, y and psi recorded
  for (int n = 0; n < syn.run.size(); ++n) {
    EXPECT_EQ(d.pose[std::size_t(n)](1), syn.run.pose(n)(1));
    EXPECT_EQ(d.pose[std::size_t(n)](2), syn.run.pose(n)(2));
    EXPECT_EQ(d.delta[std::size_t(n)](2), syn.run.samples[std::size_t(n)].delta(2));
  }
}

TEST(IdentLoop, TheSecondOrderLagIsTenSemiImplicitEulerSubstepsATick) {
  // the lag's composed map against the recurrence IDENTIFICATION.md states, written out: per
  // tick ten substeps of v += dt (w2 (u - y) - 2 zeta omega v), y += dt v at a constant u
  for (const auto& [omega, zeta] : {std::pair{2.0, 0.1}, {8.0, 0.5}, {40.0, 2.0}}) {
    PidParams p;
    p.lag = 2;
    p.omega_nm = omega;
    p.zeta_nm = zeta;
    const double h = 0.02;
    NeuromuscularLag lag(p, h);
    std::mt19937 rng(5);
    std::normal_distribution<double> n(0.0, 10.0);
    Vec3 y = Vec3::Zero(), v = Vec3::Zero();
    for (int k = 0; k < 3000; ++k) {
      const Vec3 u(n(rng), n(rng), k < 1500 ? 5.0 : -5.0);
      const Vec3 got = lag.step(u);
      if (k == 0) {
        y = u;  // the lag starts at its first input, at rest
      } else {
        const double dt = h / 10, w2 = omega * omega;
        for (int s = 0; s < 10; ++s) {
          v += dt * (w2 * (u - y) - 2.0 * zeta * omega * v);
          y += dt * v;
        }
      }
      ASSERT_LT((got - y).cwiseAbs().maxCoeff(), 1e-9 * (1.0 + y.cwiseAbs().maxCoeff()))
          << "omega " << omega << " zeta " << zeta << " tick " << k;
    }
  }
}

TEST(IdentLoop, ReferenceFilterLagsAndItsLeadCompensates) {
  // with the cruise feed-forward the vehicle follows the references: the filter delays it by
  // about 1/(2 pi f_c) at low frequency, and the time lead in the references takes that back
  const auto syn = synthetic("paper_random_external");
  LoopData plain, filtered, led;
  LinearLoop(syn.run).simulate(syn.truth, plain);
  ReferenceFilter f{0.3, 0.0};  // no lead
  LinearLoop(syn.run, f).simulate(syn.truth, filtered);
  f.time_lead = -1.0;  // the default lead 1/(2 pi f_c)
  LinearLoop(syn.run, f).simulate(syn.truth, led);
  EXPECT_NEAR(ReferenceFilter{0.3}.lead(), 1.0 / (2 * kPi * 0.3), 1e-12);
  // the lead brings the filtered loop back towards the unfiltered one
  EXPECT_LT(mse(syn.run, led)(0), mse(syn.run, filtered)(0));
  EXPECT_THROW(LinearLoop(syn.run, ReferenceFilter{6.0}), IdentError);  // above Nyquist
}

TEST(IdentLoop, NonlinearLoopNeedsTheScenario) {
  auto syn = synthetic("paper_marks_external", {{"duration", 30.0}});
  syn.run.setup.scenario = nullptr;
  try {
    NonlinearLoop loop(syn.run);
    FAIL() << "accepted a run without scenario";
  } catch (const IdentError& e) {
    EXPECT_EQ(e.kind(), IdentError::Kind::kNoScenario);
  }
}

TEST(IdentLoop, OperatorParamsRoundTrip) {
  ModelOperatorParams op;
  op.T_hat_d = 0.5;
  op.T_hat_dh = 0.3;
  const PidParams p = pid_from_operator(op, 0.5);
  EXPECT_DOUBLE_EQ(p.T_hat, 0.8);
  const ModelOperatorParams back = operator_from_pid(p, ModelOperatorParams{}, 0.5);
  EXPECT_DOUBLE_EQ(back.T_hat_d + back.T_hat_dh, 0.8);
  EXPECT_EQ(back.K_D, op.K_D);
  EXPECT_EQ(back.remnant_std, 0.0);
}

}  // namespace
}  // namespace rovlab::ident

// Tests of core/src/simulation.cpp: determinism, the open-loop plant against its analytic steady
// state, saturation and failure reporting, the recorded run.
#include "rovlab/core/simulation.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "test_util.hpp"

namespace rovlab {
namespace {

bool same(const Sample& a, const Sample& b) {
  return a.t == b.t && a.eta == b.eta && a.nu == b.nu && a.eta_r == b.eta_r && a.nu_r == b.nu_r &&
         a.eta_hr == b.eta_hr && a.delta == b.delta && a.tau == b.tau && a.tau_applied == b.tau_applied &&
         a.f == b.f && a.saturated == b.saturated && a.v_c == b.v_c && a.tau_c == b.tau_c;
}

TEST(Simulation, TwoIdenticalRunsAreBitwiseEqual) {
  Scenario s = test::preset_patched("paper_random_inboard", {{"disturbances", {{"seed", 4}}},
                                                            {"operator", {{"remnant_std", 0.5}}}});
  ModelOperator op1(s.model_operator, s.controller.h), op2(s.model_operator, s.controller.h);
  Simulation a(s, &op1), b(s, &op2);
  a.run();
  b.run();
  ASSERT_EQ(a.record().size(), b.record().size());
  for (std::size_t i = 0; i < a.record().size(); ++i) ASSERT_TRUE(same(a.record()[i], b.record()[i])) << "tick " << i;
  // and a different disturbance seed gives a different run
  Scenario s2 = test::preset_patched("paper_random_inboard", {{"disturbances", {{"seed", 5}}},
                                                             {"operator", {{"remnant_std", 0.5}}}});
  ModelOperator op3(s2.model_operator, s2.controller.h);
  Simulation c(s2, &op3);
  c.run();
  EXPECT_FALSE(same(a.record().back(), c.record().back()));
}

TEST(Simulation, AResetSimulationStepsAsANewOne) {
  // generated disturbances and a remnant: every random stream must start again; the second
  // operator has other gains, so nothing of the first run may be left in the reset one
  Scenario s = test::preset_patched("paper_marks_inboard", {{"duration", 90.0},
                                                            {"disturbances", {{"seed", 7}}},
                                                            {"operator", {{"remnant_std", 0.5}}}});
  ModelOperatorParams other = s.model_operator;
  other.K_P *= 1.5;
  other.T_dh += 0.1;
  ModelOperator first(s.model_operator, s.controller.h), second(other, s.controller.h),
      reference(other, s.controller.h);
  Simulation a(s, &first);
  a.run();
  a.reset(&second);
  EXPECT_EQ(a.tick(), 0);
  EXPECT_TRUE(a.record().empty());
  const Summary sa = a.run();
  Simulation b(s, &reference);
  const Summary sb = b.run();
  ASSERT_EQ(a.record().size(), b.record().size());
  for (std::size_t i = 0; i < a.record().size(); ++i) ASSERT_TRUE(same(a.record()[i], b.record()[i])) << "tick " << i;
  EXPECT_EQ(sa.mse, sb.mse);
  EXPECT_EQ(sa.marks_reached, sb.marks_reached);
  EXPECT_EQ(sa.saturation_time, sb.saturation_time);
  EXPECT_EQ(sa.thruster_saturation_time, sb.thruster_saturation_time);
  EXPECT_EQ(sa.clamped_sqrt, sb.clamped_sqrt);
}

TEST(Simulation, ForgettingStoredSamplesKeepsTheRestTheRunAndItsSummary) {
  // a live session forgets what it has stored: the samples it keeps, the ones that follow and the
  // summary of the whole run are those of a simulation that forgot nothing
  Scenario s = test::preset_patched("paper_marks_inboard", {{"duration", 60.0},
                                                            {"disturbances", {{"seed", 3}}},
                                                            {"operator", {{"remnant_std", 0.5}}}});
  ModelOperator op1(s.model_operator, s.controller.h), op2(s.model_operator, s.controller.h);
  Simulation whole(s, &op1), live(s, &op2);
  live.set_record_capacity(60);  // room for a checkpoint and the ticks of one in flight
  EXPECT_EQ(live.record().capacity(), 60u);
  whole.run();
  const Summary sw = whole.summary();
  std::int64_t forgotten = 0;
  std::size_t most_held = 0;
  while (live.step()) {
    most_held = std::max(most_held, live.record().size());
    if (live.tick() % 50 == 0) {
      // a checkpoint of all but the last 3 ticks (a write in flight while the run goes on)
      forgotten = live.tick() - 3;
      live.forget_record_before(forgotten);
      ASSERT_EQ(live.record_offset(), forgotten);
      ASSERT_EQ(live.record().size(), 3u);
      for (std::size_t i = 0; i < live.record().size(); ++i)
        ASSERT_TRUE(same(live.record()[i], whole.record()[std::size_t(forgotten) + i])) << "tick " << forgotten + std::int64_t(i);
      live.forget_record_before(forgotten - 10);  // behind the offset: nothing changes
      ASSERT_EQ(live.record_offset(), forgotten);
      ASSERT_EQ(live.record().size(), 3u);
    }
  }
  EXPECT_LE(most_held, 53u);
  EXPECT_EQ(live.record().capacity(), 60u);  // the samples went, the room stayed: no reallocation
  // a capacity below what is held keeps every sample
  const std::vector<Sample> held = live.record();
  live.set_record_capacity(1);
  ASSERT_EQ(live.record().size(), held.size());
  for (std::size_t i = 0; i < held.size(); ++i) ASSERT_TRUE(same(live.record()[i], held[i]));
  ASSERT_EQ(live.record_offset() + std::int64_t(live.record().size()), std::int64_t(whole.record().size()));
  for (std::size_t i = 0; i < live.record().size(); ++i)
    ASSERT_TRUE(same(live.record()[i], whole.record()[std::size_t(live.record_offset()) + i]));
  const Summary sl = live.summary();
  EXPECT_EQ(sl.ticks, sw.ticks);
  EXPECT_EQ(sl.duration, sw.duration);
  EXPECT_EQ(sl.mse, sw.mse);
  EXPECT_EQ(sl.marks_reached, sw.marks_reached);
  EXPECT_EQ(sl.saturation_time, sw.saturation_time);
  // past the end: everything goes, the summary stays
  live.forget_record_before(live.tick() + 100);
  EXPECT_TRUE(live.record().empty());
  EXPECT_EQ(live.record_offset(), live.tick());
  EXPECT_EQ(live.summary().ticks, sw.ticks);
  // a reset starts the record again at tick 0
  live.reset(&op2);
  EXPECT_EQ(live.record_offset(), 0);
}

TEST(Simulation, TheReferenceNeverLeadsTheVehicleByMoreThanItsAntiWindupBound) {
  // the path of marks leads the vehicle by about a centimetre and 1 deg while it tracks; bounds
  // of 5 mm and 0.3 deg bind, and the integrated reference stays within them at every tick
  Scenario s = test::preset_patched("paper_marks_external",
                                    {{"duration", 120.0}, {"controller", {{"max_lead", 0.005}, {"max_lead_psi_deg", 0.2}}}});
  ModelOperator op(s.model_operator, s.controller.h);
  Simulation sim(s, &op);
  sim.run();
  ASSERT_EQ(sim.record().size(), 1200u);
  double most = 0, most_psi = 0;
  for (const Sample& smp : sim.record()) {
    most = std::max(most, std::hypot(smp.eta_r(kX) - smp.eta(kX), smp.eta_r(kY) - smp.eta(kY)));
    most_psi = std::max(most_psi, std::abs(smp.eta_r(kYaw) - smp.eta(kYaw)));
  }
  EXPECT_LE(most, 0.005 + 1e-12);
  EXPECT_GT(most, 0.005 - 1e-9) << "the bound was never reached: the test does not exercise it";
  EXPECT_LE(most_psi, 0.2 * kDeg + 1e-12);
  EXPECT_GT(most_psi, 0.2 * kDeg - 1e-9);
}

TEST(Simulation, SteadySurgeSpeedBalancesThrustAgainstDamping) {
  // open_loop_surge: X = 20 N for 60 s; steady u solves 20 = 13.7 u + 141 u^2. The vehicle is made
  // neutrally buoyant, so it does not sink and no Munk moment couples heave into surge.
  nlohmann::json vehicle = io::Catalog::builtin().vehicle_document("bluerov2_heavy");
  vehicle["rigid_body"]["volume"] = 13.5 / 1000.0;
  Scenario s = test::preset_patched("open_loop_surge", {{"vehicle", vehicle}});
  Simulation sim(s, nullptr);
  sim.run();
  const double u_expected = (-13.7 + std::sqrt(13.7 * 13.7 + 4 * 141 * 20)) / (2 * 141);
  const Sample& at59 = sim.record()[590];
  EXPECT_NEAR(at59.nu(kX), u_expected, 1e-4) << "u = " << at59.nu(kX);
  // coasting after the force ends: the speed only decays
  for (std::size_t i = 601; i < sim.record().size(); ++i) EXPECT_LE(sim.record()[i].nu(kX), sim.record()[i - 1].nu(kX));
}

TEST(Simulation, SaturationIsRecordedNeverSilent) {
  Scenario s = test::preset_patched(
      "open_loop_surge", {{"mission", {{"schedule", {{{"t", 0.0}, {"tau", {100, 0, 0, 0, 0, 0}}}}}, {"through_thrusters", true}}}});
  Simulation sim(s, nullptr);
  const Summary sum = sim.run();
  EXPECT_NEAR(sum.saturation_time, sum.duration, 1e-9);
  EXPECT_EQ(sim.record()[10].saturated & 0x0Fu, 0x0Fu);
  EXPECT_LT(sim.record()[10].tau_applied(kX), 87.0);
  EXPECT_NEAR(sum.thruster_saturation_time[0], sum.duration, 1e-9);
  EXPECT_EQ(sum.thruster_saturation_time[5], 0.0);
}

TEST(Simulation, PitchTowardNinetyDegreesIsAnErrorNotANaN) {
  Scenario s = test::preset_patched("open_loop_surge",
                                    {{"mission", {{"schedule", {{{"t", 0.0}, {"tau", {0, 0, 0, 0, 8, 0}}}}}}}});
  Simulation sim(s, nullptr);
  const Summary sum = sim.run();
  ASSERT_TRUE(sum.failed);
  EXPECT_NE(sum.error.find("pitch"), std::string::npos) << sum.error;
  ASSERT_FALSE(sim.record().empty());
  for (const Sample& smp : sim.record()) ASSERT_TRUE(smp.eta.allFinite() && smp.nu.allFinite());
  EXPECT_FALSE(sim.step());  // a failed simulation does not go on
}

TEST(Simulation, RecordsEveryTickWithItsReferencesAndReachesAllMarks) {
  Scenario s = test::preset("paper_marks_inboard");
  ModelOperator op(s.model_operator, s.controller.h);
  Simulation sim(s, &op);
  const Summary sum = sim.run();
  ASSERT_FALSE(sum.failed) << sum.error;
  EXPECT_EQ(sum.ticks, 4000);
  EXPECT_EQ(sum.marks_reached, sum.marks_total);
  EXPECT_EQ(sum.marks_total, 7);
  const auto& rec = sim.record();
  for (std::size_t i = 0; i < rec.size(); i += 97) {
    EXPECT_NEAR(rec[i].t, 0.1 * double(i), 1e-9);
    EXPECT_NEAR(rec[i].eta(kZ), 5.0, 0.05);  // depth held by the autopilot
    EXPECT_NEAR(rec[i].eta(kRoll), 0.0, 0.02);
  }
  EXPECT_EQ(sim.last_substeps().size(), std::size_t(s.substeps));
  EXPECT_GT(sum.mse(2), 0.0);
  EXPECT_LT(sum.mse(0) + sum.mse(1), 0.3);  // tracking errors of the paper's size (Table 3: ~0.1)
}

TEST(Simulation, FullStickSurgeAndYawKeepRollAndPitchHeld) {
  // a person holding full surge and full yaw asks more than the thrusters give: the autopilot
  // still holds roll and pitch, and the references do not wind up
  for (const char* alloc : {"prioritised"}) {
    Scenario s = test::preset_patched("paper_marks_inboard", {{"duration", 60.0}, {"controller", {{"allocation", alloc}}}});
    ExternalOperator op(s.model_operator.delta_max);
    Simulation sim(s, &op);
    op.set_axes(Vec3(1.0, 0.0, 1.0));
    const Summary sum = sim.run();
    ASSERT_FALSE(sum.failed) << sum.error;
    EXPECT_GT(sum.saturation_time, 1.0);  // it does saturate, and says so
    for (const Sample& smp : sim.record()) {
      ASSERT_LT(std::abs(smp.eta(kRoll)), 5 * kDeg) << "t = " << smp.t;
      ASSERT_LT(std::abs(smp.eta(kPitch)), 5 * kDeg) << "t = " << smp.t;
      ASSERT_LE(std::hypot(smp.eta_r(kX) - smp.eta(kX), smp.eta_r(kY) - smp.eta(kY)), 1.0 + 0.2);
    }
  }
}

TEST(Simulation, ModelOperatorTracksBothCamerasStablyOnAllPresets) {
  for (const char* name : {"paper_marks_inboard", "paper_marks_external", "paper_random_inboard", "paper_random_external"}) {
    Scenario s = test::preset(name);
    ModelOperator op(s.model_operator, s.controller.h);
    Simulation sim(s, &op);
    const Summary sum = sim.run();
    EXPECT_FALSE(sum.failed) << name << ": " << sum.error;
    EXPECT_LT(sum.mse(0), 0.3) << name;
    EXPECT_LT(sum.mse(1), 0.3) << name;
    EXPECT_LT(sum.mse(2), 10.0) << name;
    if (s.mission == MissionKind::kMarks) {
      EXPECT_EQ(sum.marks_reached, sum.marks_total) << name;
    }
  }
}

// the paper's inboard scenario with a multisine mission of disturbance forcing only (a still
// target at the origin) and no other disturbance, so the forcing is all tau_c carries
Scenario multisine_disturbance_only(const Vec3& rms) {
  Scenario s = test::preset_patched("paper_random_inboard", {{"disturbances",
                                                              {{"current", {{"constant_ned", {0, 0, 0}}, {"sigma", 0.0}}},
                                                               {"cable", {{"constant_body", {0, 0, 0, 0, 0, 0}}, {"sigma", 0.0}}}}}});
  s.mission = MissionKind::kMultisine;
  MultisineParams& mp = s.multisine_mission;
  mp.measurement_time = 30.0;
  mp.periods = 2;
  mp.run_in = 10.0;
  mp.components = 5;  // 15 distinct k of the 15 multiples of 1/30 Hz up to 0.5 Hz
  mp.target = Vec3::Zero();
  mp.disturbance = rms;
  mp.dt = s.controller.h;
  s.multisine = std::make_shared<const MultisineForcing>(design_multisine(mp));
  s.path = std::make_shared<const IntendedPath>(build_multisine_path(*s.multisine));
  s.duration = s.multisine->duration();
  s.eta0.reset();
  return s;
}

TEST(Simulation, MultisineDisturbanceIsAppliedInTheBodyFrameAndRecordedInTauC) {
  const Scenario s = multisine_disturbance_only(Vec3(30.0, 30.0, 3.0));
  ModelOperator op(s.model_operator, s.controller.h);
  Simulation sim(s, &op);
  const Summary sum = sim.run();
  ASSERT_FALSE(sum.failed) << sum.error;
  double worst_excursion = 0;
  for (const Sample& smp : sim.record()) {
    // the target stays at the origin; the vehicle is pushed off it
    EXPECT_EQ(smp.eta_hr, Vec3::Zero());
    worst_excursion = std::max(worst_excursion, std::hypot(smp.eta(kX), smp.eta(kY)));
    // tau_c is the earth-frame forcing rotated into the body by the yaw of the tick
    const Vec3 f = multisine_disturbance(*s.multisine, smp.t);
    const double c = std::cos(smp.eta(kYaw)), sn = std::sin(smp.eta(kYaw));
    ASSERT_NEAR(smp.tau_c(kX), c * f(0) + sn * f(1), 1e-9) << "t " << smp.t;
    ASSERT_NEAR(smp.tau_c(kY), -sn * f(0) + c * f(1), 1e-9) << "t " << smp.t;
    ASSERT_EQ(smp.tau_c(kZ), 0.0);
    ASSERT_NEAR(smp.tau_c(kYaw), f(2), 1e-12) << "t " << smp.t;
  }
  EXPECT_GT(worst_excursion, 0.1);  // [m]: visibly pushed
  EXPECT_GT(sum.mse(2), 0.1);      // and turned [deg^2]
  // without the forcing (a still random target of zero amplitude: no mission forcing) it stays put
  Scenario still = s;
  still.mission = MissionKind::kRandom;
  ModelOperator op2(still.model_operator, still.controller.h);
  Simulation calm(still, &op2);
  calm.run();
  for (const Sample& smp : calm.record()) ASSERT_LT(std::hypot(smp.eta(kX), smp.eta(kY)), 1e-6) << smp.t;
}

TEST(Simulation, ReplayedMultisineDisturbancesAreNotAddedTwice) {
  const Scenario s = multisine_disturbance_only(Vec3(30.0, 20.0, 3.0));
  ModelOperator op(s.model_operator, s.controller.h);
  Simulation first(s, &op);
  first.run();
  std::vector<DisturbanceSample> recorded;
  for (const Sample& smp : first.record()) recorded.push_back({smp.v_c, smp.tau_c});
  ModelOperator op2(s.model_operator, s.controller.h);
  Simulation replay(s, &op2);
  replay.replay_disturbances(recorded);
  replay.run();
  ASSERT_EQ(first.record().size(), replay.record().size());
  for (std::size_t i = 0; i < first.record().size(); ++i)
    ASSERT_TRUE(same(first.record()[i], replay.record()[i])) << "tick " << i;
  // a reset keeps replaying
  ModelOperator op3(s.model_operator, s.controller.h);
  replay.reset(&op3);
  replay.run();
  EXPECT_TRUE(same(first.record().back(), replay.record().back()));
}

TEST(Simulation, MultisineDurationMustCoverTheMeasuredPeriods) {
  Scenario s = multisine_disturbance_only(Vec3(10.0, 0.0, 0.0));
  s.duration = s.multisine->duration() - 1.0;
  try {
    validate_scenario(s);
    ADD_FAILURE() << "a duration shorter than the forcing was accepted";
  } catch (const ModelError& e) {
    EXPECT_EQ(e.field(), "/duration");
  }
  s.duration = s.multisine->duration() + 5.0;  // longer is fine
  EXPECT_NO_THROW(validate_scenario(s));
  MultisineParams mp = s.multisine->p;
  mp.measurement_time = 30.05;  // a whole number of dt = 0.05 s, not of h = 0.1 s
  mp.dt = 0.05;
  s.multisine = std::make_shared<const MultisineForcing>(design_multisine(mp));
  s.duration = s.multisine->duration();
  try {
    validate_scenario(s);
    ADD_FAILURE() << "a period off the control ticks was accepted";
  } catch (const ModelError& e) {
    EXPECT_EQ(e.field(), "/mission/measurement_time");
  }
}

}  // namespace
}  // namespace rovlab

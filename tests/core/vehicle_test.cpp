// Tests of core/src/vehicle.cpp: mass matrix, Coriolis, damping, restoring forces, allocation (3).
#include "rovlab/core/vehicle.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "rovlab/core/kinematics.hpp"
#include "rovlab/core/disturbance.hpp"
#include "test_util.hpp"

namespace rovlab {
namespace {

Vec6 random_nu(Rng& rng, double scale = 1.0) {
  Vec6 nu;
  for (int i = 0; i < 6; ++i) nu(i) = scale * 2 * (rng.uniform() - 0.5);
  return nu;
}

// integrate the plant alone with RK4 (tau = 0), returning the kinetic energy at each step
std::vector<double> coast(const VehicleModel& m, Vec6 eta, Vec6 nu, int steps, double dt) {
  std::vector<double> ke;
  for (int k = 0; k < steps; ++k) {
    ke.push_back(test::kinetic_energy(m, nu));
    test::rk4_step(m, eta, nu, Vec6::Zero(), Vec3::Zero(), dt);
  }
  return ke;
}

VehicleParams neutral_params() {
  VehicleParams p = test::default_params();
  p.volume = p.mass / p.rho;  // B = W
  p.r_b = p.r_g;              // no restoring moment
  return p;
}

TEST(Vehicle, MassMatrixIsSymmetricPositiveDefinite) {
  const auto m = test::default_vehicle();
  EXPECT_TRUE(m->M().isApprox(m->M().transpose()));
  EXPECT_GT(m->M().llt().matrixL().toDenseMatrix().diagonal().minCoeff(), 0.0);
  // M = M_RB + M_A with the table values: diag(19.86, 20.62, 32.18, 0.449, 0.365, 0.592)
  Vec6 expected;
  expected << 19.86, 20.62, 32.18, 0.449, 0.365, 0.592;
  EXPECT_TRUE(m->M().diagonal().isApprox(expected, 1e-12));
  EXPECT_NEAR(m->W() - m->B(), 0.982, 1e-9);
}

TEST(Vehicle, CoriolisDoesNoWork) {
  // nu^T C(nu) nu = 0 for C_RB and C_A (skew-symmetric parametrisation)
  const auto m = test::default_vehicle();
  Rng rng(11);
  for (int k = 0; k < 100; ++k) {
    const Vec6 nu = random_nu(rng, 2.0);
    EXPECT_NEAR(nu.dot(m->coriolis_rb(nu) * nu), 0.0, 1e-12);
    EXPECT_NEAR(nu.dot(m->coriolis_added(nu) * nu), 0.0, 1e-12);
    EXPECT_TRUE((m->coriolis_rb(nu) + m->coriolis_rb(nu).transpose()).isZero(1e-12));
    // the matrix-free product used while stepping equals the matrices
    const Vec6 nu_r = random_nu(rng);
    EXPECT_TRUE(m->coriolis_forces(nu, nu_r).isApprox(m->coriolis_rb(nu) * nu + m->coriolis_added(nu_r) * nu_r, 1e-12));
  }
}

TEST(Vehicle, KineticEnergyNeverGrowsWithoutThrustOrCurrent) {
  const VehicleModel m(neutral_params());
  Rng rng(2);
  for (int trial = 0; trial < 5; ++trial) {
    Vec6 eta = Vec6::Zero();
    eta(kYaw) = rng.uniform();
    const auto ke = coast(m, eta, random_nu(rng, 0.8), 2000, 0.01);
    for (std::size_t k = 1; k < ke.size(); ++k) ASSERT_LE(ke[k], ke[k - 1] * (1 + 1e-12)) << "step " << k;
    EXPECT_LT(ke.back(), 0.2 * ke.front());
  }
}

TEST(Vehicle, FusedDerivativeEqualsKinematicsAndAcceleration) {
  const auto m = test::default_vehicle();
  Rng rng(8);
  for (int k = 0; k < 50; ++k) {
    Vec6 eta = random_nu(rng, 1.0), nu = random_nu(rng, 0.5), tau = random_nu(rng, 20.0);
    const Vec3 v_c(rng.uniform() - 0.5, rng.uniform() - 0.5, 0.1);
    Vec6 deta, dnu;
    m->derivative(eta, nu, tau, v_c, deta, dnu);
    EXPECT_TRUE(deta.isApprox(kinematics_J(eta) * nu, 1e-12));
    EXPECT_TRUE(dnu.isApprox(m->acceleration(eta, nu, tau, v_c), 1e-12));
  }
}

TEST(Vehicle, NeutralTrimmedVehicleAtRestStaysAtRest) {
  const VehicleModel m(neutral_params());
  Vec6 eta = Vec6::Zero();
  eta << 3, -2, 5, 0, 0, 0.7;
  const Vec6 a = m.acceleration(eta, Vec6::Zero(), Vec6::Zero(), Vec3::Zero());
  EXPECT_EQ(a, Vec6::Zero());
}

TEST(Vehicle, RestoringMatchesFossenGvectSigns) {
  const auto m = test::default_vehicle();
  // slightly heavy: at level attitude the net force points down (+z), so g_Fossen(3) = -(W - B)
  const Vec6 g0 = m->restoring(Vec6::Zero());
  EXPECT_NEAR(g0(kZ), -(m->W() - m->B()), 1e-12);
  // CB above CG: a positive roll gives a restoring moment g(4) > 0 (Fossen's g is on the left side)
  Vec6 eta = Vec6::Zero();
  eta(kRoll) = 0.1;
  EXPECT_GT(m->restoring(eta)(kRoll), 0.0);
  eta.setZero();
  eta(kPitch) = 0.1;
  EXPECT_GT(m->restoring(eta)(kPitch), 0.0);
}

TEST(Vehicle, AllocationReproducesTauWhenUnsaturated) {
  const auto m = test::default_vehicle();
  Rng rng(4);
  for (int k = 0; k < 100; ++k) {
    Vec6 tau = random_nu(rng, 10.0);
    tau.tail<3>() *= 0.2;
    const Allocation a = m->allocate(tau);
    ASSERT_EQ(a.saturated, 0u);
    EXPECT_TRUE(a.tau_applied.isApprox(tau, 1e-9));
  }
}

TEST(Vehicle, SaturationIsReportedAndAppliedForceIsBTimesF) {
  const auto m = test::default_vehicle();
  Vec6 tau = Vec6::Zero();
  tau(kX) = 100;  // more than four 30.4 N thrusters at 45 deg can give (86 N)
  const Allocation a = m->allocate(tau);
  EXPECT_EQ(a.saturated & 0x0Fu, 0x0Fu);  // the four horizontal thrusters
  EXPECT_EQ(a.saturated & 0xF0u, 0u);     // the vertical ones only trim the pitch moment (17.7 N)
  for (int i = 0; i < 8; ++i) EXPECT_LE(std::abs(a.f(i)), 30.4 + 1e-12);
  EXPECT_TRUE(a.tau_applied.isApprox(m->B_alloc() * a.f));
  EXPECT_NEAR(a.tau_applied(kX), 4 * 30.4 * std::sqrt(0.5), 0.05);
}

TEST(Vehicle, PrioritisedAllocationKeepsTheAttitudeModesAndScalesTheRest) {
  const auto m = test::default_vehicle();
  Rng rng(6);
  // unsaturated: the same as the plain allocation
  Vec6 small;
  small << 5, -3, 2, 0.1, -0.2, 0.3;
  EXPECT_TRUE(m->allocate_prioritised(small).f.isApprox(m->allocate(small).f));
  EXPECT_EQ(m->allocate_prioritised(small).saturated, 0u);
  for (int k = 0; k < 50; ++k) {
    Vec6 tau = random_nu(rng, 300.0);
    tau(kX) = tau(kX) < 0 ? -300 : 300;  // far beyond what the thrusters give
    tau(kZ) *= 0.1;
    tau(kRoll) *= 0.01;
    tau(kPitch) *= 0.01;
    tau(kYaw) *= 0.05;
    const Allocation a = m->allocate_prioritised(tau);
    for (int i = 0; i < 8; ++i) ASSERT_LE(std::abs(a.f(i)), 30.4 + 1e-9);
    EXPECT_NE(a.saturated, 0u);
    // heave, roll and pitch as asked; surge, sway and yaw in the asked direction, scaled down
    EXPECT_NEAR(a.tau_applied(kZ), tau(kZ), 1e-6);
    EXPECT_NEAR(a.tau_applied(kRoll), tau(kRoll), 1e-6);
    EXPECT_NEAR(a.tau_applied(kPitch), tau(kPitch), 1e-6);
    const Vec3 asked(tau(kX), tau(kY), tau(kYaw)), got(a.tau_applied(kX), a.tau_applied(kY), a.tau_applied(kYaw));
    EXPECT_NEAR(got.normalized().dot(asked.normalized()), 1.0, 1e-9);
    EXPECT_LT(got.norm(), asked.norm());
  }
}

TEST(Vehicle, AllocationMatrixMatchesTheSourcedGeometry) {
  // the 6x8 matrix of ../shared/vehicles/NOTES.md, rounded to 4 digits there
  const auto m = test::default_vehicle();
  const auto& B = m->B_alloc();
  EXPECT_NEAR(B(kYaw, 0), -0.1888, 2e-4);
  EXPECT_NEAR(B(kRoll, 4), -0.218, 2e-4);
  EXPECT_NEAR(B(kPitch, 6), -0.1208, 2e-4);
  EXPECT_NEAR(B(kZ, 7), -1.0, 1e-12);
}

TEST(Vehicle, RejectsNonPhysicalParameters) {
  auto expect_field = [](VehicleParams p, const std::string& field) {
    try {
      VehicleModel m(std::move(p));
      FAIL() << "accepted a vehicle that should fail at " << field;
    } catch (const ModelError& e) {
      EXPECT_EQ(e.field(), field) << e.what();
    }
  };
  VehicleParams p = test::default_params();
  p.mass = -1;
  expect_field(p, "/rigid_body/mass");
  p = test::default_params();
  p.inertia(1) = std::numeric_limits<double>::infinity();
  expect_field(p, "/rigid_body/inertia/1");
  p = test::default_params();
  p.products = Vec3(1.0, 1.0, 1.0);  // I_g no longer positive definite
  expect_field(p, "/rigid_body/inertia");
  p = test::default_params();
  p.d_quad(2) = -3;
  expect_field(p, "/damping_quadratic/2");
  p = test::default_params();
  for (auto& t : p.thrusters) t.direction = Vec3(1, 0, 0);  // all pushing forward: no heave, no sway
  expect_field(p, "/thrusters");
  p = test::default_params();
  p.thrusters.resize(5);
  expect_field(p, "/thrusters");
  p = test::default_params();
  p.thrusters[2].direction = Vec3::Zero();
  expect_field(p, "/thrusters/2/direction");
}

}  // namespace
}  // namespace rovlab

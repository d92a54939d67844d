// Tests of core/src/kinematics.cpp: rotation, attitude transform, J and its inverse.
#include "rovlab/core/kinematics.hpp"

#include <gtest/gtest.h>

#include "rovlab/core/disturbance.hpp"

namespace rovlab {
namespace {

Vec6 random_pose(Rng& rng) {
  Vec6 eta;
  for (int i = 0; i < 3; ++i) eta(i) = 20 * (rng.uniform() - 0.5);
  eta(kRoll) = (rng.uniform() - 0.5) * 2 * kPi;
  eta(kPitch) = (rng.uniform() - 0.5) * 0.98 * kPi;  // within +/-88 deg
  eta(kYaw) = (rng.uniform() - 0.5) * 4 * kPi;
  return eta;
}

TEST(Kinematics, SkewIsTheCrossProduct) {
  const Vec3 a(1, -2, 3), b(0.5, 4, -1);
  EXPECT_TRUE((skew(a) * b).isApprox(a.cross(b)));
  EXPECT_TRUE((skew(a) + skew(a).transpose()).isZero());
}

TEST(Kinematics, RotationIsOrthonormalWithUnitDeterminant) {
  Rng rng(3);
  for (int k = 0; k < 100; ++k) {
    const Vec6 eta = random_pose(rng);
    const Mat3 R = rotation_zyx(eta(3), eta(4), eta(5));
    EXPECT_TRUE((R.transpose() * R).isIdentity(1e-12));
    EXPECT_NEAR(R.determinant(), 1.0, 1e-12);
  }
}

TEST(Kinematics, YawRotatesBodyForwardIntoHeading) {
  // psi = 90 deg: body x points east (NED y)
  const Mat3 R = rotation_zyx(0, 0, kPi / 2);
  EXPECT_TRUE((R * Vec3(1, 0, 0)).isApprox(Vec3(0, 1, 0), 1e-12));
}

TEST(Kinematics, JInverseTimesJIsIdentity) {
  Rng rng(5);
  for (int k = 0; k < 200; ++k) {
    const Vec6 eta = random_pose(rng);
    EXPECT_TRUE((kinematics_J_inverse(eta) * kinematics_J(eta)).isIdentity(1e-9)) << eta.transpose();
  }
}

TEST(Kinematics, AttitudeNearNinetyDegreesIsIrregular) {
  Vec6 eta = Vec6::Zero();
  eta(kPitch) = 88.9 * kDeg;
  EXPECT_TRUE(attitude_is_regular(eta));
  eta(kPitch) = -89.5 * kDeg;
  EXPECT_FALSE(attitude_is_regular(eta));
  eta(kPitch) = std::nan("");
  EXPECT_FALSE(attitude_is_regular(eta));
}

}  // namespace
}  // namespace rovlab

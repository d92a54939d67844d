// Kinematics of Fossen (2021) ch. 2: rotation R_zyx, attitude transform T_zyx, J(eta), and the
// skew-symmetric S(a). Euler angles zyx; NED earth frame; body x forward, y starboard, z down.
#pragma once

#include "rovlab/core/types.hpp"

namespace rovlab {

// pitch angles with |theta| above this are refused: T_zyx has 1/cos(theta) [rad] (89 deg)
inline constexpr double kMaxPitch = 89.0 * kDeg;

// S(a): a x b = S(a) b (Fossen's Smtrx)
Mat3 skew(const Vec3& a);

// R_zyx(phi, theta, psi): body -> NED rotation (Fossen's Rzyx)
Mat3 rotation_zyx(double phi, double theta, double psi);

// T_zyx(phi, theta): body angular rates -> Euler-angle rates (Fossen's Tzyx); needs |theta| < 90 deg
Mat3 euler_rate_transform(double phi, double theta);

// J(eta) = blockdiag(R_zyx, T_zyx), eq. (2): eta_dot = J(eta) nu
Mat6 kinematics_J(const Vec6& eta);

// J(eta)^-1 = blockdiag(R_zyx^T, T_zyx^-1), computed in closed form
Mat6 kinematics_J_inverse(const Vec6& eta);

// true when |theta| is below kMaxPitch and every entry is finite
bool attitude_is_regular(const Vec6& eta);

}  // namespace rovlab

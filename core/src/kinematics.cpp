// Fossen (2021) ch. 2 kinematics; see kinematics.hpp.
#include "rovlab/core/kinematics.hpp"

#include <cmath>

namespace rovlab {

Mat3 skew(const Vec3& a) {
  Mat3 S;
  S << 0.0, -a(2), a(1),
       a(2), 0.0, -a(0),
       -a(1), a(0), 0.0;
  return S;
}

Mat3 rotation_zyx(double phi, double theta, double psi) {
  const double cphi = std::cos(phi), sphi = std::sin(phi);
  const double cth = std::cos(theta), sth = std::sin(theta);
  const double cpsi = std::cos(psi), spsi = std::sin(psi);
  Mat3 R;
  R << cpsi * cth, -spsi * cphi + cpsi * sth * sphi, spsi * sphi + cpsi * cphi * sth,
       spsi * cth, cpsi * cphi + sphi * sth * spsi, -cpsi * sphi + sth * spsi * cphi,
       -sth, cth * sphi, cth * cphi;
  return R;
}

Mat3 euler_rate_transform(double phi, double theta) {
  const double cphi = std::cos(phi), sphi = std::sin(phi);
  const double cth = std::cos(theta), tth = std::tan(theta);
  Mat3 T;
  T << 1.0, sphi * tth, cphi * tth,
       0.0, cphi, -sphi,
       0.0, sphi / cth, cphi / cth;
  return T;
}

Mat6 kinematics_J(const Vec6& eta) {
  // (2): J(eta) = blockdiag(R_zyx, T_zyx)
  Mat6 J = Mat6::Zero();
  J.topLeftCorner<3, 3>() = rotation_zyx(eta(kRoll), eta(kPitch), eta(kYaw));
  J.bottomRightCorner<3, 3>() = euler_rate_transform(eta(kRoll), eta(kPitch));
  return J;
}

Mat6 kinematics_J_inverse(const Vec6& eta) {
  const double phi = eta(kRoll), theta = eta(kPitch);
  const double cphi = std::cos(phi), sphi = std::sin(phi);
  const double cth = std::cos(theta), sth = std::sin(theta);
  Mat6 Ji = Mat6::Zero();
  // R is orthogonal: R^-1 = R^T
  Ji.topLeftCorner<3, 3>() = rotation_zyx(phi, theta, eta(kYaw)).transpose();
  // T_zyx^-1 maps Euler-angle rates to body rates (Fossen 2021, eq. 2.30)
  Mat3 Ti;
  Ti << 1.0, 0.0, -sth,
        0.0, cphi, cth * sphi,
        0.0, -sphi, cth * cphi;
  Ji.bottomRightCorner<3, 3>() = Ti;
  return Ji;
}

bool attitude_is_regular(const Vec6& eta) {
  return eta.allFinite() && std::abs(eta(kPitch)) < kMaxPitch;
}

}  // namespace rovlab

// The vehicle model: rigid-body and added mass, Coriolis (Fossen's m2c), damping, restoring
// forces, and the thrust allocation (3). See vehicle.hpp.
#include "rovlab/core/vehicle.hpp"

#include <Eigen/Cholesky>
#include <Eigen/LU>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <string>

#include "rovlab/core/kinematics.hpp"

namespace rovlab {
namespace {

void require_finite(double v, const std::string& field) {
  if (!std::isfinite(v)) throw ModelError(field, "must be a finite number");
}

template <int N>
void require_finite(const Eigen::Matrix<double, N, 1>& v, const std::string& field) {
  for (int i = 0; i < N; ++i) require_finite(v(i), field + "/" + std::to_string(i));
}

template <int N>
void require_nonnegative(const Eigen::Matrix<double, N, 1>& v, const std::string& field) {
  require_finite(v, field);
  for (int i = 0; i < N; ++i)
    if (v(i) < 0) throw ModelError(field + "/" + std::to_string(i), "must not be negative (magnitudes are positive)");
}

// H(r) of Fossen (2021) eq. 3.29: moves a mass matrix from the CG to the CO
Mat6 transform_H(const Vec3& r) {
  Mat6 H = Mat6::Identity();
  H.topRightCorner<3, 3>() = skew(r).transpose();
  return H;
}

// Fossen's m2c (2021, Theorem 3.2): C(nu) nu as cross products, C = [[0, -S(a1)], [-S(a1), -S(a2)]]
inline Vec6 m2c_times(const Mat6& M, const Vec6& nu) {
  const Vec3 nu1 = nu.head<3>(), nu2 = nu.tail<3>();
  const Vec3 a1 = M.topLeftCorner<3, 3>() * nu1 + M.topRightCorner<3, 3>() * nu2;
  const Vec3 a2 = M.bottomLeftCorner<3, 3>() * nu1 + M.bottomRightCorner<3, 3>() * nu2;
  Vec6 c;
  c.head<3>() = nu2.cross(a1);                   // -S(a1) nu2
  c.tail<3>() = nu1.cross(a1) + nu2.cross(a2);   // -S(a1) nu1 - S(a2) nu2
  return c;
}

Mat6 m2c_matrix(const Mat6& M, const Vec6& nu) {
  const Vec3 nu1 = nu.head<3>(), nu2 = nu.tail<3>();
  const Vec3 a1 = M.topLeftCorner<3, 3>() * nu1 + M.topRightCorner<3, 3>() * nu2;
  const Vec3 a2 = M.bottomLeftCorner<3, 3>() * nu1 + M.bottomRightCorner<3, 3>() * nu2;
  Mat6 C = Mat6::Zero();
  C.topRightCorner<3, 3>() = -skew(a1);
  C.bottomLeftCorner<3, 3>() = -skew(a1);
  C.bottomRightCorner<3, 3>() = -skew(a2);
  return C;
}

}  // namespace

VehicleModel::VehicleModel(VehicleParams params) : p_(std::move(params)) {
  // document-level checks: every number finite, magnitudes positive
  require_finite(p_.g, "/environment/g");
  require_finite(p_.rho, "/environment/rho");
  if (p_.g <= 0) throw ModelError("/environment/g", "must be positive");
  if (p_.rho <= 0) throw ModelError("/environment/rho", "must be positive");
  require_finite(p_.mass, "/rigid_body/mass");
  if (p_.mass <= 0) throw ModelError("/rigid_body/mass", "must be positive (got " + std::to_string(p_.mass) + ")");
  require_finite(p_.volume, "/rigid_body/volume");
  if (p_.volume < 0) throw ModelError("/rigid_body/volume", "must not be negative");
  require_finite(p_.inertia, "/rigid_body/inertia");
  for (int i = 0; i < 3; ++i)
    if (p_.inertia(i) <= 0) throw ModelError("/rigid_body/inertia/" + std::to_string(i), "must be positive");
  require_finite(p_.products, "/rigid_body/products");
  require_finite(p_.r_g, "/rigid_body/r_g");
  require_finite(p_.r_b, "/rigid_body/r_b");
  require_nonnegative(p_.added_mass, "/added_mass");
  require_nonnegative(p_.d_lin, "/damping_linear");
  require_nonnegative(p_.d_quad, "/damping_quadratic");

  // rigid-body mass about the CG, moved to the CO: M_RB = H(r_g)^T M_CG H(r_g)
  Mat6 M_CG = Mat6::Zero();
  M_CG.topLeftCorner<3, 3>() = p_.mass * Mat3::Identity();
  Mat3 I_g;
  I_g << p_.inertia(0), -p_.products(0), -p_.products(1),
         -p_.products(0), p_.inertia(1), -p_.products(2),
         -p_.products(1), -p_.products(2), p_.inertia(2);
  M_CG.bottomRightCorner<3, 3>() = I_g;
  const Mat6 H = transform_H(p_.r_g);
  M_RB_ = H.transpose() * M_CG * H;
  M_A_ = p_.added_mass.asDiagonal();
  M_ = M_RB_ + M_A_;
  Eigen::LLT<Mat6> llt(M_);
  if (llt.info() != Eigen::Success || I_g.llt().info() != Eigen::Success)
    throw ModelError("/rigid_body/inertia", "the mass matrix M = M_RB + M_A is not positive definite (check inertia and products)");
  M_inv_ = llt.solve(Mat6::Identity());
  W_ = p_.mass * p_.g;
  B_ = p_.rho * p_.g * p_.volume;

  // thrusters and allocation matrix B (3)
  n_thr_ = static_cast<int>(p_.thrusters.size());
  if (n_thr_ < 6) throw ModelError("/thrusters", "needs at least 6 thrusters to produce all six DOFs (got " + std::to_string(n_thr_) + ")");
  if (n_thr_ > Allocation::kMaxThrusters)
    throw ModelError("/thrusters", "at most " + std::to_string(Allocation::kMaxThrusters) + " thrusters are supported");
  B_alloc_.setZero();
  f_min_.setZero();
  f_max_.setZero();
  for (int i = 0; i < n_thr_; ++i) {
    auto& t = p_.thrusters[static_cast<std::size_t>(i)];
    const std::string f = "/thrusters/" + std::to_string(i);
    require_finite(t.position, f + "/position");
    require_finite(t.direction, f + "/direction");
    require_finite(t.f_min, f + "/f_min");
    require_finite(t.f_max, f + "/f_max");
    const double norm = t.direction.norm();
    if (norm < 1e-9) throw ModelError(f + "/direction", "must be a non-zero vector");
    t.direction /= norm;
    if (t.f_max <= 0) throw ModelError(f + "/f_max", "must be positive");
    if (t.f_min > 0) throw ModelError(f + "/f_min", "must not be positive (the largest reverse thrust, e.g. -30)");
    // column i = [e_i; r_i x e_i]
    B_alloc_.block<3, 1>(0, i) = t.direction;
    B_alloc_.block<3, 1>(3, i) = t.position.cross(t.direction);
    f_min_(i) = t.f_min;
    f_max_(i) = t.f_max;
  }
  const Mat6 BBt = B_alloc_ * B_alloc_.transpose();
  Eigen::JacobiSVD<Mat6> svd(BBt);
  const auto& sv = svd.singularValues();
  if (sv(5) < 1e-9 * sv(0)) {
    static const char* names[6] = {"surge", "sway", "heave", "roll", "pitch", "yaw"};
    // name the DOF the layout cannot reach: the largest component of the weakest direction
    Vec6 weak = svd.matrixU().col(5);
    int k = 0;
    weak.cwiseAbs().maxCoeff(&k);
    throw ModelError("/thrusters", std::string("the thruster layout cannot produce all six DOFs (B B^T is singular; ") +
                                       "it cannot act in " + names[k] + ")");
  }
  // f = B^T (B B^T)^-1 tau
  B_pinv_ = B_alloc_.transpose() * BBt.inverse();
}

Mat6 VehicleModel::coriolis_rb(const Vec6& nu) const { return m2c_matrix(M_RB_, nu); }
Mat6 VehicleModel::coriolis_added(const Vec6& nu_r) const { return m2c_matrix(M_A_, nu_r); }

Vec6 VehicleModel::coriolis_forces(const Vec6& nu, const Vec6& nu_r) const {
  return m2c_times(M_RB_, nu) + m2c_times(M_A_, nu_r);
}

Vec6 VehicleModel::damping_forces(const Vec6& nu_r) const {
  // D(nu_r) nu_r = (D_lin + D_quad |nu_r|) nu_r
  return (p_.d_lin + p_.d_quad.cwiseProduct(nu_r.cwiseAbs())).cwiseProduct(nu_r);
}

Vec6 VehicleModel::restoring(const Vec6& eta) const {
  return restoring(std::sin(eta(kRoll)), std::cos(eta(kRoll)), std::sin(eta(kPitch)), std::cos(eta(kPitch)));
}

Vec6 VehicleModel::restoring(double sphi, double cphi, double sth, double cth) const {
  // Fossen's gvect(W, B, theta, phi, r_g, r_b)
  const Vec3& rg = p_.r_g;
  const Vec3& rb = p_.r_b;
  const double WB = W_ - B_;
  Vec6 g;
  g << WB * sth,
       -WB * cth * sphi,
       -WB * cth * cphi,
       -(rg(1) * W_ - rb(1) * B_) * cth * cphi + (rg(2) * W_ - rb(2) * B_) * cth * sphi,
       (rg(2) * W_ - rb(2) * B_) * sth + (rg(0) * W_ - rb(0) * B_) * cth * cphi,
       -(rg(0) * W_ - rb(0) * B_) * cth * sphi - (rg(1) * W_ - rb(1) * B_) * sth;
  return g;
}

Vec6 VehicleModel::acceleration(const Vec6& eta, const Vec6& nu, const Vec6& tau_total, const Vec3& v_c_ned) const {
  // relative velocity: nu_r = nu - [R^T v_c; 0]
  Vec6 nu_r = nu;
  if (!v_c_ned.isZero(0.0)) {
    const Mat3 R = rotation_zyx(eta(kRoll), eta(kPitch), eta(kYaw));
    nu_r.head<3>() -= R.transpose() * v_c_ned;
  }
  // (1) in Fossen's form: M nu_dot = tau - C_RB(nu) nu - C_A(nu_r) nu_r - D(nu_r) nu_r - g(eta)
  const Vec6 rhs = tau_total - coriolis_forces(nu, nu_r) - damping_forces(nu_r) - restoring(eta);
  return M_inv_ * rhs;
}

void VehicleModel::derivative(const Vec6& eta, const Vec6& nu, const Vec6& tau_total, const Vec3& v_c_ned,
                              Vec6& eta_dot, Vec6& nu_dot) const {
  const double sphi = std::sin(eta(kRoll)), cphi = std::cos(eta(kRoll));
  const double sth = std::sin(eta(kPitch)), cth = std::cos(eta(kPitch));
  const double spsi = std::sin(eta(kYaw)), cpsi = std::cos(eta(kYaw));
  // R_zyx and T_zyx (Fossen's Rzyx, Tzyx) from the same sines and cosines
  Mat3 R;
  R << cpsi * cth, -spsi * cphi + cpsi * sth * sphi, spsi * sphi + cpsi * cphi * sth,
       spsi * cth, cpsi * cphi + sphi * sth * spsi, -cpsi * sphi + sth * spsi * cphi,
       -sth, cth * sphi, cth * cphi;
  const double tth = sth / cth;
  // (2): eta_dot = J(eta) nu
  eta_dot.head<3>() = R * nu.head<3>();
  eta_dot(3) = nu(3) + sphi * tth * nu(4) + cphi * tth * nu(5);
  eta_dot(4) = cphi * nu(4) - sphi * nu(5);
  eta_dot(5) = (sphi * nu(4) + cphi * nu(5)) / cth;
  // relative velocity nu_r = nu - [R^T v_c; 0]
  Vec6 nu_r = nu;
  nu_r.head<3>() -= R.transpose() * v_c_ned;
  // restoring forces (gvect) from the same trigonometry
  const Vec6 g = restoring(sphi, cphi, sth, cth);
  // (1) in Fossen's form
  nu_dot = M_inv_ * (tau_total - coriolis_forces(nu, nu_r) - damping_forces(nu_r) - g);
}

Vec6 VehicleModel::G(const Vec6& eta, const Vec6& nu) const {
  // (6): G = M^-1(-C(nu) nu - D(nu) nu + g_paper(eta)), g_paper = -g_Fossen
  return M_inv_ * (-coriolis_forces(nu, nu) - damping_forces(nu) - restoring(eta));
}

Allocation VehicleModel::allocate(const Vec6& tau) const {
  Allocation a;
  // (3): f = B^T (B B^T)^-1 tau, then per-thruster saturation
  a.f = B_pinv_ * tau;
  for (int i = 0; i < n_thr_; ++i) {
    if (a.f(i) > f_max_(i)) {
      a.f(i) = f_max_(i);
      a.saturated |= 1u << i;
    } else if (a.f(i) < f_min_(i)) {
      a.f(i) = f_min_(i);
      a.saturated |= 1u << i;
    }
  }
  // the force the thrusters actually give
  a.tau_applied = B_alloc_ * a.f;
  return a;
}

Allocation VehicleModel::allocate_prioritised(const Vec6& tau) const {
  Vec6 hold = Vec6::Zero(), teleop = Vec6::Zero();
  hold(kZ) = tau(kZ);
  hold(kRoll) = tau(kRoll);
  hold(kPitch) = tau(kPitch);
  teleop(kX) = tau(kX);
  teleop(kY) = tau(kY);
  teleop(kYaw) = tau(kYaw);
  const Eigen::Matrix<double, Allocation::kMaxThrusters, 1> f_hold = B_pinv_ * hold;
  const Eigen::Matrix<double, Allocation::kMaxThrusters, 1> f_tel = B_pinv_ * teleop;
  // the largest share s of the teleoperated part that every thruster can still give
  double s = 1.0;
  for (int i = 0; i < n_thr_; ++i) {
    const double room_up = std::max(0.0, f_max_(i) - f_hold(i));
    const double room_down = std::min(0.0, f_min_(i) - f_hold(i));
    if (f_tel(i) > 1e-12) s = std::min(s, room_up / f_tel(i));
    else if (f_tel(i) < -1e-12) s = std::min(s, room_down / f_tel(i));
  }
  s = std::clamp(s, 0.0, 1.0);
  Allocation a;
  a.f = f_hold + s * f_tel;
  for (int i = 0; i < n_thr_; ++i) {
    // a thruster is saturated when the held modes alone overdrive it (clipped) or it bounds s
    bool clipped = false;
    if (a.f(i) > f_max_(i)) {
      a.f(i) = f_max_(i);
      clipped = true;
    } else if (a.f(i) < f_min_(i)) {
      a.f(i) = f_min_(i);
      clipped = true;
    }
    const bool bounding = s < 1.0 && (a.f(i) >= f_max_(i) - 1e-9 || a.f(i) <= f_min_(i) + 1e-9);
    if (clipped || bounding) a.saturated |= 1u << i;
  }
  a.tau_applied = B_alloc_ * a.f;
  return a;
}

}  // namespace rovlab

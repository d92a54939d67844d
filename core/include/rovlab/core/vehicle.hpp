// The vehicle: parameters as data (VehicleParams, what a vehicle document holds) and the
// immutable VehicleModel built from them once and shared read-only by every simulation.
// Equations (1)-(3) of the paper, written with Fossen's (2021) conventions.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "rovlab/core/types.hpp"

namespace rovlab {

// one thruster of the allocation (3)
struct ThrusterParams {
  std::string name;   // label, e.g. "T1"
  Vec3 position;      // r_i: position in the body frame from the CO [m]
  Vec3 direction;     // e_i: thrust direction in the body frame (normalised when built) [-]
  double f_min;       // largest reverse thrust, negative [N]
  double f_max;       // largest forward thrust [N]
};

// everything a vehicle document gives; magnitudes positive as in von Benzon et al. (2022) Table A1
struct VehicleParams {
  std::string name;                // human-readable name
  double g = 9.81;                 // gravity [m/s^2]
  double rho = 1000.0;             // water density [kg/m^3]
  double mass = 0.0;               // m [kg]
  double volume = 0.0;             // displaced volume V [m^3]; B = rho g V
  Vec3 inertia = Vec3::Zero();     // I_x, I_y, I_z about the CG [kg m^2]
  Vec3 products = Vec3::Zero();    // I_xy, I_xz, I_yz [kg m^2]
  Vec3 r_g = Vec3::Zero();         // CG in the body frame [m]
  Vec3 r_b = Vec3::Zero();         // CB in the body frame [m]
  Vec6 added_mass = Vec6::Zero();  // -X_udot ... -N_rdot, positive [kg, kg m^2]
  Vec6 d_lin = Vec6::Zero();       // -X_u ... -N_r, positive [N s/m, N m s/rad]
  Vec6 d_quad = Vec6::Zero();      // -X_u|u| ... -N_r|r|, positive [N s^2/m^2, N m s^2/rad^2]
  std::vector<ThrusterParams> thrusters;
};

// Result of the thrust allocation (3) for one generalized force.
struct Allocation {
  static constexpr int kMaxThrusters = 16;
  Eigen::Matrix<double, kMaxThrusters, 1> f;  // thruster forces after saturation [N]
  Vec6 tau_applied;                           // B f: the force the thrusters actually give [N, N m]
  unsigned saturated = 0;                     // bit i set when thruster i hit its limit
};

// Immutable vehicle model. Build once (validates), share by const reference.
class VehicleModel {
 public:
  // validates and precomputes; throws ModelError naming the offending field
  explicit VehicleModel(VehicleParams params);

  const VehicleParams& params() const { return p_; }
  const Mat6& M() const { return M_; }          // M = M_RB + M_A
  const Mat6& M_inv() const { return M_inv_; }  // M^-1
  const Mat6& M_RB() const { return M_RB_; }
  const Mat6& M_A() const { return M_A_; }
  double W() const { return W_; }  // weight m g [N]
  double B() const { return B_; }  // buoyancy rho g V [N]
  int thruster_count() const { return n_thr_; }
  // allocation matrix B (3): tau = B f; column i = [e_i; r_i x e_i]; columns past the last
  // thruster are zero, so every product is fixed-size and allocation-free
  const Eigen::Matrix<double, 6, Allocation::kMaxThrusters>& B_alloc() const { return B_alloc_; }
  // its right pseudo-inverse B^T (B B^T)^-1 (rows past the last thruster are zero)
  const Eigen::Matrix<double, Allocation::kMaxThrusters, 6>& B_pinv() const { return B_pinv_; }

  // C_RB(nu) (Fossen's m2c with M_RB)
  Mat6 coriolis_rb(const Vec6& nu) const;
  // C_A(nu_r) (Fossen's m2c with M_A)
  Mat6 coriolis_added(const Vec6& nu_r) const;
  // C(nu, nu_r) nu-product: C_RB(nu) nu + C_A(nu_r) nu_r, without forming the matrices
  Vec6 coriolis_forces(const Vec6& nu, const Vec6& nu_r) const;
  // D(nu_r) nu_r = (D_lin + D_quad |nu_r|) nu_r
  Vec6 damping_forces(const Vec6& nu_r) const;
  // Fossen's restoring vector g(eta) (gvect); the paper's "+g(eta)" is minus this
  Vec6 restoring(const Vec6& eta) const;
  // the same from sin and cos of roll (phi) and pitch (theta), for callers that have them
  Vec6 restoring(double sphi, double cphi, double sth, double cth) const;

  // nu_dot of (1) in Fossen's form: M nu_dot = tau + tau_c - C_RB nu - C_A nu_r - D nu_r - g(eta),
  // with nu_r = nu - [R^T v_c; 0] (v_c: NED current [m/s])
  Vec6 acceleration(const Vec6& eta, const Vec6& nu, const Vec6& tau_total, const Vec3& v_c_ned) const;

  // both derivatives of (1)-(2) with one evaluation of the attitude's sines and cosines:
  // eta_dot = J(eta) nu, nu_dot = acceleration(eta, nu, tau_total, v_c_ned)
  void derivative(const Vec6& eta, const Vec6& nu, const Vec6& tau_total, const Vec3& v_c_ned, Vec6& eta_dot,
                  Vec6& nu_dot) const;

  // G(eta, nu) of (6): M^-1(-C(nu) nu - D(nu) nu + g_paper(eta)), the controller's model (no current)
  Vec6 G(const Vec6& eta, const Vec6& nu) const;

  // allocation (3): f = B^+ tau, per-thruster saturation, tau_applied = B f
  Allocation allocate(const Vec6& tau) const;
  // allocation (3) with priority for the autopilot's modes: the heave, roll and pitch part of tau
  // is allocated first and the surge, sway and yaw part is scaled down (direction kept) until no
  // thruster exceeds its limit, so saturation never costs the vehicle its attitude. The scaled
  // thrusters are reported as saturated. Without saturation it equals allocate().
  Allocation allocate_prioritised(const Vec6& tau) const;

 private:
  VehicleParams p_;
  Mat6 M_RB_, M_A_, M_, M_inv_;
  double W_ = 0, B_ = 0;
  int n_thr_ = 0;
  Eigen::Matrix<double, 6, Allocation::kMaxThrusters> B_alloc_;
  Eigen::Matrix<double, Allocation::kMaxThrusters, 6> B_pinv_;
  Eigen::Matrix<double, Allocation::kMaxThrusters, 1> f_min_, f_max_;
};

}  // namespace rovlab

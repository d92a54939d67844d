// The inner digital controller of the paper, (10)-(14), on the Euler sampled-data model (4)-(9).
//
// Derivation of the base law (the first part of (10)). With the virtual velocity reference
//   nu_ref,n = J_n^-1 (eta_r_dot,n - K_p eta~_n),      eta~_n = eta_n - eta_r,n,
// the velocity error is nu~_n = nu_n - nu_ref,n (the paper's nu~). The sampled-data model (4)
// predicts nu_n+1 = nu_n + h (G_n + M^-1 tau_n). Asking for nu~_n+1 = (I - h K_v) nu~_n gives
//   nu_n+1 = nu_ref,n+1 + (I - h K_v)(nu_n - nu_ref,n), hence
//   tau_n = M ( -K_v nu~_n + (nu_ref,n+1 - nu_ref,n)/h - G_n ),
// which is (10) without the b and c terms: (1/h)(-J_n^-1 eta_r_dot,n + J_n+1^-1 eta_r_dot,n+1
// - J_n+1^-1 K_p eta~_n+1 + J_n^-1 K_p eta~_n) is exactly (nu_ref,n+1 - nu_ref,n)/h. eta_n+1 and
// J_n+1 are the one-step predictions of (5). Then (5) gives
//   eta~_n+1 = (I - h K_p) eta~_n + h J_n nu~_n,
// i.e. (18) plus a term that (17) drives to zero: both errors contract when (13)-(14) hold.
// Because tau_n carries M, the factor is (I - h K_v); (17) writes (I - h M^-1 K_v) for the analog
// gain of (15), where K_v acts as a force. We test the (I - h K_v) contraction.
//
// The printed correction -b/(2h^2) +/- sqrt((b^T b - 4 h^2 c)/6)/(2h^2) o, with b of (11) and c of
// (12), replaces (I - h K_v) nu~_n by a vector of norm^2 |(I - h K_v) nu~_n|^2 - c along o: it is
// available as an option (Correction::kPrinted); a negative discriminant is clamped to zero and
// counted. See README "Inner controller" for what it does to stability with Table 1's gains.
#pragma once

#include <cstdint>

#include "rovlab/core/types.hpp"
#include "rovlab/core/vehicle.hpp"

namespace rovlab {

struct ControllerParams {
  enum class Correction { kNone, kPrinted };
  Vec6 K_p = Vec6::Constant(1.0);   // diagonal of K_p, Table 1 [1/s]
  Vec6 K_v = Vec6::Constant(12.0);  // diagonal of K_v, Table 1 [1/s]
  double h = 0.1;                   // sampling period, Table 1 [s]
  Correction correction = Correction::kNone;
  double correction_sign = +1.0;    // the +/- of (10) when the printed correction is on
  // disturbance observer: estimates the lumped acceleration disturbance d (cable tug, current,
  // digitisation error eps_v of (8)) from the one-step prediction error and cancels it, so that
  // constant perturbations leave no steady error (the role of the adaptive part of [10]).
  bool disturbance_observer = true;
  double observer_gain = 0.3;       // gamma in (0, 2): d^_n+1 = d^_n + gamma (measured - predicted)/h
  // thrust allocation: true = VehicleModel::allocate_prioritised (attitude first), false = the
  // plain pseudo-inverse with per-thruster clipping of (3)
  bool prioritised_allocation = true;
  // reference anti-windup: the joystick-integrated references of x, y and psi never lead the
  // vehicle by more than this, so a command the thrusters cannot follow does not wind up
  double max_lead = 1.0;            // [m] in the plane
  double max_lead_psi = 30 * kDeg;  // [rad]
};

// throws ModelError naming the bound of (13)-(14) that K_p or K_v violates, or a bad h/gain
void validate_controller(const ControllerParams& p);

// The reference generator's anti-windup (ControllerParams::max_lead, max_lead_psi): the reference
// of the teleoperated modes, eta_r = (x, y [m], psi [rad]), pulled back to lead the vehicle's eta
// by at most max_lead in the plane and max_lead_psi in yaw. Simulation's reference stage and the
// identification's LinearLoop both apply it after each period.
Vec3 limit_reference_lead(const Vec3& eta_r, const Vec3& eta, double max_lead, double max_lead_psi);

// references of the inner loop at t_n and t_n+1
struct InnerReference {
  Vec6 eta_r;           // eta_r(t_n)
  Vec6 eta_r_dot;       // eta_r_dot(t_n)
  Vec6 eta_r_next;      // eta_r(t_n+1)
  Vec6 eta_r_dot_next;  // eta_r_dot(t_n+1)
};

struct ControlOutput {
  Vec6 tau;          // generalized force asked of the thrusters [N, N m]
  Vec6 nu_tilde;     // velocity error nu~_n
  Vec6 eta_tilde;    // path error eta~_n (angles wrapped)
  bool clamped_sqrt = false;  // the printed correction's discriminant was negative
};

class InnerController {
 public:
  InnerController(const VehicleModel& model, const ControllerParams& p);  // validates p

  // tau_n of (10) for the measured eta_n, nu_n and the references; updates the observer with the
  // previous step's prediction error
  ControlOutput compute(const Vec6& eta, const Vec6& nu, const InnerReference& ref);
  // what the thrusters actually applied at this step (after saturation), for the observer
  void applied(const Vec6& tau_applied);

  const ControllerParams& params() const { return p_; }
  const Vec6& disturbance_estimate() const { return d_hat_; }  // [m/s^2, rad/s^2]
  std::int64_t clamped_count() const { return clamped_; }
  void reset();

 private:
  const VehicleModel& model_;
  ControllerParams p_;
  Vec6 d_hat_ = Vec6::Zero();
  Vec6 nu_pred_ = Vec6::Zero();   // predicted nu_n+1 without the disturbance
  Vec6 G_last_ = Vec6::Zero();
  Vec6 nu_last_ = Vec6::Zero();
  bool have_pred_ = false;
  std::int64_t clamped_ = 0;
};

}  // namespace rovlab

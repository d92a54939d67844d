// The inner digital controller (10)-(14); derivation in controller.hpp.
#include "rovlab/core/controller.hpp"

#include <cmath>
#include <sstream>

#include "rovlab/core/kinematics.hpp"

namespace rovlab {
namespace {

// eta_a - eta_b with the three angles wrapped to (-pi, pi]
Vec6 pose_difference(const Vec6& a, const Vec6& b) {
  Vec6 d = a - b;
  for (int i = 3; i < 6; ++i) d(i) = wrap_angle(d(i));
  return d;
}

std::string fmt(double v) {
  std::ostringstream os;
  os << v;
  return os.str();
}

}  // namespace

void validate_controller(const ControllerParams& p) {
  if (!std::isfinite(p.h) || p.h <= 0) throw ModelError("/controller/h", "must be a positive number of seconds");
  const double bound = 2.0 / p.h;
  for (int i = 0; i < 6; ++i) {
    const std::string idx = std::to_string(i);
    if (!std::isfinite(p.K_p(i))) throw ModelError("/controller/K_p/" + idx, "must be a finite number");
    if (!std::isfinite(p.K_v(i))) throw ModelError("/controller/K_v/" + idx, "must be a finite number");
    // (13): 2/h I > K_p >= 0
    if (p.K_p(i) < 0 || p.K_p(i) >= bound)
      throw ModelError("/controller/K_p/" + idx, "= " + fmt(p.K_p(i)) + " violates (13): 0 <= K_p < 2/h = " + fmt(bound));
    // (14): 2/h I > K_v >= 0
    if (p.K_v(i) < 0 || p.K_v(i) >= bound)
      throw ModelError("/controller/K_v/" + idx, "= " + fmt(p.K_v(i)) + " violates (14): 0 <= K_v < 2/h = " + fmt(bound));
  }
  if (p.disturbance_observer && !(p.observer_gain > 0 && p.observer_gain < 2))
    throw ModelError("/controller/observer_gain", "must lie in (0, 2) for the observer to converge");
  if (!std::isfinite(p.max_lead) || p.max_lead <= 0)
    throw ModelError("/controller/max_lead", "must be a positive distance [m]");
  if (!std::isfinite(p.max_lead_psi) || p.max_lead_psi <= 0)
    throw ModelError("/controller/max_lead_psi_deg", "must be a positive angle [deg]");
  if (p.correction_sign != 1.0 && p.correction_sign != -1.0)
    throw ModelError("/controller/correction_sign", "must be +1 or -1 (the +/- of (10))");
}

InnerController::InnerController(const VehicleModel& model, const ControllerParams& p) : model_(model), p_(p) {
  validate_controller(p_);
}

void InnerController::reset() {
  d_hat_.setZero();
  have_pred_ = false;
  clamped_ = 0;
}

Vec3 limit_reference_lead(const Vec3& eta_r, const Vec3& eta, double max_lead, double max_lead_psi) {
  Vec3 out = eta_r;
  const double lx = eta_r(0) - eta(0), ly = eta_r(1) - eta(1);
  const double n = std::sqrt(lx * lx + ly * ly);
  if (n > max_lead) {
    out(0) = eta(0) + lx * max_lead / n;
    out(1) = eta(1) + ly * max_lead / n;
  }
  const double lead_psi = eta_r(2) - eta(2);
  if (std::abs(lead_psi) > max_lead_psi) out(2) = eta(2) + std::copysign(max_lead_psi, lead_psi);
  return out;
}

ControlOutput InnerController::compute(const Vec6& eta, const Vec6& nu, const InnerReference& ref) {
  const double h = p_.h;
  ControlOutput out;

  // observer: the lumped disturbance is what the sampled-data model (4) failed to predict
  if (p_.disturbance_observer && have_pred_) {
    const Vec6 d_measured = (nu - nu_pred_) / h;
    d_hat_ += p_.observer_gain * (d_measured - d_hat_);
  }

  // path and velocity errors at t_n: eta~ = eta - eta_r, nu~ = nu - nu_ref (10)
  const Mat6 J_n = kinematics_J(eta);
  const Mat6 Jinv_n = kinematics_J_inverse(eta);
  out.eta_tilde = pose_difference(eta, ref.eta_r);
  const Vec6 nu_ref = Jinv_n * (ref.eta_r_dot - p_.K_p.cwiseProduct(out.eta_tilde));
  out.nu_tilde = nu - nu_ref;

  // one-step prediction of the pose (5), and the virtual reference at t_n+1
  const Vec6 eta_next = eta + h * (J_n * nu);
  const Vec6 eta_tilde_next = pose_difference(eta_next, ref.eta_r_next);
  const Vec6 nu_ref_next = kinematics_J_inverse(eta_next) * (ref.eta_r_dot_next - p_.K_p.cwiseProduct(eta_tilde_next));

  // G_n of (6)
  const Vec6 G_n = model_.G(eta, nu);

  // base law: nu~_n+1 = (I - h K_v) nu~_n on the model (4)
  Vec6 a = -p_.K_v.cwiseProduct(out.nu_tilde) + (nu_ref_next - nu_ref) / h - G_n;
  if (p_.disturbance_observer) a -= d_hat_;

  if (p_.correction == ControllerParams::Correction::kPrinted) {
    // (11): b = 2h (I - h K_v) nu~
    const Vec6 b = 2.0 * h * (Vec6::Ones() - h * p_.K_v).cwiseProduct(out.nu_tilde);
    // (12) as printed: q = J nu~ + eta_r_dot, dr = eta_r,n - eta_r,n+1
    const Vec6 q = J_n * out.nu_tilde + ref.eta_r_dot;
    const Vec6 dr = pose_difference(ref.eta_r, ref.eta_r_next);
    const Vec6 contracted = (Vec6::Ones() - h * p_.K_p).cwiseProduct(out.eta_tilde);
    const double c = h * h * q.squaredNorm() + h * q.dot(dr) + dr.squaredNorm() + 2.0 * contracted.dot(h * q + dr);
    // guarded square root: a negative discriminant is clamped to zero and counted
    double disc = (b.squaredNorm() - 4.0 * h * h * c) / 6.0;
    if (disc < 0.0) {
      disc = 0.0;
      out.clamped_sqrt = true;
      ++clamped_;
    }
    a += -b / (2.0 * h * h) + Vec6::Constant(p_.correction_sign * std::sqrt(disc) / (2.0 * h * h));
  }

  // (10): tau_n = M (...)
  out.tau = model_.M() * a;
  G_last_ = G_n;
  nu_last_ = nu;
  return out;
}

void InnerController::applied(const Vec6& tau_applied) {
  // the model's prediction of nu_n+1 without disturbance, for the observer at the next step
  nu_pred_ = nu_last_ + p_.h * (G_last_ + model_.M_inv() * tau_applied);
  have_pred_ = true;
}

}  // namespace rovlab

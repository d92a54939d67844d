// The controlled-ROV error model (15)-(20); see error_model.hpp.
#include "rovlab/core/error_model.hpp"

namespace rovlab {

ControlledRovModel::ControlledRovModel(const Mat6& M_inv, const ControllerParams& p, Form form)
    : M_inv_(M_inv), p_(p), form_(form) {
  validate_controller(p_);
}

ErrorState ControlledRovModel::step(const ErrorState& s, const Mat6& J, const Vec6& tau_c, const Vec6& nu_c_body) const {
  const double h = p_.h;
  ErrorState n;
  if (form_ == Form::kPrinted) {
    // (17) with (19): nu~+ = (I - h M^-1 K_v) nu~ + h M^-1 (-J^T eta~ + tau_c)
    n.nu_tilde = s.nu_tilde - h * (M_inv_ * (p_.K_v.cwiseProduct(s.nu_tilde))) +
                 h * (M_inv_ * (-J.transpose() * s.eta_tilde + tau_c));
  } else {
    // the digital law (10): nu~+ = (I - h K_v) nu~ + h M^-1 tau_c
    n.nu_tilde = velocity_factor().cwiseProduct(s.nu_tilde) + h * (M_inv_ * tau_c);
  }
  // (18) with (20): eta~+ = (I - h K_p) eta~ + h J nu~ + h J nu_c
  n.eta_tilde = path_factor().cwiseProduct(s.eta_tilde) + h * (J * (s.nu_tilde + nu_c_body));
  return n;
}

Vec6 ControlledRovModel::velocity_factor() const {
  if (form_ == Form::kPrinted) return Vec6::Ones() - p_.h * M_inv_.diagonal().cwiseProduct(p_.K_v);
  return Vec6::Ones() - p_.h * p_.K_v;
}
Vec6 ControlledRovModel::path_factor() const { return Vec6::Ones() - p_.h * p_.K_p; }

double ControlledRovModel::path_step(int dof, double eta, double eta_r, double eta_r_next) const {
  // eta~+ = (1 - h K_p) eta~: the pose follows its reference with the contraction of (18)
  return eta_r_next + (1.0 - p_.h * p_.K_p(dof)) * (eta - eta_r);
}

}  // namespace rovlab

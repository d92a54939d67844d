// The controlled-ROV error model (15)-(20): a fast linear plant for identification and analysis.
// Two forms:
//  - kDigitalLaw (default), the error dynamics that the digital law (10) as implemented produces
//    (see controller.hpp):
//      nu~_n+1  = (I - h K_v) nu~_n + h M^-1 tau_c,n
//      eta~_n+1 = (I - h K_p) eta~_n + h J_n nu~_n + h J_n nu_c,n            (18), (20)
//  - kPrinted, (17) and (19) as the paper prints them, from the analog model (15):
//      nu~_n+1  = (I - h M^-1 K_v) nu~_n + h M^-1 (-J_n^T eta~_n + tau_c,n)  (17), (19)
//      eta~_n+1 as above.
// The bounded digitisation terms F_v, F_eta are left out. J is held constant over a step
// (high-quality attitude autopilots, §2.4).
#pragma once

#include "rovlab/core/controller.hpp"
#include "rovlab/core/types.hpp"

namespace rovlab {

struct ErrorState {
  Vec6 nu_tilde = Vec6::Zero();   // velocity error [m/s, rad/s]
  Vec6 eta_tilde = Vec6::Zero();  // path error [m, rad]
};

class ControlledRovModel {
 public:
  enum class Form { kDigitalLaw, kPrinted };
  // M^-1 from the vehicle; gains from the controller parameters
  ControlledRovModel(const Mat6& M_inv, const ControllerParams& p, Form form = Form::kDigitalLaw);

  // one step of (17)-(18) with the perturbation samples; J = J(eta_n)
  ErrorState step(const ErrorState& s, const Mat6& J, const Vec6& tau_c, const Vec6& nu_c_body) const;

  // per-step contraction of nu~: diag(I - h K_v) (digital law) or the diagonal of I - h M^-1 K_v
  Vec6 velocity_factor() const;
  // per-step contraction of eta~ (18): diag(I - h K_p)
  Vec6 path_factor() const;

  // the teleoperated-mode position plant used by identification: eta_n+1 = eta_r,n+1 +
  // (1 - h K_p)(eta_n - eta_r,n) per mode (the error dynamics with nu~ already contracted)
  double path_step(int dof, double eta, double eta_r, double eta_r_next) const;

 private:
  Mat6 M_inv_;
  ControllerParams p_;
  Form form_;
};

}  // namespace rovlab

// The outer loop: delayed perception, the PID-like model operator and the external operator.
#include "rovlab/core/operator.hpp"

#include <algorithm>
#include <cmath>
#include <string>

namespace rovlab {

StateHistory::StateHistory(double dt, std::size_t capacity)
    : dt_(dt), eta_(std::max<std::size_t>(capacity, 2)), eta_dot_(std::max<std::size_t>(capacity, 2)) {}

void StateHistory::push(const Vec6& eta, const Vec6& eta_dot) {
  const auto i = static_cast<std::size_t>(count_ % std::int64_t(eta_.size()));
  eta_[i] = eta;
  eta_dot_[i] = eta_dot;
  ++count_;
}

void StateHistory::at(double t, Vec6& eta, Vec6& eta_dot) const {
  if (count_ == 0) {
    eta.setZero();
    eta_dot.setZero();
    return;
  }
  const auto cap = std::int64_t(eta_.size());
  const double oldest = double(std::max<std::int64_t>(0, count_ - cap));
  const double newest = double(count_ - 1);
  double x = std::clamp(t / dt_, oldest, newest);
  // exact to the sample: a delay that is a whole number of samples reads that sample
  const double r = std::round(x);
  if (std::abs(x - r) < 1e-9) x = r;
  const auto i = static_cast<std::int64_t>(std::floor(x));
  const double w = x - double(i);
  const auto a = static_cast<std::size_t>(i % cap);
  if (w == 0.0 || i + 1 > count_ - 1) {
    eta = eta_[a];
    eta_dot = eta_dot_[a];
    return;
  }
  const auto b = static_cast<std::size_t>((i + 1) % cap);
  // fractional delay: linear interpolation (angles are continuous, not wrapped, in the history)
  eta = eta_[a] + w * (eta_[b] - eta_[a]);
  eta_dot = eta_dot_[a] + w * (eta_dot_[b] - eta_dot_[a]);
}

PerceivedError perceived_error(Camera camera, const IntendedPath& path, const StateHistory& history, double t,
                               double t_seen, double t_hat) {
  // the intended mark delayed by T^, the pose seen T ago (Fig. 3)
  return perceived_error(camera, path.at(t - t_hat), history, t - t_seen);
}

PerceivedError perceived_error(Camera camera, const PathPoint& intended, const StateHistory& history,
                               double t_seen_at) {
  Vec6 eta, eta_dot;
  history.at(t_seen_at, eta, eta_dot);
  const double dx = intended.pose(0) - eta(kX);
  const double dy = intended.pose(1) - eta(kY);
  const double dpsi = wrap_angle(intended.pose(2) - eta(kYaw));
  const double dxd = intended.rate(0) - eta_dot(kX);
  const double dyd = intended.rate(1) - eta_dot(kY);
  const double dpsid = intended.rate(2) - eta_dot(kYaw);
  PerceivedError pe;
  if (camera == Camera::kExternal) {
    // earth axes
    pe.e = Vec3(dx, dy, dpsi / kDeg);
    pe.e_dot = Vec3(dxd, dyd, dpsid / kDeg);
  } else {
    // body axes of the seen pose: e_b = R(psi)^T d, e_b_dot = R^T d_dot + (d/dt R^T) d
    const double c = std::cos(eta(kYaw)), s = std::sin(eta(kYaw)), r = eta_dot(kYaw);
    pe.e = Vec3(c * dx + s * dy, -s * dx + c * dy, dpsi / kDeg);
    pe.e_dot = Vec3(c * dxd + s * dyd + r * (-s * dx + c * dy), -s * dxd + c * dyd + r * (-c * dx - s * dy),
                    dpsid / kDeg);
  }
  return pe;
}

Vec3 feedforward_deflection(Camera camera, const IntendedPath& path, double t, const Vec3& gamma) {
  return feedforward_deflection(camera, path.at(t), gamma);
}

Vec3 feedforward_deflection(Camera camera, const PathPoint& p, const Vec3& gamma) {
  Vec3 rate(p.rate(0), p.rate(1), p.rate(2) / kDeg);
  if (camera == Camera::kInboard) {
    // intended body rates: rotate by the intended heading
    const double c = std::cos(p.pose(2)), s = std::sin(p.pose(2));
    rate.head<2>() = Eigen::Vector2d(c * p.rate(0) + s * p.rate(1), -s * p.rate(0) + c * p.rate(1));
  }
  Vec3 delta;
  for (int i = 0; i < 3; ++i) delta(i) = gamma(i) != 0.0 ? rate(i) / gamma(i) : 0.0;
  return delta;
}

Vec3 commanded_rates(const Vec3& delta_deg, const Vec3& gamma) {
  Vec3 r = gamma.cwiseProduct(delta_deg);
  r(2) *= kDeg;  // (deg/s) -> rad/s
  return r;
}

Vec3 operator_law(const ModelOperatorParams& p, Camera camera, const IntendedPath& path, double t,
                  const PerceivedError& pe, const Vec3& integral, double ff_lead) {
  // the cruise the operator reproduces is the intended one as he places it, delayed by T^ (Fig. 3)
  const double T_hat = p.T_hat_d + p.T_hat_dh;
  return operator_law(p, pe, integral,
                      p.feedforward ? feedforward_deflection(camera, path, t - T_hat + ff_lead, p.gamma) : Vec3::Zero());
}

Vec3 operator_law(const ModelOperatorParams& p, const PerceivedError& pe, const Vec3& integral,
                  const Vec3& feedforward) {
  // PID on the perceived error
  Vec3 delta = p.K_P.cwiseProduct(pe.e) + p.K_I.cwiseProduct(integral) + p.K_D.cwiseProduct(pe.e_dot);
  if (p.feedforward) delta += p.feedforward_gain * feedforward;
  return delta;
}

void validate_operator(const ModelOperatorParams& p) {
  auto vec = [](const Vec3& v, const std::string& field, bool nonneg) {
    for (int i = 0; i < 3; ++i) {
      if (!std::isfinite(v(i))) throw ModelError(field + "/" + std::to_string(i), "must be a finite number");
      if (nonneg && v(i) < 0) throw ModelError(field + "/" + std::to_string(i), "must not be negative");
    }
  };
  vec(p.K_P, "/operator/K_P", true);
  vec(p.K_I, "/operator/K_I", false);
  vec(p.K_D, "/operator/K_D", false);
  // A gain past these saturates the joystick (delta_max, some tens of degrees) on errors of
  // millimetres: a bang-bang operator, not a PID one, and no longer the paper's model. K_P must
  // not be negative (it would steer away from the path); K_I and K_D may (Table 1 has K_D_psi < 0).
  auto bounded = [](const Vec3& v, const std::string& field, double limit) {
    for (int i = 0; i < 3; ++i)
      if (std::abs(v(i)) > limit)
        throw ModelError(field + "/" + std::to_string(i),
                         "must lie within +/-" + std::to_string(int(limit)) +
                             " (a larger gain saturates the joystick on millimetre errors)");
  };
  bounded(p.K_P, "/operator/K_P", kMaxOperatorGain);
  bounded(p.K_I, "/operator/K_I", kMaxOperatorGain);
  bounded(p.K_D, "/operator/K_D", kMaxOperatorGain);
  vec(p.gamma, "/operator/gamma", true);
  auto delay = [](double v, const char* field) {
    if (!std::isfinite(v) || v < 0 || v > 10)
      throw ModelError(field, "must be a delay between 0 and 10 s");
  };
  delay(p.T_dh, "/operator/T_dh");
  delay(p.T_hat_d, "/operator/T_hat_d");
  delay(p.T_hat_dh, "/operator/T_hat_dh");
  if (!std::isfinite(p.feedforward_gain) || p.feedforward_gain < 0 || p.feedforward_gain > 2)
    throw ModelError("/operator/feedforward_gain", "must lie in [0, 2]");
  if (!std::isfinite(p.delta_max) || p.delta_max <= 0)
    throw ModelError("/operator/delta_max", "must be a positive deflection [deg]");
  if (!std::isfinite(p.remnant_std) || p.remnant_std < 0)
    throw ModelError("/operator/remnant_std", "must be a non-negative deflection [deg]");
  if (!std::isfinite(p.remnant_time_constant) || p.remnant_time_constant <= 0)
    throw ModelError("/operator/remnant_time_constant", "must be positive [s]");
}

ModelOperator::ModelOperator(const ModelOperatorParams& p, double h) : p_(p), h_(h), rng_(p.remnant_seed) {
  validate_operator(p_);
}

void ModelOperator::reset() {
  integral_.setZero();
  remnant_.setZero();
  rng_ = Rng(p_.remnant_seed);
}

Vec3 ModelOperator::deflection(const OperatorContext& ctx) {
  // perceived error with T = T_d + T_dh and the prediction T^ = T^_d + T^_dh (Fig. 3)
  const double T = ctx.video_delay + p_.T_dh;
  const double T_hat = p_.T_hat_d + p_.T_hat_dh;
  const PerceivedError pe = perceived_error(ctx.camera, *ctx.path, *ctx.history, ctx.t, T, T_hat);
  integral_ += h_ * pe.e;
  Vec3 delta = operator_law(p_, ctx.camera, *ctx.path, ctx.t, pe, integral_);
  // remnant: first-order Gauss-Markov noise, exact discretisation over h
  if (p_.remnant_std > 0) {
    const double a = std::exp(-h_ / p_.remnant_time_constant);
    for (int i = 0; i < 3; ++i) remnant_(i) = a * remnant_(i) + p_.remnant_std * std::sqrt(1 - a * a) * rng_.normal();
    delta += remnant_;
  }
  // the joystick's travel
  return delta.cwiseMax(-p_.delta_max).cwiseMin(p_.delta_max);
}

void ExternalOperator::set_axes(const Vec3& axes) {
  for (int i = 0; i < 3; ++i) axes_(i) = std::isfinite(axes(i)) ? std::clamp(axes(i), -1.0, 1.0) : 0.0;
}

Vec3 ExternalOperator::deflection(const OperatorContext&) { return delta_max_ * axes_; }

}  // namespace rovlab

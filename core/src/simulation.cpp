// The nested-loop simulation; see simulation.hpp.
#include "rovlab/core/simulation.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "rovlab/core/kinematics.hpp"

namespace rovlab {
namespace {

void require(bool ok, const std::string& field, const std::string& reason) {
  if (!ok) throw ModelError(field, reason);
}

void validate_gauss_markov(const GaussMarkovParams& g, const std::string& field) {
  require(std::isfinite(g.sigma) && g.sigma >= 0, field + "/sigma", "must be a non-negative standard deviation");
  require(std::isfinite(g.time_constant) && g.time_constant > 0, field + "/time_constant", "must be positive [s]");
}

// history long enough for the video delay plus the largest reaction delay an operator may have
std::size_t history_capacity(const Scenario& s) {
  return static_cast<std::size_t>(std::ceil((s.video_delay + 10.0) / s.controller.h)) + 16;
}

Vec6 initial_pose(const Scenario& s) {
  if (s.eta0) return *s.eta0;
  Vec6 eta = Vec6::Zero();
  if (s.path && !s.path->samples().empty()) {
    const PathPoint p = s.path->at(0.0);
    eta << p.pose(0), p.pose(1), s.path->depth(), 0.0, 0.0, p.pose(2);
  }
  return eta;
}

}  // namespace

void validate_scenario(const Scenario& s) {
  require(s.vehicle != nullptr, "/vehicle", "is required (a preset name or a vehicle document)");
  validate_controller(s.controller);
  require(s.substeps >= 1 && s.substeps <= 100, "/controller/substeps", "must be an integer from 1 to 100");
  require(std::isfinite(s.video_delay) && s.video_delay >= 0 && s.video_delay <= 10, "/video_delay",
          "must be a delay between 0 and 10 s");
  require(std::isfinite(s.duration) && s.duration >= s.controller.h && s.duration / s.controller.h <= kMaxTicks,
          "/duration", "must be between one control period and 100000 control periods (10000 s at h = 0.1 s)");
  require(s.controller.h >= 0.005, "/controller/h", "must be at least 0.005 s");
  if (s.mission == MissionKind::kOpenLoop) {
    double last = -1;
    for (std::size_t i = 0; i < s.open_loop.size(); ++i) {
      const auto& st = s.open_loop[i];
      const std::string f = "/mission/schedule/" + std::to_string(i);
      require(std::isfinite(st.t) && st.t >= 0, f + "/t", "must be a non-negative time [s]");
      require(st.t > last, f + "/t", "must be later than the previous step");
      require(st.tau.allFinite(), f + "/tau", "must be six finite numbers [N, N m]");
      last = st.t;
    }
  } else {
    require(s.path != nullptr && !s.path->samples().empty(), "/mission", "has no intended path");
    require(std::isfinite(s.reach_radius) && s.reach_radius > 0, "/mission/reach_radius", "must be positive [m]");
  }
  if (s.mission == MissionKind::kMultisine) {
    require(s.multisine != nullptr, "/mission", "has no multisine forcing (design_multisine)");
    const MultisineParams& mp = s.multisine->p;
    const double h = s.controller.h;
    // the disturbance is sampled once per control period and the analysis takes whole periods
    // of ticks: the period and the window's start must fall on ticks, the band below h's Nyquist
    auto on_ticks = [h](double t) { return std::abs(t / h - std::round(t / h)) < 1e-6 * std::max(1.0, t / h); };
    require(on_ticks(mp.measurement_time), "/mission/measurement_time",
            "must be a whole number of control periods h = " + std::to_string(h) + " s");
    require(on_ticks(mp.run_in), "/mission/run_in",
            "must be a whole number of control periods h = " + std::to_string(h) + " s");
    require(mp.band_hz < 0.5 / h, "/mission/band_hz",
            "must be below the Nyquist frequency of the control period, " + std::to_string(0.5 / h) + " Hz");
    require(s.duration >= s.multisine->duration() - 1e-9, "/duration",
            "must cover the multisine's run-in and measured periods, run_in + periods * measurement_time = " +
                std::to_string(s.multisine->duration()) + " s");
  }
  validate_operator(s.model_operator);
  require(s.disturbances.current.constant_ned.allFinite(), "/disturbances/current/constant_ned",
          "must be three finite numbers [m/s]");
  validate_gauss_markov(s.disturbances.current.random, "/disturbances/current");
  require(std::isfinite(s.disturbances.current.vertical_ratio) && s.disturbances.current.vertical_ratio >= 0,
          "/disturbances/current/vertical_ratio", "must be non-negative");
  require(s.disturbances.cable.constant_body.allFinite(), "/disturbances/cable/constant_body",
          "must be six finite numbers [N, N m]");
  validate_gauss_markov(s.disturbances.cable.random, "/disturbances/cable");
  require(std::isfinite(s.disturbances.cable.moment_ratio) && s.disturbances.cable.moment_ratio >= 0,
          "/disturbances/cable/moment_ratio", "must be non-negative [m]");
  if (s.eta0) {
    require(s.eta0->allFinite(), "/initial/eta", "must be finite");
    require(std::abs((*s.eta0)(kPitch)) < kMaxPitch, "/initial/eta/theta_deg", "must be within +/-89 deg");
  }
  require(s.nu0.allFinite(), "/initial/nu", "must be finite");
}

Simulation::Simulation(const Scenario& s, Operator* op)
    : s_(s),
      op_(op),
      controller_((validate_scenario(s), *s.vehicle), s.controller),
      disturbances_(s.disturbances, s.controller.h),
      history_(s.controller.h, history_capacity(s)) {
  total_ticks_ = static_cast<std::int64_t>(std::llround(s_.duration / s_.controller.h));
  record_.reserve(static_cast<std::size_t>(total_ticks_) + 1);
  substeps_.reserve(static_cast<std::size_t>(s_.substeps) + 1);
  reset(op);
}

void Simulation::reset(Operator* op) {
  op_ = op;
  controller_.reset();
  disturbances_.restart();
  history_.clear();
  tick_ = 0;
  eta_ = initial_pose(s_);
  nu_ = s_.nu0;
  eta_r_ = eta_;
  eta_r_hold_ = eta_;
  next_mark_ = 0;
  failed_ = false;
  error_.clear();
  record_.clear();
  substeps_.clear();
  sum_sq_error_.setZero();
  saturated_time_ = 0;
  thruster_saturated_time_.assign(static_cast<std::size_t>(s_.vehicle->thruster_count()), 0.0);
  if (op_) op_->reset();
}

void Simulation::replay_disturbances(std::vector<DisturbanceSample> recorded) {
  disturbances_ = Disturbances(std::move(recorded));
  replaying_ = true;
}

Vec6 Simulation::forcing_body(double t) const {
  // earth-frame (F_x, F_y) into the body by the yaw (the autopilot holds the vehicle level), the
  // yaw moment as it is
  const Vec3 f = multisine_disturbance(*s_.multisine, t);
  const double c = std::cos(eta_(kYaw)), sn = std::sin(eta_(kYaw));
  Vec6 tau = Vec6::Zero();
  tau(kX) = c * f(0) + sn * f(1);
  tau(kY) = -sn * f(0) + c * f(1);
  tau(kYaw) = f(2);
  return tau;
}

void Simulation::plant_rk4(const Vec6& tau_total, const Vec3& v_c, double dt) {
  const VehicleModel& m = *s_.vehicle;
  // (1)-(2): eta_dot = J(eta) nu, nu_dot from Fossen's form
  auto f = [&](const Vec6& eta, const Vec6& nu, Vec6& deta, Vec6& dnu) { m.derivative(eta, nu, tau_total, v_c, deta, dnu); };
  Vec6 k1e, k1n, k2e, k2n, k3e, k3n, k4e, k4n;
  f(eta_, nu_, k1e, k1n);
  f(eta_ + 0.5 * dt * k1e, nu_ + 0.5 * dt * k1n, k2e, k2n);
  f(eta_ + 0.5 * dt * k2e, nu_ + 0.5 * dt * k2n, k3e, k3n);
  f(eta_ + dt * k3e, nu_ + dt * k3n, k4e, k4n);
  eta_ += dt / 6.0 * (k1e + 2.0 * k2e + 2.0 * k3e + k4e);
  nu_ += dt / 6.0 * (k1n + 2.0 * k2n + 2.0 * k3n + k4n);
}

// ---- the step's stages ------------------------------------------------------------------------

void Simulation::check_state(double t) {
  // kinematics: refuse singular or non-finite states instead of producing NaN
  if (!eta_.allFinite() || !nu_.allFinite()) {
    fail("the vehicle state is not finite (the integration diverged)");
    throw SimulationError(t, error_);
  }
  if (std::abs(eta_(kPitch)) >= kMaxPitch) {
    fail("pitch angle theta = " + std::to_string(eta_(kPitch) / kDeg) +
         " deg is too close to +/-90 deg, where the Euler-angle kinematics T_zyx are singular");
    throw SimulationError(t, error_);
  }
}

void Simulation::open_loop_forces(Sample& smp) const {
  // open loop: the schedule drives the plant directly (or through the thrusters)
  smp.tau = open_loop_tau(s_.open_loop, smp.t);
  if (s_.open_loop_through_thrusters) {
    const Allocation a = s_.vehicle->allocate(smp.tau);
    smp.tau_applied = a.tau_applied;
    for (int i = 0; i < Allocation::kMaxThrusters; ++i) smp.f[static_cast<std::size_t>(i)] = a.f(i);
    smp.saturated = a.saturated;
  } else {
    smp.tau_applied = smp.tau;
  }
  smp.eta_r = eta_;
}

Vec6 Simulation::operate(Sample& smp) {
  // operator: joystick deflection from what the camera shows
  OperatorContext ctx;
  ctx.t = smp.t;
  ctx.tick = tick_;
  ctx.camera = s_.camera;
  ctx.video_delay = s_.video_delay;
  ctx.path = s_.path.get();
  ctx.history = &history_;
  smp.delta = op_ ? op_->deflection(ctx) : Vec3::Zero();
  smp.command = commanded_rates(smp.delta, s_.model_operator.gamma);

  // joystick -> inner-loop references: body rates (inboard) or earth-frame rates (external)
  Vec6 rates = Vec6::Zero();
  rates(kX) = smp.command(0);
  rates(kY) = smp.command(1);
  rates(kYaw) = smp.command(2);
  Vec6 eta_r_dot;
  if (s_.camera == Camera::kInboard) {
    smp.nu_r = rates;
    eta_r_dot = kinematics_J(eta_r_) * smp.nu_r;
  } else {
    eta_r_dot = rates;
    smp.nu_r = kinematics_J_inverse(eta_r_) * eta_r_dot;
  }
  smp.eta_r = eta_r_;
  return eta_r_dot;
}

void Simulation::control(const Vec6& eta_r_dot, Sample& smp) {
  const double h = s_.controller.h;
  // inner digital controller (10); the joystick is held over the period
  InnerReference ref{eta_r_, eta_r_dot, eta_r_ + h * eta_r_dot, eta_r_dot};
  const ControlOutput out = controller_.compute(eta_, nu_, ref);
  // allocation (3) with saturation
  const Allocation a = s_.controller.prioritised_allocation ? s_.vehicle->allocate_prioritised(out.tau)
                                                            : s_.vehicle->allocate(out.tau);
  controller_.applied(a.tau_applied);
  smp.tau = out.tau;
  smp.tau_applied = a.tau_applied;
  for (int i = 0; i < Allocation::kMaxThrusters; ++i) smp.f[static_cast<std::size_t>(i)] = a.f(i);
  smp.saturated = a.saturated;
}

void Simulation::judge(Sample& smp) {
  const PathPoint intended = s_.path->at(smp.t);
  smp.eta_hr = intended.pose;
  // marks reached in order
  if (s_.mission == MissionKind::kMarks && next_mark_ < int(s_.marks.size())) {
    const Mark& mk = s_.marks[static_cast<std::size_t>(next_mark_)];
    if (std::hypot(eta_(kX) - mk.x, eta_(kY) - mk.y) <= s_.reach_radius) ++next_mark_;
  }
}

void Simulation::integrate(const Vec6& tau_total, const Vec3& v_c, double t) {
  // truth plant: RK4 sub-steps with tau and the perturbations held over the period
  const double dt = s_.controller.h / s_.substeps;
  substeps_.clear();
  for (int k = 0; k < s_.substeps; ++k) {
    plant_rk4(tau_total, v_c, dt);
    substeps_.push_back({t + dt * (k + 1), eta_});
  }
}

void Simulation::advance_reference(const Vec6& eta_r_dot) {
  // reference integration (the digital reference generator), held modes untouched
  eta_r_ += s_.controller.h * eta_r_dot;
  eta_r_(kZ) = eta_r_hold_(kZ);
  eta_r_(kRoll) = eta_r_hold_(kRoll);
  eta_r_(kPitch) = eta_r_hold_(kPitch);
  // anti-windup: the reference may lead the vehicle by at most max_lead and max_lead_psi
  const Vec3 r = limit_reference_lead(Vec3(eta_r_(kX), eta_r_(kY), eta_r_(kYaw)), Vec3(eta_(kX), eta_(kY), eta_(kYaw)),
                                      s_.controller.max_lead, s_.controller.max_lead_psi);
  eta_r_(kX) = r(0);
  eta_r_(kY) = r(1);
  eta_r_(kYaw) = r(2);
}

// ---- the step: a short driver of the stages -----------------------------------------------------

bool Simulation::step() {
  if (finished()) return false;
  const double t = time();
  check_state(t);
  // sensing: what the delayed video will show, and this tick's perturbations
  history_.push(eta_, kinematics_J(eta_) * nu_);
  DisturbanceSample dist = disturbances_.at_tick(tick_);
  if (s_.mission == MissionKind::kMultisine && !replaying_) dist.tau_c += forcing_body(t);

  Sample smp;
  smp.t = t;
  smp.eta = eta_;
  smp.nu = nu_;
  smp.v_c = dist.v_c_ned;
  smp.tau_c = dist.tau_c;
  Vec6 eta_r_dot = Vec6::Zero();
  if (s_.mission == MissionKind::kOpenLoop) {
    open_loop_forces(smp);
  } else {
    eta_r_dot = operate(smp);  // operator -> joystick -> references
    control(eta_r_dot, smp);   // inner controller (10) -> allocation (3)
    judge(smp);                // the intended path and the marks reached
  }
  smp.marks_reached = next_mark_;
  record_.push_back(smp);
  // the summary's sums, in record order (the same sums a scan of the record gives)
  if (s_.mission != MissionKind::kOpenLoop) {
    const double ex = smp.eta(kX) - smp.eta_hr(0);
    const double ey = smp.eta(kY) - smp.eta_hr(1);
    const double epsi = wrap_angle(smp.eta(kYaw) - smp.eta_hr(2)) / kDeg;
    sum_sq_error_ += Vec3(ex * ex, ey * ey, epsi * epsi);
  }
  if (smp.saturated) saturated_time_ += s_.controller.h;
  for (std::size_t i = 0; i < thruster_saturated_time_.size(); ++i)
    if (smp.saturated & (1u << i)) thruster_saturated_time_[i] += s_.controller.h;

  integrate(smp.tau_applied + dist.tau_c, dist.v_c_ned, t);  // truth plant (1)-(2)
  if (s_.mission != MissionKind::kOpenLoop) advance_reference(eta_r_dot);
  ++tick_;
  if (!eta_.allFinite() || !nu_.allFinite()) {
    fail("the vehicle state is not finite (the integration diverged)");
    throw SimulationError(time(), error_);
  }
  return !finished();
}

void Simulation::fail(const std::string& reason) {
  failed_ = true;
  error_ = reason;
}

void Simulation::forget_record_before(std::int64_t tick) {
  const std::int64_t n = std::clamp<std::int64_t>(tick - record_offset(), 0, std::int64_t(record_.size()));
  record_.erase(record_.begin(), record_.begin() + std::ptrdiff_t(n));
}

void Simulation::set_record_capacity(std::size_t samples) {
  std::vector<Sample> kept;
  kept.reserve(std::max(samples, record_.size()));
  kept.insert(kept.end(), record_.begin(), record_.end());
  record_.swap(kept);
}

Summary Simulation::run() {
  try {
    while (step()) {
    }
  } catch (const SimulationError& e) {
    if (!failed_) fail(e.what());
  }
  return summary();
}

Summary Simulation::summary() const {
  Summary s;
  const double h = s_.controller.h;
  s.ticks = tick_;  // the samples recorded, held or forgotten
  s.duration = double(s.ticks) * h;
  s.marks_total = int(s_.marks.size());
  s.marks_reached = next_mark_;
  s.thruster_saturation_time = thruster_saturated_time_;
  s.mse = sum_sq_error_;
  s.saturation_time = saturated_time_;
  if (s.ticks > 0) s.mse /= double(s.ticks);
  s.clamped_sqrt = controller_.clamped_count();
  s.failed = failed_;
  s.error = error_;
  return s;
}

}  // namespace rovlab

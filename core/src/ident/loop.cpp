// The closed loops identification fits: the linear controlled-ROV plant and the full nested loop.
#include "rovlab/core/ident/loop.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>

#include "rovlab/core/kinematics.hpp"

namespace rovlab::ident {
namespace {

ControllerParams controller_of(const PreparedRun& run) {
  ControllerParams c;
  if (run.setup.scenario) c = run.setup.scenario->controller;
  c.h = run.h;
  c.K_p(kX) = run.setup.K_p(0);
  c.K_p(kY) = run.setup.K_p(1);
  c.K_p(kYaw) = run.setup.K_p(2);
  return c;
}

Vec6 pose6(const Vec3& p, double depth) {
  Vec6 e = Vec6::Zero();
  e(kX) = p(0);
  e(kY) = p(1);
  e(kZ) = depth;
  e(kYaw) = p(2);
  return e;
}

Vec6 rate6(const Vec3& r) {
  Vec6 e = Vec6::Zero();
  e(kX) = r(0);
  e(kY) = r(1);
  e(kYaw) = r(2);
  return e;
}

}  // namespace

PidParams pid_from_operator(const ModelOperatorParams& op, double video_delay) {
  PidParams p;
  p.K_P = op.K_P;
  p.K_I = op.K_I;
  p.K_D = op.K_D;
  p.T_dh = op.T_dh;
  p.T_hat = op.T_hat_d + op.T_hat_dh;
  p.feedforward = op.feedforward;
  p.feedforward_gain = op.feedforward_gain;
  (void)video_delay;
  return p;
}

ModelOperatorParams operator_from_pid(const PidParams& p, ModelOperatorParams base, double video_delay) {
  base.K_P = p.K_P;
  base.K_I = p.K_I;
  base.K_D = p.K_D;
  base.T_dh = p.T_dh;
  // the prediction enters only as the sum T^_d + T^_dh: keep T^_d = T_d when it fits
  base.T_hat_d = std::min(video_delay, p.T_hat);
  base.T_hat_dh = p.T_hat - base.T_hat_d;
  base.feedforward = p.feedforward;
  base.feedforward_gain = p.feedforward_gain;
  base.remnant_std = 0.0;
  return base;
}

namespace {
// the ids of LinearLoops: unique over the process, so a LoopData never reads another loop's path
std::uint64_t next_loop_id() {
  static std::atomic<std::uint64_t> next{1};
  return next.fetch_add(1, std::memory_order_relaxed);
}
}  // namespace

NeuromuscularLag::NeuromuscularLag(const PidParams& p, double h)
    : order_(p.lag), h_(h), a1_(p.lag == 1 ? 1.0 - std::exp(-h / std::max(p.T_n, 1e-6)) : 1.0),
      omega_(p.omega_nm), zeta_(p.zeta_nm) {
  if (order_ != 2) return;
  // one substep: v' = (1 - c dt) v + dt w2 (u - y), y' = y + dt v', with c = 2 zeta omega
  constexpr int kSub = 10;
  const double dt = h_ / kSub, w2 = omega_ * omega_, c = 2.0 * zeta_ * omega_;
  const double S[2][2] = {{1.0 - c * dt, -dt * w2}, {dt * (1.0 - c * dt), 1.0 - dt * dt * w2}};
  const double s[2] = {dt * w2, dt * dt * w2};
  for (int k = 0; k < kSub; ++k) {
    // [F G] <- S [F G] + [0 s]
    const double F[2][2] = {{F_[0][0], F_[0][1]}, {F_[1][0], F_[1][1]}}, G[2] = {G_[0], G_[1]};
    for (int r = 0; r < 2; ++r) {
      F_[r][0] = S[r][0] * F[0][0] + S[r][1] * F[1][0];
      F_[r][1] = S[r][0] * F[0][1] + S[r][1] * F[1][1];
      G_[r] = S[r][0] * G[0] + S[r][1] * G[1] + s[r];
    }
  }
}

Vec3 NeuromuscularLag::step(const Vec3& u) {
  if (order_ == 0) return u;
  if (!started_) {
    started_ = true;
    y_ = u;
    v_.setZero();
    return y_;
  }
  if (order_ == 1) {
    y_ += a1_ * (u - y_);
    return y_;
  }
  for (int i = 0; i < 3; ++i) {
    const double v = v_(i), y = y_(i);
    v_(i) = F_[0][0] * v + F_[0][1] * y + G_[0] * u(i);
    y_(i) = F_[1][0] * v + F_[1][1] * y + G_[1] * u(i);
  }
  return y_;
}

double ReferenceFilter::lead() const {
  if (cutoff_hz <= 0.0) return std::max(0.0, time_lead);
  return time_lead >= 0.0 ? time_lead : 1.0 / (2.0 * kPi * cutoff_hz);
}

LinearLoop::LinearLoop(const PreparedRun& run, ReferenceFilter filter)
    : run_(run), filter_(filter), plant_(Mat6::Identity(), controller_of(run)), id_(next_loop_id()) {
  if (!(filter_.cutoff_hz >= 0.0) || !std::isfinite(filter_.cutoff_hz) || filter_.cutoff_hz >= 0.5 / run.h)
    throw IdentError(IdentError::Kind::kBadOption, "low-pass cut-off must lie in [0, " +
                                                       std::to_string(0.5 / run.h) + ") Hz (the Nyquist frequency)");
  if (!std::isfinite(filter_.time_lead) || filter_.time_lead > 10.0)
    throw IdentError(IdentError::Kind::kBadOption, "time lead must be at most 10 s");
  rec_eta_dot_.reserve(run.samples.size());
  for (const Sample& s : run.samples) rec_eta_dot_.push_back(kinematics_J(s.eta) * s.nu);
}

void LinearLoop::simulate(const PidParams& p, LoopData& d, unsigned simulated, int ticks) const {
  const PreparedRun& r = run_;
  const std::size_t N = r.samples.size();
  const std::size_t n_stop = ticks < 0 ? N : std::min(N, std::size_t(ticks));
  const double h = r.h;
  const Camera camera = r.setup.camera;
  const Vec3& gamma = r.setup.gamma;
  const double depth = r.samples.front().eta(kZ);
  const double lead = filter_.lead();
  const double T_seen = r.setup.video_delay + p.T_dh;
  const double T_hat = p.T_hat;
  ModelOperatorParams law;  // the gains and prediction being tried, as the model operator holds them
  law.K_P = p.K_P;
  law.K_I = p.K_I;
  law.K_D = p.K_D;
  law.T_dh = p.T_dh;
  law.T_hat_d = T_hat;
  law.T_hat_dh = 0.0;
  law.gamma = gamma;
  law.feedforward = p.feedforward;
  law.feedforward_gain = p.feedforward_gain;
  // first-order low-pass on the references, exact discretisation: eta_rf += a (eta_r - eta_rf)
  const double a = filter_.cutoff_hz > 0.0 ? 1.0 - std::exp(-2.0 * kPi * filter_.cutoff_hz * h) : 1.0;
  const Vec3 K_p = r.setup.K_p;
  const Vec3 contraction_v(plant_.velocity_factor()(kX), plant_.velocity_factor()(kY), plant_.velocity_factor()(kYaw));
  bool sim[3];
  for (int i = 0; i < 3; ++i) sim[i] = (simulated & mode_bit(i)) != 0;

  d.pose.resize(N);
  d.delta.resize(N);
  if (d.history.dt() != h || d.history_capacity != N + 2) {
    d.history = StateHistory(h, N + 2);
    d.history_capacity = N + 2;
  }
  d.history.clear();
  // the path as this prediction places it, per tick (the same values operator_law and
  // perceived_error would read from the path)
  if (d.path_for != id_ || d.path_T_hat != T_hat || d.intended.size() != N) {
    d.intended.resize(N);
    d.feedforward.resize(N);
    for (std::size_t n = 0; n < N; ++n) {
      const double t = r.samples[n].t;
      d.intended[n] = r.path->at(t - T_hat);
      d.feedforward[n] = feedforward_deflection(camera, *r.path, t - T_hat + lead, gamma);
    }
    d.path_for = id_;
    d.path_T_hat = T_hat;
  }

  // initial state: the recorded first pose, its reference and rate
  Vec3 eta = r.pose(0);
  Vec3 eta_dot(rec_eta_dot_[0](kX), rec_eta_dot_[0](kY), rec_eta_dot_[0](kYaw));
  Vec3 eta_r = Vec3(r.samples[0].eta_r(kX), r.samples[0].eta_r(kY), r.samples[0].eta_r(kYaw));
  Vec3 eta_rf = eta_r;
  Vec3 integral = Vec3::Zero();
  NeuromuscularLag lag(p, h);
  for (std::size_t n = 0; n < n_stop; ++n) {
    const Sample& s = r.samples[n];
    const double t = s.t;
    // modes not simulated follow the recording
    for (int i = 0; i < 3; ++i)
      if (!sim[i]) {
        eta(i) = s.eta(kTeleopDof[i]);
        eta_dot(i) = rec_eta_dot_[n](kTeleopDof[i]);
        eta_r(i) = s.eta_r(kTeleopDof[i]);
        eta_rf(i) = eta_r(i);
      }
    d.pose[n] = eta;
    d.history.push(pose6(eta, depth), rate6(eta_dot));

    // the PID-like operator on the delayed, predicted error (Fig. 3)
    const PerceivedError pe = perceived_error(camera, d.intended[n], d.history, t - T_seen);
    integral += h * pe.e;
    // the model operator's own law (operator_law); the time lead of §3.1 advances the
    // feed-forward, so that the filtered references are back in time
    Vec3 delta = lag.step(operator_law(law, pe, integral, d.feedforward[n]));
    delta = delta.cwiseMax(-r.setup.delta_max).cwiseMin(r.setup.delta_max);
    for (int i = 0; i < 3; ++i)
      if (!sim[i]) delta(i) = s.delta(i);
    d.delta[n] = delta;
    if (n + 1 == n_stop) break;

    // joystick -> reference rates: body rates rotated by the reference heading (inboard) or
    // earth-frame rates (external), as Simulation integrates them
    const Vec3 rates = commanded_rates(delta, gamma);
    Vec3 eta_r_dot = rates;
    if (camera == Camera::kInboard) {
      const double c = std::cos(eta_r(2)), sn = std::sin(eta_r(2));
      eta_r_dot(0) = c * rates(0) - sn * rates(1);
      eta_r_dot(1) = sn * rates(0) + c * rates(1);
    }
    const Vec3 eta_r_next = eta_r + h * eta_r_dot;
    const Vec3 eta_rf_next = eta_rf + a * (eta_r_next - eta_rf);
    const Vec3 eta_rf_dot = (eta_rf_next - eta_rf) / h;  // the (filtered) reference rate held over h
    // the inner loop per mode, earth frame (J constant over a step, §2.4): the virtual reference
    // nu_ref = eta_r_dot - K_p eta~, and the digital law (10) that makes the velocity error contract
    // as (1 - h K_v) (17) about the one-step prediction eta + h eta_dot of (5)
    const Vec3 nu_ref = eta_rf_dot - K_p.cwiseProduct(eta - eta_rf);
    const Vec3 nu_ref_next = eta_rf_dot - K_p.cwiseProduct(eta + h * eta_dot - eta_rf_next);
    const Vec3 eta_dot_next = nu_ref_next + contraction_v.cwiseProduct(eta_dot - nu_ref);
    // the pose integrates the velocity over the period (the truth plant is continuous): trapezoid;
    // with eta_dot = nu_ref this is (18), eta~_n+1 = (1 - h K_p) eta~_n
    const Vec3 eta_next = eta + 0.5 * h * (eta_dot + eta_dot_next);
    eta_dot = eta_dot_next;
    eta = eta_next;
    // the reference generator's anti-windup, as Simulation's reference stage applies it after the
    // plant's period (a stick the vehicle cannot follow does not wind the reference up); without
    // the filter the inner loop's reference is the generator's
    eta_r = limit_reference_lead(eta_r_next, eta, r.setup.max_lead, r.setup.max_lead_psi);
    eta_rf = a == 1.0 ? eta_r : eta_rf_next;
  }
}

NonlinearLoop::NonlinearLoop(const PreparedRun& run) : run_(run) {
  if (!run.setup.scenario)
    throw IdentError(IdentError::Kind::kNoScenario,
                     "the nonlinear plant needs the scenario that ran (a JSON run carries it; a CSV run does not: "
                     "use the linear plant)");
  scenario_ = *run.setup.scenario;
  // start where the run started and last as long; the intended path the run was judged against
  scenario_.eta0 = run.samples.front().eta;
  scenario_.nu0 = run.samples.front().nu;
  scenario_.duration = run.h * double(run.samples.size());
  scenario_.path = run.path;
  disturbances_.reserve(run.samples.size());
  for (const Sample& s : run.samples) disturbances_.push_back({s.v_c, s.tau_c});
}

void NonlinearLoop::simulate(const PidParams& p, LoopData& d, int ticks) {
  if (p.lag != 0)
    throw IdentError(IdentError::Kind::kBadOption,
                     "the neuromuscular-lag structures are fitted on the linear plant only");
  const std::size_t N = run_.samples.size();
  const std::size_t n_stop = ticks < 0 ? N : std::min(N, std::size_t(std::max(ticks, 1)));
  // the operator being tried; the simulation of the run built once and reset for each try (the
  // scenario's own operator parameters that Simulation reads, Gamma, do not change between tries)
  op_.emplace(operator_from_pid(p, scenario_.model_operator, scenario_.video_delay), scenario_.controller.h);
  if (!sim_) {
    sim_ = std::make_unique<Simulation>(scenario_, &*op_);
    sim_->replay_disturbances(disturbances_);
  } else {
    sim_->reset(&*op_);
  }
  Simulation& sim = *sim_;
  while (sim.record().size() < n_stop && sim.step()) {
  }
  const auto& rec = sim.record();
  d.pose.resize(N);
  d.delta.resize(N);
  for (std::size_t n = 0; n < N; ++n) {
    const Sample& smp = rec[std::min(n, rec.size() - 1)];
    d.pose[n] = Vec3(smp.eta(kX), smp.eta(kY), smp.eta(kYaw));
    d.delta[n] = smp.delta;
  }
}

}  // namespace rovlab::ident

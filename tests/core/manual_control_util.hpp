// Runs with forcing functions for the manual-control analysis (issue 14), shared by its test and
// its benchmark: a multisine target per mode on integer multiples of 1 / T_m (built here, not with
// the mission library: the analysis must not share code with what it is checked against), and a
// synthetic operator of known precision-model parameters written independently of the analysis.
#pragma once

#include <cmath>
#include <complex>
#include <memory>
#include <random>
#include <vector>

#include "rovlab/core/ident/manual_control.hpp"
#include "test_util.hpp"

namespace rovlab::test::mc {

struct ForcingDesign {
  double T_m = 70.0;       // measurement time: one period [s]
  int periods = 4;
  double run_in = 20.0;    // before the window; the forcing fades in over its first half [s]
  double f_max = 1.1;      // highest forcing frequency [Hz]
  int per_mode = 10;       // sinusoids per mode
  // amplitude of mode m's component at w: A0_m / sqrt(1 + (w / w_b)^2) [m, m, deg] (a low-pass
  // profile: the error's high-frequency part is then of the same size as its low-frequency part
  // after the loop has reduced that, and the stick moves by about a degree per component)
  Vec3 A0 = Vec3(0.3, 0.3, 3.0);
  double w_b = 0.5;        // [rad/s]
  std::uint64_t seed = 5;  // phases
  double duration() const { return run_in + double(periods) * T_m + 1.0; }
};

// 3 per_mode distinct bins, log spaced from k = 2 to f_max T_m (nudged up where rounding repeats
// one), dealt round-robin to x, y, psi so that each mode spans the band
inline void design_bins(const ForcingDesign& d, std::vector<int> out[3]) {
  const int n = 3 * d.per_mode;
  const double k_hi = d.f_max * d.T_m;
  int last = 1;
  for (int i = 0; i < n; ++i) {
    int k = int(std::lround(2.0 * std::pow(k_hi / 2.0, double(i) / double(n - 1))));
    k = std::max(k, last + 1);
    out[i % 3].push_back(k);
    last = k;
  }
}

// the intended path: x, y [m] and psi [rad] the multisines of design_bins, faded in with
// 0.5 (1 - cos(pi t / t_f)) over t_f = run_in / 2; rates analytic (the operator's lead reads them)
inline std::shared_ptr<const IntendedPath> forcing_path(const ForcingDesign& d) {
  std::vector<int> bins[3];
  design_bins(d, bins);
  std::mt19937_64 rng(d.seed);
  std::uniform_real_distribution<double> phase(0.0, 2.0 * kPi);
  struct Comp {
    double w, a, ph;
  };
  std::vector<Comp> comps[3];
  for (int m = 0; m < 3; ++m)
    for (int k : bins[m]) {
      const double w = 2.0 * kPi * double(k) / d.T_m;
      const double a = d.A0(m) / std::sqrt(1.0 + std::pow(w / d.w_b, 2)) * (m == 2 ? kDeg : 1.0);
      comps[m].push_back({w, a, phase(rng)});
    }
  const double dt = 0.05, t_f = 0.5 * d.run_in;
  const int n = int(std::ceil(d.duration() / dt)) + 2;
  std::vector<PathPoint> pts(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) {
    const double t = double(i) * dt;
    const double g = t >= t_f ? 1.0 : 0.5 * (1.0 - std::cos(kPi * t / t_f));
    const double g_dot = t >= t_f ? 0.0 : 0.5 * kPi / t_f * std::sin(kPi * t / t_f);
    PathPoint& p = pts[std::size_t(i)];
    for (int m = 0; m < 3; ++m) {
      double s = 0, s_dot = 0;
      for (const Comp& c : comps[m]) s += c.a * std::sin(c.w * t + c.ph), s_dot += c.a * c.w * std::cos(c.w * t + c.ph);
      p.pose(m) = g * s;
      p.rate(m) = g_dot * s + g * s_dot;
    }
  }
  return std::make_shared<const IntendedPath>(dt, std::move(pts), 5.0);
}

inline ident::ForcingSpec forcing_spec(const ForcingDesign& d) {
  ident::ForcingSpec f;
  f.measurement_time = d.T_m;
  f.start = d.run_in;
  f.periods = d.periods;
  design_bins(d, f.target_k);
  return f;
}

// the scenario: the paper's random-path preset (external camera, Table 1 inner loop, its current
// and cable tug) with the forcing path instead of the random one
inline std::shared_ptr<const Scenario> forcing_scenario(const ForcingDesign& d, Camera camera = Camera::kExternal) {
  Scenario s = preset("paper_random_external");
  s.mission = MissionKind::kRandom;
  s.path = forcing_path(d);
  s.duration = d.duration();
  s.camera = camera;
  s.eta0.reset();
  return std::make_shared<const Scenario>(s);
}

// the simplified precision model per mode, at the control period h:
//   v_n = K_p (e(t_n - T) + T_L e_dot(t_n - T))      (the error through perceived_error(), its exact rate)
//   delta = w_nm^2 / (s^2 + 2 zeta w_nm s + w_nm^2) v, v linear between v_{n-1} and v_n, RK4 in
//           `substeps` steps per tick (so delta_n responds to v_n at once: no half-tick shift)
//   + a first-order Gauss-Markov remnant (sd remnant_std, time constant remnant_tc)
// No feed-forward: a compensatory operator.
struct PrecisionTruth {
  Vec3 K_p = Vec3(12.0, 9.0, 1.2);  // [deg/m, deg/m, deg/deg]
  Vec3 T_L = Vec3(0.8, 0.6, 0.5);   // [s]
  double T = 0.7;                   // T_d + reaction delay [s]
  double omega_nm = 7.5;            // [rad/s]
  double zeta_nm = 0.4;
  double remnant_std = 0.0;         // [deg]
  double remnant_tc = 0.3;          // [s]
  std::uint64_t seed = 3;
  int substeps = 10;
};

// the neuromuscular filter of PrecisionTruth as the operator steps it (one mode)
class NmStepper {
 public:
  NmStepper(double omega_nm, double zeta, double h, int substeps) : w_(omega_nm), z_(zeta), h_(h), m_(substeps) {}
  double step(double v) {
    const double dt = h_ / double(m_);
    auto f = [this](double q, double qd, double in, double& a, double& b) {
      a = qd;
      b = w_ * w_ * (in - q) - 2.0 * z_ * w_ * qd;
    };
    for (int i = 0; i < m_; ++i) {
      const double s0 = double(i) / double(m_), s1 = double(i + 1) / double(m_);
      const double in0 = v_prev_ + s0 * (v - v_prev_), in1 = v_prev_ + s1 * (v - v_prev_);
      const double inm = 0.5 * (in0 + in1);
      double a1, b1, a2, b2, a3, b3, a4, b4;
      f(q_, qd_, in0, a1, b1);
      f(q_ + 0.5 * dt * a1, qd_ + 0.5 * dt * b1, inm, a2, b2);
      f(q_ + 0.5 * dt * a2, qd_ + 0.5 * dt * b2, inm, a3, b3);
      f(q_ + dt * a3, qd_ + dt * b3, in1, a4, b4);
      q_ += dt / 6 * (a1 + 2 * a2 + 2 * a3 + a4);
      qd_ += dt / 6 * (b1 + 2 * b2 + 2 * b3 + b4);
    }
    v_prev_ = v;
    return q_;
  }

 private:
  double w_, z_, h_;
  int m_;
  double q_ = 0, qd_ = 0, v_prev_ = 0;
};

class PrecisionOperator final : public Operator {
 public:
  PrecisionOperator(const PrecisionTruth& p, double h)
      : p_(p), h_(h), nm_{NmStepper(p.omega_nm, p.zeta_nm, h, p.substeps), NmStepper(p.omega_nm, p.zeta_nm, h, p.substeps),
                          NmStepper(p.omega_nm, p.zeta_nm, h, p.substeps)},
        rng_(p.seed) {}
  Vec3 deflection(const OperatorContext& ctx) override {
    const PerceivedError pe = perceived_error(ctx.camera, *ctx.path, *ctx.history, ctx.t, p_.T, p_.T);
    const double a = std::exp(-h_ / p_.remnant_tc);
    Vec3 d;
    for (int m = 0; m < 3; ++m) {
      const double v = p_.K_p(m) * (pe.e(m) + p_.T_L(m) * pe.e_dot(m));
      remnant_(m) = a * remnant_(m) + std::sqrt(1 - a * a) * p_.remnant_std * normal_(rng_);
      d(m) = nm_[m].step(v) + remnant_(m);
    }
    return d;
  }

 private:
  PrecisionTruth p_;
  double h_;
  NmStepper nm_[3];
  Vec3 remnant_ = Vec3::Zero();
  std::mt19937_64 rng_;
  std::normal_distribution<double> normal_{0.0, 1.0};
};

// the true discrete describing function e_n -> delta_n of PrecisionOperator at w [rad/s]:
// K_p (1 + j w T_L) e^(-j w T) times the stepper's own frequency response, read from its impulse
// response (the stepper is linear and time-invariant), so the half-tick and hold effects of the
// discretisation are in it exactly
inline std::complex<double> true_describing_function(const PrecisionTruth& p, int mode, double h, double w) {
  NmStepper nm(p.omega_nm, p.zeta_nm, h, p.substeps);
  std::complex<double> H = 0;
  for (int n = 0; n < 4000; ++n) H += nm.step(n == 0 ? 1.0 : 0.0) * std::polar(1.0, -w * h * double(n));
  return p.K_p(mode) * std::complex<double>(1.0, w * p.T_L(mode)) * std::polar(1.0, -w * p.T) * H;
}

struct ForcedRun {
  std::shared_ptr<const Scenario> scenario;
  ident::PreparedRun run;
  double max_abs_delta = 0;  // [deg]: the joystick's clamp (30 deg) must not bind for linearity
};

inline ForcedRun forced_run(const ForcingDesign& d, Operator& op, Camera camera = Camera::kExternal) {
  ForcedRun out{forcing_scenario(d, camera), {}, 0.0};
  Simulation sim(*out.scenario, &op);
  sim.run();
  for (const Sample& s : sim.record()) out.max_abs_delta = std::max(out.max_abs_delta, s.delta.cwiseAbs().maxCoeff());
  out.run = ident::prepare_run(sim.record(), ident::setup_from_scenario(out.scenario));
  return out;
}

}  // namespace rovlab::test::mc

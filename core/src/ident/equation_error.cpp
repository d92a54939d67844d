// Equation-error least squares for the PID-like operator; see equation_error.hpp.
#include "rovlab/core/ident/equation_error.hpp"

#include <Eigen/Dense>
#include <cmath>
#include <limits>

#include "rovlab/core/kinematics.hpp"

namespace rovlab::ident {
namespace {

struct Regression {
  Eigen::Matrix3d A = Eigen::Matrix3d::Zero();  // sum phi phi^T
  Vec3 b = Vec3::Zero();                        // sum phi y
  double yy = 0, y_sum = 0;
  int n = 0;
};

struct Pass {
  Regression reg[3];
  int clamped = 0;
};

// accumulate the normal equations for one pair of delays
Pass accumulate(const PreparedRun& run, const StateHistory& hist, const EquationErrorOptions& o, double T_dh,
                double T_hat) {
  const double h = run.h;
  const double T_seen = run.setup.video_delay + T_dh;
  const double t0 = run.t0();
  Pass pass;
  Vec3 integral = Vec3::Zero();
  const double lim = run.setup.delta_max * (1.0 - 1e-9);
  for (std::size_t n = 0; n < run.samples.size(); ++n) {
    const Sample& s = run.samples[n];
    const PerceivedError pe = perceived_error(run.setup.camera, *run.path, hist, s.t, T_seen, T_hat);
    // the operator integrates from the start of the run, rectangle rule (ModelOperator)
    integral += h * pe.e;
    const double tr = s.t - t0;
    if (tr < o.window_start - 1e-9 || tr > o.window_end + 1e-9) continue;
    const Vec3 ff = o.base.feedforward ? Vec3(o.base.feedforward_gain * feedforward_deflection(run.setup.camera, *run.path,
                                                                                                s.t - T_hat, run.setup.gamma))
                                       : Vec3::Zero();
    for (int i = 0; i < 3; ++i) {
      if (std::abs(s.delta(i)) >= lim) {
        ++pass.clamped;
        continue;
      }
      const Vec3 phi(pe.e(i), integral(i), pe.e_dot(i));
      const double y = s.delta(i) - ff(i);
      Regression& r = pass.reg[i];
      r.A += phi * phi.transpose();
      r.b += phi * y;
      r.yy += y * y;
      r.y_sum += y;
      ++r.n;
    }
  }
  return pass;
}

// solve one mode; returns the residual sum of squares
double solve(const Regression& r, Vec3& k) {
  // scale the columns so that K_I's regressor (an integral) and e_dot's are treated alike
  const Vec3 scale = r.A.diagonal().cwiseMax(1e-300).cwiseSqrt();
  const Eigen::Matrix3d As = scale.cwiseInverse().asDiagonal() * r.A * scale.cwiseInverse().asDiagonal();
  const Vec3 bs = scale.cwiseInverse().cwiseProduct(r.b);
  const Vec3 ks = As.ldlt().solve(bs);
  k = ks.cwiseQuotient(scale);
  return std::max(0.0, r.yy - 2.0 * k.dot(r.b) + k.dot(r.A * k));
}

double total_cost(const Pass& p, unsigned modes) {
  double c = 0;
  for (int i = 0; i < 3; ++i) {
    if (!(modes & mode_bit(i)) || p.reg[i].n == 0) continue;
    Vec3 k;
    const double var = std::max(1e-300, p.reg[i].yy / p.reg[i].n);
    c += solve(p.reg[i], k) / (var * p.reg[i].n);
  }
  return c;
}

}  // namespace

EquationErrorResult equation_error(const PreparedRun& run, const EquationErrorOptions& o) {
  // the perception of the recorded poses: exactly what the model operator read in the run
  StateHistory hist(run.h, run.samples.size() + 2);
  for (const Sample& s : run.samples) hist.push(s.eta, kinematics_J(s.eta) * s.nu);

  double T_dh = o.base.T_dh, T_hat = o.base.T_hat;
  auto hat_of = [&](double tdh) { return o.tie_prediction ? run.setup.video_delay + tdh : o.base.T_hat; };
  if (o.estimate_delay) {
    // coarse scan at half the sample period, then golden-section refinement about the best
    const double step = 0.5 * run.h;
    double best = std::numeric_limits<double>::infinity(), best_d = o.delay_min;
    for (double d = o.delay_min; d <= o.delay_max + 1e-12; d += step) {
      const double c = total_cost(accumulate(run, hist, o, d, hat_of(d)), o.modes);
      if (c < best) best = c, best_d = d;
    }
    double lo = std::max(o.delay_min, best_d - step), hi = std::min(o.delay_max, best_d + step);
    const double g = 0.5 * (std::sqrt(5.0) - 1.0);
    double x1 = hi - g * (hi - lo), x2 = lo + g * (hi - lo);
    double f1 = total_cost(accumulate(run, hist, o, x1, hat_of(x1)), o.modes);
    double f2 = total_cost(accumulate(run, hist, o, x2, hat_of(x2)), o.modes);
    for (int it = 0; it < 30 && hi - lo > 1e-5; ++it) {
      if (f1 < f2) {
        hi = x2, x2 = x1, f2 = f1, x1 = hi - g * (hi - lo);
        f1 = total_cost(accumulate(run, hist, o, x1, hat_of(x1)), o.modes);
      } else {
        lo = x1, x1 = x2, f1 = f2, x2 = lo + g * (hi - lo);
        f2 = total_cost(accumulate(run, hist, o, x2, hat_of(x2)), o.modes);
      }
    }
    T_dh = 0.5 * (lo + hi);
    T_hat = hat_of(T_dh);
  }

  const Pass pass = accumulate(run, hist, o, T_dh, T_hat);
  EquationErrorResult out;
  out.pid = o.base;
  out.pid.T_dh = T_dh;
  out.pid.T_hat = T_hat;
  out.clamped = pass.clamped;
  static const char* names[3] = {"x", "y", "psi"};
  for (int i = 0; i < 3; ++i) {
    if (!(o.modes & mode_bit(i))) continue;
    const Regression& r = pass.reg[i];
    if (r.n < 10)
      throw IdentError(IdentError::Kind::kTooShort,
                       std::string("equation error: the window holds ") + std::to_string(r.n) + " usable ticks of mode " +
                           names[i] + " (at least 10 needed)");
    if (r.A(0, 0) <= 0.0)
      throw IdentError(IdentError::Kind::kMissingMode,
                       std::string("mode ") + names[i] + " has no perceived error in the window: it is not excited");
    Vec3 k;
    const double ssr = solve(r, k);
    out.pid.K_P(i) = k(0);
    out.pid.K_I(i) = k(1);
    out.pid.K_D(i) = k(2);
    out.residual_rms(i) = std::sqrt(ssr / r.n);
    const double mean = r.y_sum / r.n, var = r.yy / r.n - mean * mean;
    out.fit(i) = var > 0 ? std::max(0.0, 1.0 - ssr / r.n / var) : 0.0;
    out.samples = std::max(out.samples, r.n);
  }
  return out;
}

}  // namespace rovlab::ident

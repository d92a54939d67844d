// Equation-error least squares for the PID-like operator; see equation_error.hpp.
#include "rovlab/core/ident/equation_error.hpp"

#include <Eigen/Dense>
#include <cmath>
#include <limits>

#include "rovlab/core/kinematics.hpp"

namespace rovlab::ident {
namespace {

// the normal equations of one mode for the regressors psi = [e, integral e, e_dot, delta_ff at
// g = 1] and y = delta: the fixed-g problem and the g-estimating one both follow from them
struct Regression {
  Eigen::Matrix4d A = Eigen::Matrix4d::Zero();  // sum psi psi^T
  Eigen::Vector4d b = Eigen::Vector4d::Zero();  // sum psi y
  double yy = 0, y_sum = 0, f_sum = 0;
  int n = 0;
};

struct Pass {
  Regression reg[3];
  int clamped = 0;
  int window_ticks = 0;  // ticks in the window, clamped or not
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
    ++pass.window_ticks;
    const Vec3 ff = o.base.feedforward ? feedforward_deflection(run.setup.camera, *run.path, s.t - T_hat, run.setup.gamma)
                                       : Vec3::Zero();
    for (int i = 0; i < 3; ++i) {
      if (std::abs(s.delta(i)) >= lim) {
        ++pass.clamped;
        continue;
      }
      // a mode without the derivative term: e_dot left out of its regression (K_D = 0)
      const double e_dot = (o.fixed_derivative & mode_bit(i)) ? 0.0 : pe.e_dot(i);
      const Eigen::Vector4d psi(pe.e(i), integral(i), e_dot, ff(i));
      const double y = s.delta(i);
      Regression& r = pass.reg[i];
      r.A += psi * psi.transpose();
      r.b += psi * y;
      r.yy += y * y;
      r.y_sum += y;
      r.f_sum += ff(i);
      ++r.n;
    }
  }
  // the regressor left out: a unit pivot with a zero right-hand side solves K_D = 0
  for (int i = 0; i < 3; ++i)
    if (o.fixed_derivative & mode_bit(i)) pass.reg[i].A(2, 2) = 1.0;
  return pass;
}

// the PID gains of one mode with the feed-forward share g fixed; returns the residual sum of squares
double solve_fixed(const Regression& r, double g, Vec3& k) {
  const Eigen::Matrix3d A = r.A.topLeftCorner<3, 3>();
  const Vec3 b = r.b.head<3>() - g * r.A.block<3, 1>(0, 3);
  const double yy = r.yy - 2.0 * g * r.b(3) + g * g * r.A(3, 3);
  // scale the columns so that K_I's regressor (an integral) and e_dot's are treated alike
  const Vec3 scale = A.diagonal().cwiseMax(1e-300).cwiseSqrt();
  const Eigen::Matrix3d As = scale.cwiseInverse().asDiagonal() * A * scale.cwiseInverse().asDiagonal();
  const Vec3 bs = scale.cwiseInverse().cwiseProduct(b);
  const Vec3 ks = As.ldlt().solve(bs);
  k = ks.cwiseQuotient(scale);
  return std::max(0.0, yy - 2.0 * k.dot(b) + k.dot(A * k));
}

// variance of the regressed deflection of a mode (its weight in the joint problem is 1 / var)
double y_var(const Regression& r) {
  const double m = r.y_sum / std::max(1, r.n);
  return std::max(1e-300, r.yy / std::max(1, r.n) - m * m);
}

// g shared by the modes: the joint least squares over [K of every mode, g], each mode's rows
// weighted by 1 / var(delta_m) (degrees of x, y and psi deflection alike); g clamped to
// [g_lo, g_hi] (then the gains are re-solved with it fixed)
double solve_gain(const Pass& p, unsigned modes, double g_lo, double g_hi) {
  int M = 0;
  for (int i = 0; i < 3; ++i) M += (modes & mode_bit(i)) && p.reg[i].n >= 10 ? 1 : 0;
  const int dim = 3 * M + 1;
  Eigen::MatrixXd N = Eigen::MatrixXd::Zero(dim, dim);
  Eigen::VectorXd rhs = Eigen::VectorXd::Zero(dim);
  int j = 0;
  for (int i = 0; i < 3; ++i) {
    const Regression& r = p.reg[i];
    if (!(modes & mode_bit(i)) || r.n < 10) continue;
    const double w = 1.0 / (y_var(r) * r.n);
    N.block(3 * j, 3 * j, 3, 3) = w * r.A.topLeftCorner<3, 3>();
    N.block(3 * j, dim - 1, 3, 1) = w * r.A.block<3, 1>(0, 3);
    N.block(dim - 1, 3 * j, 1, 3) = w * r.A.block<1, 3>(3, 0);
    N(dim - 1, dim - 1) += w * r.A(3, 3);
    rhs.segment(3 * j, 3) = w * r.b.head<3>();
    rhs(dim - 1) += w * r.b(3);
    ++j;
  }
  const Eigen::VectorXd scale = N.diagonal().cwiseMax(1e-300).cwiseSqrt();
  const Eigen::MatrixXd Ns = scale.cwiseInverse().asDiagonal() * N * scale.cwiseInverse().asDiagonal();
  const Eigen::VectorXd th = Ns.ldlt().solve(scale.cwiseInverse().cwiseProduct(rhs)).cwiseQuotient(scale);
  if (M == 0) return std::max(g_lo, std::min(g_hi, 1.0));
  const double g = th(dim - 1);
  return std::isfinite(g) ? std::min(g_hi, std::max(g_lo, g)) : std::max(g_lo, std::min(g_hi, 1.0));
}

// the cost of a pass (normalised residual over the modes) at the best g (or the given one)
double total_cost(const Pass& p, const EquationErrorOptions& o) {
  const double g = o.estimate_feedforward_gain && o.base.feedforward ? solve_gain(p, o.modes, o.g_min, o.g_max)
                                                                       : o.base.feedforward_gain;
  double c = 0;
  for (int i = 0; i < 3; ++i) {
    if (!(o.modes & mode_bit(i)) || p.reg[i].n < 10) continue;
    Vec3 k;
    c += solve_fixed(p.reg[i], g, k) / (y_var(p.reg[i]) * p.reg[i].n);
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
      const double c = total_cost(accumulate(run, hist, o, d, hat_of(d)), o);
      if (c < best) best = c, best_d = d;
    }
    double lo = std::max(o.delay_min, best_d - step), hi = std::min(o.delay_max, best_d + step);
    const double g = 0.5 * (std::sqrt(5.0) - 1.0);
    double x1 = hi - g * (hi - lo), x2 = lo + g * (hi - lo);
    double f1 = total_cost(accumulate(run, hist, o, x1, hat_of(x1)), o);
    double f2 = total_cost(accumulate(run, hist, o, x2, hat_of(x2)), o);
    for (int it = 0; it < 30 && hi - lo > 1e-5; ++it) {
      if (f1 < f2) {
        hi = x2, x2 = x1, f2 = f1, x1 = hi - g * (hi - lo);
        f1 = total_cost(accumulate(run, hist, o, x1, hat_of(x1)), o);
      } else {
        lo = x1, x1 = x2, f1 = f2, x2 = lo + g * (hi - lo);
        f2 = total_cost(accumulate(run, hist, o, x2, hat_of(x2)), o);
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
  if (o.estimate_feedforward_gain && o.base.feedforward)
    out.pid.feedforward_gain = solve_gain(pass, o.modes, o.g_min, o.g_max);
  if (pass.window_ticks < 10)
    throw IdentError(IdentError::Kind::kTooShort, "equation error: the window holds " +
                                                      std::to_string(pass.window_ticks) + " ticks (at least 10 needed)");
  for (int i = 0; i < 3; ++i) {
    if (!(o.modes & mode_bit(i))) continue;
    const Regression& r = pass.reg[i];
    out.usable[i] = r.n;
    if (r.n < 10 || r.A(0, 0) <= 0.0) {
      out.unestimated_modes |= mode_bit(i);
      continue;
    }
    Vec3 k;
    const double ssr = solve_fixed(r, out.pid.feedforward_gain, k);
    out.pid.K_P(i) = k(0);
    out.pid.K_I(i) = k(1);
    out.pid.K_D(i) = k(2);
    out.residual_rms(i) = std::sqrt(ssr / r.n);
    // the share explained of the PID part's variance, delta - g delta_ff
    const double g = out.pid.feedforward_gain;
    const double yy = r.yy - 2.0 * g * r.b(3) + g * g * r.A(3, 3);
    const double mean = (r.y_sum - g * r.f_sum) / r.n, var = yy / r.n - mean * mean;
    out.fit(i) = var > 0 ? std::max(0.0, 1.0 - ssr / r.n / var) : 0.0;
    out.samples = std::max(out.samples, r.n);
  }
  return out;
}

}  // namespace rovlab::ident

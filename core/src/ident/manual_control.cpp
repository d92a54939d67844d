// Manual-control analysis of a run with forcing functions (issue 14): describing functions from
// the Fourier coefficients averaged over the measured periods, their confidence circles, the
// remnant, the crossover, and the crossover and precision models fitted to them (frequency
// domain) and to the deflection (time domain). See manual_control.hpp.
//
// References: M. M. van Paassen & M. Mulder, "Identification of human operator control
// behaviour in multiple-loop tracking tasks", IFAC Man-Machine Systems 1998 (Fourier
// coefficients at the forcing frequencies, averaged over periods); D. T. McRuer & H. R. Jex,
// "A review of quasi-linear pilot models", IEEE Trans. HFE 8(3), 1967 (crossover model, precision
// model); P. M. T. Zaal, D. M. Pool, Q. P. Chu, M. M. van Paassen, M. Mulder & J. A. Mulder,
// "Modeling human multimodal perception and control using genetic maximum likelihood
// estimation", J. Guidance, Control, and Dynamics 32(4), 2009 (time-domain fit of the precision
// model to the control output, started from the frequency-domain estimate).
#include "rovlab/core/ident/manual_control.hpp"

#include <Eigen/Dense>
#include <unsupported/Eigen/MatrixFunctions>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <set>
#include <sstream>
#include <stdexcept>

#include "rovlab/core/ident/identify.hpp"
#include "rovlab/core/ident/loop.hpp"
#include "rovlab/core/ident/optimize.hpp"
#include "time_domain_stages.hpp"

namespace rovlab::ident {
namespace {

using cd = std::complex<double>;
const cd kJ(0.0, 1.0);
const char* const kModeName[3] = {"x", "y", "psi"};

std::string num(double v, int prec = 3) {
  std::ostringstream s;
  s.precision(prec);
  s << v;
  return s.str();
}

// the conf quantile of F(2, d): its CDF is 1 - (1 + 2x/d)^(-d/2), so with a = 1 - conf
// x = (d/2)(a^(-2/d) - 1)
double f2_quantile(double conf, int d) {
  const double a = 1.0 - conf;
  return 0.5 * double(d) * (std::pow(a, -2.0 / double(d)) - 1.0);
}

// the standard normal quantile (Acklam's rational approximation, relative error < 1.2e-9)
double normal_quantile(double p) {
  static const double a[] = {-3.969683028665376e+01, 2.209460984245205e+02, -2.759285104469687e+02,
                             1.383577518672690e+02,  -3.066479806614716e+01, 2.506628277459239e+00};
  static const double b[] = {-5.447609879822406e+01, 1.615858368580409e+02, -1.556989798598866e+02,
                             6.680131188771972e+01,  -1.328068155288572e+01};
  static const double c[] = {-7.784894002430293e-03, -3.223964580411365e-01, -2.400758277161838e+00,
                             -2.549732539343734e+00, 4.374664141464968e+00,  2.938163982698783e+00};
  static const double d[] = {7.784695709041462e-03, 3.224671290700398e-01, 2.445134137142996e+00,
                             3.754408661907416e+00};
  const double lo = 0.02425;
  if (p < lo) {
    const double q = std::sqrt(-2 * std::log(p));
    return (((((c[0] * q + c[1]) * q + c[2]) * q + c[3]) * q + c[4]) * q + c[5]) /
           ((((d[0] * q + d[1]) * q + d[2]) * q + d[3]) * q + 1);
  }
  if (p > 1 - lo) return -normal_quantile(1 - p);
  const double q = p - 0.5, r = q * q;
  return (((((a[0] * r + a[1]) * r + a[2]) * r + a[3]) * r + a[4]) * r + a[5]) * q /
         (((((b[0] * r + b[1]) * r + b[2]) * r + b[3]) * r + b[4]) * r + 1);
}

// two-sided Student's t multiplier of a conf interval with dof degrees of freedom
double t_multiplier(double conf, int dof) {
  if (std::abs(conf - 0.95) < 1e-12) return stages::student_t_975(std::max(dof, 1));
  // Cornish-Fisher expansion about the normal quantile (within 1% past 5 degrees of freedom)
  const double z = normal_quantile(0.5 + 0.5 * conf), v = double(std::max(dof, 1));
  const double z3 = z * z * z, z5 = z3 * z * z;
  return z + (z3 + z) / (4 * v) + (5 * z5 + 16 * z3 + 3 * z) / (96 * v * v);
}

// ---- signals ------------------------------------------------------------------------------

// e, u and the vehicle's output y per mode over the whole run: x, y [m], psi [deg]
struct Signals {
  std::vector<double> e[3], u[3], y[3];
};

Signals camera_signals(const PreparedRun& run) {
  const int n_all = run.size();
  Signals s;
  for (int m = 0; m < 3; ++m) s.e[m].resize(std::size_t(n_all)), s.u[m].resize(std::size_t(n_all)),
                              s.y[m].resize(std::size_t(n_all));
  // the error through perceived_error() itself, at the sample's own instant (no delay): the very
  // transform the operator sees, so the two cannot drift apart. Rates are not needed (e only).
  StateHistory hist(run.h, std::size_t(n_all));
  for (const Sample& smp : run.samples) hist.push(smp.eta, Vec6::Zero());
  const Camera cam = run.setup.camera;
  double acc_x = 0, acc_y = 0;
  for (int n = 0; n < n_all; ++n) {
    const Sample& smp = run.samples[std::size_t(n)];
    const PerceivedError pe = perceived_error(cam, run.path->at(smp.t), hist, double(n) * run.h);
    for (int m = 0; m < 3; ++m) s.e[m][std::size_t(n)] = pe.e(m), s.u[m][std::size_t(n)] = smp.delta(m);
    if (n > 0) {
      const Sample& prev = run.samples[std::size_t(n - 1)];
      const double dx = smp.eta(kX) - prev.eta(kX), dy = smp.eta(kY) - prev.eta(kY);
      if (cam == Camera::kExternal) {
        acc_x += dx, acc_y += dy;
      } else {
        // the step in the body axes of the heading halfway through it
        const double psi = 0.5 * (smp.eta(kYaw) + prev.eta(kYaw));
        const double c = std::cos(psi), sn = std::sin(psi);
        acc_x += c * dx + sn * dy, acc_y += -sn * dx + c * dy;
      }
    }
    s.y[0][std::size_t(n)] = acc_x;
    s.y[1][std::size_t(n)] = acc_y;
    s.y[2][std::size_t(n)] = (smp.eta(kYaw) - run.samples.front().eta(kYaw)) / kDeg;
  }
  return s;
}

// the DFT sum_{n < N} x[n] e^(-j 2 pi k n / N) at bin k, twiddles tw[i] = e^(-j 2 pi i / N)
cd dft_bin(const double* x, int N, int k, const std::vector<cd>& tw) {
  cd s = 0;
  int idx = 0;
  for (int n = 0; n < N; ++n) {
    s += x[n] * tw[std::size_t(idx)];
    idx += k;
    if (idx >= N) idx -= N;
  }
  return s;
}

// the ratio of the means over the periods, num_i ~ H den_i + noise_i, and E|H^ - H|^2: with the
// residuals r_i = num_i - H^ den_i, s^2 = sum |r_i|^2 / (P - 1) estimates the noise's variance
// (exactly when the den_i are equal: the r_i are then an oblique projection of the noise with
// trace P - 1), and H^ - H = mean(noise) / mean(den) has variance s^2 / (P |mean den|^2);
// P |H^ - H|^2 |mean den|^2 / s^2 is then (chi^2_2 / 2) / (chi^2_2(P-1) / 2(P-1)) = F(2, 2(P-1))
struct Ratio {
  cd H, mean_num, mean_den;
  double var = 0;
};
Ratio ratio_of_means(const std::vector<cd>& numer, const std::vector<cd>& denom) {
  const int P = int(numer.size());
  Ratio r;
  for (int i = 0; i < P; ++i) r.mean_num += numer[std::size_t(i)], r.mean_den += denom[std::size_t(i)];
  r.mean_num /= double(P), r.mean_den /= double(P);
  r.H = r.mean_num / r.mean_den;
  double ss = 0;
  for (int i = 0; i < P; ++i) ss += std::norm(numer[std::size_t(i)] - r.H * denom[std::size_t(i)]);
  const double s2 = ss / double(P - 1);
  r.var = s2 / (double(P) * std::norm(r.mean_den));
  return r;
}

// ---- the precision model's parameters -----------------------------------------------------

// the fitted vector's layout: K_p, T_L, [T_I], tau, [omega_nm, zeta_nm]
struct Layout {
  bool lag = false, nm = true;
  std::vector<std::string> names;
  VecX lo, hi;
  Layout(bool with_lag, bool with_nm) : lag(with_lag), nm(with_nm) {
    names = {"K_p", "T_L"};
    if (lag) names.push_back("T_I");
    names.push_back("tau");
    if (nm) names.push_back("omega_nm"), names.push_back("zeta_nm");
    std::vector<double> l = {1e-6, 0.0}, u = {100.0, 10.0};
    if (lag) l.push_back(0.0), u.push_back(20.0);
    l.push_back(0.0), u.push_back(3.0);
    if (nm) l.push_back(1.0), u.push_back(40.0), l.push_back(0.05), u.push_back(2.0);
    lo = Eigen::Map<VecX>(l.data(), Eigen::Index(l.size()));
    hi = Eigen::Map<VecX>(u.data(), Eigen::Index(u.size()));
  }
  int size() const { return int(names.size()); }
  // K_p, T_L, T_I, tau, omega_nm, zeta_nm (T_I = 0, omega_nm = 0 when not fitted)
  std::array<double, 6> full(const VecX& x) const {
    std::array<double, 6> p{x(0), x(1), 0.0, 0.0, 0.0, 0.0};
    int i = 2;
    if (lag) p[2] = x(i++);
    p[3] = x(i++);
    if (nm) p[4] = x(i), p[5] = x(i + 1);
    return p;
  }
  VecX pack(const std::array<double, 6>& p) const {
    VecX x(size());
    int i = 0;
    x(i++) = p[0], x(i++) = p[1];
    if (lag) x(i++) = p[2];
    x(i++) = p[3];
    if (nm) x(i++) = p[4], x(i++) = p[5];
    return x;
  }
};

std::complex<double> model_at(const std::array<double, 6>& p, double omega) {
  return precision_model(p[0], p[1], p[2], p[3], p[4], p[5], omega);
}

// the parameters' estimates, standard errors and intervals from the weighted residuals' Jacobian
// J at the optimum: cov = scale (J^T J)^-1 over the parameters off their bounds (one on a bound
// is held there: its se is 0 and it is flagged)
std::vector<FittedParam> params_from_jacobian(const std::vector<std::string>& names, const VecX& x,
                                              const Eigen::MatrixXd& J, const VecX& lo, const VecX& hi, double scale,
                                              double conf, int dof, std::vector<std::string>& warnings,
                                              const std::string& what) {
  const Eigen::Index p = x.size();
  std::vector<int> free;
  std::vector<FittedParam> out(static_cast<std::size_t>(p));
  for (Eigen::Index i = 0; i < p; ++i) {
    FittedParam& fp = out[std::size_t(i)];
    fp.name = names[std::size_t(i)];
    fp.value = x(i);
    const double tol = 1e-5 * (hi(i) - lo(i));
    fp.at_bound = x(i) - lo(i) < tol || hi(i) - x(i) < tol;
    if (fp.at_bound) {
      warnings.push_back(what + ": " + fp.name + " = " + num(x(i)) + " is at its bound [" + num(lo(i)) + ", " +
                         num(hi(i)) + "]: held there, no interval");
    } else {
      free.push_back(int(i));
    }
  }
  Eigen::MatrixXd Jf(J.rows(), Eigen::Index(free.size()));
  for (std::size_t c = 0; c < free.size(); ++c) Jf.col(Eigen::Index(c)) = J.col(free[c]);
  const Eigen::MatrixXd info = Jf.transpose() * Jf;
  Eigen::MatrixXd cov = Eigen::MatrixXd::Zero(info.rows(), info.cols());
  bool singular = free.empty();
  if (!free.empty()) {
    Eigen::LDLT<Eigen::MatrixXd> ldlt(info);
    if (ldlt.info() != Eigen::Success || ldlt.rcond() < 1e-14) {
      singular = true;
    } else {
      cov = scale * ldlt.solve(Eigen::MatrixXd::Identity(info.rows(), info.cols()));
    }
  }
  if (singular && !free.empty()) warnings.push_back(what + ": the Jacobian is singular: no intervals");
  const double t = t_multiplier(conf, dof);
  for (std::size_t c = 0; c < free.size(); ++c) {
    FittedParam& fp = out[std::size_t(free[c])];
    const double v = cov(Eigen::Index(c), Eigen::Index(c));
    fp.se = singular || !(v >= 0) ? 0.0 : std::sqrt(v);
  }
  for (FittedParam& fp : out) fp.lo = fp.value - t * fp.se, fp.hi = fp.value + t * fp.se;
  return out;
}

double bic(double cost, int n, int k) {
  return double(n) * std::log(std::max(cost, 1e-300) / double(n)) + double(k) * std::log(double(n));
}

// ---- frequency-domain fits ----------------------------------------------------------------

// McRuer's crossover model in the complex log, log H = log w_c - log w - j (pi/2 + w tau_e): the
// real part fixes log w_c and the imaginary part tau_e, each linear, so the weighted least squares
// is exact once each point's phase branch is chosen; a scan of tau_e over [0, 3] s chooses them
// (the phase wraps at high frequency, where a local search would stop in the wrong branch).
// Weights: Var(Re log H) = Var(Im log H) = Var(H) / (2 |H|^2).
FittedModel fit_crossover(const std::vector<const FrfPoint*>& pts, double conf, std::vector<std::string>& warnings) {
  FittedModel fm;
  fm.model = "crossover", fm.domain = "frequency";
  const int n = int(pts.size());
  if (n < 2) {
    fm.message = "fewer than 2 open-loop points";
    return fm;
  }
  std::vector<double> w(static_cast<std::size_t>(n)), lw(w), lh(w), ph(w), om(w);
  double sw = 0, swl = 0;
  for (int i = 0; i < n; ++i) {
    const FrfPoint& p = *pts[std::size_t(i)];
    const auto ii = std::size_t(i);
    w[ii] = 2.0 * std::norm(p.H_ol) / std::max(p.H_ol_var, 1e-300);
    om[ii] = p.omega, lw[ii] = std::log(p.omega), lh[ii] = std::log(std::abs(p.H_ol)), ph[ii] = std::arg(p.H_ol);
    sw += w[ii], swl += w[ii] * (lw[ii] + lh[ii]);
  }
  const double log_wc = swl / sw;
  auto phase_res = [&](double tau, int i) {
    return wrap_angle(-0.5 * kPi - om[std::size_t(i)] * tau - ph[std::size_t(i)]);
  };
  double best_tau = 0, best = std::numeric_limits<double>::infinity();
  for (double tau = 0; tau <= 3.0 + 1e-12; tau += 0.002) {
    double c = 0;
    for (int i = 0; i < n; ++i) c += w[std::size_t(i)] * std::pow(phase_res(tau, i), 2);
    if (c < best) best = c, best_tau = tau;
  }
  // the branches at the scan's best, then the exact weighted least squares on them (twice: a
  // branch may move by the refinement)
  for (int it = 0; it < 2; ++it) {
    double a = 0, b = 0;
    for (int i = 0; i < n; ++i) {
      const auto ii = std::size_t(i);
      // the unwrapped measured phase on the branch nearest the model: -pi/2 - w tau - res
      const double target = -0.5 * kPi - om[ii] * best_tau - phase_res(best_tau, i);
      a += w[ii] * om[ii] * (-0.5 * kPi - target);
      b += w[ii] * om[ii] * om[ii];
    }
    best_tau = std::clamp(a / b, 0.0, 3.0);
  }
  double cost = 0, err = 0, tot = 0;
  for (int i = 0; i < n; ++i) {
    const auto ii = std::size_t(i);
    const double re = log_wc - lw[ii] - lh[ii], im = phase_res(best_tau, i);
    cost += w[ii] * (re * re + im * im);
    err += std::norm(crossover_model(std::exp(log_wc), best_tau, om[ii]) - pts[ii]->H_ol);
    tot += std::norm(pts[ii]->H_ol);
  }
  const int dof = 2 * n - 2;
  const double scale = dof > 0 ? std::max(1.0, cost / double(dof)) : 1.0;
  double swo = 0;
  for (int i = 0; i < n; ++i) swo += w[std::size_t(i)] * om[std::size_t(i)] * om[std::size_t(i)];
  const double se_log = std::sqrt(scale / sw), se_tau = std::sqrt(scale / swo);
  const double t = t_multiplier(conf, std::max(dof, 1));
  FittedParam wc{"omega_c", std::exp(log_wc), std::exp(log_wc) * se_log, std::exp(log_wc - t * se_log),
                 std::exp(log_wc + t * se_log), false};
  FittedParam te{"tau_e", best_tau, se_tau, best_tau - t * se_tau, best_tau + t * se_tau,
                 best_tau <= 0.0 || best_tau >= 3.0};
  if (te.at_bound) warnings.push_back("crossover model: tau_e = " + num(best_tau) + " s is at its bound [0, 3]");
  fm.params = {wc, te};
  fm.ok = true;
  fm.cost = cost;
  fm.vaf = 100.0 * (1.0 - err / tot);
  fm.bic = bic(cost, 2 * n, 2);
  fm.message = "closed form on the phase branches of a tau_e scan; " + std::to_string(n) + " points";
  return fm;
}

// the precision model to H_p at every point of both channels, complex residuals weighted by
// 1 / sqrt(Var(H_p) / 2) per part: the complex difference needs no phase unwrapping, and the
// weights are those of the circles. Multi-start LM over a grid of T_L and tau (the phase of a
// delay has a minimum per wrap).
FittedModel fit_precision_frequency(const std::vector<FrfPoint>& pts, const Layout& L, const ManualControlOptions& o,
                                    VecX& x_out, std::vector<std::string>& warnings) {
  FittedModel fm;
  fm.model = "precision", fm.domain = "frequency";
  const int n = int(pts.size());
  if (2 * n <= L.size()) {
    fm.message = "fewer points than parameters";
    return fm;
  }
  std::vector<double> sd(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) sd[std::size_t(i)] = std::sqrt(std::max(pts[std::size_t(i)].H_p_var, 1e-300) / 2.0);
  const Residuals f = [&](const VecX& x, VecX& r) {
    const std::array<double, 6> p = L.full(x);
    r.resize(2 * n);
    for (int i = 0; i < n; ++i) {
      const cd d = (model_at(p, pts[std::size_t(i)].omega) - pts[std::size_t(i)].H_p) / sd[std::size_t(i)];
      r(2 * i) = d.real(), r(2 * i + 1) = d.imag();
    }
  };
  // K_p from the lowest point, where the lead and the neuromuscular terms are nearest 1
  const FrfPoint& first = pts.front();
  std::vector<VecX> more;
  for (double T_L : {0.3, 1.0, 3.0})
    for (double tau : {0.3, 0.8, 1.5}) {
      const double K = std::abs(first.H_p) / std::abs(cd(1.0, first.omega * T_L));
      more.push_back(L.pack({std::clamp(K, 1e-3, 100.0), T_L, 1.0, tau, 8.0, 0.5}));
    }
  const VecX x0 = more.front();
  more.erase(more.begin());
  OptimOptions opt;
  opt.starts = 1 + int(more.size()) + std::max(0, o.starts);
  opt.start_evals = 30 * (L.size() + 1);
  opt.local_evals = 150 * (L.size() + 1);
  opt.xtol = 1e-7;
  opt.ftol_rel = 1e-10;
  const OptimResult res = minimize_least_squares(f, x0, L.lo, L.hi, opt, more);
  VecX r0;
  f(res.x, r0);
  const Eigen::MatrixXd J = stages::difference_jacobian(f, res.x, r0, L.lo, L.hi, 1e-6, true);
  const int dof = 2 * n - L.size();
  const double cost = r0.squaredNorm();
  // the weights are the estimated variances: a reduced chi-square past 1 says the model or the
  // variances are off, and the intervals widen by it (below 1 they are not narrowed)
  const double scale = std::max(1.0, cost / double(dof));
  fm.params = params_from_jacobian(L.names, res.x, J, L.lo, L.hi, scale, o.confidence, dof, warnings,
                                   "precision model (frequency)");
  double err = 0, tot = 0;
  const std::array<double, 6> p = L.full(res.x);
  for (const FrfPoint& pt : pts) err += std::norm(model_at(p, pt.omega) - pt.H_p), tot += std::norm(pt.H_p);
  fm.ok = true;
  fm.cost = cost;
  fm.vaf = 100.0 * (1.0 - err / tot);
  fm.bic = bic(cost, 2 * n, L.size());
  fm.message = std::string(res.converged ? "converged" : "not converged: " + res.message) + "; reduced chi-square " +
               num(cost / double(dof));
  if (!res.converged) warnings.push_back("precision model (frequency): " + res.message);
  x_out = res.x;
  return fm;
}

// ---- the time-domain fit ------------------------------------------------------------------

// The precision model as a filter on the recorded error: w(t) = e(t - tau) (linear interpolation of
// the samples), then the rational part K_p w_nm^2 (T_L s + 1) / ((T_I s + 1)(s^2 + 2 zeta w_nm s +
// w_nm^2)) in controllable canonical form, discretised exactly for an input linear between the
// samples (the augmented matrix exponential of the first-order hold). Without a neuromuscular
// term or lag the model is improper, K_p (w + T_L w_dot), and w_dot is the central difference of
// e over one sample about t - tau (zero phase error, a sinc(w h / 2) droop).
class PrecisionFilter {
 public:
  PrecisionFilter(const std::vector<double>& e, double h) : e_(e), h_(h) {}

  // the output at samples [n_begin, n_end) into y (size n_end - n_begin), started at n_begin in
  // the steady state for the input there
  void run(const std::array<double, 6>& p, int n_begin, int n_end, std::vector<double>& y) const {
    y.resize(std::size_t(n_end - n_begin));
    const double K = p[0], T_L = p[1], T_I = p[2] > 1e-6 ? p[2] : 0.0, tau = p[3];
    const double wn = p[4] > 0 ? p[4] : 0.0, z = p[5];
    // numerator and denominator, ascending powers of s
    std::vector<double> nu = {K, K * T_L}, de = {1.0};
    auto mul = [](const std::vector<double>& a, const std::vector<double>& b) {
      std::vector<double> c(a.size() + b.size() - 1, 0.0);
      for (std::size_t i = 0; i < a.size(); ++i)
        for (std::size_t j = 0; j < b.size(); ++j) c[i + j] += a[i] * b[j];
      return c;
    };
    if (T_I > 0) de = mul(de, {1.0, T_I});
    if (wn > 0) nu = mul(nu, {wn * wn}), de = mul(de, {wn * wn, 2 * z * wn, 1.0});
    const int n = int(de.size()) - 1;
    if (n == 0) {
      for (int k = n_begin; k < n_end; ++k) {
        const double t = double(k) - tau / h_;
        y[std::size_t(k - n_begin)] = K * (at(t) + T_L * (at(t + 0.5) - at(t - 0.5)) / h_);
      }
      return;
    }
    const double lead = de[std::size_t(n)];
    for (double& c : de) c /= lead;
    for (double& c : nu) c /= lead;
    nu.resize(std::size_t(n + 1), 0.0);
    // proper: split off the direct term
    const double D = nu[std::size_t(n)];
    for (int i = 0; i < n; ++i) nu[std::size_t(i)] -= D * de[std::size_t(i)];
    Eigen::MatrixXd A = Eigen::MatrixXd::Zero(n, n);
    for (int i = 0; i + 1 < n; ++i) A(i, i + 1) = 1.0;
    for (int i = 0; i < n; ++i) A(n - 1, i) = -de[std::size_t(i)];
    Eigen::VectorXd B = Eigen::VectorXd::Zero(n);
    B(n - 1) = 1.0;
    Eigen::RowVectorXd C(n);
    for (int i = 0; i < n; ++i) C(i) = nu[std::size_t(i)];
    Eigen::MatrixXd M = Eigen::MatrixXd::Zero(n + 2, n + 2);
    M.topLeftCorner(n, n) = A * h_;
    M.block(0, n, n, 1) = B * h_;
    M(n, n + 1) = 1.0;
    const Eigen::MatrixXd E = M.exp();
    const Eigen::MatrixXd Phi = E.topLeftCorner(n, n);
    const Eigen::VectorXd Ga = E.block(0, n, n, 1), Gb = E.block(0, n + 1, n, 1);
    double w_prev = at(double(n_begin) - tau / h_);
    Eigen::VectorXd x = -A.partialPivLu().solve(B * w_prev);
    y[0] = C.dot(x) + D * w_prev;
    for (int k = n_begin + 1; k < n_end; ++k) {
      const double w = at(double(k) - tau / h_);
      x = Phi * x + Ga * w_prev + Gb * (w - w_prev);
      y[std::size_t(k - n_begin)] = C.dot(x) + D * w;
      w_prev = w;
    }
  }

 private:
  // e at fractional sample index t, linearly interpolated, held outside the record
  double at(double t) const {
    const int last = int(e_.size()) - 1;
    if (t <= 0) return e_.front();
    if (t >= double(last)) return e_.back();
    const int i = int(std::floor(t));
    const double f = t - double(i);
    return e_[std::size_t(i)] + f * (e_[std::size_t(i + 1)] - e_[std::size_t(i)]);
  }
  const std::vector<double>& e_;
  double h_;
};

FittedModel fit_precision_time(const Signals& sig, int mode, int n0, int n1, int n_run_in, double h, const Layout& L,
                               const VecX& start, const ManualControlOptions& o, std::vector<std::string>& warnings) {
  FittedModel fm;
  fm.model = "precision", fm.domain = "time";
  const PrecisionFilter filt(sig.e[mode], h);
  const std::vector<double>& u = sig.u[mode];
  const int N = n1 - n0, skip = n0 - n_run_in;
  std::vector<double> y;
  const Residuals f = [&](const VecX& x, VecX& r) {
    filt.run(L.full(x), n_run_in, n1, y);
    r.resize(N);
    for (int k = 0; k < N; ++k) r(k) = u[std::size_t(n0 + k)] - y[std::size_t(skip + k)];
  };
  OptimOptions opt;
  opt.starts = 1;
  opt.start_evals = 40 * (L.size() + 1);
  opt.local_evals = 60 * (L.size() + 1);
  opt.xtol = 1e-6;
  opt.ftol_rel = 1e-9;
  const OptimResult res = minimize_least_squares(f, start, L.lo, L.hi, opt);
  VecX r0;
  f(res.x, r0);
  const double cost = r0.squaredNorm();
  const Eigen::MatrixXd J = stages::difference_jacobian(f, res.x, r0, L.lo, L.hi, 1e-6, true);
  const int dof = N - L.size();
  // residual variance as the noise's: the remnant is coloured, so these intervals are too narrow
  // (the samples are not independent); the frequency-domain intervals are the honest ones
  fm.params = params_from_jacobian(L.names, res.x, J, L.lo, L.hi, cost / double(dof), o.confidence, dof, warnings,
                                   "precision model (time)");
  double mu = 0;
  for (int k = 0; k < N; ++k) mu += u[std::size_t(n0 + k)];
  mu /= double(N);
  double var = 0, rmu = r0.mean();
  for (int k = 0; k < N; ++k) var += std::pow(u[std::size_t(n0 + k)] - mu, 2);
  fm.ok = true;
  fm.cost = cost;
  fm.vaf = 100.0 * (1.0 - (r0.array() - rmu).square().sum() / var);
  fm.bic = bic(cost, N, L.size());
  fm.message = std::string(res.converged ? "converged" : "not converged: " + res.message) +
               "; intervals from the residual variance assume white residuals (the remnant is coloured: too narrow)";
  if (!res.converged) warnings.push_back("precision model (time): " + res.message);
  return fm;
}

// ---- crossover ----------------------------------------------------------------------------

// the lowest crossing of |H_ol| = 1 from above between adjacent target points, interpolated in
// log|H_ol| over log w, the unwrapped phase linearly in log w; standard errors by the delta method
// from the two points' variances (Var(log|H|) = Var(arg H) = Var(H) / (2 |H|^2), independent)
void find_crossover(ModeAnalysis& ma) {
  std::vector<const FrfPoint*> t;
  for (const FrfPoint& p : ma.points)
    if (p.has_open_loop) t.push_back(&p);
  double phase_prev = 0;
  std::vector<double> ph(t.size());
  for (std::size_t i = 0; i < t.size(); ++i) {
    const double a = std::arg(t[i]->H_ol);
    ph[i] = i == 0 ? a : phase_prev + wrap_angle(a - phase_prev);
    phase_prev = ph[i];
  }
  for (std::size_t i = 0; i + 1 < t.size(); ++i) {
    const double g1 = std::log(std::abs(t[i]->H_ol)), g2 = std::log(std::abs(t[i + 1]->H_ol));
    if (!(g1 >= 0 && g2 < 0)) continue;
    const double x1 = std::log(t[i]->omega), x2 = std::log(t[i + 1]->omega);
    const double D = g1 - g2, s = g1 / D;
    const double xc = x1 + s * (x2 - x1);
    const double v1 = t[i]->H_ol_var / (2 * std::norm(t[i]->H_ol)), v2 = t[i + 1]->H_ol_var / (2 * std::norm(t[i + 1]->H_ol));
    // ds/dg1 = -g2 / D^2, ds/dg2 = g1 / D^2
    const double var_s = (g2 * g2 * v1 + g1 * g1 * v2) / (D * D * D * D);
    ma.crossover_found = true;
    ma.omega_c = std::exp(xc);
    ma.omega_c_se = ma.omega_c * std::abs(x2 - x1) * std::sqrt(var_s);
    const double phi = ph[i] + s * (ph[i + 1] - ph[i]);
    ma.phase_margin = 180.0 + phi / kDeg;
    // d phi_c = (1 - s) d phi_1 + s d phi_2 + (phi_2 - phi_1) ds  [rad]
    const double dphi = ph[i + 1] - ph[i];
    ma.phase_margin_se = std::sqrt((1 - s) * (1 - s) * v1 + s * s * v2 + dphi * dphi * var_s) / kDeg;
    return;
  }
}

}  // namespace

std::complex<double> precision_model(double K_p, double T_L, double T_I, double tau, double omega_nm, double zeta_nm,
                                     double omega) {
  const cd s = kJ * omega;
  cd H = K_p * (T_L * s + 1.0) * std::exp(-tau * s);
  if (T_I > 0) H /= T_I * s + 1.0;
  if (omega_nm > 0) H *= omega_nm * omega_nm / (s * s + 2.0 * zeta_nm * omega_nm * s + omega_nm * omega_nm);
  return H;
}

std::complex<double> crossover_model(double omega_c, double tau_e, double omega) {
  return omega_c * std::exp(-kJ * omega * tau_e) / (kJ * omega);
}

const FittedParam& param(const FittedModel& m, const std::string& name) {
  for (const FittedParam& p : m.params)
    if (p.name == name) return p;
  throw std::out_of_range("no parameter " + name + " in the " + m.model + " model (" + m.domain + ")");
}

const FittedModel* find_model(const ModeAnalysis& m, const std::string& model, const std::string& domain) {
  for (const FittedModel& f : m.models)
    if (f.model == model && f.domain == domain && f.ok) return &f;
  return nullptr;
}

ManualControlResult analyse_manual_control(const PreparedRun& run, const ForcingSpec& forcing,
                                           const ManualControlOptions& o) {
  // wall time is reported only; nothing computed depends on it
  using K = IdentError::Kind;
  const double h = run.h;
  if (!(o.confidence > 0 && o.confidence < 1)) throw IdentError(K::kBadOption, "confidence must lie in (0, 1)");
  if (forcing.periods < 2)
    throw IdentError(K::kBadOption, "the forcing needs at least 2 measured periods (got " +
                                        std::to_string(forcing.periods) + "): one leaves no residual to judge by");
  if (!(forcing.measurement_time > 0)) throw IdentError(K::kBadOption, "measurement_time must be positive");
  const int N = int(std::lround(forcing.measurement_time / h));
  if (std::abs(double(N) * h - forcing.measurement_time) > 1e-6 * forcing.measurement_time || N < 4)
    throw IdentError(K::kBadOption, "measurement_time " + num(forcing.measurement_time, 6) +
                                        " s is not a whole number of samples of " + num(h) + " s");
  const double rel_start = forcing.start - run.t0();
  const int n0 = int(std::lround(rel_start / h));
  const int n1 = n0 + forcing.periods * N;
  if (rel_start < -1e-9 || n1 > run.size())
    throw IdentError(K::kWindow, "the measurement window [" + num(forcing.start, 6) + ", " +
                                     num(forcing.start + forcing.periods * forcing.measurement_time, 6) +
                                     ") s lies outside the run [" + num(run.t0(), 6) + ", " +
                                     num(run.t0() + double(run.size()) * h, 6) + ") s");
  ManualControlResult out;
  out.forcing = forcing;
  if (std::abs(double(n0) * h - rel_start) > 1e-6)
    out.warnings.push_back("the window start " + num(forcing.start, 6) + " s is not on a sample: taken at " +
                           num(run.t0() + double(n0) * h, 6) + " s");
  if (forcing.periods < 4)
    out.warnings.push_back("only " + std::to_string(forcing.periods) +
                           " periods: the confidence circles rest on F(2, " + std::to_string(2 * (forcing.periods - 1)) +
                           ") and are wide");
  // every excited bin of any mode (the remnant is read elsewhere), and the checks
  std::set<int> excited_all;
  bool any = false;
  for (int m = 0; m < 3; ++m) {
    std::set<int> mine;
    for (const auto* list : {&forcing.target_k[m], &forcing.disturbance_k[m]})
      for (int k : *list) {
        if (k < 1 || 2 * k >= N)
          throw IdentError(K::kBadOption, std::string("forcing bin ") + std::to_string(k) + " of " + kModeName[m] +
                                              " lies outside (0, Nyquist) of the period's " + std::to_string(N) +
                                              " samples");
        if (!mine.insert(k).second)
          throw IdentError(K::kBadOption, std::string("forcing bin ") + std::to_string(k) + " of " + kModeName[m] +
                                              " is excited twice: its channels cannot be told apart");
        if (excited_all.count(k))
          out.warnings.push_back(std::string("forcing bin ") + std::to_string(k) + " of " + kModeName[m] +
                                 " is excited in another mode too: cross-coupling there is read as this mode's");
        excited_all.insert(k);
      }
    if ((o.modes & mode_bit(m)) && !mine.empty()) any = true;
  }
  if (!any) throw IdentError(K::kBadOption, "no forcing frequency in the modes asked (" + modes_text(o.modes) + ")");

  const Signals sig = camera_signals(run);
  std::vector<cd> tw(static_cast<std::size_t>(N));
  for (int i = 0; i < N; ++i) tw[std::size_t(i)] = std::polar(1.0, -2.0 * kPi * double(i) / double(N));
  const double fq = f2_quantile(o.confidence, 2 * (forcing.periods - 1));
  const int P = forcing.periods;
  const int n_run_in = std::max(0, n0 - int(std::lround(o.run_in / h)));
  if (o.time_domain && n0 - n_run_in < int(std::lround(o.run_in / h)))
    out.warnings.push_back("the time-domain filter's run-in is " + num(double(n0 - n_run_in) * h) + " s, not " +
                           num(o.run_in) + " s: the window starts near the run's start");

  for (int m = 0; m < 3; ++m) {
    if (!(o.modes & mode_bit(m))) continue;
    if (forcing.target_k[m].empty() && forcing.disturbance_k[m].empty()) {
      out.warnings.push_back(std::string("mode ") + kModeName[m] + " has no forcing: not analysed");
      continue;
    }
    ModeAnalysis ma;
    ma.mode = m;
    const std::string tag = std::string(kModeName[m]) + ": ";
    auto coefficients = [&](const std::vector<double>& x, int k) {
      std::vector<cd> c(static_cast<std::size_t>(P));
      for (int i = 0; i < P; ++i) c[std::size_t(i)] = dft_bin(x.data() + n0 + i * N, N, k, tw);
      return c;
    };
    std::vector<int> low_coherence;
    std::vector<std::pair<int, bool>> bins;
    for (int k : forcing.target_k[m]) bins.emplace_back(k, true);
    for (int k : forcing.disturbance_k[m]) bins.emplace_back(k, false);
    std::sort(bins.begin(), bins.end());
    int k_max = 0;
    double periodic_power = 0;
    for (const auto& b : bins) {
      const int k = b.first;
      k_max = std::max(k_max, k);
      const std::vector<cd> E = coefficients(sig.e[m], k), U = coefficients(sig.u[m], k);
      FrfPoint p;
      p.k = k;
      p.f_hz = double(k) / forcing.measurement_time;
      p.omega = 2 * kPi * p.f_hz;
      p.target = b.second;
      const Ratio hp = ratio_of_means(U, E);
      p.H_p = hp.H, p.H_p_var = hp.var, p.H_p_radius = std::sqrt(hp.var * fq);
      p.E = hp.mean_den, p.U = hp.mean_num;
      double pu = 0;
      for (const cd& c : U) pu += std::norm(c);
      p.coherence = std::norm(hp.mean_num) / (pu / double(P));
      // one-sided power of the periodic part: a sinusoid of amplitude A gives |U| = A N / 2
      periodic_power += 2.0 * std::norm(hp.mean_num) / (double(N) * double(N));
      if (p.coherence < 0.5) low_coherence.push_back(k);
      if (p.target) {
        std::vector<cd> Y = coefficients(sig.y[m], k);
        const Ratio ol = ratio_of_means(Y, E);
        p.has_open_loop = true;
        p.H_ol = ol.H, p.H_ol_var = ol.var, p.H_ol_radius = std::sqrt(ol.var * fq);
        p.H_c = ol.mean_num / hp.mean_num;
      }
      ma.points.push_back(p);
    }
    if (!low_coherence.empty()) {
      std::string list;
      for (int k : low_coherence) list += (list.empty() ? "" : ", ") + std::to_string(k);
      ma.warnings.push_back(tag + "coherence below 0.5 (the remnant dominates) at bins " + list);
    }
    // remnant and the linear share
    double mu = 0, var = 0;
    for (int n = n0; n < n1; ++n) mu += sig.u[m][std::size_t(n)];
    mu /= double(n1 - n0);
    for (int n = n0; n < n1; ++n) var += std::pow(sig.u[m][std::size_t(n)] - mu, 2);
    var /= double(n1 - n0);
    ma.variance_u = var;
    ma.linear_share = var > 0 ? periodic_power / var : 0.0;
    const int k_top = std::min(N / 2 - 1, int(std::floor(1.5 * double(k_max))));
    for (int k = 1; k <= k_top; ++k) {
      if (excited_all.count(k)) continue;
      const std::vector<cd> U = coefficients(sig.u[m], k);
      double pw = 0;
      for (const cd& c : U) pw += std::norm(c);
      ma.remnant.push_back({double(k) / forcing.measurement_time, 2.0 * pw / double(P) / (double(N) * double(N))});
    }
    find_crossover(ma);
    if (!ma.crossover_found && !forcing.target_k[m].empty())
      ma.warnings.push_back(tag + "|H_ol| does not cross 1 between the target frequencies: no crossover");
    if (o.crossover && !forcing.target_k[m].empty()) {
      std::vector<const FrfPoint*> pts, near;
      for (const FrfPoint& p : ma.points)
        if (p.has_open_loop) {
          pts.push_back(&p);
          if (ma.crossover_found && o.crossover_band > 0 && p.omega >= ma.omega_c / o.crossover_band &&
              p.omega <= ma.omega_c * o.crossover_band)
            near.push_back(&p);
        }
      FittedModel cm = fit_crossover(near.size() >= 3 ? near : pts, o.confidence, ma.warnings);
      ma.models.push_back(cm);
    }
    VecX x_freq;
    const Layout L(o.lead_lag, o.neuromuscular);
    if (o.precision || o.time_domain) {
      FittedModel pm = fit_precision_frequency(ma.points, L, o, x_freq, ma.warnings);
      if (o.precision) ma.models.push_back(pm);
    }
    if (o.time_domain) {
      if (x_freq.size() == 0) x_freq = L.pack({1.0, 0.5, 1.0, 0.5, 8.0, 0.5});
      ma.models.push_back(fit_precision_time(sig, m, n0, n1, n_run_in, h, L, x_freq, o, ma.warnings));
    }
    out.modes.push_back(std::move(ma));
  }
  return out;
}

}  // namespace rovlab::ident

// Time-domain output-error identification; see time_domain.hpp.
#include "rovlab/core/ident/time_domain.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <memory>
#include <sstream>

namespace rovlab::ident {
namespace {

constexpr const char* kModeName[3] = {"x", "y", "psi"};
constexpr const char* kModeUnitP[3] = {"deg/m", "deg/m", "deg/deg"};
constexpr const char* kModeUnitI[3] = {"deg/(m s)", "deg/(m s)", "deg/(deg s)"};
constexpr const char* kModeUnitD[3] = {"deg s/m", "deg s/m", "deg s/deg"};

// output in the units of Tables 2-3: x, y [m], psi [deg]
inline Vec3 table_units(const Vec3& pose) { return Vec3(pose(0), pose(1), pose(2) / kDeg); }

// 1/s_m^2: inverse variance of the recorded tracking error over the window (floor: 1 mm, 0.1 deg)
Vec3 mode_weights(const PreparedRun& run, int nb, int ne) {
  Vec3 sum = Vec3::Zero(), sq = Vec3::Zero();
  for (int n = nb; n < ne; ++n) {
    const Sample& s = run.samples[std::size_t(n)];
    const Vec3 e = table_units(run.pose(n)) - table_units(s.eta_hr);
    sum += e;
    sq += e.cwiseProduct(e);
  }
  const double k = double(ne - nb);
  Vec3 var = sq / k - (sum / k).cwiseProduct(sum / k);
  const Vec3 floor(1e-6, 1e-6, 1e-2);
  return var.cwiseMax(floor).cwiseInverse();
}

// one closed-loop evaluation of either plant
struct Evaluator {
  const PreparedRun& run;
  std::unique_ptr<LinearLoop> linear;
  std::unique_ptr<NonlinearLoop> nonlinear;
  LoopData data;
  int evaluations = 0;

  int ticks = -1;  // how far the fit needs the model (the window's end)

  void simulate(const PidParams& p, Plant plant, unsigned simulated) {
    ++evaluations;
    if (plant == Plant::kNonlinear) nonlinear->simulate(p, data, ticks);
    else linear->simulate(p, data, simulated, ticks);
  }
};

// weighted output residuals of the modes over the window, mode after mode: x, y [m], psi [deg]
void residuals(const PreparedRun& run, const LoopData& d, unsigned modes, int nb, int ne, const Vec3& w,
               std::vector<double>& r) {
  r.clear();
  for (int i = 0; i < 3; ++i) {
    if (!(modes & mode_bit(i))) continue;
    const double sw = std::sqrt(w(i));
    for (int n = nb; n < ne; ++n)
      r.push_back(sw * (table_units(run.pose(n))(i) - table_units(d.pose[std::size_t(n)])(i)));
  }
}

double sum_sq(const std::vector<double>& r) {
  double c = 0;
  for (double v : r) c += v * v;
  return c;
}

}  // namespace

int ParamLayout::size() const {
  int k = 0;
  for (int i = 0; i < 3; ++i)
    if (modes & mode_bit(i)) k += 3;
  return k + (delay ? 1 : 0) + (prediction ? 1 : 0) + (feedforward_gain ? 1 : 0) + (lag == 1 ? 1 : lag == 2 ? 2 : 0);
}

VecX ParamLayout::pack(const PidParams& p) const {
  VecX x(size());
  int k = 0;
  for (int i = 0; i < 3; ++i)
    if (modes & mode_bit(i)) x(k++) = p.K_P(i), x(k++) = p.K_I(i), x(k++) = p.K_D(i);
  if (delay) x(k++) = p.T_dh;
  if (prediction) x(k++) = p.T_hat;
  if (feedforward_gain) x(k++) = p.feedforward_gain;
  if (lag == 1) x(k++) = p.T_n;
  if (lag == 2) x(k++) = p.omega_nm, x(k++) = p.zeta_nm;
  return x;
}

PidParams ParamLayout::unpack(const VecX& x, PidParams p) const {
  int k = 0;
  for (int i = 0; i < 3; ++i)
    if (modes & mode_bit(i)) p.K_P(i) = x(k++), p.K_I(i) = x(k++), p.K_D(i) = x(k++);
  if (delay) {
    p.T_dh = x(k++);
    if (!prediction) p.T_hat = video_delay + p.T_dh;
  }
  if (prediction) p.T_hat = x(k++);
  if (feedforward_gain) p.feedforward_gain = x(k++);
  if (lag) p.lag = lag;
  if (lag == 1) p.T_n = x(k++);
  if (lag == 2) p.omega_nm = x(k++), p.zeta_nm = x(k++);
  return p;
}

void ParamLayout::bounds(const ParamBounds& b, VecX& lo, VecX& hi) const {
  lo.resize(size());
  hi.resize(size());
  int k = 0;
  for (int i = 0; i < 3; ++i)
    if (modes & mode_bit(i)) {
      lo(k) = b.K_P_lo(i), hi(k++) = b.K_P_hi(i);
      lo(k) = b.K_I_lo(i), hi(k++) = b.K_I_hi(i);
      lo(k) = b.K_D_lo(i), hi(k++) = b.K_D_hi(i);
    }
  if (delay) lo(k) = b.T_dh_lo, hi(k++) = b.T_dh_hi;
  if (prediction) lo(k) = b.T_hat_lo, hi(k++) = b.T_hat_hi;
  if (feedforward_gain) lo(k) = b.g_lo, hi(k++) = b.g_hi;
  if (lag == 1) lo(k) = b.T_n_lo, hi(k++) = b.T_n_hi;
  if (lag == 2) {
    lo(k) = b.omega_nm_lo, hi(k++) = b.omega_nm_hi;
    lo(k) = b.zeta_nm_lo, hi(k++) = b.zeta_nm_hi;
  }
}

std::vector<std::string> ParamLayout::names() const {
  std::vector<std::string> v;
  for (int i = 0; i < 3; ++i)
    if (modes & mode_bit(i)) {
      v.push_back(std::string("K_P_") + kModeName[i]);
      v.push_back(std::string("K_I_") + kModeName[i]);
      v.push_back(std::string("K_D_") + kModeName[i]);
    }
  if (delay) v.push_back("T_dh");
  if (prediction) v.push_back("T_hat");
  if (feedforward_gain) v.push_back("g");
  if (lag == 1) v.push_back("T_n");
  if (lag == 2) v.push_back("omega_nm"), v.push_back("zeta_nm");
  return v;
}

std::vector<std::string> ParamLayout::units() const {
  std::vector<std::string> v;
  for (int i = 0; i < 3; ++i)
    if (modes & mode_bit(i)) {
      v.push_back(kModeUnitP[i]);
      v.push_back(kModeUnitI[i]);
      v.push_back(kModeUnitD[i]);
    }
  if (delay) v.push_back("s");
  if (prediction) v.push_back("s");
  if (feedforward_gain) v.push_back("1");
  if (lag == 1) v.push_back("s");
  if (lag == 2) v.push_back("rad/s"), v.push_back("1");
  return v;
}

void window_ticks(const PreparedRun& run, double start, double end, int& nb, int& ne) {
  using K = IdentError::Kind;
  const double dur = run.h * double(run.size());  // the samples cover [t0, t0 + N h)
  std::ostringstream o;
  if (!std::isfinite(start) || !std::isfinite(end) || start < 0 || end <= start) {
    o << "identification window [" << start << ", " << end << "] s is not an interval starting at or after 0";
    throw IdentError(K::kWindow, o.str());
  }
  if (end > dur + 0.5 * run.h) {
    o << "the run lasts " << dur << " s (" << run.size() << " samples), too short for the identification window ["
      << start << ", " << end << "] s";
    throw IdentError(start < dur ? K::kTooShort : K::kWindow, o.str());
  }
  nb = int(std::lround(start / run.h));
  // [start, end): window / h samples (an FFT-friendly count for round windows)
  ne = std::min(run.size(), int(std::lround(end / run.h)));
  if (ne - nb < 20) {
    o << "identification window [" << start << ", " << end << "] s holds " << (ne - nb)
      << " samples; at least 20 are needed";
    throw IdentError(K::kTooShort, o.str());
  }
}

void output_residuals(const PreparedRun& run, const LoopData& d, unsigned modes, int nb, int ne, const Vec3& w,
                      std::vector<double>& r) {
  std::vector<double> part;
  residuals(run, d, modes, nb, ne, w, part);
  r.insert(r.end(), part.begin(), part.end());
}

namespace {

// Yule-Walker AR(p) of a series (Levinson-Durbin, so the model is stationary), order by BIC up to
// max_order; returns the coefficients a (x_t = sum a_k x_t-k + w_t) and sets the innovation variance
Eigen::VectorXd yule_walker(const Eigen::VectorXd& x, int max_order, double& sigma2) {
  const Eigen::Index T = x.size();
  const Eigen::VectorXd c = x.array() - x.mean();
  Eigen::VectorXd acov(max_order + 1);
  for (int l = 0; l <= max_order; ++l) acov(l) = c.head(T - l).dot(c.tail(T - l)) / double(T);
  sigma2 = acov(0);
  Eigen::VectorXd best = Eigen::VectorXd::Zero(0), a = Eigen::VectorXd::Zero(0);
  if (acov(0) <= 0) return best;
  double best_bic = double(T) * std::log(acov(0)), e = acov(0), best_sigma2 = acov(0);
  for (int k = 1; k <= max_order; ++k) {
    // Levinson-Durbin step
    double num = acov(k);
    for (int j = 1; j < k; ++j) num -= a(j - 1) * acov(k - j);
    const double refl = num / e;
    Eigen::VectorXd next(k);
    for (int j = 1; j < k; ++j) next(j - 1) = a(j - 1) - refl * a(k - j - 1);
    next(k - 1) = refl;
    a = next;
    e *= (1.0 - refl * refl);
    if (e <= 0) break;
    const double bic = double(T) * std::log(e) + double(k) * std::log(double(T));
    if (bic < best_bic) best_bic = bic, best = a, best_sigma2 = e;
  }
  sigma2 = best_sigma2;
  return best;
}

// the residual noise model of the prediction-error stage: per mode, x_t = sum a_k x_t-k + w_t
constexpr int kMaxAr = 24;
struct NoiseModel {
  Eigen::VectorXd a[3];
  double sigma[3] = {1, 1, 1};  // innovation standard deviation [m | deg]
};

// raw output residual of mode i over the window: x, y [m], psi [deg]
void mode_residual(const PreparedRun& run, const LoopData& d, int i, int nb, int ne, Eigen::VectorXd& e) {
  e.resize(ne - nb);
  for (int n = nb; n < ne; ++n)
    e(n - nb) = table_units(run.pose(n))(i) - table_units(d.pose[std::size_t(n)])(i);
}

// AR(p) of a series by least squares (the covariance method), order by BIC up to max_order.
// Not Yule-Walker: an output residual is smooth, close to an integrated process, and Yule-Walker's
// estimates are badly biased near the unit circle (its innovation variance varied five-fold
// between remnant seeds of one run); least squares is not. A(q) is only used as a whitening FIR
// filter, so it need not be stationary. Every order is fitted on the same samples, from the
// lagged products computed once.
Eigen::VectorXd ar_least_squares(const Eigen::VectorXd& x, int max_order, double& sigma2) {
  const Eigen::Index T = x.size(), P = max_order, R = T - P;
  Eigen::MatrixXd X(R, P + 1);  // column 0: x_t, column k: x_t-k
  for (Eigen::Index k = 0; k <= P; ++k) X.col(k) = x.segment(P - k, R);
  const Eigen::MatrixXd G = X.transpose() * X;
  double best_bic = double(R) * std::log(std::max(G(0, 0) / double(R), 1e-300));
  sigma2 = G(0, 0) / double(R);
  Eigen::VectorXd best = Eigen::VectorXd::Zero(0);
  for (Eigen::Index p = 1; p <= P; ++p) {
    const Eigen::MatrixXd A = G.block(1, 1, p, p);
    const Eigen::VectorXd b = G.block(1, 0, p, 1);
    const Eigen::LDLT<Eigen::MatrixXd> ldlt(A);
    if (ldlt.info() != Eigen::Success) break;
    const Eigen::VectorXd a = ldlt.solve(b);
    const double s2 = (G(0, 0) - 2.0 * a.dot(b) + a.dot(A * a)) / double(R);
    if (!(s2 > 0) || !a.allFinite()) break;
    const double bic = double(R) * std::log(s2) + double(p) * std::log(double(R));
    if (bic < best_bic) best_bic = bic, best = a, sigma2 = s2;
  }
  return best;
}

NoiseModel noise_model(const PreparedRun& run, const LoopData& d, unsigned modes, int nb, int ne) {
  NoiseModel m;
  Eigen::VectorXd e;
  for (int i = 0; i < 3; ++i) {
    if (!(modes & mode_bit(i))) continue;
    mode_residual(run, d, i, nb, ne, e);
    double s2 = 0;
    m.a[i] = ar_least_squares(e, kMaxAr, s2);
    m.sigma[i] = std::sqrt(std::max(s2, 1e-30));
  }
  return m;
}

// whitened residuals (A(q) e) / sigma per mode, the first kMaxAr ticks left out (every mode the
// same length, so the series stay separable)
void whitened_residuals(const PreparedRun& run, const LoopData& d, unsigned modes, int nb, int ne,
                        const NoiseModel& m, Eigen::VectorXd& r) {
  int M = 0;
  for (int i = 0; i < 3; ++i) M += (modes & mode_bit(i)) ? 1 : 0;
  const int T = ne - nb - kMaxAr;
  r.resize(Eigen::Index(M) * T);
  Eigen::VectorXd e;
  Eigen::Index j = 0;
  for (int i = 0; i < 3; ++i) {
    if (!(modes & mode_bit(i))) continue;
    mode_residual(run, d, i, nb, ne, e);
    const Eigen::VectorXd& a = m.a[i];
    for (int n = kMaxAr; n < ne - nb; ++n) {
      double v = e(n);
      for (Eigen::Index k = 1; k <= a.size(); ++k) v -= a(k - 1) * e(n - k);
      r(j++) = v / m.sigma[i];
    }
  }
}

// the regularised upper incomplete gamma Q(a, x) (series below a + 1, continued fraction above)
double gamma_q(double a, double x) {
  if (x <= 0) return 1.0;
  const double lg = std::lgamma(a);
  if (x < a + 1.0) {
    double ap = a, sum = 1.0 / a, del = sum;
    for (int n = 0; n < 500; ++n) {
      ap += 1.0;
      del *= x / ap;
      sum += del;
      if (std::abs(del) < std::abs(sum) * 1e-14) break;
    }
    return std::max(0.0, 1.0 - sum * std::exp(-x + a * std::log(x) - lg));
  }
  double b = x + 1.0 - a, c = 1e300, d = 1.0 / b, hh = d;
  for (int i = 1; i < 500; ++i) {
    const double an = -i * (i - a);
    b += 2.0;
    d = an * d + b;
    if (std::abs(d) < 1e-300) d = 1e-300;
    c = b + an / c;
    if (std::abs(c) < 1e-300) c = 1e-300;
    d = 1.0 / d;
    const double del = d * c;
    hh *= del;
    if (std::abs(del - 1.0) < 1e-14) break;
  }
  return std::exp(-x + a * std::log(x) - lg) * hh;
}

}  // namespace

Whiteness ljung_box(const Eigen::VectorXd& e, int lags) {
  Whiteness w;
  const Eigen::Index T = e.size();
  w.lags = int(std::min<Eigen::Index>(lags, T / 4));
  if (w.lags < 1) return w;
  const Eigen::VectorXd c = e.array() - e.mean();
  const double c0 = c.squaredNorm();
  if (!(c0 > 0)) return w;
  double q = 0;
  for (int k = 1; k <= w.lags; ++k) {
    const double rho = c.head(T - k).dot(c.tail(T - k)) / c0;
    q += rho * rho / double(T - k);
  }
  w.Q = double(T) * double(T + 2) * q;
  w.p = gamma_q(0.5 * w.lags, 0.5 * w.Q);
  return w;
}

Eigen::MatrixXd ls_covariance(const Eigen::MatrixXd& J, const Eigen::VectorXd& r, bool correlated, int T) {
  const Eigen::Index N = J.rows(), p = J.cols();
  const Eigen::MatrixXd JtJ = J.transpose() * J;
  const Eigen::MatrixXd Jinv = JtJ.completeOrthogonalDecomposition().pseudoInverse();
  if (!correlated || T <= 0 || N % T != 0) {
    const double s2 = r.squaredNorm() / double(std::max<Eigen::Index>(1, N - p));
    return s2 * Jinv;
  }
  // serially correlated residuals: model each mode's residual series as AR(p), so that its
  // covariance is Sigma = sigma^2 H H^T (H: the impulse response of 1/A(q) as a Toeplitz matrix),
  // and use the sandwich (J^T J)^-1 J^T Sigma J (J^T J)^-1, with H^T J by filtering J backwards in time
  const Eigen::Index M = N / T;
  Eigen::MatrixXd S = Eigen::MatrixXd::Zero(p, p);
  for (Eigen::Index m = 0; m < M; ++m) {
    double sigma2 = 0;
    const Eigen::VectorXd a = yule_walker(r.segment(m * T, T), 6, sigma2);
    Eigen::MatrixXd G = J.middleRows(m * T, T);
    for (Eigen::Index t = T - 1; t >= 0; --t)
      for (Eigen::Index k = 1; k <= a.size() && t + k < T; ++k) G.row(t) += a(k - 1) * G.row(t + k);
    S += sigma2 * G.transpose() * G;
  }
  const double dof = double(N) / double(std::max<Eigen::Index>(1, N - p));
  return dof * Jinv * S * Jinv;
}

std::vector<ParamEstimate> param_estimates(const ParamLayout& layout, const VecX& x, const Eigen::MatrixXd& cov,
                                           const VecX& lo, const VecX& hi, const VecX& seed, double window_s,
                                           std::vector<std::string>& warnings) {
  const auto names = layout.names();
  const auto units = layout.units();
  const Eigen::VectorXd se = cov.diagonal().cwiseMax(0.0).cwiseSqrt();
  std::vector<ParamEstimate> out;
  for (int k = 0; k < layout.size(); ++k) {
    ParamEstimate e;
    e.name = names[std::size_t(k)];
    e.unit = units[std::size_t(k)];
    e.value = x(k);
    e.se = se(k);
    e.lo95 = x(k) - 1.96 * se(k);
    e.hi95 = x(k) + 1.96 * se(k);
    e.seed = seed(k);
    const double width = hi(k) - lo(k);
    e.at_bound = x(k) - lo(k) < 1e-6 * width || hi(k) - x(k) < 1e-6 * width;
    // poorly determined: the data fix it to no better than +/-50% (95%), or its interval
    // reaches past the bounds
    e.poorly_determined = !std::isfinite(se(k)) || 1.96 * se(k) > 0.5 * std::abs(x(k)) ||
                          e.lo95 < lo(k) - 0.5 * width || e.hi95 > hi(k) + 0.5 * width;
    if (e.poorly_determined) {
      std::ostringstream m;
      m << e.name << " is poorly determined by the data over the window: " << e.value << " +/- " << 1.96 * e.se
        << " " << e.unit << " (95%)";
      if (e.name.rfind("K_I", 0) == 0)
        m << "; an integral gain this small acts over minutes, so a " << window_s
          << " s window hardly constrains it";
      warnings.push_back(m.str());
    }
    if (e.at_bound) warnings.push_back(e.name + " sits on its bound; widen the bounds or check the data");
    out.push_back(e);
  }
  return out;
}

TimeDomainResult identify_time_domain(const PreparedRun& run, const TimeDomainOptions& o) {
  using K = IdentError::Kind;
  if ((o.modes & kAllModes) == 0) throw IdentError(K::kBadOption, "no mode to identify");
  if (o.plant == Plant::kNonlinear && o.filter.cutoff_hz > 0)
    throw IdentError(K::kBadOption, "the low-pass reference filter is available with the linear plant only");
  if (o.lag < 0 || o.lag > 2) throw IdentError(K::kBadOption, "the neuromuscular lag is of order 0, 1 or 2");
  if (o.plant == Plant::kNonlinear && o.lag != 0)
    throw IdentError(K::kBadOption, "the neuromuscular-lag structures are fitted on the linear plant only");
  int nb = 0, ne = 0;
  window_ticks(run, o.window_start, o.window_end, nb, ne);
  const Vec3 w = mode_weights(run, nb, ne);

  TimeDomainResult out;
  // seed: equation error on the recorded perception
  EquationErrorOptions eo;
  eo.modes = o.modes;
  eo.window_start = o.window_start;
  eo.window_end = o.window_end;
  eo.base = o.base;
  eo.estimate_delay = o.estimate_delays;
  eo.tie_prediction = o.tie_prediction;
  eo.delay_min = o.bounds.T_dh_lo;
  eo.delay_max = o.bounds.T_dh_hi;
  eo.estimate_feedforward_gain = o.estimate_feedforward_gain;
  eo.g_min = o.bounds.g_lo;
  eo.g_max = o.bounds.g_hi;
  out.seed = equation_error(run, eo);

  Evaluator ev{run, std::make_unique<LinearLoop>(run, o.filter), nullptr, {}, 0, ne};
  if (o.plant == Plant::kNonlinear) ev.nonlinear = std::make_unique<NonlinearLoop>(run);

  ParamLayout layout;
  layout.modes = o.modes & kAllModes;
  layout.delay = o.estimate_delays;
  layout.prediction = o.estimate_delays && !o.tie_prediction;
  layout.feedforward_gain = o.estimate_feedforward_gain && o.base.feedforward;
  layout.lag = o.lag;
  layout.video_delay = run.setup.video_delay;
  VecX lo, hi;
  layout.bounds(o.bounds, lo, hi);
  // the seed inside the bounds (the lag from the base's time constants: the equation error has none)
  out.seed.pid.lag = o.lag;
  if (o.lag == 2) out.seed.pid.omega_nm = 6.0, out.seed.pid.zeta_nm = 0.7;
  // the equation error has no lag, so its delay holds the lag's too: start the lag structures
  // from the delay less the lag's low-frequency equivalent (T_n; 2 zeta / omega)
  if (o.lag && o.estimate_delays) {
    const double eq = o.lag == 1 ? out.seed.pid.T_n : 2.0 * out.seed.pid.zeta_nm / out.seed.pid.omega_nm;
    out.seed.pid.T_dh = std::max(o.bounds.T_dh_lo, out.seed.pid.T_dh - eq);
    if (o.tie_prediction) out.seed.pid.T_hat = run.setup.video_delay + out.seed.pid.T_dh;
  }
  PidParams seed = out.seed.pid;
  VecX x0 = layout.pack(seed).cwiseMax(lo).cwiseMin(hi);

  std::vector<double> rbuf;
  // a misfit of 1e-6 of the tracking-error variance per sample is a perfect fit: converged
  OptimOptions optim = o.optim;
  if (o.lag) optim.starts = std::max(optim.starts, 6);  // the delay-lag ridge has more than one basin
  if (optim.stopval < 0) optim.stopval = 1e-12 * double(ne - nb);
  auto fit = [&](const ParamLayout& lay, const VecX& start, const VecX& l, const VecX& u, Plant plant,
                 unsigned simulated, const OptimOptions& opt, const PidParams& base) {
    Objective f = [&](const VecX& x) {
      ev.simulate(lay.unpack(x, base), plant, simulated);
      residuals(run, ev.data, lay.modes, nb, ne, w, rbuf);
      return sum_sq(rbuf);
    };
    return minimize(f, start, l, u, opt);
  };

  OptimResult res;
  PidParams best = seed;
  if (o.coupling == Coupling::kPerMode && o.plant == Plant::kLinear) {
    // one mode at a time, the others following the recording; delays then polished jointly
    res.converged = true;
    for (int i = 0; i < 3; ++i) {
      if (!(layout.modes & mode_bit(i))) continue;
      ParamLayout one;
      one.modes = mode_bit(i);
      one.feedforward_gain = layout.feedforward_gain;
      one.lag = layout.lag;
      one.video_delay = layout.video_delay;
      VecX l1, u1;
      one.bounds(o.bounds, l1, u1);
      const OptimResult r1 = fit(one, one.pack(best).cwiseMax(l1).cwiseMin(u1), l1, u1, Plant::kLinear,
                                 mode_bit(i), optim, best);
      best = one.unpack(r1.x, best);
      res.converged = res.converged && r1.converged;
      res.evaluations += r1.evaluations;
      for (const auto& m : r1.minima) res.minima.push_back(m);
      if (!r1.converged) res.message = std::string("mode ") + kModeName[i] + ": " + r1.message;
    }
    if (layout.delay) {
      OptimOptions polish = optim;
      polish.starts = 1;
      const OptimResult r2 = fit(layout, layout.pack(best), lo, hi, Plant::kLinear, kAllModes, polish, best);
      best = layout.unpack(r2.x, best);
      res.converged = res.converged && r2.converged;
      res.evaluations += r2.evaluations;
      if (!r2.converged) res.message = "delay polish: " + r2.message;
    }
    if (res.message.empty()) res.message = "converged";
  } else {
    // global stage (multi-start) on the linear plant, which is cheap
    res = fit(layout, x0, lo, hi, Plant::kLinear, kAllModes, optim, seed);
    best = layout.unpack(res.x, seed);
  }
  OptimOptions local = optim;
  local.starts = 1;
  local.initial_step = 0.01;
  if (o.plant == Plant::kNonlinear) {
    // the local stage on the full nested loop, from the better (on that loop) of the linear
    // optimum and the equation-error seed
    OptimOptions nl = local;
    nl.local_evals = o.nonlinear_evals;
    Objective f = [&](const VecX& xv) {
      ev.simulate(layout.unpack(xv, seed), Plant::kNonlinear, kAllModes);
      residuals(run, ev.data, layout.modes, nb, ne, w, rbuf);
      return sum_sq(rbuf);
    };
    VecX start = layout.pack(best);
    if (f(x0) < f(start)) start = x0;
    const OptimResult r2 = minimize(f, start, lo, hi, nl);
    best = layout.unpack(r2.x, seed);
    res.converged = res.converged && r2.converged;
    if (!r2.converged) res.message = "nonlinear local stage: " + r2.message;
    res.evaluations += r2.evaluations;
  }
  // the prediction-error stage (linear plant): the fit on the residuals whitened by their own AR
  // noise model, the model re-estimated at the refined point once
  NoiseModel noise;
  const int T_white = ne - nb - kMaxAr;
  if (o.prewhiten && o.plant == Plant::kLinear && T_white > 20) {
    OptimOptions pe = optim;
    pe.starts = 1;
    pe.local_evals = 30 * (layout.size() + 1);
    pe.stopval = -1;
    // two passes on the parameters of lay from p, the noise model re-estimated before each
    auto stage = [&](const ParamLayout& lay, PidParams p, OptimResult& last) {
      VecX l, u;
      lay.bounds(o.bounds, l, u);
      for (int pass = 0; pass < 2; ++pass) {
        ev.simulate(p, Plant::kLinear, kAllModes);
        residuals(run, ev.data, layout.modes, nb, ne, w, rbuf);
        // a perfect fit leaves nothing to model: the output-error optimum stands
        if (sum_sq(rbuf) <= optim.stopval) break;
        noise = noise_model(run, ev.data, layout.modes, nb, ne);
        Residuals fw = [&](const VecX& xv, VecX& r) {
          ev.simulate(lay.unpack(xv, p), Plant::kLinear, kAllModes);
          whitened_residuals(run, ev.data, layout.modes, nb, ne, noise, r);
        };
        last = minimize_least_squares(fw, lay.pack(p), l, u, pe);
        p = lay.unpack(last.x, p);
        res.evaluations += last.evaluations;
        out.prewhitened = true;
      }
      return p;
    };
    // a fitted delay (and a free prediction) first stays at its output-error estimate and the
    // gains are refined. In the whitened cost the delay lies on a nearly flat ridge with K_D and
    // K_I, along which a free stage drifted it long (+0.01-0.03 s on average, +0.3 s for one
    // remnant seed of 12 for a cost only 7 lower; IDENTIFICATION.md, "Known gaps"). So the
    // delay moves only when the whitened data ask for it: a likelihood-ratio test of the held
    // delay against the free one (both under the free stage's noise model; the whitened cost is
    // chi-squared with unit innovation variance), at the 0.1 % level of chi-squared with one
    // degree of freedom (two with a free prediction). The
    // delay's interval comes from the whitened Jacobian below either way
    ParamLayout held = layout;
    held.delay = false, held.prediction = false;
    OptimResult last;
    best = stage(held, best, last);
    if (out.prewhitened && (layout.delay || layout.prediction)) {
      const double chi2_999 = layout.delay && layout.prediction ? 13.82 : 10.83;
      OptimResult last_free;
      const PidParams moved = stage(layout, best, last_free);
      Eigen::VectorXd r_held, r_moved;
      ev.simulate(best, Plant::kLinear, kAllModes);
      whitened_residuals(run, ev.data, layout.modes, nb, ne, noise, r_held);
      ev.simulate(moved, Plant::kLinear, kAllModes);
      whitened_residuals(run, ev.data, layout.modes, nb, ne, noise, r_moved);
      const double lr = r_held.squaredNorm() - r_moved.squaredNorm();
      if (lr > chi2_999) best = moved, last = last_free;
    }
    if (out.prewhitened) {
      res.converged = res.converged && last.converged;
      if (!last.converged) res.message = "prediction-error stage: " + last.message;
    }
    if (out.prewhitened)
      for (int i = 0; i < 3; ++i) out.ar_order[i] = int(noise.a[i].size());
  }

  out.pid = best;
  out.minima = res.minima;
  out.chosen = res.chosen;
  out.converged = res.converged;
  out.status = res.message;

  // the residual Jacobian at the optimum, central differences on the chosen plant
  const VecX x = layout.pack(best);
  const int p = layout.size();
  std::vector<double> r0;
  ev.simulate(best, o.plant, kAllModes);
  residuals(run, ev.data, layout.modes, nb, ne, w, r0);
  out.cost = sum_sq(r0);
  Eigen::MatrixXd J(Eigen::Index(r0.size()), p);
  // central differences on the linear plant; forward ones on the (costly) nonlinear loop
  const bool central = o.plant == Plant::kLinear;
  for (int k = 0; k < p && !out.prewhitened; ++k) {
    const double step = (central ? 1e-4 : 1e-5) * (hi(k) - lo(k));
    VecX xp = x, xm = x;
    xp(k) += step;
    xm(k) -= step;
    std::vector<double> rp, rm;
    ev.simulate(layout.unpack(xp, best), o.plant, kAllModes);
    residuals(run, ev.data, layout.modes, nb, ne, w, rp);
    if (central) {
      ev.simulate(layout.unpack(xm, best), o.plant, kAllModes);
      residuals(run, ev.data, layout.modes, nb, ne, w, rm);
    }
    for (std::size_t j = 0; j < r0.size(); ++j)
      J(Eigen::Index(j), k) = central ? (rp[j] - rm[j]) / (2 * step) : (rp[j] - r0[j]) / step;
  }
  Eigen::VectorXd rv = Eigen::Map<const Eigen::VectorXd>(r0.data(), Eigen::Index(r0.size()));
  int series = ne - nb;
  if (out.prewhitened) {
    // the Jacobian of the whitened residuals (central differences, the noise model held)
    Eigen::VectorXd w0, wp, wm;
    ev.simulate(best, Plant::kLinear, kAllModes);
    // the noise model of the final point's own residual, so the innovations have unit variance
    noise = noise_model(run, ev.data, layout.modes, nb, ne);
    for (int i = 0; i < 3; ++i) out.ar_order[i] = int(noise.a[i].size());
    whitened_residuals(run, ev.data, layout.modes, nb, ne, noise, w0);
    out.whitened_cost = w0.squaredNorm();
    Eigen::MatrixXd Jw(w0.size(), p);
    for (int k = 0; k < p; ++k) {
      const double step = 1e-4 * (hi(k) - lo(k));
      VecX xp = x, xm = x;
      xp(k) += step;
      xm(k) -= step;
      ev.simulate(layout.unpack(xp, best), Plant::kLinear, kAllModes);
      whitened_residuals(run, ev.data, layout.modes, nb, ne, noise, wp);
      ev.simulate(layout.unpack(xm, best), Plant::kLinear, kAllModes);
      whitened_residuals(run, ev.data, layout.modes, nb, ne, noise, wm);
      Jw.col(k) = (wp - wm) / (2 * step);
    }
    J = Jw;
    rv = w0;
    series = T_white;
  }
  const Eigen::MatrixXd cov = ls_covariance(J, rv, o.hac, series);
  // how well posed: the reciprocal condition of J^T J with J's columns scaled to unit norm
  {
    Eigen::MatrixXd Js = J;
    double cmax = 0;
    for (int k = 0; k < p; ++k) cmax = std::max(cmax, J.col(k).norm());
    bool dead = false;
    for (int k = 0; k < p; ++k) {
      const double c = J.col(k).norm();
      if (!(c > 1e-12 * cmax) || !std::isfinite(c)) dead = true;
      else Js.col(k) /= c;
    }
    const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(Js.transpose() * Js);
    const double emax = es.eigenvalues().maxCoeff(), emin = es.eigenvalues().minCoeff();
    out.info_rcond = dead || !(emax > 0) ? 0.0 : std::max(0.0, emin / emax);
  }
  // the residual's whiteness and the innovation variance (the prediction error of the fitted model
  // with its AR noise model, re-estimated at the final point whatever the stage), and the BIC
  if (ne - nb - kMaxAr > 4 * kMaxAr) {
    ev.simulate(best, o.plant, kAllModes);
    const NoiseModel nm = noise_model(run, ev.data, layout.modes, nb, ne);
    Eigen::VectorXd wr;
    whitened_residuals(run, ev.data, layout.modes, nb, ne, nm, wr);
    const int T = ne - nb - kMaxAr;
    out.residual_samples = T;
    int j = 0, M = 0;
    double bic = 0;
    for (int i = 0; i < 3; ++i) {
      if (!(layout.modes & mode_bit(i))) continue;
      out.whiteness[i] = ljung_box(wr.segment(Eigen::Index(j) * T, T));
      out.innovation_var(i) = nm.sigma[i] * nm.sigma[i];
      bic += double(T) * std::log(std::max(out.innovation_var(i), 1e-300));
      ++j, ++M;
    }
    out.bic = bic + double(p) * std::log(double(M) * double(T));
  }
  const Eigen::VectorXd se = cov.diagonal().cwiseMax(0.0).cwiseSqrt();
  out.correlation = cov;
  for (int a = 0; a < p; ++a)
    for (int b = 0; b < p; ++b)
      out.correlation(a, b) = se(a) > 0 && se(b) > 0 ? cov(a, b) / (se(a) * se(b)) : (a == b ? 1.0 : 0.0);

  out.params = param_estimates(layout, x, cov, lo, hi, layout.pack(out.seed.pid), o.window_end - o.window_start,
                               out.warnings);
  if (!out.converged)
    out.warnings.push_back("the optimisation did not converge (" + out.status +
                           "): the parameters are its best point, not a converged estimate");
  out.evaluations = ev.evaluations;
  return out;
}

}  // namespace rovlab::ident

// The residual noise model and statistics of the time-domain fit: the AR fits, the whitening of
// the prediction-error stage (core/IDENTIFICATION.md "Time domain", step 4), the Ljung-Box test
// and the least-squares covariance (step 5); see time_domain_stages.hpp and time_domain.hpp.
#include <Eigen/Dense>
#include <algorithm>
#include <cmath>

#include "time_domain_stages.hpp"

namespace rovlab::ident {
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

// raw output residual y_m,n - y^_m,n of mode i over the window: x, y [m], psi [deg]
void mode_residual(const PreparedRun& run, const LoopData& d, int i, int nb, int ne, Eigen::VectorXd& e) {
  e.resize(ne - nb);
  for (int n = nb; n < ne; ++n)
    e(n - nb) = stages::table_units(run.pose(n))(i) - stages::table_units(d.pose[std::size_t(n)])(i);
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

namespace stages {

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
    // the normal equations of order p: G_11 a = g_10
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

void whiten(const Eigen::VectorXd& e, const Eigen::VectorXd& a, double sigma, double* out) {
  for (Eigen::Index n = kMaxAr; n < e.size(); ++n) {
    // A(q) e_t = e_t - sum_k a_k e_t-k
    double v = e(n);
    for (Eigen::Index k = 1; k <= a.size(); ++k) v -= a(k - 1) * e(n - k);
    out[n - kMaxAr] = v / sigma;
  }
}

// the first kMaxAr ticks left out of every mode, so the series stay the same length and separable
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
    whiten(e, m.a[i], m.sigma[i], r.data() + j);
    if (m.band > 0) band_limit(r.data() + j, T, m.band);
    j += T;
  }
}

void band_limit(double* x, int T, double band) {
  // the Butterworth's two sections, by the bilinear transform with the cut-off prewarped; both
  // forwards (F = F_2 F_1), then both backwards (F^T): L = F^T F, exactly symmetric
  const double K = std::tan(kPi * band);
  for (int dir = 0; dir < 2; ++dir)
    for (const double Q : {0.54119610014619701, 1.3065629648763766}) {
      const double norm = 1.0 / (1.0 + K / Q + K * K);
      const double b0 = K * K * norm, b1 = 2.0 * b0, b2 = b0;
      const double a1 = 2.0 * (K * K - 1.0) * norm, a2 = (1.0 - K / Q + K * K) * norm;
      double x1 = 0, x2 = 0, y1 = 0, y2 = 0;
      for (int k = 0; k < T; ++k) {
        double& v = x[dir == 0 ? k : T - 1 - k];
        const double y = b0 * v + b1 * x1 + b2 * x2 - a1 * y1 - a2 * y2;
        x2 = x1, x1 = v, y2 = y1, y1 = y;
        v = y;
      }
    }
}

Eigen::MatrixXd band_covariance(const Eigen::MatrixXd& J, int T, double band) {
  const Eigen::MatrixXd Jinv = (J.transpose() * J).completeOrthogonalDecomposition().pseudoInverse();
  Eigen::MatrixXd G = J;
  for (Eigen::Index c = 0; c < G.cols(); ++c)
    for (Eigen::Index m = 0; m + T <= G.rows(); m += T) band_limit(G.col(c).data() + m, T, band);
  return Jinv * (G.transpose() * G) * Jinv;
}

}  // namespace stages

Whiteness ljung_box(const Eigen::VectorXd& e, int lags) {
  Whiteness w;
  const Eigen::Index T = e.size();
  w.lags = int(std::min<Eigen::Index>(lags, T / 4));
  if (w.lags < 1) return w;
  const Eigen::VectorXd c = e.array() - e.mean();
  const double c0 = c.squaredNorm();
  if (!(c0 > 0)) return w;
  // Q = T (T + 2) sum_k rho_k^2 / (T - k), chi-square with L degrees of freedom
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
  // white residuals: s^2 (J^T J)^-1, s^2 = |r|^2 / (N - p)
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

}  // namespace rovlab::ident

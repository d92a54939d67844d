// Tests of core/src/ident/time_domain_stages.cpp and time_domain_noise.cpp: each stage of the
// time-domain fit on a constructed case whose answer is known in closed form.
#include <gtest/gtest.h>

#include <cmath>
#include <tuple>
#include <vector>

#include "rovlab/core/disturbance.hpp"
#include "time_domain_stages.hpp"

namespace rovlab::ident::stages {
namespace {

// a run of n samples at h = 0.1 s: pose(t) and the intended path eta_h,r(t) (x, y [m], psi [rad])
template <class Pose, class Path>
PreparedRun constructed_run(int n, Pose pose, Path path) {
  PreparedRun run;
  for (int k = 0; k < n; ++k) {
    Sample s;
    s.t = 0.1 * k;
    const Vec3 p = pose(k);
    s.eta(kX) = p(0), s.eta(kY) = p(1), s.eta(kYaw) = p(2);
    s.eta_hr = path(k);
    run.samples.push_back(s);
  }
  return run;
}

// an AR(2) series e_t = a_1 e_t-1 + a_2 e_t-2 + sigma w_t and its innovations w
void ar2(double a1, double a2, double sigma, int T, std::uint64_t seed, Eigen::VectorXd& e, Eigen::VectorXd& w) {
  Rng rng(seed);
  e.setZero(T);
  w.setZero(T);
  for (int t = 0; t < T; ++t) {
    w(t) = rng.normal();
    e(t) = sigma * w(t) + (t >= 1 ? a1 * e(t - 1) : 0.0) + (t >= 2 ? a2 * e(t - 2) : 0.0);
  }
}

TEST(IdentTimeDomainStages, ModeWeightsAreTheInverseTrackingErrorVarianceOverTheWindow) {
  // over the window [100, 300): x errs by +/-0.1 m (variance 0.01), y by a constant 2 m
  // (variance 0: the 1 mm floor), psi by 1 deg +/- 0.5 deg (variance 0.25 deg^2); outside the
  // window x errs by 5 m, which must not count
  const auto run = constructed_run(
      400,
      [](int k) {
        const double sx = (k % 2 ? 0.1 : -0.1) * (k >= 100 && k < 300 ? 1.0 : 50.0);
        return Vec3(3.0 + sx, 2.0, (1.0 + (k % 2 ? 0.5 : -0.5)) * kDeg);
      },
      [](int) { return Vec3(3.0, 0.0, 0.0); });
  const Vec3 w = mode_weights(run, 100, 300);
  EXPECT_NEAR(w(0), 1.0 / 0.01, 1e-6);
  EXPECT_DOUBLE_EQ(w(1), 1.0 / 1e-6);
  EXPECT_NEAR(w(2), 1.0 / 0.25, 1e-9);
  // errors that never vary: every mode at its floor, 1 mm, 1 mm, 0.1 deg
  const auto still =
      constructed_run(50, [](int) { return Vec3(1.0, 2.0, 3.0 * kDeg); }, [](int) { return Vec3::Zero(); });
  const Vec3 f = mode_weights(still, 0, 50);
  EXPECT_NEAR(f(0), 1e6, 1e-3);
  EXPECT_NEAR(f(1), 1e6, 1e-3);
  EXPECT_NEAR(f(2), 1e2, 1e-6);
}

TEST(IdentTimeDomainStages, ResidualsAreWeightedInTableUnitsModeAfterMode) {
  // the model misses x by 0.2 m and psi by 0.01 rad at every tick: residuals sqrt(w) * (y - y^),
  // psi in degrees, only the modes asked, x's series before psi's
  const auto run = constructed_run(10, [](int) { return Vec3(1.0, 0.0, 0.0); }, [](int) { return Vec3::Zero(); });
  LoopData d;
  d.pose.assign(10, Vec3(0.8, 0.0, -0.01));
  std::vector<double> r = {42.0};
  residuals(run, d, mode_bit(0) | mode_bit(2), 2, 6, Vec3(4.0, 9.0, 0.25), r);
  ASSERT_EQ(r.size(), 8u);  // cleared first
  for (int n = 0; n < 4; ++n) {
    EXPECT_NEAR(r[std::size_t(n)], 2.0 * 0.2, 1e-12);
    EXPECT_NEAR(r[std::size_t(4 + n)], 0.5 * 0.01 / kDeg, 1e-12);
  }
}

TEST(IdentTimeDomainStages, FreeParametersFollowTheOptions) {
  TimeDomainOptions o;
  o.modes = mode_bit(1);
  ParamLayout l = free_parameters(o, 0.5);
  EXPECT_EQ(l.size(), 3);  // K_P, K_I, K_D of y
  o.estimate_delays = true;
  EXPECT_EQ(free_parameters(o, 0.5).size(), 4);  // + T_dh, T^ tied to it
  o.tie_prediction = false;
  EXPECT_EQ(free_parameters(o, 0.5).names().back(), "T_hat");
  // g only with a feed-forward to scale
  o.estimate_feedforward_gain = true;
  o.base.feedforward = false;
  EXPECT_EQ(free_parameters(o, 0.5).size(), 5);
  o.base.feedforward = true;
  o.lag = 2;
  l = free_parameters(o, 0.7);
  EXPECT_EQ(l.names(), (std::vector<std::string>{"K_P_y", "K_I_y", "K_D_y", "T_dh", "T_hat", "g", "omega_nm",
                                                 "zeta_nm"}));
  EXPECT_DOUBLE_EQ(l.video_delay, 0.7);
}

TEST(IdentTimeDomainStages, AHeldDerivativeIsNoFreeParameterAndUnpacksToZero) {
  // the reduced PID (TimeDomainOptions::fixed_derivative): K_D of the held modes is not in the
  // vector, bounds, names or units, and unpacks to 0 whatever the base holds; a held mode that is
  // not fitted changes nothing
  TimeDomainOptions o;
  o.modes = mode_bit(0) | mode_bit(2);
  o.estimate_delays = true;
  o.fixed_derivative = mode_bit(0) | mode_bit(1);
  const ParamLayout l = free_parameters(o, 0.5);
  EXPECT_EQ(l.fixed_derivative, mode_bit(0));
  EXPECT_EQ(l.names(), (std::vector<std::string>{"K_P_x", "K_I_x", "K_P_psi", "K_I_psi", "K_D_psi", "T_dh"}));
  EXPECT_EQ(l.units().size(), 6u);
  VecX lo, hi;
  l.bounds(o.bounds, lo, hi);
  ASSERT_EQ(lo.size(), 6);
  EXPECT_DOUBLE_EQ(lo(4), o.bounds.K_D_lo(2));
  EXPECT_DOUBLE_EQ(hi(5), o.bounds.T_dh_hi);
  PidParams base;
  base.K_D = Vec3(0.7, 0.8, 0.9);
  base.K_P = Vec3(1.1, 1.2, 1.3);
  const VecX x = l.pack(base);
  EXPECT_EQ(x.size(), 6);
  const PidParams p = l.unpack(x, base);
  EXPECT_EQ(p.K_D(0), 0.0);
  EXPECT_EQ(p.K_D(1), 0.8);  // not fitted: base's
  EXPECT_EQ(p.K_D(2), 0.9);
  EXPECT_EQ(p.K_P, base.K_P);
}

TEST(IdentTimeDomainStages, TheSeedOfALagStructureTakesTheLagOutOfTheDelay) {
  TimeDomainOptions o;
  o.estimate_delays = true;
  PidParams s;
  s.T_dh = 0.35;
  s.T_n = 0.2;
  // first order: T_dh - T_n, the prediction tied
  o.lag = 1;
  PidParams p = s;
  seed_lag(p, o, 0.5);
  EXPECT_EQ(p.lag, 1);
  EXPECT_DOUBLE_EQ(p.T_dh, 0.35 - 0.2);
  EXPECT_DOUBLE_EQ(p.T_hat, 0.5 + p.T_dh);
  // second order: from omega 6 rad/s, zeta 0.7, T_dh - 2 zeta / omega
  o.lag = 2;
  p = s;
  seed_lag(p, o, 0.5);
  EXPECT_DOUBLE_EQ(p.omega_nm, 6.0);
  EXPECT_DOUBLE_EQ(p.zeta_nm, 0.7);
  EXPECT_DOUBLE_EQ(p.T_dh, 0.35 - 2.0 * 0.7 / 6.0);
  // never below the bound; T^ left alone when untied
  o.lag = 1;
  o.bounds.T_dh_lo = 0.3;
  o.tie_prediction = false;
  p = s;
  p.T_hat = 2.0;
  seed_lag(p, o, 0.5);
  EXPECT_DOUBLE_EQ(p.T_dh, 0.3);
  EXPECT_DOUBLE_EQ(p.T_hat, 2.0);
  // fixed delays, or no lag: the equation-error seed stands
  o.estimate_delays = false;
  p = s;
  seed_lag(p, o, 0.5);
  EXPECT_DOUBLE_EQ(p.T_dh, 0.35);
  o.estimate_delays = true;
  o.lag = 0;
  p = s;
  seed_lag(p, o, 0.5);
  EXPECT_DOUBLE_EQ(p.T_dh, 0.35);
  EXPECT_EQ(p.lag, 0);
}

TEST(IdentTimeDomainStages, FitOptionsGiveALagSixStartsAndAPerfectFitItsLevel) {
  TimeDomainOptions o;
  OptimOptions f = fit_options(o, 2500);
  EXPECT_EQ(f.starts, o.optim.starts);
  EXPECT_DOUBLE_EQ(f.stopval, 1e-12 * 2500);
  o.lag = 1;
  o.optim.stopval = 0.5;
  f = fit_options(o, 2500);
  EXPECT_EQ(f.starts, 6);
  EXPECT_DOUBLE_EQ(f.stopval, 0.5);  // asked for: kept
  o.optim.starts = 9;
  EXPECT_EQ(fit_options(o, 2500).starts, 9);
}

TEST(IdentTimeDomainStages, CheckOptionsRefusesWhatNoStageCanHonour) {
  TimeDomainOptions o;
  EXPECT_NO_THROW(check_options(o));
  o.modes = 0;
  EXPECT_THROW(check_options(o), IdentError);
  o = {};
  o.lag = 3;
  EXPECT_THROW(check_options(o), IdentError);
  // the linear plant's own: the lag structures and the reference filter
  o = {};
  o.plant = Plant::kNonlinear;
  o.lag = 1;
  EXPECT_THROW(check_options(o), IdentError);
  o.lag = 0;
  EXPECT_NO_THROW(check_options(o));
  o.filter.cutoff_hz = 0.3;
  EXPECT_THROW(check_options(o), IdentError);
  // the prediction-error stage's band: 0 (all of it) or a positive frequency
  o = {};
  o.pe_band_hz = 0.3;
  EXPECT_NO_THROW(check_options(o));
  for (const double bad : {-0.1, std::nan("")}) {
    o.pe_band_hz = bad;
    EXPECT_THROW(check_options(o), IdentError) << bad;
  }
}

TEST(IdentTimeDomainStages, TheIntervalsOfALinearLeastSquaresProblemAreTheTextbookOnes) {
  // the straight line y_t = b_0 + b_1 t + noise, t = 0..N-1, through the stage's own difference
  // Jacobian: var(b_1) = s^2 / sum (t - t_mean)^2, var(b_0) = s^2 (1/N + t_mean^2 / sum (t - t_mean)^2)
  const int N = 200;
  Rng rng(11);
  Eigen::VectorXd y(N), t(N);
  for (int k = 0; k < N; ++k) t(k) = k, y(k) = 1.5 + 0.02 * k + 0.3 * rng.normal();
  int calls = 0;
  const Residuals f = [&](const VecX& x, VecX& r) {
    ++calls;
    r = y - (x(0) + x(1) * t.array()).matrix();
  };
  // at the least-squares solution
  const double tm = t.mean(), Stt = (t.array() - tm).square().sum();
  const double b1 = ((t.array() - tm) * (y.array() - y.mean())).sum() / Stt, b0 = y.mean() - b1 * tm;
  const VecX x = (VecX(2) << b0, b1).finished(), lo = VecX::Constant(2, -10.0), hi = VecX::Constant(2, 10.0);
  VecX r0;
  f(x, r0);
  for (const bool central : {true, false}) {
    calls = 0;
    const Eigen::MatrixXd J = difference_jacobian(f, x, r0, lo, hi, 1e-4, central);
    EXPECT_EQ(calls, central ? 4 : 2);
    // r = y - b_0 - b_1 t: dr/db_0 = -1, dr/db_1 = -t
    for (int k = 0; k < N; ++k) {
      EXPECT_NEAR(J(k, 0), -1.0, 1e-8);
      EXPECT_NEAR(J(k, 1), -t(k), 1e-6 * N);
    }
    const Eigen::MatrixXd cov = ls_covariance(J, r0, false, N);
    const double s2 = r0.squaredNorm() / (N - 2);
    EXPECT_NEAR(cov(1, 1) / (s2 / Stt), 1.0, 1e-6);
    EXPECT_NEAR(cov(0, 0) / (s2 * (1.0 / N + tm * tm / Stt)), 1.0, 1e-6);
    EXPECT_NEAR(cov(0, 1) / (-s2 * tm / Stt), 1.0, 1e-6);
    // and the 95% intervals of the estimates: +/- 1.96 se (the line as K_P, K_I of x)
    ParamLayout l;
    l.modes = mode_bit(0);
    Eigen::MatrixXd c3 = Eigen::MatrixXd::Zero(3, 3);
    c3.topLeftCorner(2, 2) = cov;
    std::vector<std::string> warnings;
    const auto est = param_estimates(l, (VecX(3) << b0, b1, 0.0).finished(), c3, VecX::Constant(3, -10.0),
                                     VecX::Constant(3, 10.0), VecX::Zero(3), 250.0, warnings);
    EXPECT_NEAR(est[1].hi95 - est[1].value, 1.96 * std::sqrt(s2 / Stt), 1e-9);
  }
}

TEST(IdentTimeDomainStages, InformationRcondIsOneForOrthogonalColumnsAndZeroForADeadOne) {
  // columns of any scale but orthogonal: perfectly posed
  Eigen::MatrixXd J = Eigen::MatrixXd::Zero(4, 3);
  J(0, 0) = 1e-3, J(1, 1) = 5.0, J(2, 2) = 1e4;
  EXPECT_NEAR(information_rcond(J), 1.0, 1e-12);
  // two columns at an angle phi: the scaled J^T J is [[1, c], [c, 1]], c = cos phi
  const double phi = 0.1;
  Eigen::MatrixXd K = Eigen::MatrixXd::Zero(3, 2);
  K(0, 0) = 2.0;
  K(0, 1) = 7.0 * std::cos(phi), K(1, 1) = 7.0 * std::sin(phi);
  const double c = std::cos(phi);
  EXPECT_NEAR(information_rcond(K), (1 - c) / (1 + c), 1e-12);
  // a parameter the residuals do not see, or hardly (below 1e-12 of the largest column)
  J(2, 2) = 1e-12;
  EXPECT_EQ(information_rcond(J), 0.0);
  J(2, 2) = 0.0;
  EXPECT_EQ(information_rcond(J), 0.0);
  J(2, 2) = std::nan("");
  EXPECT_EQ(information_rcond(J), 0.0);
}

TEST(IdentTimeDomainStages, StudentsTAtNinetySevenAndAHalfPercent) {
  EXPECT_DOUBLE_EQ(student_t_975(1), 12.706);
  EXPECT_DOUBLE_EQ(student_t_975(7), 2.365);  // the person's jackknife: 8 blocks
  EXPECT_NEAR(student_t_975(20), 2.086, 2e-3);
  EXPECT_NEAR(student_t_975(30), 2.042, 2e-3);
  EXPECT_NEAR(student_t_975(100000), 1.960, 1e-3);
  EXPECT_TRUE(std::isinf(student_t_975(0)));
}

TEST(IdentTimeDomainStages, CorrelationOfACovariance) {
  Eigen::MatrixXd cov(3, 3);
  cov << 4, 2, 0, 2, 9, 0, 0, 0, 0;
  const Eigen::MatrixXd rho = correlation(cov);
  EXPECT_DOUBLE_EQ(rho(0, 1), 2.0 / (2.0 * 3.0));
  EXPECT_DOUBLE_EQ(rho(1, 0), rho(0, 1));
  EXPECT_DOUBLE_EQ(rho(0, 0), 1.0);
  // a parameter of zero variance: 1 on the diagonal, 0 off it
  EXPECT_DOUBLE_EQ(rho(2, 2), 1.0);
  EXPECT_DOUBLE_EQ(rho(0, 2), 0.0);
}

TEST(IdentTimeDomainStages, BicCountsTheModesFittedAndTheParameters) {
  const Vec3 var(1e-2, 123.0, 4.0);  // y not fitted: its variance must not count
  const double b = bic(var, mode_bit(0) | mode_bit(2), 100, 7);
  EXPECT_NEAR(b, 100 * std::log(1e-2) + 100 * std::log(4.0) + 7 * std::log(200.0), 1e-9);
  // one parameter more costs log(M T)
  EXPECT_NEAR(bic(var, mode_bit(0) | mode_bit(2), 100, 8) - b, std::log(200.0), 1e-12);
}

TEST(IdentTimeDomainStages, ArLeastSquaresRecoversAnAr2NoiseModelAndWhitensIt) {
  // e_t = 1.5 e_t-1 - 0.7 e_t-2 + 0.3 w_t: smooth, near the unit circle, as an output residual is
  Eigen::VectorXd e, w;
  ar2(1.5, -0.7, 0.3, 6000, 5, e, w);
  double s2 = 0;
  const Eigen::VectorXd a = ar_least_squares(e, kMaxAr, s2);
  ASSERT_EQ(a.size(), 2);  // BIC: no order beyond the true one
  EXPECT_NEAR(a(0), 1.5, 0.02);
  EXPECT_NEAR(a(1), -0.7, 0.02);
  EXPECT_NEAR(s2 / (0.3 * 0.3), 1.0, 0.05);
  // a white series: order 0 and its variance
  Eigen::VectorXd white, unused;
  ar2(0.0, 0.0, 2.0, 6000, 6, white, unused);
  EXPECT_EQ(ar_least_squares(white, kMaxAr, s2).size(), 0);
  EXPECT_NEAR(s2 / 4.0, 1.0, 0.05);
  // under the true A(q) and sigma the whitening gives back the innovations exactly
  std::vector<double> out(std::size_t(e.size() - kMaxAr));
  whiten(e, (Eigen::VectorXd(2) << 1.5, -0.7).finished(), 0.3, out.data());
  for (Eigen::Index t = kMaxAr; t < e.size(); t += 97) EXPECT_NEAR(out[std::size_t(t - kMaxAr)], w(t), 1e-9) << t;
}

TEST(IdentTimeDomainStages, BandLimitIsAZeroPhaseLowPassHalvingItsCutOff) {
  // a person's prediction-error band: 0.3 Hz at h = 0.1 s. Away from the series' ends a sinusoid
  // well inside the band passes unchanged and unshifted, one at the cut-off comes out halved (the
  // Butterworth's |H|^2 = 1/2, run both ways), one at 1 Hz is gone
  const int T = 4000;
  const double h = 0.1, band = 0.3 * h;
  for (const auto& [f, gain, tol] : {std::tuple{0.05, 1.0, 1e-3}, std::tuple{0.3, 0.5, 1e-3}, std::tuple{1.0, 0.0, 1e-4}}) {
    std::vector<double> x(static_cast<std::size_t>(T)), in(static_cast<std::size_t>(T));
    for (int k = 0; k < T; ++k) in[std::size_t(k)] = x[std::size_t(k)] = std::sin(2 * kPi * f * k * h + 0.4);
    band_limit(x.data(), T, band);
    for (int k = 500; k < T - 500; k += 37) EXPECT_NEAR(x[std::size_t(k)], gain * in[std::size_t(k)], tol) << f << " Hz";
  }
  // L is symmetric (forwards, then backwards): <L u, v> = <u, L v>
  Rng rng(3);
  std::vector<double> u(static_cast<std::size_t>(T)), v(static_cast<std::size_t>(T)), Lu, Lv;
  for (int k = 0; k < T; ++k) u[std::size_t(k)] = rng.normal(), v[std::size_t(k)] = rng.normal();
  Lu = u, Lv = v;
  band_limit(Lu.data(), T, band);
  band_limit(Lv.data(), T, band);
  double a = 0, b = 0;
  for (int k = 0; k < T; ++k) a += Lu[std::size_t(k)] * v[std::size_t(k)], b += u[std::size_t(k)] * Lv[std::size_t(k)];
  EXPECT_NEAR(a, b, 1e-9 * std::abs(a));
}

TEST(IdentTimeDomainStages, BandCovarianceIsTheSpreadOfTheBandLimitedEstimate) {
  // y = X beta + w, w white of unit variance, beta estimated by least squares on the band-limited
  // residual L (y - X beta): over 400 noise draws the estimates spread as band_covariance says,
  // where the white-residual formula s^2 (J^T J)^-1 would be far too narrow
  const int T = 1000;
  const double h = 0.1, band = 0.3 * h;
  Eigen::MatrixXd X(T, 2);
  for (int k = 0; k < T; ++k) X(k, 0) = std::sin(2 * kPi * 0.05 * k * h), X(k, 1) = std::cos(2 * kPi * 0.17 * k * h);
  Eigen::MatrixXd J = -X;
  for (int c = 0; c < 2; ++c) band_limit(J.col(c).data(), T, band);
  const Eigen::MatrixXd predicted = band_covariance(J, T, band);
  Rng rng(17);
  const int draws = 400;
  Eigen::MatrixXd est(draws, 2);
  Eigen::VectorXd y(T), white_var = Eigen::VectorXd::Zero(2);
  for (int d = 0; d < draws; ++d) {
    for (int k = 0; k < T; ++k) y(k) = 0.5 * X(k, 0) - 0.2 * X(k, 1) + rng.normal();
    Eigen::VectorXd Ly = y;
    band_limit(Ly.data(), T, band);
    const Eigen::VectorXd beta = (-J).colPivHouseholderQr().solve(Ly);
    est.row(d) = beta.transpose();
    const Eigen::VectorXd r = Ly + J * beta;
    white_var += (ls_covariance(J, r, false, T).diagonal()) / draws;
  }
  const Eigen::RowVectorXd mean = est.colwise().mean();
  for (int c = 0; c < 2; ++c) {
    const double var = (est.col(c).array() - mean(c)).square().sum() / (draws - 1);
    EXPECT_NEAR(predicted(c, c) / var, 1.0, 0.2) << c;
    EXPECT_LT(white_var(c), 0.6 * var) << c;
  }
}

TEST(IdentTimeDomainStages, LjungBoxTellsWhiteFromColouredResiduals) {
  Eigen::VectorXd white, ar, w;
  ar2(0.0, 0.0, 1.0, 3000, 8, white, w);
  ar2(0.5, 0.0, 1.0, 3000, 9, ar, w);
  const Whiteness a = ljung_box(white), b = ljung_box(ar);
  EXPECT_EQ(a.lags, 20);
  EXPECT_GT(a.p, 0.01);
  // rho_1 = 0.5: Q ~ T rho_1^2 = 750 on its own
  EXPECT_GT(b.Q, 500.0);
  EXPECT_LT(b.p, 1e-10);
  // Q = T (T + 2) sum_k rho_k^2 / (T - k), and p its chi-square tail with L = 20 degrees of
  // freedom: for even L, P(chi2_L > Q) = exp(-Q/2) sum_j<L/2 (Q/2)^j / j!
  const Eigen::VectorXd c = white.array() - white.mean();
  const double T = double(c.size());
  double q = 0;
  for (int k = 1; k <= 20; ++k) {
    const double rho = c.head(c.size() - k).dot(c.tail(c.size() - k)) / c.squaredNorm();
    q += rho * rho / (T - k);
  }
  EXPECT_NEAR(a.Q, T * (T + 2) * q, 1e-9 * a.Q);
  double tail = 0, term = 1;
  for (int j = 0; j < 10; ++j) tail += term, term *= 0.5 * a.Q / (j + 1);
  EXPECT_NEAR(a.p, std::exp(-0.5 * a.Q) * tail, 1e-10);
  // lags capped at T / 4
  EXPECT_EQ(ljung_box(white.head(40)).lags, 10);
}

}  // namespace
}  // namespace rovlab::ident::stages

// The stages of the time-domain output-error fit (§3.2; core/IDENTIFICATION.md "Time domain:
// output error", steps 1-5), internal to rovlab_core. identify_time_domain (time_domain.cpp) is
// their driver:
//   window and weights -> seed (equation error) -> output-error fit (multi-start, local; per mode
//   or joint; then on the nonlinear loop) -> prediction-error fit (AR noise model) -> Jacobian and
//   covariance -> diagnostics (whiteness, innovation variance, BIC) -> estimates and flags.
// Declared here so that tests/core/ident_time_domain_stages_test.cpp checks each in-process.
#pragma once

#include <memory>
#include <vector>

#include "rovlab/core/ident/time_domain.hpp"

namespace rovlab::ident::stages {

// output in the units of Tables 2-3: x, y [m], psi [deg]
inline Vec3 table_units(const Vec3& pose) { return Vec3(pose(0), pose(1), pose(2) / kDeg); }

// the fit's problem: the run, the window, the weights of J(theta) and the closed loop of either
// plant that predicts the output y^(theta)
struct OutputErrorProblem {
  explicit OutputErrorProblem(const PreparedRun& prepared) : run(prepared) {}

  const PreparedRun& run;
  int nb = 0, ne = 0;   // the window's ticks [n_begin, n_end)
  Vec3 w = Vec3::Ones();  // 1/s_m^2 per mode [1/m^2 | 1/deg^2]
  std::unique_ptr<LinearLoop> linear;
  std::unique_ptr<NonlinearLoop> nonlinear;  // only for Plant::kNonlinear
  LoopData data;           // the last simulation
  int evaluations = 0;     // closed-loop simulations so far
  std::vector<double> r;   // scratch: the last weighted residuals
  double pe_band = 0;      // the prediction-error stage's band f_c h (TimeDomainOptions::pe_band_hz; 0: all of it)

  // the closed loop under p over the window's ticks into data (modes outside `simulated` follow
  // the recording: linear plant only)
  void simulate(const PidParams& p, Plant plant, unsigned simulated);
  // J(theta) of the modes in `modes` at p: sum_m (1/s_m^2) sum_n (y_m,n - y^_m,n)^2
  double cost(const PidParams& p, Plant plant, unsigned simulated, unsigned modes);
};

// ---- window and weights -------------------------------------------------------------------

// refuses the option sets no stage can honour (IdentError kBadOption)
void check_options(const TimeDomainOptions& o);

// 1/s_m^2 of J(theta): the inverse variance of the recorded tracking error of each mode over the
// window [nb, ne) in the units of Tables 2-3, floored at (1 mm)^2, (1 mm)^2, (0.1 deg)^2
Vec3 mode_weights(const PreparedRun& run, int nb, int ne);

// weighted output residuals sqrt(1/s_m^2) (y_m,n - y^_m,n) of the modes over [nb, ne), mode after
// mode: x, y [m], psi [deg] (r cleared first)
void residuals(const PreparedRun& run, const LoopData& d, unsigned modes, int nb, int ne, const Vec3& w,
               std::vector<double>& r);

// ---- step 1: the seed ---------------------------------------------------------------------

// the seed itself: equation_error(run, seed_options(o)), shared with the frequency domain
// (equation_error.hpp)

// the free parameters: the modes' gains, T_dh when delays are estimated, T^ when it is not tied
// to T_d + T_dh (§2.5), g with a feed-forward, the lag structure's constants
ParamLayout free_parameters(const TimeDomainOptions& o, double video_delay);

// the seed of a lag structure (the equation error has no lag, so its delay holds the lag's too):
// the lag's start (omega_nm = 6 rad/s, zeta_nm = 0.7 for order 2) and, with delays estimated, the
// delay less the lag's low-frequency equivalent (T_n; 2 zeta_nm / omega_nm), at least T_dh_lo,
// T^ = T_d + T_dh when tied
void seed_lag(PidParams& seed, const TimeDomainOptions& o, double video_delay);

// the optimiser's settings: six starts for a lag (the delay-lag ridge has more than one basin),
// and a misfit of 1e-12 per sample as the perfect fit that counts as converged
OptimOptions fit_options(const TimeDomainOptions& o, int window_ticks);

// ---- steps 2-3: the output-error fit ------------------------------------------------------

// multi-start then local BOBYQA on the linear plant, every mode at once, from x0; the best point
// unpacked over `seed`
OptimResult fit_joint(OutputErrorProblem& pb, const ParamLayout& layout, const VecX& x0, const VecX& lo,
                      const VecX& hi, const OptimOptions& optim, const PidParams& seed, PidParams& best);

// one mode at a time on the linear plant, the others following the recording, from best; then,
// with a delay, one local polish of every parameter jointly
OptimResult fit_per_mode(OutputErrorProblem& pb, const ParamLayout& layout, const ParamBounds& bounds,
                         const VecX& lo, const VecX& hi, const OptimOptions& optim, PidParams& best);

// the local stage on the full nested loop (budget `evals`), from the better on that loop of the
// linear optimum `best` and the seed x0; folds its result into res
void fit_nonlinear_local(OutputErrorProblem& pb, const ParamLayout& layout, const VecX& x0, const VecX& lo,
                         const VecX& hi, const OptimOptions& optim, int evals, const PidParams& seed,
                         PidParams& best, OptimResult& res);

// ---- step 4: the prediction-error fit -----------------------------------------------------

// the first ticks of the window that the whitening filter A(q) needs (its highest order)
constexpr int kMaxAr = 24;

// the residual noise model: per mode, e_t = sum_k a_k e_t-k + sigma w_t with w white, unit variance
struct NoiseModel {
  Eigen::VectorXd a[3];         // a_1..a_p of each mode (empty: white)
  double sigma[3] = {1, 1, 1};  // innovation standard deviation [m | deg]
  // the innovations low-passed to f_c h = band (band_limit) before they are residuals; 0: not
  double band = 0;
};

// the zero-phase low-pass of the prediction-error stage's band: a fourth-order Butterworth
// (two biquads) run forwards then backwards over x[0 .. T), cut-off band = f_c h (< 0.5), so
// |H|^2 is the Butterworth's squared: the series' power kept below f_c, halved at it
void band_limit(double* x, int T, double band);

// the covariance of an estimate that minimises |L w(theta)|^2 with w white of unit variance
// and L = band_limit (symmetric): (J^T J)^-1 (L J)^T (L J) (J^T J)^-1, J = d(L w)/d theta with
// the modes' series of length T one after the other
Eigen::MatrixXd band_covariance(const Eigen::MatrixXd& J, int T, double band);

// AR(p) of a series by least squares (the covariance method), p <= max_order by BIC
// (T log sigma_p^2 + p log T on the same T - max_order samples); sets the innovation variance
Eigen::VectorXd ar_least_squares(const Eigen::VectorXd& x, int max_order, double& sigma2);

// the noise model of each mode's raw output residual (x, y [m], psi [deg]) over the window
NoiseModel noise_model(const PreparedRun& run, const LoopData& d, unsigned modes, int nb, int ne);

// the innovations of a series under A(q): w_t = (e_t - sum_k a_k e_t-k) / sigma for t >= kMaxAr,
// written to out[0 .. e.size() - kMaxAr)
void whiten(const Eigen::VectorXd& e, const Eigen::VectorXd& a, double sigma, double* out);

// the whitened residuals of the modes, mode after mode, each e.size() - kMaxAr long
void whitened_residuals(const PreparedRun& run, const LoopData& d, unsigned modes, int nb, int ne,
                        const NoiseModel& m, Eigen::VectorXd& r);

// bounded Levenberg-Marquardt on the whitened residuals from best, the noise model fitted at best
// and re-estimated once at the refined point (the Box-Jenkins prediction-error estimate); skipped
// on a perfect fit. A fitted delay (and prediction) is held at its output-error value first and
// freed after; the freed point is kept only if it lowers the whitened cost by more than the 0.1 %
// point of chi-squared (1 or 2 degrees of freedom). Returns whether it ran; folds its result into
// res and sets ar_order.
bool fit_prediction_error(OutputErrorProblem& pb, const ParamLayout& layout, const ParamBounds& bounds,
                          const OptimOptions& optim, PidParams& best, OptimResult& res, int ar_order[3]);

// ---- step 5: the Jacobian and the covariance ----------------------------------------------

// the Jacobian of r(x) by differences, step_k = rel_step (hi_k - lo_k): central
// (r(x + s e_k) - r(x - s e_k)) / 2s, or forward (r(x + s e_k) - r0) / s
Eigen::MatrixXd difference_jacobian(const Residuals& f, const VecX& x, const Eigen::VectorXd& r0, const VecX& lo,
                                    const VecX& hi, double rel_step, bool central);

// the residuals of the covariance and their Jacobian at the optimum
struct Linearisation {
  Eigen::MatrixXd J;  // rows: residuals, columns: the layout's parameters
  Eigen::VectorXd r;  // residuals at the optimum
  int series = 0;     // the length of each mode's series in r (for the AR sandwich)
  NoiseModel noise;   // whitened_linearisation: the noise model of best's residual that whitens r
};

// the weighted output residuals at best and their Jacobian on the chosen plant: central
// differences (1e-4 of the bound width) on the linear plant, forward (1e-5) on the costly
// nonlinear loop; sets cost to J(theta) at best
Linearisation output_error_linearisation(OutputErrorProblem& pb, const ParamLayout& layout, const PidParams& best,
                                         const VecX& lo, const VecX& hi, Plant plant, double& cost);

// after the prediction-error fit: the whitened residuals at best under the noise model of best's
// own residual (unit innovation variance) and their central-difference Jacobian, the noise model
// held; sets ar_order and whitened_cost
Linearisation whitened_linearisation(OutputErrorProblem& pb, const ParamLayout& layout, const PidParams& best,
                                     const VecX& lo, const VecX& hi, int ar_order[3], double& whitened_cost);

// The delete-a-block jackknife of the prediction-error estimate: the window cut into `blocks`
// contiguous blocks; for each, the fit re-run from best on the whitened residuals (best's noise
// model) with that block's residuals left out; returns (K - 1)/K sum_k (theta_k - mean)(theta_k -
// mean)^T over the layout's parameters; `noise` is best's (Linearisation::noise). It measures how far the estimate moves with the data
// (the remnant slides it along the K_P / K_D / T_dh ridge), which the Jacobian's covariance,
// exact only for the right model and noise model, does not.
// the 97.5 % point of Student's t with `dof` degrees of freedom (exact to 3 decimals up to 10,
// the Cornish-Fisher expansion past them)
double student_t_975(int dof);

Eigen::MatrixXd jackknife_covariance(OutputErrorProblem& pb, const ParamLayout& layout, const PidParams& best,
                                     const NoiseModel& noise, const VecX& lo, const VecX& hi,
                                     const OptimOptions& optim, int blocks);

// the delete-a-group jackknife's covariance of K estimates, each with one group of the data left
// out: (K - 1)/K sum_k (theta_k - mean)(theta_k - mean)^T (both domains' jackknife)
Eigen::MatrixXd jackknife_spread(const std::vector<VecX>& estimates, Eigen::Index p);

// cov with each row and column k scaled so that its standard error is the jackknife's cj (with
// Student's t of blocks - 1 degrees of freedom) where that is the wider, the correlations kept;
// the k so widened are marked true in the result (both domains' intervals for a person)
std::vector<bool> widen_to_jackknife(Eigen::MatrixXd& cov, const Eigen::MatrixXd& cj, int blocks);

// how well posed the fit is: the reciprocal condition of J^T J with J's columns scaled to unit
// norm (0 when a column is dead: below 1e-12 of the largest, or not finite)
double information_rcond(const Eigen::MatrixXd& J);

// the correlation of the estimates from their covariance (1 on the diagonal, 0 off it where a
// standard error is zero)
Eigen::MatrixXd correlation(const Eigen::MatrixXd& cov);

// ---- diagnostics --------------------------------------------------------------------------

// the BIC of a structure with k parameters: sum_m T log(sigma^2_m) + k log(M T) over the M modes
// in `modes`, sigma^2_m each mode's innovation variance from T residual samples
double bic(const Vec3& innovation_var, unsigned modes, int T, int k);

// at best on the chosen plant, with the AR noise model re-estimated there whatever the stage:
// each mode's Ljung-Box test of the whitened residual, its innovation variance and the BIC
// (left at their defaults when the window holds too few samples for the noise model)
void residual_diagnostics(OutputErrorProblem& pb, const ParamLayout& layout, const PidParams& best, Plant plant,
                          TimeDomainResult& out);

}  // namespace rovlab::ident::stages

// Time-domain output-error identification (§3.2): the PID-like operator whose closed loop best
// reproduces the recorded trajectory over the identification window, in the least-squares sense
//   J(theta) = sum_modes (1/s_m^2) sum_{n in window} (y_m,n - y^_m,n(theta))^2,
// y = x, y [m] and psi [deg], s_m^2 the variance of the recorded tracking error of mode m over the
// window (so modes in different units weigh alike). Seeded by the equation-error estimate, a
// multi-start stage then a local derivative-free stage (NLopt BOBYQA), bounds on every parameter,
// per mode or jointly. Standard errors from the Jacobian of the residuals at the optimum.
#pragma once

#include <string>
#include <vector>

#include "rovlab/core/ident/equation_error.hpp"
#include "rovlab/core/ident/loop.hpp"
#include "rovlab/core/ident/optimize.hpp"

namespace rovlab::ident {

enum class Plant {
  kLinear,     // the controlled-ROV model (15)-(18): fast (the default)
  kNonlinear,  // the full nested loop with the run's disturbances replayed: exact for model runs
};
enum class Coupling {
  kJoint,    // all modes' gains at once, the modes coupled as they are in the loop (the default)
  kPerMode,  // one mode at a time, the others following the recording (linear plant only)
};

// bounds on every identified parameter (per mode: x, y, psi)
struct ParamBounds {
  Vec3 K_P_lo = Vec3(0.0, 0.0, 0.0), K_P_hi = Vec3(10.0, 10.0, 10.0);       // [deg/m | deg/deg]
  Vec3 K_I_lo = Vec3(-0.5, -0.5, -0.5), K_I_hi = Vec3(0.5, 0.5, 0.5);       // [.../s]
  Vec3 K_D_lo = Vec3(-5.0, -5.0, -5.0), K_D_hi = Vec3(5.0, 5.0, 5.0);       // [... s]
  double T_dh_lo = 0.0, T_dh_hi = 1.5;    // reaction delay [s]
  double T_hat_lo = 0.0, T_hat_hi = 3.0;  // prediction [s]
  double g_lo = 0.0, g_hi = 1.0;          // feed-forward share [1]
  double T_n_lo = 0.01, T_n_hi = 1.0;     // first-order neuromuscular time constant [s]
  double omega_nm_lo = 2.0, omega_nm_hi = 40.0;  // second-order natural frequency [rad/s]
  double zeta_nm_lo = 0.1, zeta_nm_hi = 2.0;     // second-order damping [1]
};

// Which parameters are free, and their packing into the optimiser's vector: for each mode in
// order, (K_P, K_I, K_D); then T_dh; then T^ when it is not tied to T_d + T_dh; then g; then the
// neuromuscular lag's T_n (lag 1) or omega_nm, zeta_nm (lag 2).
struct ParamLayout {
  unsigned modes = kAllModes;
  bool delay = false;          // T_dh free
  bool prediction = false;     // T^ free (else T^ = T_d + T_dh when delay is free, else fixed)
  bool feedforward_gain = false;  // g, the share of the intended cruise fed forward, free
  int lag = 0;                 // neuromuscular lag structure fitted (PidParams::lag): 0, 1 or 2
  double video_delay = 0.5;    // T_d, for the tie
  unsigned fixed_derivative = 0;  // modes whose K_D is held at 0, not free (the reduced PID)

  int size() const;
  VecX pack(const PidParams& p) const;
  PidParams unpack(const VecX& x, PidParams base) const;
  void bounds(const ParamBounds& b, VecX& lo, VecX& hi) const;
  std::vector<std::string> names() const;  // "K_P_x", ..., "T_dh", "T_hat", "g", "T_n", "omega_nm", "zeta_nm"
  std::vector<std::string> units() const;
};

struct TimeDomainOptions {
  Plant plant = Plant::kLinear;
  Coupling coupling = Coupling::kJoint;
  unsigned modes = kAllModes;
  double window_start = 0.0;   // identification window, from the start of the run [s]
  double window_end = 250.0;
  bool estimate_delays = false;
  bool tie_prediction = true;  // T^ = T_d + T_dh when estimating delays
  // the feed-forward share g too, in [bounds.g_lo, bounds.g_hi] (only with base.feedforward): for
  // a person's run, where the scenario's model-operator g says nothing; else base's g is used
  bool estimate_feedforward_gain = false;
  ParamBounds bounds;
  OptimOptions optim;          // multi-start and local stage
  int nonlinear_evals = 120;   // budget of the local stage on the nonlinear loop (~13 ms each, 300 s)
  ReferenceFilter filter;      // linear plant only (§3.1)
  PidParams base;              // fixed delays, feed-forward (and the gains of modes not identified)
  bool hac = true;             // standard errors robust to serially correlated residuals (AR model)
  // linear plant: after the output-error fit, a prediction-error stage: each mode's residual is
  // modelled as AR(p) noise (p <= 6 by BIC) and the fit refined on the whitened residuals
  // (Levenberg-Marquardt, the noise model re-estimated once). The output-error fit weighs every
  // frequency alike although the residual (the loop's response to the remnant) is mostly low
  // frequency; whitening weighs each frequency by its signal-to-noise ratio, which is what fixes
  // the derivative gains. Its residuals are white, so the plain Jacobian covariance is valid.
  bool prewhiten = true;
  // the neuromuscular lag between the PID and the stick, fitted with the gains (PidParams::lag:
  // 0 the paper's PID, 1 first order, 2 second order); linear plant only
  int lag = 0;
  // after the prediction-error stage: the delete-a-block jackknife over this many blocks of the
  // window (0: off). Each parameter's interval is then the wider of the Jacobian's and the
  // jackknife's (the latter with Student's t of blocks - 1 degrees of freedom). The Jacobian's is
  // right when the model and its noise model are; for a person they are not, and it covered the
  // truth in about half of the cases (IDENTIFICATION.md, "Known gaps"). identify() sets 8 for a
  // person's run. Linear plant with the prediction-error stage only.
  int jackknife_blocks = 0;
  // modes whose derivative gain K_D is held at 0 instead of fitted: the reduced PID that
  // identify() fits for a person's run when the full fit's K_D of a mode sits on a bound
  // (IdentifyOptions::reduce_derivative)
  unsigned fixed_derivative = 0;
  // the prediction-error stage's band [Hz] (0: up to the Nyquist frequency): its whitened
  // residuals, and so its estimate, its Jacobian covariance and the jackknife, low-passed to this
  // cut-off by a zero-phase fourth-order Butterworth (run forwards and backwards). identify() sets
  // the identification band (0.3 Hz) for a person's run: a person's remnant and the PID's misfit
  // above the band then no longer weigh in. Below the Nyquist frequency
  double pe_band_hz = 0;
};

// the Ljung-Box portmanteau test of a residual series: Q = T (T + 2) sum_k=1..L rho_k^2 / (T - k),
// chi-square with L degrees of freedom under whiteness
struct Whiteness {
  int lags = 0;        // L
  double Q = 0;        // the statistic
  double p = 1;        // P(chi2_L > Q): small means not white
};
Whiteness ljung_box(const Eigen::VectorXd& e, int lags = 20);

// per-parameter uncertainty
struct ParamEstimate {
  std::string name;  // "K_P_x", ...
  std::string unit;
  double value = 0;
  double se = 0;             // standard error
  double lo95 = 0, hi95 = 0; // 95% interval
  double seed = 0;           // the equation-error estimate it started from
  bool at_bound = false;     // the optimum sits on a bound
  bool poorly_determined = false;
  bool jackknife = false;    // se and the interval are the block jackknife's (wider than the Jacobian's)
};

// the modes whose K_D estimate sits on a search bound, where the data did not determine it (the
// reduced PID's candidates; see IdentifyOptions::reduce_derivative)
unsigned derivatives_on_bound(const std::vector<ParamEstimate>& params);

struct TimeDomainResult {
  PidParams pid;
  EquationErrorResult seed;
  std::vector<ParamEstimate> params;
  Eigen::MatrixXd correlation;     // of the estimates
  double cost = 0;                 // J at the optimum (weighted, see above)
  bool prewhitened = false;        // the prediction-error stage ran (see TimeDomainOptions)
  int ar_order[3] = {0, 0, 0};     // the AR order of each mode's residual noise model (0: white)
  double whitened_cost = 0;        // sum of squared whitened residuals / innovation variance
  Whiteness whiteness[3];          // Ljung-Box of each mode's final residual (whitened when prewhitened)
  Vec3 innovation_var = Vec3::Zero();  // per mode: variance of the one-step prediction error [m^2 | deg^2]
  int residual_samples = 0;        // per mode, in the whiteness test and the innovation variance
  double bic = 0;                  // sum_m T log(innovation var_m) + k log(M T): lower explains better
  unsigned fixed_derivative = 0;   // modes whose K_D was held at 0 (TimeDomainOptions::fixed_derivative)
  double info_rcond = 1;           // reciprocal condition of the scaled information matrix J^T J
  bool converged = false;
  std::string status;              // how the optimiser ended
  std::vector<LocalMinimum> minima;
  int chosen = 0;
  int evaluations = 0;             // closed-loop simulations
  std::vector<std::string> warnings;
};

// weighted output-error residuals of mode mask `modes` over the window (appended to r)
void output_residuals(const PreparedRun& run, const LoopData& d, unsigned modes, int n_begin, int n_end,
                      const Vec3& weight, std::vector<double>& r);

// tick range [n_begin, n_end) of a window [s from the start]; throws IdentError(kWindow, kTooShort)
void window_ticks(const PreparedRun& run, double start, double end, int& n_begin, int& n_end);

TimeDomainResult identify_time_domain(const PreparedRun& run, const TimeDomainOptions& o);

// the block jackknife of a fit made with o but o.jackknife_blocks = 0, done afterwards: r becomes
// what identify_time_domain(run, o) returns (evaluations aside). identify() fits a person's PID and
// reduced PID without it and widens the one it keeps. Throws std::invalid_argument when o's
// parameters are not r's.
void widen_by_jackknife(const PreparedRun& run, const TimeDomainOptions& o, TimeDomainResult& r);

// the estimates of the layout's parameters x with covariance cov: 95% intervals, at_bound against
// [lo, hi], poorly_determined (half-width over half the value, or far past the bounds); a warning
// per weak parameter appended to warnings (window_s: the window's length, for K_I's)
std::vector<ParamEstimate> param_estimates(const ParamLayout& layout, const VecX& x, const Eigen::MatrixXd& cov,
                                           const VecX& lo, const VecX& hi, const VecX& seed, double window_s,
                                           std::vector<std::string>& warnings);

// covariance of least-squares estimates from the residual Jacobian (rows: residuals), white or
// robust to serial correlation (each mode's residual series modelled as AR(p), p <= 6 by BIC)
Eigen::MatrixXd ls_covariance(const Eigen::MatrixXd& jac, const Eigen::VectorXd& r, bool correlated,
                              int series_length);

}  // namespace rovlab::ident

// Manual-control analysis of a run with forcing functions (issue 14): the operator's describing
// function H_p(jw) and the open loop H_ol(jw) at the excited frequencies from the Fourier
// coefficients of the error and the deflection averaged over the measured periods (van Paassen &
// Mulder's method), their 95% confidence regions and coherence, the remnant's spectrum at the
// frequencies not excited, the crossover frequency and phase margin, and the operator models of
// the field fitted to them: McRuer's crossover model H_ol = w_c e^(-tau_e jw) / (jw) and the
// (simplified) precision model
//   H_p = K_p (T_L jw + 1) / (T_I jw + 1) e^(-tau jw) w_nm^2 / ((jw)^2 + 2 zeta_nm w_nm jw + w_nm^2)
// in the frequency domain (to the describing function) and in the time domain (to the deflection,
// driven by the recorded error).
//
// Signals per mode, as identification reads them (core/IDENTIFICATION.md): the error
// e = eta_h,r - eta in the camera's frame (x, y [m], psi [deg]) and the deflection delta [deg];
// H_p is in deg/m (x, y) or deg/deg (psi), H_ol is dimensionless. The error is the true one, not
// the one seen on the delayed video: the fitted tau is the total delay T_d + reaction delay.
// The vehicle's output Y in the camera frame (for H_ol = Y / E and the controlled element
// H_c = Y / U) is its displacement accumulated in that frame: earth axes for the external camera
// (the pose itself, less a constant), the body axes of the pose at each step for the inboard one
// (so that a rotation of a pose far from the origin does not read as motion); the target
// forcing in the camera frame is then F = Y + E.
//
// References: M. M. van Paassen & M. Mulder, "Identification of human operator control
// behaviour in multiple-loop tracking tasks", IFAC Man-Machine Systems 1998 (the Fourier
// coefficient method); D. T. McRuer & H. R. Jex, "A review of quasi-linear pilot models", IEEE
// Trans. Human Factors in Electronics 8(3), 1967 (crossover and precision models); P. M. T. Zaal
// et al., "Estimating parameters of multichannel human operator models by time-domain maximum
// likelihood", J. Guidance, Control, and Dynamics 32(3), 2009 (the time-domain fit).
#pragma once

#include <complex>
#include <optional>
#include <string>
#include <vector>

#include "rovlab/core/ident/loop.hpp"
#include "rovlab/core/ident/run.hpp"

namespace rovlab::ident {

// where a run's forcing functions put their power: integer multiples k of the base frequency
// 1 / measurement_time, per mode (0: x, 1: y, 2: psi) and channel
struct ForcingSpec {
  double measurement_time = 0;  // T_m: one period of every forcing function [s]
  double start = 0;             // start of the measurement window, after the run-in [s from t = 0]
  int periods = 0;              // whole periods measured from `start`
  std::vector<int> target_k[3];       // target forcing (the intended path): H_p, H_ol measured
  std::vector<int> disturbance_k[3];  // disturbance forcing on the vehicle: H_p measured
};

// which models to fit, and how
struct ManualControlOptions {
  unsigned modes = kAllModes;
  bool crossover = true;        // fit the crossover model to H_ol
  bool precision = true;        // fit the precision model to H_p (frequency domain)
  bool time_domain = true;      // fit the precision model to the deflection (time domain)
  bool lead_lag = false;        // T_I fitted too (the full precision model); false: T_I = 0
  bool neuromuscular = true;    // w_nm, zeta_nm fitted; false: none
  double confidence = 0.95;     // level of the confidence regions and intervals
  // the crossover model is McRuer's approximation near crossover only: it is fitted to the
  // target points within [w_c / r, w_c r] of the measured crossover (at least 3 of them, else
  // all); 0: every target point
  double crossover_band = 3.0;
  // the time-domain filter starts this long before the window (as far as the run allows), from
  // its steady state for the error there, so its transient is over when the residuals start [s]
  double run_in = 5.0;
  int starts = 6;               // multi-start of the frequency-domain precision fit
};

struct FrfPoint {
  int k = 0;                    // frequency index: f = k / T_m
  double f_hz = 0;              // [Hz]
  double omega = 0;             // [rad/s]
  bool target = true;           // target (true) or disturbance (false) channel
  std::complex<double> H_p;     // describing function [deg/m | deg/deg]
  double H_p_radius = 0;        // radius of the confidence circle around H_p (same unit)
  double coherence = 0;         // squared coherence of the deflection with the forcing [0, 1]
  bool has_open_loop = false;   // H_ol measured here (target channel)
  std::complex<double> H_ol;    // open loop [-]
  double H_ol_radius = 0;
  std::complex<double> H_c;     // controlled element Y / U (target channel) [m/deg | deg/deg]
  // variances E|H - H_true|^2 (the circles are these times the F quantile, rooted)
  double H_p_var = 0, H_ol_var = 0;
  std::complex<double> E, U;    // mean Fourier coefficients over the periods (sum over a period)
};

struct RemnantPoint {
  double f_hz = 0;
  double power = 0;             // power of the deflection at a bin not excited [deg^2]
};

struct FittedParam {
  std::string name;             // "K_p", "T_L", "T_I", "tau", "omega_nm", "zeta_nm", "omega_c", "tau_e"
  double value = 0;
  double se = 0;                // standard error
  double lo = 0, hi = 0;        // confidence interval
  bool at_bound = false;
};

struct FittedModel {
  std::string model;            // "crossover" | "precision"
  std::string domain;           // "frequency" | "time"
  bool ok = false;              // fitted (false: not enough points, failed; see message)
  std::string message;
  std::vector<FittedParam> params;
  double vaf = 0;               // variance accounted for [%] (time domain: of the deflection;
                                // frequency domain: of the FRF points, 1 - sum|r|^2 / sum|H|^2)
  double cost = 0;
  double bic = 0;
};

struct ModeAnalysis {
  int mode = 0;
  std::vector<FrfPoint> points;        // by increasing frequency
  std::vector<RemnantPoint> remnant;   // the bins not excited, up to the highest excited one x 1.5
  double linear_share = 0;   // power of the deflection at the excited bins / its total variance [0, 1]
  double variance_u = 0;     // total variance of the deflection over the window [deg^2]
  bool crossover_found = false;
  double omega_c = 0;        // crossover frequency of the measured H_ol [rad/s] (|H_ol| = 1, log interpolation)
  double phase_margin = 0;   // 180 + angle H_ol(w_c) [deg]
  double omega_c_se = 0, phase_margin_se = 0;
  std::vector<FittedModel> models;
  std::vector<std::string> warnings;
};

struct ManualControlResult {
  ForcingSpec forcing;
  std::vector<ModeAnalysis> modes;  // the analysed modes, in order x, y, psi
  std::vector<std::string> warnings;
  double elapsed_s = 0;  // wall time of the analysis, set by the caller (core keeps no clocks) [s]
};

// the precision model's H_p at omega [rad/s] for parameter values p (names as in FittedParam);
// omega_nm <= 0: no neuromuscular term
std::complex<double> precision_model(double K_p, double T_L, double T_I, double tau, double omega_nm,
                                     double zeta_nm, double omega);
// the crossover model's H_ol = omega_c e^(-tau_e jw) / (jw)
std::complex<double> crossover_model(double omega_c, double tau_e, double omega);

// a fitted model's parameter by name (throws std::out_of_range when absent)
const FittedParam& param(const FittedModel& m, const std::string& name);
// a mode's fitted model by model and domain (null when not fitted)
const FittedModel* find_model(const ModeAnalysis& m, const std::string& model, const std::string& domain);

// The paper's PID against the FRF (issue 14's cross-check): the describing function of a PID
// identified on the same run, H = (K_P + K_I / (jw) + K_D jw) e^(-jw (T_d + T_dh)) (its lag
// too when it has one; T^ = T assumed: the error it reads is the true one delayed), at each FRF
// point of `mode`: model "pid", domain `domain` ("time" or "frequency": the fit it came from),
// its gains and delay as params (not fitted here: se 0), the FRF's VAF of it, and the message
// saying at how many points it lies inside the confidence circle. Added to the mode's models by
// the callers that have a PID result (the identification job, rovlab identify).
FittedModel pid_against_frf(const ModeAnalysis& m, const PidParams& pid, double video_delay, const std::string& domain);
struct IdentificationResult;
// pid_against_frf for every analysed mode the identification fitted, for its time-domain and
// complex-spectrum PIDs (whichever it has), appended to the modes' models
void add_pid_checks(ManualControlResult& mc, const IdentificationResult& r);
// the PID's describing function at omega [rad/s] for mode m (as pid_against_frf reads it)
std::complex<double> pid_describing_function(const PidParams& pid, int mode, double video_delay, double omega);

// the forcing functions of a scenario: a multisine mission's excited k per mode and channel and
// its measurement window (run-in, periods); nullopt for a mission without forcing functions
std::optional<ForcingSpec> forcing_of(const Scenario& s);

// Throws IdentError (kWindow: the measurement window lies outside the run; kBadOption: no forcing
// frequency in the requested modes, a frequency past Nyquist, fewer than 2 periods, a
// measurement time that is not a whole number of samples, a bin repeated across channels or
// modes, a confidence outside (0, 1))
ManualControlResult analyse_manual_control(const PreparedRun& run, const ForcingSpec& forcing,
                                           const ManualControlOptions& o = {});

}  // namespace rovlab::ident

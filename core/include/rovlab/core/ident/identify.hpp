// Identification of a recorded run, end to end (§3): checks the request against the run, fits in
// the time domain (output error, §3.2) and/or the frequency domain (complex and magnitude-only
// spectrum fits, §3.1), and evaluates every fitted model over the whole run. The result is plain
// data holding everything a results page draws: parameters with intervals, metrics, trajectories
// and spectra.
#pragma once

#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "rovlab/core/ident/frequency_domain.hpp"
#include "rovlab/core/ident/time_domain.hpp"

namespace rovlab::ident {

enum class Method { kTime, kFrequency, kBoth };

// the operator structure of the time-domain fit: the paper's PID, or the PID with a first- or
// second-order neuromuscular lag before the stick; kAuto fits the PID as the headline and compares
// all three (StructureFit)
enum class Structure { kPid, kPidLag1, kPidLag2, kAuto };
const char* structure_name(Structure s);  // "pid", "pid+lag1", "pid+lag2", "auto"
Structure parse_structure(const std::string& name);  // throws IdentError(kBadOption)

// Thresholds of the data checks (the flags below); x, y in m, psi in deg, deflections in deg.
struct JudgeOptions {
  Vec3 target_sd_min = Vec3(0.05, 0.05, 0.5);  // the intended path moves less: not excited...
  double stick_sd_min = 1.0;      // ... unless the stick moved at least this much (sd) [deg]
  double no_input_deg = 0.1;      // the stick never left +/- this: no input [deg]
  double clamped_share = 0.5;     // the stick at its limit longer than this share of the window
  // the intended path moved but the tracking error's sd was at least this share of the path's:
  // the mode was not steered along it (1: as if not steered at all; people who track: <= 0.44)
  double not_followed_ratio = 0.8;
  double clamp_level = 0.98;      // "at its limit": |delta| >= this share of delta_max
  double min_window_s = 60.0;     // a shorter window is flagged as too short [s]
  double validation_ratio = 10.0; // validation MSE above this multiple of the fit's
  double whiteness_p = 1e-3;      // Ljung-Box p below this: the residual is not white
  double rcond_min = 1e-10;       // scaled information matrix this ill-conditioned: singular
};

// A judgement on the result: a stable machine-readable code and a message in words. Codes:
//  before the fit, from the data (mode): no_input, mode_not_excited, reference_not_followed,
//  input_clamped; (run):
//  window_too_short, delays_assumed;
//  after it (fit, and mode or param where it applies): not_converged, param_at_bound,
//  delay_at_bound, zero_width_interval, singular_information, poorly_determined, negative_vaf,
//  validation_mse_high, residual_not_white, phase_mismatch, start_basin_worse, derivative_fixed
//  (K_D of the mode held at 0, withheld; see IdentifyOptions::reduce_derivative).
// withheld: the flagged value(s) - the mode's gains, the parameter, or the whole fit - are not a
// result and must not be averaged or shown as one.
struct Flag {
  std::string code;
  std::string fit;       // "" (the data, every fit), "time", "frequency_complex", "frequency_magnitude"
  std::string mode;      // "x", "y", "psi" or ""
  std::string param;     // "K_P_x", "T_dh", ... or ""
  bool withheld = false;
  std::string message;
};

// one structure of the comparison (Structure::kAuto): its time-domain fit and how well it explains
// the run
struct StructureFit {
  Structure structure = Structure::kPid;
  TimeDomainResult fit;
  Vec3 vaf_tracking = Vec3::Zero();  // VAF of the deviation from the intended path [%]
  double bic = 0;                    // TimeDomainResult::bic: lower is better
  bool best = false;                 // the lowest BIC of the comparison
};
// the blocks of the time-domain jackknife for a person's run (TimeDomainOptions::jackknife_blocks)
inline constexpr int kPersonJackknifeBlocks = 8;

struct IdentifyOptions {
  Method method = Method::kTime;
  unsigned modes = kAllModes;      // x, y, psi
  double window_start = 0.0;       // identification window from the start of the run [s]
  double window = 250.0;           // its length [s] (the paper's 250 s)
  bool estimate_delays = false;    // both domains: the reaction delay T_dh too (T^ = T_d + T_dh)
  bool person = false;             // a person drove the run: delays not estimated are flagged
  // a person's run, both domains: where the PID fit puts a mode's derivative gain on its search
  // bound, the domain is fitted again with those K_D held at 0, and that reduced PID is the result
  // when its BIC is no higher (the K_D flagged derivative_fixed and withheld). Such a K_D is the
  // remnant's: through the vehicle's rate in e_dot the remnant trades K_D against g and K_P, and a
  // gain on the bound drags K_P with it (core/IDENTIFICATION.md, "A person's run")
  bool reduce_derivative = true;
  Structure structure = Structure::kPid;  // time domain (kAuto: PID headline + the comparison)
  JudgeOptions judge;
  ParamBounds bounds;              // both domains
  bool estimate_feedforward_gain = false;  // both domains: the feed-forward share g too, in [0, 1]
  Plant plant = Plant::kLinear;    // time domain: the closed loop fitted (default: linear (15)-(18))
  Coupling coupling = Coupling::kJoint;
  double band_hz = 0.3;            // frequency domain band [Hz]
  ReferenceFilter filter;          // frequency domain: §3.1 low-pass after the references
  PidParams base;                  // delays assumed when not estimated, feed-forward on/off
  OptimOptions time_optim{3, 60, 1500};  // time-domain optimiser (multi-start, final local stage)
  OptimOptions frequency_optim{8, 30, 1000};  // frequency-domain optimiser (multi-start, LM evaluations)
  // called before every objective evaluation of either domain and between the stages: an
  // exception it throws ends identify() there and is rethrown (a job's time limit, a cancel);
  // time_optim's and frequency_optim's own interrupt, if set, are called as well
  std::function<void()> interrupt;
};

// how well one fitted model reproduces the run (x, y in m, psi in deg; MSE in m^2 and deg^2)
struct FitMetrics {
  Vec3 mse_identified = Vec3::Zero();  // over the identification window (Table 2, identified)
  Vec3 mse_validation = Vec3::Zero();  // over the rest of the run (Table 2, non-identified)
  Vec3 mse_run = Vec3::Zero();         // over the whole run (Table 3)
  Vec3 vaf = Vec3::Zero();             // variance accounted for, trajectory, window [%]
  Vec3 vaf_tracking = Vec3::Zero();    // VAF of the deviation from the intended path, window [%]
  Vec3 mse_intended = Vec3::Zero();    // the run's own tracking MSE against eta_h,r, whole run
  bool has_validation = false;         // the run extends past the window
};

// a fitted model, evaluated over the whole run
struct ModelFit {
  std::string label;              // "time", "frequency_complex", "frequency_magnitude", ...
  PidParams pid;
  FitMetrics metrics;
  std::vector<Vec3> pose;         // model x, y [m], psi [deg] per sample
  std::vector<Vec3> delta;        // model deflection [deg] per sample
};

struct IdentificationResult {
  // the request as carried out
  Camera camera = Camera::kInboard;
  double h = 0.1;
  double duration = 0;            // [s]
  double window_start = 0, window_end = 0;  // [s]
  unsigned modes = kAllModes;
  Method method = Method::kTime;
  Plant plant = Plant::kLinear;
  bool path_rebuilt = false;      // the intended path came from the recorded eta_hr
  double video_delay = 0.5;       // T_d used [s]
  bool estimate_feedforward_gain = false;  // g was fitted (else base's, as the models' pid say)
  bool estimate_delays = false;   // T_dh (and T^ tied to it) fitted in both domains; else fixed
  double T_dh_fixed = 0.2, T_hat_fixed = 0.7;  // the delays assumed when not estimated [s]
  Structure structure = Structure::kPid;
  std::vector<StructureFit> structures;  // the comparison (kAuto), pid first
  std::vector<Flag> flags;        // what the result is worth: see Flag
  unsigned withheld_modes = 0;    // modes the data flags withhold from every fit
  // the modes the fits estimated: for a person's run those requested less the ones the data
  // withhold (a mode with no input, not excited or clamped is no unknown of the fit: it follows
  // the recording, its gains and metrics are null); all requested for a model operator's run, or
  // when the data withhold every one
  unsigned fitted_modes = kAllModes;
  // the recorded run, for plotting
  std::vector<double> t;          // [s]
  std::vector<Vec3> recorded;     // x, y [m], psi [deg]
  std::vector<Vec3> intended;     // eta_h,r: x, y [m], psi [deg]
  std::vector<Vec3> delta;        // recorded deflection [deg]
  // the fits
  std::optional<TimeDomainResult> time;
  std::optional<FrequencyResult> frequency_complex, frequency_magnitude;
  std::vector<ModelFit> models;   // one per fit above, evaluated over the whole run
  std::vector<std::string> warnings;
  bool converged = true;          // every optimisation converged
};

// Checks the request (window inside the run, enough samples, requested modes present and
// excited, band inside the data) and runs it. Throws IdentError naming what is wrong.
IdentificationResult identify(const PreparedRun& run, const IdentifyOptions& o);

// the metrics of a model trajectory against the run (window in ticks [nb, ne))
FitMetrics fit_metrics(const PreparedRun& run, const std::vector<Vec3>& model_pose_deg, int n_begin, int n_end);

// the model fit of p over the whole run on the given plant; on the linear plant the modes outside
// `simulated` follow the recording, as in the fit, and their metrics are NaN (not a model's)
ModelFit evaluate_model(const PreparedRun& run, const PidParams& p, Plant plant, const ReferenceFilter& filter,
                        int n_begin, int n_end, std::string label, unsigned simulated = kAllModes);

// "x,y,psi" <-> mode mask; throws IdentError(kBadOption) on an unknown name
unsigned parse_modes(const std::string& list);
std::string modes_text(unsigned modes);

}  // namespace rovlab::ident

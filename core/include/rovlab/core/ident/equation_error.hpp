// The fast linear equation-error estimate that seeds the output-error fit (§3.2): with the
// operator's perception rebuilt from the recorded poses (the same perceived_error the model
// operator uses, at the recorded rate, with fractional delays), regress the recorded PID part of
// the deflection on the perceived error, its integral and its rate, per mode:
//   delta_n - g delta_ff,n = K_P e_n + K_I (h sum_k<=n e_k) + K_D e_dot_n + residual
// (with g, the feed-forward share, known or estimated with the gains)
// by linear least squares over the window. Ticks where the joystick sat at its travel limit are
// left out (the law does not hold there). Optionally the reaction delay is scanned as well.
#pragma once

#include "rovlab/core/ident/loop.hpp"
#include "rovlab/core/ident/run.hpp"

namespace rovlab::ident {

struct EquationErrorOptions {
  unsigned modes = kAllModes;    // modes to estimate (the others keep base's gains)
  double window_start = 0.0;     // [s] from the start of the run
  double window_end = 250.0;     // [s]
  PidParams base;                // delays and feed-forward used (and the gains of other modes)
  bool estimate_delay = false;   // scan the reaction delay T_dh too
  bool tie_prediction = true;    // with estimate_delay: T^ = T_d + T_dh (the operator predicts fully)
  double delay_min = 0.0;        // T_dh scan range [s]
  double delay_max = 1.5;
  // the feed-forward share g too (one for all modes, linear in the regression), within [g_min, g_max]
  bool estimate_feedforward_gain = false;
  double g_min = 0.0, g_max = 1.0;
  unsigned fixed_derivative = 0;  // modes regressed without e_dot: their K_D is 0
};

struct EquationErrorResult {
  PidParams pid;                 // the estimate (delays as used or as found)
  Vec3 residual_rms = Vec3::Zero();  // rms of the regression residual per mode [deg]
  Vec3 fit = Vec3::Zero();       // share of the regressed deflection's variance explained [0..1]
  int samples = 0;               // ticks used
  int clamped = 0;               // ticks left out: the joystick at its travel limit
  int usable[3] = {0, 0, 0};     // ticks of each mode in the regression (not clamped)
  // modes with too few unclamped ticks (< 10) or no perceived error: their gains are base's, not
  // estimated (a keyboard run at full stick; a mode never excited). The caller flags them.
  unsigned unestimated_modes = 0;
};

// A mode the regression cannot estimate keeps base's gains and is named in unestimated_modes.
EquationErrorResult equation_error(const PreparedRun& run, const EquationErrorOptions& o);

// The equation-error options that seed a fit with options o (TimeDomainOptions or
// FrequencyOptions: the modes, window, base, which delays and feed-forward gain are estimated,
// and their bounds), so both domains start from the same estimate.
template <class FitOptions>
EquationErrorOptions seed_options(const FitOptions& o) {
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
  eo.fixed_derivative = o.fixed_derivative;
  return eo;
}

}  // namespace rovlab::ident

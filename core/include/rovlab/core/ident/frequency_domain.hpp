// Frequency-domain identification (§3.1): the PID-like operator whose closed loop's spectrum best
// matches the recorded one over the band f < band_hz (0.3 Hz, the human band of the paper), by
// least squares on the FFT (Eigen's FFT module) of each mode's trajectory over the window:
//   complex fit:    J = sum_m w_m sum_{0 < f_k < band} |Y_m(f_k) - Y^_m(f_k; theta)|^2
//   magnitude fit:  J = sum_m w_m sum_{0 < f_k < band} (|Y_m(f_k)| - |Y^_m(f_k; theta)|)^2   (the paper's)
// x, y in m and psi in deg; each series has the straight line through the recorded window's end
// points removed (the same line from both, so the complex fit stays the band-limited output
// error); w_m = 1 / sum |Y_m|^2 over the band. Model: the linear plant (LinearLoop), optionally with
// the low-pass reference filter and its time lead. Magnitude fits ignore phase and have wrong
// local minima from poor starts: multi-start, every minimum kept, the chosen one named, and the
// phase misfit at the optimum reported so a phase-wrong minimum is detected. A person's complex
// fit is then noise-weighted (FrequencyOptions::noise_weighted): J with each bin's |.|^2 divided
// by its local residual power, the frequency domain's prediction-error estimate.
#pragma once

#include <complex>
#include <optional>
#include <string>
#include <vector>

#include "rovlab/core/ident/time_domain.hpp"

namespace rovlab::ident {

enum class SpectrumFit { kComplex, kMagnitude };

struct FrequencyOptions {
  SpectrumFit fit = SpectrumFit::kComplex;
  unsigned modes = kAllModes;
  double window_start = 0.0;   // [s] from the start of the run
  double window_end = 250.0;   // [s]
  double band_hz = 0.3;        // fit over 0 < f < band_hz [Hz]
  double plot_hz = 1.0;        // spectra kept for plotting up to this frequency [Hz]
  ParamBounds bounds;
  bool estimate_feedforward_gain = false;  // g too (see TimeDomainOptions)
  OptimOptions optim{8, 30, 1000};  // multi-start (8 starts: magnitude fits need them); LM evaluations
  ReferenceFilter filter;      // §3.1 low-pass after the references, with its time lead
  // the reaction delay T_dh too (fractional: the loop interpolates the delayed pose), seeded by the
  // equation error's delay scan; T^ = T_d + T_dh unless tie_prediction is false
  bool estimate_delays = false;
  bool tie_prediction = true;
  PidParams base;              // delays (when not estimated) and feed-forward
  std::optional<PidParams> start;  // start point (default: the equation-error estimate)
  unsigned fixed_derivative = 0;  // modes whose K_D is held at 0 (see TimeDomainOptions)
  // complex fit: after the output-error optimum, refit with each bin's residual divided by the
  // root of its local residual power (smoothed over +/-3 bins of its mode), the weights
  // re-estimated once: the remnant's closed-loop response sits at the band's low end, and the
  // unweighted fit lets it outweigh the bins higher up where the delay and the lead show
  // (identify() sets it for a person's run; a model operator's run keeps the paper's fit)
  bool noise_weighted = false;
  // with noise_weighted, a person's run: the delete-a-group jackknife over this many interleaved
  // groups of the band's bins widens an interval where it is wider than the sandwich's
  // (identify() sets kPersonJackknifeBlocks for a person; 0: none)
  int jackknife_blocks = 0;
};

// a complex-fit cost at or below this is a perfect fit (no remnant): nothing to weight
inline constexpr double kPerfectSpectrumFit = 1e-12;

// one-sided spectra of a mode, recorded and model, at f_k = k / window
struct ModeSpectrum {
  std::vector<std::complex<double>> recorded, model;  // [m s | deg s] (scaled by h)
};
struct Spectra {
  std::vector<double> f_hz;     // frequencies [Hz], from 1/window up to plot_hz
  int band_bins = 0;            // how many of them lie in the fitted band
  ModeSpectrum mode[3];
};

struct FrequencyResult {
  SpectrumFit fit = SpectrumFit::kComplex;
  PidParams pid;
  PidParams start;              // where the search started
  double cost = 0;              // J at the optimum (normalised, dimensionless)
  double complex_cost = 0;      // the complex-fit J at the optimum (phase misfit included)
  double magnitude_cost = 0;    // the magnitude-fit J at the optimum
  bool converged = false;
  std::string status;
  std::vector<LocalMinimum> minima;  // every multi-start search; minima[0] began at `start`
  int chosen = 0;               // the minimum taken (the lowest cost)
  bool start_basin_worse = false;  // the search from `start` alone ended in a worse minimum
  bool phase_mismatch = false;  // the optimum fits the magnitudes but not the phases
  Spectra spectra;              // at the optimum
  // 95% intervals from the residual Jacobian at the optimum: the sandwich
  // (J^T J)^-1 J^T S J (J^T J)^-1, S the spectral noise estimate (each bin's residual power,
  // smoothed over +/-3 neighbouring bins of its mode; the bins of a stationary residual are
  // nearly independent with a variance that follows its spectrum)
  std::vector<ParamEstimate> params;
  double info_rcond = 1;        // reciprocal condition of the scaled J^T J
  int evaluations = 0;
  unsigned fixed_derivative = 0;  // modes whose K_D was held at 0
  bool noise_weighted = false;    // the complex fit's result is the noise-weighted refit
  // N log(|r|^2 / N) + k log N of the fit's own residuals (N of them, k parameters): lower
  // explains better (the reduced PID's test, IdentifyOptions::reduce_derivative)
  double bic = 0;
  std::vector<std::string> warnings;
};

// the spectra of the recorded run and of a model trajectory over the window (throws IdentError
// kBand when the band holds no frequency of the window's grid or passes the Nyquist frequency)
Spectra window_spectra(const PreparedRun& run, const LoopData& model, int n_begin, int n_end, double band_hz,
                       double plot_hz);

FrequencyResult identify_frequency_domain(const PreparedRun& run, const FrequencyOptions& o);

}  // namespace rovlab::ident

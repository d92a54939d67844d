// Time-domain output-error identification; see time_domain.hpp. identify_time_domain drives the
// stages of the fit (time_domain_stages.hpp); this file also holds the parameter layout, the
// window and the per-parameter estimates that the frequency-domain fit shares.
#include "rovlab/core/ident/time_domain.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <memory>
#include <sstream>
#include <stdexcept>
#include <string>

#include "time_domain_stages.hpp"

namespace rovlab::ident {
namespace {

constexpr const char* kModeName[3] = {"x", "y", "psi"};
constexpr const char* kModeUnitP[3] = {"deg/m", "deg/m", "deg/deg"};
constexpr const char* kModeUnitI[3] = {"deg/(m s)", "deg/(m s)", "deg/(deg s)"};
constexpr const char* kModeUnitD[3] = {"deg s/m", "deg s/m", "deg s/deg"};

// pb's window [nb, ne), its weights 1/s_m^2 of J(theta) and the linear closed loop
void window_problem(const PreparedRun& run, const TimeDomainOptions& o, stages::OutputErrorProblem& pb) {
  window_ticks(run, o.window_start, o.window_end, pb.nb, pb.ne);
  pb.w = stages::mode_weights(run, pb.nb, pb.ne);
  pb.linear = std::make_unique<LinearLoop>(run, o.filter);
  pb.pe_band = o.pe_band_hz > 0 ? o.pe_band_hz * run.h : 0.0;
  if (pb.pe_band >= 0.5) {
    std::ostringstream m;
    m << "the prediction-error stage's band " << o.pe_band_hz << " Hz is not below the Nyquist frequency "
      << 0.5 / run.h << " Hz";
    throw IdentError(IdentError::Kind::kBand, m.str());
  }
}

// the block jackknife of the prediction-error estimate best (TimeDomainOptions::jackknife_blocks)
// under the noise model of its own residual: cov with each row and column k scaled so that se_k is
// the jackknife's (with Student's t) where that is wider, the correlations kept; from_jackknife
// marks those k
Eigen::MatrixXd jackknife_widened(stages::OutputErrorProblem& pb, const ParamLayout& layout, const PidParams& best,
                                  const stages::NoiseModel& noise, const VecX& lo, const VecX& hi,
                                  const OptimOptions& optim, int blocks, Eigen::MatrixXd cov,
                                  std::vector<bool>& from_jackknife) {
  const Eigen::MatrixXd cj = stages::jackknife_covariance(pb, layout, best, noise, lo, hi, optim, blocks);
  from_jackknife = stages::widen_to_jackknife(cov, cj, blocks);
  return cov;
}

}  // namespace

int ParamLayout::size() const {
  int k = 0;
  for (int i = 0; i < 3; ++i)
    if (modes & mode_bit(i)) k += (fixed_derivative & mode_bit(i)) ? 2 : 3;
  return k + (delay ? 1 : 0) + (prediction ? 1 : 0) + (feedforward_gain ? 1 : 0) + (lag == 1 ? 1 : lag == 2 ? 2 : 0);
}

VecX ParamLayout::pack(const PidParams& p) const {
  VecX x(size());
  int k = 0;
  for (int i = 0; i < 3; ++i)
    if (modes & mode_bit(i)) {
      x(k++) = p.K_P(i), x(k++) = p.K_I(i);
      if (!(fixed_derivative & mode_bit(i))) x(k++) = p.K_D(i);
    }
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
    if (modes & mode_bit(i)) {
      p.K_P(i) = x(k++), p.K_I(i) = x(k++);
      p.K_D(i) = (fixed_derivative & mode_bit(i)) ? 0.0 : x(k++);
    }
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
      if (!(fixed_derivative & mode_bit(i))) lo(k) = b.K_D_lo(i), hi(k++) = b.K_D_hi(i);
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

namespace {
// f(name, unit) of each free parameter of l, in its packing order
template <class F>
void each_param(const ParamLayout& l, F&& f) {
  for (int i = 0; i < 3; ++i)
    if (l.modes & mode_bit(i)) {
      f(std::string("K_P_") + kModeName[i], kModeUnitP[i]);
      f(std::string("K_I_") + kModeName[i], kModeUnitI[i]);
      if (!(l.fixed_derivative & mode_bit(i))) f(std::string("K_D_") + kModeName[i], kModeUnitD[i]);
    }
  if (l.delay) f("T_dh", "s");
  if (l.prediction) f("T_hat", "s");
  if (l.feedforward_gain) f("g", "1");
  if (l.lag == 1) f("T_n", "s");
  if (l.lag == 2) f("omega_nm", "rad/s"), f("zeta_nm", "1");
}
}  // namespace

std::vector<std::string> ParamLayout::names() const {
  std::vector<std::string> v;
  each_param(*this, [&](std::string name, const char*) { v.push_back(std::move(name)); });
  return v;
}

std::vector<std::string> ParamLayout::units() const {
  std::vector<std::string> v;
  each_param(*this, [&](const std::string&, const char* unit) { v.push_back(unit); });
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
  stages::residuals(run, d, modes, nb, ne, w, part);
  r.insert(r.end(), part.begin(), part.end());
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

unsigned derivatives_on_bound(const std::vector<ParamEstimate>& params) {
  unsigned m = 0;
  for (const auto& e : params)
    for (int i = 0; i < 3; ++i)
      if (e.name == std::string("K_D_") + kModeName[i] && e.at_bound)
        m |= mode_bit(i);
  return m;
}

TimeDomainResult identify_time_domain(const PreparedRun& run, const TimeDomainOptions& o) {
  using namespace stages;
  check_options(o);
  // the window and the weights 1/s_m^2 of J(theta)
  OutputErrorProblem pb(run);
  window_problem(run, o, pb);

  // step 1, the seed: equation error on the recorded perception
  TimeDomainResult out;
  out.seed = equation_error(run, seed_options(o));

  // the closed loop that predicts y^(theta): the controlled-ROV model (15)-(18) (window_problem),
  // or the full nested loop
  if (o.plant == Plant::kNonlinear) pb.nonlinear = std::make_unique<NonlinearLoop>(run);

  // the free parameters, their bounds and the seed inside them
  const ParamLayout layout = free_parameters(o, run.setup.video_delay);
  VecX lo, hi;
  layout.bounds(o.bounds, lo, hi);
  seed_lag(out.seed.pid, o, run.setup.video_delay);
  const PidParams seed = out.seed.pid;
  const VecX x0 = layout.pack(seed).cwiseMax(lo).cwiseMin(hi);
  const OptimOptions optim = fit_options(o, pb.ne - pb.nb);

  // steps 2-3, the output-error fit: on the linear plant, which is cheap (per mode or jointly),
  // then the local stage on the full nested loop when that is the plant
  OptimResult res;
  PidParams best = seed;
  if (o.coupling == Coupling::kPerMode && o.plant == Plant::kLinear)
    res = fit_per_mode(pb, layout, o.bounds, lo, hi, optim, best);
  else
    res = fit_joint(pb, layout, x0, lo, hi, optim, seed, best);
  if (o.plant == Plant::kNonlinear)
    fit_nonlinear_local(pb, layout, x0, lo, hi, optim, o.nonlinear_evals, seed, best, res);

  // step 4, the prediction-error fit on the whitened residuals (linear plant)
  if (o.prewhiten && o.plant == Plant::kLinear && pb.ne - pb.nb - kMaxAr > 20)
    out.prewhitened = fit_prediction_error(pb, layout, o.bounds, optim, best, res, out.ar_order);

  out.pid = best;
  out.minima = res.minima;
  out.chosen = res.chosen;
  out.converged = res.converged;
  out.status = res.message;

  // step 5, the uncertainty: the residual Jacobian at the optimum (whitened after step 4, whose
  // residuals are white; else the output error with the AR sandwich) and the covariance
  Linearisation lin;
  if (out.prewhitened) {
    out.cost = pb.cost(best, o.plant, kAllModes, layout.modes);
    lin = whitened_linearisation(pb, layout, best, lo, hi, out.ar_order, out.whitened_cost);
  } else {
    lin = output_error_linearisation(pb, layout, best, lo, hi, o.plant, out.cost);
  }
  Eigen::MatrixXd cov = out.prewhitened && pb.pe_band > 0 ? band_covariance(lin.J, lin.series, pb.pe_band)
                                                           : ls_covariance(lin.J, lin.r, o.hac, lin.series);
  // a person's run: the block jackknife where it is wider
  std::vector<bool> from_jackknife(std::size_t(layout.size()), false);
  if (o.jackknife_blocks >= 2 && out.prewhitened)
    cov = jackknife_widened(pb, layout, best, lin.noise, lo, hi, optim, o.jackknife_blocks, cov, from_jackknife);
  out.info_rcond = information_rcond(lin.J);

  // the diagnostics: whiteness, innovation variance, BIC (the structure choice's figure)
  residual_diagnostics(pb, layout, best, o.plant, out);

  // the estimates, their intervals and flags
  out.correlation = correlation(cov);
  out.params = param_estimates(layout, layout.pack(best), cov, lo, hi, layout.pack(out.seed.pid),
                               o.window_end - o.window_start, out.warnings);
  for (std::size_t k = 0; k < out.params.size(); ++k) out.params[k].jackknife = from_jackknife[k];
  if (!out.converged)
    out.warnings.push_back("the optimisation did not converge (" + out.status +
                           "): the parameters are its best point, not a converged estimate");
  out.evaluations = pb.evaluations;
  out.fixed_derivative = layout.fixed_derivative;
  return out;
}

void widen_by_jackknife(const PreparedRun& run, const TimeDomainOptions& o, TimeDomainResult& r) {
  using namespace stages;
  check_options(o);
  if (o.jackknife_blocks < 2 || !r.prewhitened) return;
  OutputErrorProblem pb(run);
  window_problem(run, o, pb);
  const ParamLayout layout = free_parameters(o, run.setup.video_delay);
  if (std::size_t(layout.size()) != r.params.size())
    throw std::invalid_argument("widen_by_jackknife: the options do not describe the fit (" +
                                std::to_string(layout.size()) + " parameters against " +
                                std::to_string(r.params.size()) + ")");
  VecX lo, hi;
  layout.bounds(o.bounds, lo, hi);
  // the fit's covariance again from its intervals and correlations, and the noise model of its
  // residual as the prediction-error stage's last one
  const Eigen::Index p = layout.size();
  VecX se(p), seed(p);
  for (Eigen::Index k = 0; k < p; ++k) se(k) = r.params[std::size_t(k)].se, seed(k) = r.params[std::size_t(k)].seed;
  const Eigen::MatrixXd cov = se.asDiagonal() * r.correlation * se.asDiagonal();
  pb.simulate(r.pid, Plant::kLinear, kAllModes);
  NoiseModel noise = noise_model(pb.run, pb.data, layout.modes, pb.nb, pb.ne);
  noise.band = pb.pe_band;
  std::vector<bool> from_jackknife;
  const Eigen::MatrixXd wide = jackknife_widened(pb, layout, r.pid, noise, lo, hi, fit_options(o, pb.ne - pb.nb),
                                                 o.jackknife_blocks, cov, from_jackknife);
  // the estimates from the wide covariance; their warnings replace the narrow ones'
  const double window_s = o.window_end - o.window_start;
  const VecX x = layout.pack(r.pid);
  std::vector<std::string> narrow;
  param_estimates(layout, x, cov, lo, hi, seed, window_s, narrow);
  for (const std::string& w : narrow) {
    const auto at = std::find(r.warnings.begin(), r.warnings.end(), w);
    if (at != r.warnings.end()) r.warnings.erase(at);
  }
  r.params = param_estimates(layout, x, wide, lo, hi, seed, window_s, r.warnings);
  for (std::size_t k = 0; k < r.params.size(); ++k) r.params[k].jackknife = from_jackknife[k];
  r.evaluations += pb.evaluations;
}

}  // namespace rovlab::ident

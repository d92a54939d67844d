// Identification of a recorded run end to end; see identify.hpp.
#include "rovlab/core/ident/identify.hpp"

#include <cmath>
#include <limits>
#include <sstream>

namespace rovlab::ident {
namespace {

constexpr const char* kModeName[3] = {"x", "y", "psi"};

Vec3 deg_pose(const Vec3& p) { return Vec3(p(0), p(1), p(2) / kDeg); }

// a requested mode must carry a signal: a deflection or a motion over the window
void require_modes(const PreparedRun& run, unsigned modes, int nb, int ne) {
  for (int i = 0; i < 3; ++i) {
    if (!(modes & mode_bit(i))) continue;
    double dmin = 1e300, dmax = -1e300, pmin = 1e300, pmax = -1e300;
    for (int n = nb; n < ne; ++n) {
      const Sample& s = run.samples[std::size_t(n)];
      dmin = std::min(dmin, s.delta(i)), dmax = std::max(dmax, s.delta(i));
      const double p = deg_pose(run.pose(n))(i);
      pmin = std::min(pmin, p), pmax = std::max(pmax, p);
    }
    if (dmax - dmin < 1e-9 && pmax - pmin < 1e-9)
      throw IdentError(IdentError::Kind::kMissingMode,
                       std::string("mode ") + kModeName[i] +
                           " is missing from the run: its joystick deflection and its pose are constant over the "
                           "window (not teleoperated?); leave it out with --modes");
  }
}

double mse_of(const std::vector<Vec3>& a, const std::vector<Vec3>& b, int i, int nb, int ne) {
  double s = 0;
  for (int n = nb; n < ne; ++n) {
    const double e = a[std::size_t(n)](i) - b[std::size_t(n)](i);
    s += e * e;
  }
  return ne > nb ? s / double(ne - nb) : 0.0;
}

double vaf_of(const std::vector<double>& y, const std::vector<double>& e) {
  auto var = [](const std::vector<double>& v) {
    double m = 0, q = 0;
    for (double x : v) m += x;
    m /= double(v.size());
    for (double x : v) q += (x - m) * (x - m);
    return q / double(v.size());
  };
  const double vy = var(y);
  return vy > 0 ? 100.0 * (1.0 - var(e) / vy) : 0.0;
}

void flag(IdentificationResult& r, std::string code, std::string fit, std::string mode, std::string param,
          bool withheld, std::string message) {
  r.flags.push_back({std::move(code), std::move(fit), std::move(mode), std::move(param), withheld, std::move(message)});
}

std::string num_text(double v, int prec = 3) {
  std::ostringstream o;
  o.precision(prec);
  o << v;
  return o.str();
}

// before the fit: is each requested mode excited, driven, not clamped; is the window long enough;
// were the delays of a person's run assumed
void judge_data(const PreparedRun& run, const IdentifyOptions& o, int nb, int ne, IdentificationResult& r) {
  const JudgeOptions& j = o.judge;
  const double k = double(ne - nb);
  for (int i = 0; i < 3; ++i) {
    if (!(o.modes & mode_bit(i))) continue;
    double ds = 0, dq = 0, dmax = 0, ts = 0, tq = 0, es = 0, eq = 0;
    int clamped = 0;
    for (int n = nb; n < ne; ++n) {
      const Sample& s = run.samples[std::size_t(n)];
      const double d = s.delta(i), t = deg_pose(s.eta_hr)(i);
      // the tracking error (psi wrapped to +/-180 deg)
      double e = t - deg_pose(run.pose(n))(i);
      if (i == 2) e = std::remainder(e, 360.0);
      ds += d, dq += d * d, ts += t, tq += t * t, es += e, eq += e * e;
      dmax = std::max(dmax, std::abs(d));
      if (std::abs(d) >= j.clamp_level * run.setup.delta_max) ++clamped;
    }
    const double stick_sd = std::sqrt(std::max(0.0, dq / k - (ds / k) * (ds / k)));
    const double target_sd = std::sqrt(std::max(0.0, tq / k - (ts / k) * (ts / k)));
    const double error_sd = std::sqrt(std::max(0.0, eq / k - (es / k) * (es / k)));
    const std::string m = kModeName[i];
    const char* unit = i == 2 ? "deg" : "m";
    if (dmax <= j.no_input_deg) {
      r.withheld_modes |= mode_bit(i);
      flag(r, "no_input", "", m, "", true,
           "mode " + m + ": the stick never moved in the window (|delta| <= " + num_text(j.no_input_deg) +
               " deg): there is nothing to identify, its gains are withheld");
    } else if (target_sd < j.target_sd_min(i) && stick_sd < j.stick_sd_min) {
      r.withheld_modes |= mode_bit(i);
      flag(r, "mode_not_excited", "", m, "", true,
           "mode " + m + " was not excited: the intended path moved " + num_text(target_sd) + " " + unit +
               " (sd; at least " + num_text(j.target_sd_min(i)) + " needed) and the stick " + num_text(stick_sd) +
               " deg (sd; at least " + num_text(j.stick_sd_min) + "); its gains are withheld");
    } else if (target_sd >= j.target_sd_min(i) && error_sd >= j.not_followed_ratio * target_sd) {
      // the path moved and the vehicle did not go with it: the operator steered this mode by
      // some other rule (a person who holds heading on the path of marks), which the PID on the
      // intended path does not describe
      r.withheld_modes |= mode_bit(i);
      flag(r, "reference_not_followed", "", m, "", true,
           "mode " + m + ": the run did not follow the intended path: its tracking error varied " +
               num_text(error_sd) + " " + unit + " (sd) while the path itself moved " + num_text(target_sd) + " " +
               unit + " (sd; following it leaves less than " + num_text(100.0 * j.not_followed_ratio, 2) +
               " % of that); the operator steered it by some other rule (held it?), its gains are withheld");
    }
    const double share = double(clamped) / k;
    if (share > j.clamped_share) {
      r.withheld_modes |= mode_bit(i);
      flag(r, "input_clamped", "", m, "", true,
           "mode " + m + ": the stick sat at its limit (+/-" + num_text(run.setup.delta_max) + " deg) " +
               num_text(100.0 * share, 2) + " % of the window (more than " + num_text(100.0 * j.clamped_share, 2) +
               " %): the PID law does not hold there (a keyboard run at full stick?); its gains are withheld");
    }
  }
  if (k * run.h < j.min_window_s)
    flag(r, "window_too_short", "", "", "", false,
         "the identification window is " + num_text(k * run.h) + " s; at least " + num_text(j.min_window_s) +
             " s are needed for a trustworthy fit (the paper's is 250 s)");
  if (o.person && !o.estimate_delays)
    flag(r, "delays_assumed", "", "", "", false,
         "a person drove this run but the reaction delay was not estimated: T_dh = " + num_text(o.base.T_dh) +
             " s and T^ = " + num_text(o.base.T_hat) + " s were assumed (the scenario's model operator's)");
}

std::string mode_of_param(const std::string& name) {
  for (const char* m : {"_psi", "_x", "_y"}) {
    const std::string suf = m;
    if (name.size() > suf.size() && name.compare(name.size() - suf.size(), suf.size(), suf) == 0)
      return suf.substr(1);
  }
  return "";
}

// after a fit: its parameters, its information matrix, its convergence
void judge_params(IdentificationResult& r, const std::string& fit, const std::vector<ParamEstimate>& ps,
                  double rcond, bool converged, const JudgeOptions& j) {
  for (const ParamEstimate& e : ps) {
    const std::string m = mode_of_param(e.name);
    const bool delay = e.name == "T_dh" || e.name == "T_hat";
    if (e.at_bound)
      flag(r, delay ? "delay_at_bound" : "param_at_bound", fit, m, e.name, true,
           fit + ": " + e.name + " = " + num_text(e.value, 4) + " " + e.unit +
               " sits on its search bound: the data did not determine it (withheld)");
    if (!std::isfinite(e.se) || !(e.se > 1e-12 * std::max(1.0, std::abs(e.value))))
      flag(r, "zero_width_interval", fit, m, e.name, true,
           fit + ": " + e.name + " has an interval of zero width: the fit does not constrain it (withheld)");
    else if (e.poorly_determined)
      flag(r, "poorly_determined", fit, m, e.name, false,
           fit + ": " + e.name + " = " + num_text(e.value, 4) + " +/- " + num_text(1.96 * e.se, 3) + " " + e.unit +
               " (95%) is poorly determined; read it as not identified");
  }
  if (rcond < j.rcond_min)
    flag(r, "singular_information", fit, "", "", true,
         fit + ": the information matrix is singular (reciprocal condition " + num_text(rcond, 2) +
             "): some parameters are not identifiable from this run; the fit is withheld");
  if (!converged)
    flag(r, "not_converged", fit, "", "", false,
         fit + ": the optimisation did not converge; the parameters are its best point");
}

// a person's run (IdentifyOptions::reduce_derivative): the reduced PID, the full fit's K_D that sit
// on a bound held at 0, fitted by fit_with(run, o with those K_D fixed) and kept when its BIC is no
// higher; then each held K_D is flagged on `fits`. Returns whether the reduced fit was kept
// (`full` is replaced by it).
template <class Fit, class Options>
bool reduce_derivative(IdentificationResult& r, Fit& full, unsigned fitted, std::initializer_list<const char*> fits,
                       const PreparedRun& run, const Options& o, Fit (*fit_with)(const PreparedRun&, const Options&)) {
  const unsigned d = derivatives_on_bound(full.params) & fitted;
  if (!d) return false;
  Options reduced_options = o;
  reduced_options.fixed_derivative = d;
  Fit reduced = fit_with(run, reduced_options);
  reduced.evaluations += full.evaluations;
  if (!(reduced.bic <= full.bic)) {
    full.evaluations = reduced.evaluations;
    return false;
  }
  for (const ParamEstimate& e : full.params) {
    int i = 0;
    while (i < 3 && e.name != std::string("K_D_") + kModeName[i]) ++i;
    if (i == 3 || !(d & mode_bit(i))) continue;
    for (const char* fit : fits)
      flag(r, "derivative_fixed", fit, kModeName[i], e.name, true,
           std::string(fit) + ": " + e.name + " is not identified by this run (the PID fit gave " +
               num_text(e.value, 3) + " +/- " + num_text(1.96 * e.se, 3) + " " + e.unit +
               ", on its search bound, and the fit without it explains the run as well or better: BIC " +
               num_text(reduced.bic, 6) + " against " + num_text(full.bic, 6) +
               "); it is held at 0 (withheld: 0 is no estimate) and the other gains are that reduced PID's");
  }
  full = std::move(reduced);
  return true;
}

// after a fit: how its model reproduces the run
void judge_model(IdentificationResult& r, const ModelFit& f, unsigned modes, const JudgeOptions& j) {
  for (int i = 0; i < 3; ++i) {
    if (!(modes & mode_bit(i))) continue;
    const std::string m = kModeName[i];
    const FitMetrics& mt = f.metrics;
    if (mt.vaf(i) < 0 || mt.vaf_tracking(i) < 0)
      flag(r, "negative_vaf", f.label, m, "", true,
           f.label + ", mode " + m + ": VAF " + num_text(mt.vaf(i), 3) + " % of the trajectory, " +
               num_text(mt.vaf_tracking(i), 3) +
               " % of the deviation from the intended path: the model explains the run worse than the path "
               "itself (withheld)");
    if (mt.has_validation && mt.mse_validation(i) > j.validation_ratio * mt.mse_identified(i) &&
        mt.mse_validation(i) > 0)
      flag(r, "validation_mse_high", f.label, m, "", false,
           f.label + ", mode " + m + ": the MSE on the rest of the run (" + num_text(mt.mse_validation(i)) +
               ") is more than " + num_text(j.validation_ratio) + " times the identified interval's (" +
               num_text(mt.mse_identified(i)) + "): the model does not cross-validate");
  }
}

void judge_whiteness(IdentificationResult& r, const TimeDomainResult& t, unsigned modes, const JudgeOptions& j) {
  for (int i = 0; i < 3; ++i) {
    if (!(modes & mode_bit(i)) || t.whiteness[i].lags == 0) continue;
    if (t.whiteness[i].p < j.whiteness_p)
      flag(r, "residual_not_white", "time", kModeName[i], "", false,
           std::string("time, mode ") + kModeName[i] + ": the residual fails the Ljung-Box whiteness test (Q = " +
               num_text(t.whiteness[i].Q) + " over " + std::to_string(t.whiteness[i].lags) + " lags, p = " +
               num_text(t.whiteness[i].p, 2) + "): the model leaves structure unexplained");
  }
}

// opt with the identification's interrupt called before its own (if any)
OptimOptions interruptible(OptimOptions opt, const std::function<void()>& outer) {
  if (!outer) return opt;
  if (!opt.interrupt) opt.interrupt = outer;
  else opt.interrupt = [outer, inner = opt.interrupt] { outer(), inner(); };
  return opt;
}

}  // namespace

const char* structure_name(Structure s) {
  switch (s) {
    case Structure::kPid: return "pid";
    case Structure::kPidLag1: return "pid+lag1";
    case Structure::kPidLag2: return "pid+lag2";
    case Structure::kAuto: return "auto";
  }
  return "pid";
}

Structure parse_structure(const std::string& name) {
  for (Structure s : {Structure::kPid, Structure::kPidLag1, Structure::kPidLag2, Structure::kAuto})
    if (name == structure_name(s)) return s;
  throw IdentError(IdentError::Kind::kBadOption,
                   "unknown structure '" + name + "' (the structures are pid, pid+lag1, pid+lag2, auto)");
}

unsigned parse_modes(const std::string& list) {
  unsigned m = 0;
  std::stringstream ss(list);
  std::string item;
  while (std::getline(ss, item, ',')) {
    if (item == "x") m |= mode_bit(0);
    else if (item == "y") m |= mode_bit(1);
    else if (item == "psi") m |= mode_bit(2);
    else
      throw IdentError(IdentError::Kind::kBadOption, "unknown mode '" + item + "' (the modes are x, y, psi)");
  }
  if (!m) throw IdentError(IdentError::Kind::kBadOption, "no mode given (the modes are x, y, psi)");
  return m;
}

std::string modes_text(unsigned modes) {
  std::string s;
  for (int i = 0; i < 3; ++i)
    if (modes & mode_bit(i)) s += (s.empty() ? "" : ",") + std::string(kModeName[i]);
  return s;
}

FitMetrics fit_metrics(const PreparedRun& run, const std::vector<Vec3>& model, int nb, int ne) {
  const int N = run.size();
  std::vector<Vec3> rec(static_cast<std::size_t>(N)), hr(static_cast<std::size_t>(N));
  for (int n = 0; n < N; ++n) {
    rec[std::size_t(n)] = deg_pose(run.pose(n));
    hr[std::size_t(n)] = deg_pose(run.samples[std::size_t(n)].eta_hr);
  }
  FitMetrics m;
  m.has_validation = ne < N;
  for (int i = 0; i < 3; ++i) {
    m.mse_identified(i) = mse_of(rec, model, i, nb, ne);
    // the non-identified interval: the run outside the window
    double s = 0;
    int k = 0;
    for (int n = 0; n < N; ++n) {
      if (n >= nb && n < ne) continue;
      const double e = rec[std::size_t(n)](i) - model[std::size_t(n)](i);
      s += e * e, ++k;
    }
    m.mse_validation(i) = k ? s / k : 0.0;
    m.mse_run(i) = mse_of(rec, model, i, 0, N);
    m.mse_intended(i) = mse_of(rec, hr, i, 0, N);
    std::vector<double> y, e, dev, edev;
    for (int n = nb; n < ne; ++n) {
      y.push_back(rec[std::size_t(n)](i));
      e.push_back(rec[std::size_t(n)](i) - model[std::size_t(n)](i));
      dev.push_back(rec[std::size_t(n)](i) - hr[std::size_t(n)](i));
    }
    m.vaf(i) = vaf_of(y, e);
    m.vaf_tracking(i) = vaf_of(dev, e);
  }
  return m;
}

ModelFit evaluate_model(const PreparedRun& run, const PidParams& p, Plant plant, const ReferenceFilter& filter,
                        int nb, int ne, std::string label, unsigned simulated) {
  LoopData d;
  if (plant == Plant::kNonlinear) NonlinearLoop(run).simulate(p, d);
  else LinearLoop(run, filter).simulate(p, d, simulated);
  ModelFit f;
  f.label = std::move(label);
  f.pid = p;
  f.pose.reserve(d.pose.size());
  for (const Vec3& q : d.pose) f.pose.push_back(deg_pose(q));
  f.delta = d.delta;
  f.metrics = fit_metrics(run, f.pose, nb, ne);
  if (plant == Plant::kLinear)
    for (int i = 0; i < 3; ++i)
      if (!(simulated & mode_bit(i))) {
        constexpr double kNone = std::numeric_limits<double>::quiet_NaN();
        for (Vec3* v : {&f.metrics.mse_identified, &f.metrics.mse_validation, &f.metrics.mse_run, &f.metrics.vaf,
                        &f.metrics.vaf_tracking})
          (*v)(i) = kNone;
      }
  return f;
}

IdentificationResult identify(const PreparedRun& run, const IdentifyOptions& o) {
  using K = IdentError::Kind;
  if (!(o.window > 0) || !std::isfinite(o.window))
    throw IdentError(K::kWindow, "the identification window must be a positive length in seconds");
  const double start = o.window_start, end = o.window_start + o.window;
  int nb = 0, ne = 0;
  window_ticks(run, start, end, nb, ne);
  require_modes(run, o.modes, nb, ne);
  if (o.plant == Plant::kNonlinear && std::abs(run.t0()) > 0.5 * run.h)
    throw IdentError(K::kBadOption, "the nonlinear plant replays a run from t = 0; this one starts at t = " +
                                        std::to_string(run.t0()) + " s");

  IdentificationResult r;
  r.camera = run.setup.camera;
  r.h = run.h;
  r.duration = run.duration();
  r.window_start = start;
  r.window_end = end;
  r.modes = o.modes;
  r.method = o.method;
  r.plant = o.plant;
  r.path_rebuilt = run.path_rebuilt;
  r.video_delay = run.setup.video_delay;
  r.estimate_feedforward_gain = o.estimate_feedforward_gain && o.base.feedforward;
  r.estimate_delays = o.estimate_delays;
  r.T_dh_fixed = o.base.T_dh;
  r.T_hat_fixed = o.base.T_hat;
  r.structure = o.structure;
  judge_data(run, o, nb, ne, r);
  // in a person's run a mode the data withhold is left out of the fits: its gains would be
  // directions the data do not determine (zero-width intervals, singular information, a search
  // that does not converge) and would drag the fitted modes' shared parameters (delay, g) with
  // them. A model operator's run (no remnant) keeps them: its weakly excited mode still comes back
  // exactly, withheld by the flag as before (a batch compares it across a sweep)
  const unsigned usable = o.modes & ~r.withheld_modes;
  const unsigned fitted = o.person && usable ? usable : o.modes;
  r.fitted_modes = fitted;
  for (int n = 0; n < run.size(); ++n) {
    const Sample& s = run.samples[std::size_t(n)];
    r.t.push_back(s.t);
    r.recorded.push_back(deg_pose(run.pose(n)));
    r.intended.push_back(deg_pose(s.eta_hr));
    r.delta.push_back(s.delta);
  }
  if (run.path_rebuilt)
    r.warnings.push_back("the run carries no scenario: the intended path was rebuilt from the recorded eta_hr and "
                         "the setup (camera, T_d, Gamma) taken from the options");

  if (o.method != Method::kFrequency) {
    TimeDomainOptions to;
    to.plant = o.plant;
    to.coupling = o.coupling;
    to.modes = fitted;
    to.window_start = start;
    to.window_end = end;
    to.estimate_delays = o.estimate_delays;
    to.estimate_feedforward_gain = o.estimate_feedforward_gain;
    to.optim = interruptible(o.time_optim, o.interrupt);
    to.bounds = o.bounds;
    to.base = o.base;
    to.lag = o.structure == Structure::kPidLag1 ? 1 : o.structure == Structure::kPidLag2 ? 2 : 0;
    // a person's prediction-error stage weighs only the identification band, as the spectrum
    // fits do: above it a person's residual is the PID's misfit and the remnant, not information
    // (IDENTIFICATION.md, "Time domain", step 4); a model operator's run keeps the whole band
    to.pe_band_hz = o.person ? o.band_hz : 0.0;
    // a person is not the fitted model: intervals that also hold when it is wrong (the block
    // jackknife); when the reduced PID may replace the fit, only the kept one is widened
    const bool reduce = o.person && o.reduce_derivative;
    to.jackknife_blocks = o.person && !reduce ? kPersonJackknifeBlocks : 0;
    r.time = identify_time_domain(run, to);
    if (o.interrupt) o.interrupt();
    if (reduce) {
      const bool kept = reduce_derivative(r, *r.time, fitted, {"time"}, run, to, identify_time_domain);
      // the structure comparison holds the same K_D at 0
      if (kept) to.fixed_derivative = r.time->fixed_derivative;
      if (o.interrupt) o.interrupt();
      to.jackknife_blocks = kPersonJackknifeBlocks;
      widen_by_jackknife(run, to, *r.time);
      if (o.interrupt) o.interrupt();
    }
    r.models.push_back(evaluate_model(run, r.time->pid, o.plant, {}, nb, ne, "time", fitted));
    r.converged = r.converged && r.time->converged;
    for (const auto& w : r.time->warnings) r.warnings.push_back("time domain: " + w);
    judge_params(r, "time", r.time->params, r.time->info_rcond, r.time->converged, o.judge);
    judge_model(r, r.models.back(), fitted, o.judge);
    judge_whiteness(r, *r.time, fitted, o.judge);
    // the structure comparison: the PID (the headline) beside the PID with each lag
    if (o.structure == Structure::kAuto && o.plant == Plant::kLinear) {
      StructureFit pid{Structure::kPid, *r.time, r.models.back().metrics.vaf_tracking, r.time->bic, false};
      r.structures.push_back(std::move(pid));
      for (Structure st : {Structure::kPidLag1, Structure::kPidLag2}) {
        to.lag = st == Structure::kPidLag1 ? 1 : 2;
        StructureFit sf;
        sf.structure = st;
        sf.fit = identify_time_domain(run, to);
        if (o.interrupt) o.interrupt();
        sf.vaf_tracking =
            evaluate_model(run, sf.fit.pid, Plant::kLinear, {}, nb, ne, "", fitted).metrics.vaf_tracking;
        sf.bic = sf.fit.bic;
        r.structures.push_back(std::move(sf));
      }
      std::size_t best = 0;
      for (std::size_t k = 1; k < r.structures.size(); ++k)
        if (r.structures[k].bic < r.structures[best].bic) best = k;
      r.structures[best].best = true;
    } else if (o.structure == Structure::kAuto) {
      r.warnings.push_back("the structure comparison (pid, pid+lag1, pid+lag2) runs on the linear plant only");
    }
  }
  if (o.method != Method::kTime) {
    if (o.interrupt) o.interrupt();
    FrequencyOptions fo;
    fo.modes = fitted;
    fo.window_start = start;
    fo.window_end = end;
    fo.band_hz = o.band_hz;
    fo.filter = o.filter;
    const OptimOptions frequency_optim = interruptible(o.frequency_optim, o.interrupt);
    fo.optim = frequency_optim;
    fo.bounds = o.bounds;
    fo.base = o.base;
    fo.estimate_delays = o.estimate_delays;
    fo.estimate_feedforward_gain = o.estimate_feedforward_gain;
    // a person's run: the noise-weighted complex fit, its intervals widened by the jackknife
    fo.noise_weighted = o.person;
    fo.jackknife_blocks = o.person ? kPersonJackknifeBlocks : 0;
    // the complex fit is well posed from the equation-error start: one local search
    fo.fit = SpectrumFit::kComplex;
    fo.optim.starts = 1;
    r.frequency_complex = identify_frequency_domain(run, fo);
    if (o.interrupt) o.interrupt();
    // the reduced PID where the complex fit's K_D sit on a bound, for both spectrum fits
    if (o.person && o.reduce_derivative) {
      const bool kept = reduce_derivative(r, *r.frequency_complex, fitted, {"frequency_complex", "frequency_magnitude"},
                                          run, fo, identify_frequency_domain);
      if (kept) fo.fixed_derivative = r.frequency_complex->fixed_derivative;
      if (o.interrupt) o.interrupt();
    }
    fo.optim = frequency_optim;
    fo.fit = SpectrumFit::kMagnitude;
    r.frequency_magnitude = identify_frequency_domain(run, fo);
    r.models.push_back(evaluate_model(run, r.frequency_complex->pid, Plant::kLinear, o.filter, nb, ne,
                                      "frequency_complex", fitted));
    r.models.push_back(evaluate_model(run, r.frequency_magnitude->pid, Plant::kLinear, o.filter, nb, ne,
                                      "frequency_magnitude", fitted));
    r.converged = r.converged && r.frequency_complex->converged && r.frequency_magnitude->converged;
    for (const auto& w : r.frequency_complex->warnings) r.warnings.push_back("frequency (complex): " + w);
    for (const auto& w : r.frequency_magnitude->warnings) r.warnings.push_back("frequency (magnitude): " + w);
    const auto& fc = *r.frequency_complex;
    const auto& fm = *r.frequency_magnitude;
    judge_params(r, "frequency_complex", fc.params, fc.info_rcond, fc.converged, o.judge);
    judge_params(r, "frequency_magnitude", fm.params, fm.info_rcond, fm.converged, o.judge);
    for (std::size_t k = r.models.size() - 2; k < r.models.size(); ++k) judge_model(r, r.models[k], fitted, o.judge);
    if (fm.phase_mismatch)
      flag(r, "phase_mismatch", "frequency_magnitude", "", "", false,
           "frequency_magnitude: the optimum matches the amplitudes but not the phases (a wrong minimum, or a "
           "delay the model lacks)");
    if (fm.start_basin_worse)
      flag(r, "start_basin_worse", "frequency_magnitude", "", "", false,
           "frequency_magnitude: the search from the start point ended in a worse local minimum; another start's "
           "was taken");
  }
  return r;
}

}  // namespace rovlab::ident

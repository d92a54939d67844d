// Identification of a recorded run end to end; see identify.hpp.
#include "rovlab/core/ident/identify.hpp"

#include <cmath>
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

}  // namespace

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
                        int nb, int ne, std::string label) {
  LoopData d;
  if (plant == Plant::kNonlinear) NonlinearLoop(run).simulate(p, d);
  else LinearLoop(run, filter).simulate(p, d);
  ModelFit f;
  f.label = std::move(label);
  f.pid = p;
  f.pose.reserve(d.pose.size());
  for (const Vec3& q : d.pose) f.pose.push_back(deg_pose(q));
  f.delta = d.delta;
  f.metrics = fit_metrics(run, f.pose, nb, ne);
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
    to.modes = o.modes;
    to.window_start = start;
    to.window_end = end;
    to.estimate_delays = o.estimate_delays;
    to.estimate_feedforward_gain = o.estimate_feedforward_gain;
    to.optim = o.time_optim;
    to.base = o.base;
    r.time = identify_time_domain(run, to);
    r.models.push_back(evaluate_model(run, r.time->pid, o.plant, {}, nb, ne, "time"));
    r.converged = r.converged && r.time->converged;
    for (const auto& w : r.time->warnings) r.warnings.push_back("time domain: " + w);
  }
  if (o.method != Method::kTime) {
    FrequencyOptions fo;
    fo.modes = o.modes;
    fo.window_start = start;
    fo.window_end = end;
    fo.band_hz = o.band_hz;
    fo.filter = o.filter;
    fo.optim = o.frequency_optim;
    fo.base = o.base;
    fo.estimate_feedforward_gain = o.estimate_feedforward_gain;
    // the complex fit is well posed from the equation-error start: one local search
    fo.fit = SpectrumFit::kComplex;
    fo.optim.starts = 1;
    r.frequency_complex = identify_frequency_domain(run, fo);
    fo.optim = o.frequency_optim;
    fo.fit = SpectrumFit::kMagnitude;
    r.frequency_magnitude = identify_frequency_domain(run, fo);
    r.models.push_back(evaluate_model(run, r.frequency_complex->pid, Plant::kLinear, o.filter, nb, ne,
                                      "frequency_complex"));
    r.models.push_back(evaluate_model(run, r.frequency_magnitude->pid, Plant::kLinear, o.filter, nb, ne,
                                      "frequency_magnitude"));
    r.converged = r.converged && r.frequency_complex->converged && r.frequency_magnitude->converged;
    for (const auto& w : r.frequency_complex->warnings) r.warnings.push_back("frequency (complex): " + w);
    for (const auto& w : r.frequency_magnitude->warnings) r.warnings.push_back("frequency (magnitude): " + w);
  }
  return r;
}

}  // namespace rovlab::ident

// Missions: the intended path of marks (§3), the band-limited random path (§3.1), the multisine
// forcing, open loop.
#include "rovlab/core/mission.hpp"

#include <algorithm>
#include <cmath>
#include <set>
#include <string>

#include "rovlab/core/disturbance.hpp"

namespace rovlab {

IntendedPath::IntendedPath(double dt, std::vector<PathPoint> samples, double depth)
    : dt_(dt), depth_(depth), samples_(std::move(samples)) {}

double IntendedPath::duration() const {
  return samples_.empty() ? 0.0 : dt_ * double(samples_.size() - 1);
}

PathPoint IntendedPath::at(double t) const {
  if (samples_.empty()) return {};
  if (t <= 0.0) return samples_.front();
  const double x = t / dt_;
  const auto last = samples_.size() - 1;
  if (x >= double(last)) {
    PathPoint p = samples_.back();
    if (x > double(last)) p.rate.setZero();
    return p;
  }
  const auto i = static_cast<std::size_t>(x);
  const double w = x - double(i);
  const PathPoint& a = samples_[i];
  const PathPoint& b = samples_[i + 1];
  // linear interpolation between samples
  return {a.pose + w * (b.pose - a.pose), a.rate + w * (b.rate - a.rate)};
}

namespace {

// one piece of the path of marks: a straight run (omega = 0) or an arc at constant turn rate
struct Piece {
  double t0 = 0, duration = 0;  // start [s], length [s]
  double x0 = 0, y0 = 0, psi0 = 0;
  double omega = 0;  // signed yaw rate [rad/s]
};

PathPoint evaluate(const Piece& p, double U, double tau) {
  PathPoint out;
  const double psi = p.psi0 + p.omega * tau;
  double x, y;
  if (p.omega == 0.0) {
    x = p.x0 + U * std::cos(p.psi0) * tau;
    y = p.y0 + U * std::sin(p.psi0) * tau;
  } else {
    // advance and turn together: a circular arc of radius U/omega
    x = p.x0 + U / p.omega * (std::sin(psi) - std::sin(p.psi0));
    y = p.y0 - U / p.omega * (std::cos(psi) - std::cos(p.psi0));
  }
  out.pose = Vec3(x, y, psi);
  out.rate = Vec3(U * std::cos(psi), U * std::sin(psi), p.omega);
  return out;
}

void require(bool ok, const std::string& field, const std::string& reason) {
  if (!ok) throw ModelError(field, reason);
}

// the components' indices k on the grid k * grid_hz: at most `components`, spread log-uniformly
// over [low_hz, band_hz)
std::set<int> grid_indices(const RandomPathParams& p) {
  require(std::isfinite(p.band_hz) && p.band_hz > 0, "/mission/band_hz", "must be a positive frequency [Hz]");
  require(std::isfinite(p.low_hz) && p.low_hz >= 0 && p.low_hz < p.band_hz, "/mission/low_hz",
          "must lie in [0, band_hz)");
  require(p.components >= 1 && p.components <= 64, "/mission/components", "must be between 1 and 64");
  require(std::isfinite(p.grid_hz) && p.grid_hz > 0 && p.grid_hz <= p.band_hz, "/mission/grid_hz",
          "must be a positive frequency step [Hz] no larger than band_hz");
  // frequencies on the fixed grid k * grid_hz strictly below the band, spread log-uniformly. The
  // grid does not depend on the duration, so neither do the spectrum, the excursion and the
  // target's speed: a 40 s trial moves the target as fast as a 400 s one (with the default
  // grid 1/400 Hz a 400 s path is the one the grid k/duration gave before)
  const double df = p.grid_hz;
  const int k_lo = std::max(1, int(std::ceil(p.low_hz / df - 1e-9)));
  const int k_hi = int(std::ceil(p.band_hz / df - 1e-9)) - 1;
  require(k_hi >= k_lo, "/mission/band_hz", "leaves no frequency on the grid grid_hz below the band");
  std::set<int> ks;
  const int m = std::min(p.components, k_hi - k_lo + 1);
  for (int i = 0; i < m; ++i) {
    const double r = m == 1 ? 0.0 : double(i) / double(m - 1);
    ks.insert(int(std::lround(std::exp(std::log(double(k_lo)) + r * (std::log(double(k_hi)) - std::log(double(k_lo)))))));
  }
  // fill in if rounding merged some
  for (int k = k_lo; int(ks.size()) < m && k <= k_hi; ++k) ks.insert(k);
  return ks;
}

}  // namespace

IntendedPath build_marks_path(const MarksMissionParams& p) {
  require(p.marks.size() >= 2, "/mission/marks", "needs at least two marks");
  require(std::isfinite(p.cruise_speed) && p.cruise_speed > 0, "/mission/cruise_speed", "must be a positive speed [m/s]");
  require(std::isfinite(p.turn_rate) && p.turn_rate > 0, "/mission/turn_rate_deg", "must be a positive yaw rate");
  require(std::isfinite(p.reach_radius) && p.reach_radius > 0, "/mission/reach_radius", "must be a positive distance [m]");
  require(std::isfinite(p.depth), "/mission/depth", "must be a finite depth [m]");
  require(std::isfinite(p.dt) && p.dt > 0, "/mission/dt", "must be positive");
  for (std::size_t i = 0; i < p.marks.size(); ++i) {
    require(std::isfinite(p.marks[i].x) && std::isfinite(p.marks[i].y) && std::abs(p.marks[i].x) <= kMaxCoordinate &&
                std::abs(p.marks[i].y) <= kMaxCoordinate,
            "/mission/marks/" + std::to_string(i), "must be two finite coordinates [x, y] within +/-10000 m");
    if (i > 0)
      require(std::hypot(p.marks[i].x - p.marks[i - 1].x, p.marks[i].y - p.marks[i - 1].y) > 1e-6,
              "/mission/marks/" + std::to_string(i), "repeats the previous mark");
  }
  const double U = p.cruise_speed;
  const double w = p.turn_rate;

  // plan the pieces: a straight run to each mark; at each intermediate mark, an arc until the
  // heading points at the next mark
  std::vector<Piece> pieces;
  double t = 0, x = p.marks[0].x, y = p.marks[0].y;
  double psi = std::atan2(p.marks[1].y - y, p.marks[1].x - x);
  for (std::size_t i = 1; i < p.marks.size(); ++i) {
    const double dist = std::hypot(p.marks[i].x - x, p.marks[i].y - y);
    Piece run{t, dist / U, x, y, psi, 0.0};
    pieces.push_back(run);
    const PathPoint end = evaluate(run, U, run.duration);
    t += run.duration;
    x = end.pose(0);
    y = end.pose(1);
    if (i + 1 == p.marks.size()) break;
    const Mark& next = p.marks[i + 1];
    auto bearing_error = [&](const Piece& arc, double tau) {
      const PathPoint q = evaluate(arc, U, tau);
      return wrap_angle(std::atan2(next.y - q.pose(1), next.x - q.pose(0)) - q.pose(2));
    };
    Piece arc{t, 0.0, x, y, psi, 0.0};
    const double e0 = wrap_angle(std::atan2(next.y - y, next.x - x) - psi);
    if (std::abs(e0) < 1e-9) continue;  // already pointing at the next mark
    arc.omega = e0 > 0 ? w : -w;
    // march until the bearing error changes sign, then bisect
    const double step = std::min(0.05, 0.1 / w);
    const double limit = 2.0 * kPi / w;
    double lo = 0, hi = -1;
    for (double tau = step; tau <= limit + step; tau += step) {
      const double e = bearing_error(arc, tau);
      if ((e > 0) != (e0 > 0) && std::abs(e) < kPi / 2) {
        hi = tau;
        break;
      }
      lo = tau;
    }
    require(hi > 0, "/mission/marks/" + std::to_string(i + 1),
            "lies inside the turning circle at mark " + std::to_string(i) + " (radius cruise_speed/turn_rate = " +
                std::to_string(U / w) + " m): it cannot be reached");
    for (int k = 0; k < 60; ++k) {
      const double mid = 0.5 * (lo + hi);
      ((bearing_error(arc, mid) > 0) == (e0 > 0) ? lo : hi) = mid;
    }
    arc.duration = 0.5 * (lo + hi);
    pieces.push_back(arc);
    const PathPoint arc_end = evaluate(arc, U, arc.duration);
    t += arc.duration;
    x = arc_end.pose(0);
    y = arc_end.pose(1);
    psi = arc_end.pose(2);
  }

  require(t <= kMaxPathTime, "/mission/marks",
          "make a path of " + std::to_string(t) + " s at the cruise speed; at most 86400 s");
  // sample at dt; the last sample is the end of the path
  const auto n = static_cast<std::size_t>(std::ceil(t / p.dt - 1e-9)) + 1;
  std::vector<PathPoint> samples;
  samples.reserve(n);
  std::size_t j = 0;
  for (std::size_t k = 0; k < n; ++k) {
    const double tk = double(k) * p.dt;
    while (j + 1 < pieces.size() && tk >= pieces[j + 1].t0) ++j;
    const Piece& pc = pieces[j];
    samples.push_back(evaluate(pc, U, std::min(tk - pc.t0, pc.duration)));
  }
  return IntendedPath(p.dt, std::move(samples), p.depth);
}

IntendedPath build_random_path(const RandomPathParams& p) {
  require(std::isfinite(p.duration) && p.duration > 0 && p.duration <= 7200, "/duration",
          "must be between 0 and 7200 s for a random path");
  const std::set<int> ks = grid_indices(p);
  require(p.amplitude.allFinite() && (p.amplitude.array() >= 0).all(), "/mission/amplitude",
          "must be finite and non-negative");
  require(p.drift.allFinite(), "/mission/drift", "must be finite");
  require(std::isfinite(p.dt) && p.dt > 0, "/mission/dt", "must be positive");
  const double df = p.grid_hz;
  Rng rng(p.seed);
  struct Component {
    double omega, a, phase;
  };
  std::vector<Component> comps[3];
  for (int mode = 0; mode < 3; ++mode) {
    double power = 0;
    for (int k : ks) {
      const double f = double(k) * df;
      const double a = 1.0 / f;  // amplitude falling as 1/f: rates stay bounded
      comps[mode].push_back({2 * kPi * f, a, 2 * kPi * rng.uniform()});
      power += 0.5 * a * a;
    }
    // scale to the asked rms excursion
    const double scale = power > 0 ? p.amplitude(mode) / std::sqrt(power) : 0.0;
    for (auto& c : comps[mode]) c.a *= scale;
  }
  const auto n = static_cast<std::size_t>(std::floor(p.duration / p.dt)) + 1;
  std::vector<PathPoint> samples(n);
  for (std::size_t i = 0; i < n; ++i) {
    const double t = double(i) * p.dt;
    for (int mode = 0; mode < 3; ++mode) {
      double v = p.drift(mode) * t, r = p.drift(mode);
      for (const auto& c : comps[mode]) {
        // start each component at zero so the path starts at the origin at rest offset only
        v += c.a * (std::sin(c.omega * t + c.phase) - std::sin(c.phase));
        r += c.a * c.omega * std::cos(c.omega * t + c.phase);
      }
      samples[i].pose(mode) = v;
      samples[i].rate(mode) = r;
    }
  }
  return IntendedPath(p.dt, std::move(samples), p.depth);
}

Vec3 random_path_rms_rate(const RandomPathParams& p) {
  double inv_f2 = 0;
  const std::set<int> ks = grid_indices(p);
  for (int k : ks) inv_f2 += 1.0 / std::pow(double(k) * p.grid_hz, 2);
  // a component of amplitude c/f moves at 2 pi c: sum 0.5 (c/f_k)^2 = A^2 fixes c
  return p.amplitude * (2 * kPi * std::sqrt(double(ks.size())) / std::sqrt(inv_f2));
}

// ---- multisine ----------------------------------------------------------------------------------

namespace {

// a time is a whole number of steps (within a tolerance for decimal inputs such as 0.1)
bool whole_multiple(double t, double step) {
  const double n = t / step;
  return std::abs(n - std::round(n)) < 1e-6 * std::max(1.0, n);
}

// N distinct integers in [1, k_max], as close to log-uniform as distinct integers allow: the low
// end, where log spacing is finer than 1, takes consecutive k
std::vector<int> log_spaced(int n, int k_max) {
  std::vector<int> ks;
  int prev = 0;
  for (int i = 0; i < n; ++i) {
    const double r = n == 1 ? 0.0 : double(i) / double(n - 1);
    const int ideal = int(std::lround(std::exp(r * std::log(double(k_max)))));
    ks.push_back(std::clamp(ideal, prev + 1, k_max - (n - 1 - i)));
    prev = ks.back();
  }
  return ks;
}

// one period of a channel on the design grid: sin and cos of each component at every grid time
struct PhaseDesign {
  std::vector<double> amp;
  std::vector<std::vector<double>> sn, cs;  // [component][sample]
  std::size_t n = 0;

  PhaseDesign(const std::vector<SineComponent>& c, double T_m, double dt) {
    n = static_cast<std::size_t>(std::lround(T_m / dt));
    for (const auto& sc : c) {
      amp.push_back(sc.amplitude);
      std::vector<double> s(n), co(n);
      for (std::size_t j = 0; j < n; ++j) {
        const double w = 2 * kPi * double(sc.k) * double(j) / double(n);
        s[j] = std::sin(w);
        co[j] = std::cos(w);
      }
      sn.push_back(std::move(s));
      cs.push_back(std::move(co));
    }
  }
  void signal(const std::vector<double>& phase, std::vector<double>& x) const {
    x.assign(n, 0.0);
    for (std::size_t i = 0; i < amp.size(); ++i) {
      const double a = amp[i] * std::cos(phase[i]), b = amp[i] * std::sin(phase[i]);
      for (std::size_t j = 0; j < n; ++j) x[j] += a * sn[i][j] + b * cs[i][j];
    }
  }
  // peak over the analytic rms sqrt(sum a^2 / 2) (exact on the grid for k < n / 2)
  double crest(const std::vector<double>& phase, std::vector<double>& x) const {
    signal(phase, x);
    double peak = 0, power = 0;
    for (double v : x) peak = std::max(peak, std::abs(v));
    for (double a : amp) power += 0.5 * a * a;
    return power > 0 ? peak / std::sqrt(power) : 0.0;
  }
};

// low-crest-factor phases, evaluated on the dt grid over one period: Schroeder's phases (for the
// amplitudes given) and four seeded random starts, each improved by the clipping algorithm (clip
// the peaks, keep the phases of the clipped signal's components; Van der Ouderaa et al. 1988);
// from the best, Guillaume's L_p descent (p = 4 ... 128, 1991), then a seeded random search.
// Whatever the iterations do, the best set seen is kept, so the result is never worse than
// Schroeder's. About 1.4-1.5 for 10 low-pass components, 1.65 flat (random phases: 2.3-2.7).
void design_phases(std::vector<SineComponent>& c, double T_m, double dt, Rng& rng) {
  const std::size_t m = c.size();
  if (m == 0) return;
  const PhaseDesign d(c, T_m, dt);
  std::vector<double> x;
  double total = 0;
  for (const auto& sc : c) total += sc.amplitude * sc.amplitude;
  std::vector<double> schroeder(m);
  for (std::size_t i = 0; i < m; ++i) {
    // phi_i = -2 pi sum_{l < i} (i - l) p_l, p_l the power share of component l
    double acc = 0;
    for (std::size_t l = 0; l < i; ++l) acc += double(i - l) * c[l].amplitude * c[l].amplitude / total;
    schroeder[i] = -2 * kPi * acc;
  }
  // iterations bounded by the work (components x samples) so a 3600 s period with 30 components
  // still designs in about a second; the usual designs (60 s, 10 components) get the full count
  const double work = double(m) * double(d.n);
  const int iterations = std::clamp(int(1e7 / work), 10, 100);
  std::vector<double> best = schroeder;
  double best_cf = d.crest(best, x);
  // Schroeder's start, then seeded random ones: the clipping algorithm finds a local optimum of
  // each, the best is kept
  for (int start = 0; start < 5; ++start) {
    std::vector<double> ph = schroeder;
    if (start > 0)
      for (auto& v : ph) v = 2 * kPi * rng.uniform();
    for (int it = 0; it < iterations; ++it) {
      const double cf = d.crest(ph, x);
      if (cf < best_cf) {
        best_cf = cf;
        best = ph;
      }
      double peak = 0;
      for (double v : x) peak = std::max(peak, std::abs(v));
      const double clip = 0.9 * peak;  // clip the top 10 % of the peaks
      for (double& v : x) v = std::clamp(v, -clip, clip);
      for (std::size_t i = 0; i < m; ++i) {
        double s = 0, co = 0;
        for (std::size_t j = 0; j < d.n; ++j) {
          s += x[j] * d.sn[i][j];
          co += x[j] * d.cs[i][j];
        }
        // a sin(w t + phi) = a cos(phi) sin(w t) + a sin(phi) cos(w t)
        ph[i] = std::atan2(co, s);
      }
    }
  }
  // Guillaume et al. (1991): minimise the L_p norm of the signal for growing p (L_inf is the
  // peak), by gradient descent with an adaptive step; dJ/dphi_i = sum_j x_j^(p-1) a_i cos(w_i t_j + phi_i)
  {
    std::vector<double> ph = best, trial(m), grad(m), weight(d.n);
    auto lp = [&](const std::vector<double>& phase, double pw) {
      d.signal(phase, x);
      double peak = 0;
      for (double v : x) peak = std::max(peak, std::abs(v));
      double sum = 0;
      for (double v : x) sum += std::pow(std::abs(v) / peak, pw);
      return peak * std::pow(sum / double(d.n), 1.0 / pw);
    };
    double step = 0.1;
    for (double pw : {4.0, 8.0, 16.0, 32.0, 64.0, 128.0}) {
      double J = lp(ph, pw);
      for (int it = 0; it < iterations / 2; ++it) {
        // the gradient at ph (x holds its signal), normalised
        double peak = 0;
        for (double v : x) peak = std::max(peak, std::abs(v));
        for (std::size_t j = 0; j < d.n; ++j) {
          const double u = x[j] / peak;
          weight[j] = std::copysign(std::pow(std::abs(u), pw - 1), u);
        }
        double norm = 0;
        for (std::size_t i = 0; i < m; ++i) {
          const double a = d.amp[i] * std::cos(ph[i]), b = d.amp[i] * std::sin(ph[i]);
          double g = 0;
          // d/dphi of a sin(w t + phi) = a cos(w t + phi) = a cos(phi) cos(w t) - a sin(phi) sin(w t)
          for (std::size_t j = 0; j < d.n; ++j) g += weight[j] * (a * d.cs[i][j] - b * d.sn[i][j]);
          grad[i] = g;
          norm += g * g;
        }
        norm = std::sqrt(norm);
        if (norm == 0) break;
        for (std::size_t i = 0; i < m; ++i) trial[i] = ph[i] - step * grad[i] / norm;
        const double Jt = lp(trial, pw);
        if (Jt < J) {
          ph = trial;
          J = Jt;
          step *= 1.3;
          const double cf = d.crest(ph, x);
          if (cf < best_cf) {
            best_cf = cf;
            best = ph;
          }
          d.signal(ph, x);
        } else {
          step *= 0.5;
          d.signal(ph, x);
        }
      }
    }
  }
  // random search: nudge one phase at a time, by less and less, keep what lowers the crest factor
  const int nudges = 4 * iterations;
  for (int it = 0; it < nudges; ++it) {
    std::vector<double> ph = best;
    const auto i = static_cast<std::size_t>(rng.next_u64() % m);
    ph[i] += (1.0 - 0.9 * double(it) / nudges) * (rng.uniform() - 0.5);
    const double cf = d.crest(ph, x);
    if (cf < best_cf) {
      best_cf = cf;
      best = std::move(ph);
    }
  }
  for (std::size_t i = 0; i < m; ++i) c[i].phase = wrap_angle(best[i]);
}

double lowpass_amplitude(const MultisineParams& p, double f) {
  if (p.profile == "flat") return 1.0;
  const double T1 = 1.0 / (2 * kPi * p.corner_hz), T2 = T1 * std::sqrt(p.floor);
  const double w = 2 * kPi * f;
  return (1 + w * w * T2 * T2) / (1 + w * w * T1 * T1);
}

}  // namespace

double MultisineForcing::fade(double t) const {
  const double T = std::min(p.run_in, kMultisineMaxFade);
  if (t >= T) return 1.0;
  if (t <= 0) return 0.0;
  return 0.5 * (1 - std::cos(kPi * t / T));
}

MultisineForcing design_multisine(const MultisineParams& p) {
  require(std::isfinite(p.dt) && p.dt > 0 && p.dt <= 1, "/mission/dt", "must be between 0 and 1 s");
  require(std::isfinite(p.measurement_time) && p.measurement_time >= 1 && p.measurement_time <= 3600,
          "/mission/measurement_time", "must be a period between 1 and 3600 s");
  require(whole_multiple(p.measurement_time, p.dt), "/mission/measurement_time",
          "must be a whole number of sampling steps dt = " + std::to_string(p.dt) + " s");
  require(p.periods >= 2 && p.periods <= 1000, "/mission/periods", "must be an integer from 2 to 1000");
  require(std::isfinite(p.run_in) && p.run_in >= 0, "/mission/run_in", "must be a non-negative time [s]");
  require(whole_multiple(p.run_in, p.dt), "/mission/run_in",
          "must be a whole number of sampling steps dt = " + std::to_string(p.dt) + " s");
  require(p.run_in + double(p.periods) * p.measurement_time <= 7200, "/mission/periods",
          "make run_in + periods * measurement_time longer than 7200 s");
  require(std::isfinite(p.band_hz) && p.band_hz > 0, "/mission/band_hz", "must be a positive frequency [Hz]");
  require(p.band_hz < 0.5 / p.dt, "/mission/band_hz",
          "must be below the Nyquist frequency of dt, " + std::to_string(0.5 / p.dt) + " Hz");
  require(p.components >= 1 && p.components <= kMultisineMaxComponents, "/mission/components",
          "must be an integer from 1 to 30");
  require(p.profile == "flat" || p.profile == "lowpass", "/mission/profile", "must be \"flat\" or \"lowpass\"");
  require(std::isfinite(p.corner_hz) && p.corner_hz > 0, "/mission/corner_hz", "must be a positive frequency [Hz]");
  require(std::isfinite(p.floor) && p.floor > 0 && p.floor <= 1, "/mission/floor", "must lie in (0, 1]");
  require(std::isfinite(p.depth), "/mission/depth", "must be a finite depth [m]");
  static const char* const kTargetField[3] = {"/mission/target/x", "/mission/target/y", "/mission/target/psi_deg"};
  static const char* const kDistField[3] = {"/mission/disturbance/x", "/mission/disturbance/y",
                                            "/mission/disturbance/psi"};
  int channels = 0;
  for (int m = 0; m < 3; ++m) {
    require(std::isfinite(p.target(m)) && p.target(m) >= 0, kTargetField[m], "must be a non-negative rms");
    require(std::isfinite(p.disturbance(m)) && p.disturbance(m) >= 0, kDistField[m], "must be a non-negative rms");
    channels += (p.target(m) > 0) + (p.disturbance(m) > 0);
  }
  require(channels > 0, "/mission/target", "and the disturbance are all zero: the mission would force nothing");

  // the integer multiples of 1/T_m at or below the band, one set per channel, none shared
  const int k_max = int(std::floor(p.band_hz * p.measurement_time + 1e-9));
  const int needed = channels * p.components;
  require(needed <= k_max, "/mission/components",
          "asks for " + std::to_string(needed) + " distinct frequencies (" + std::to_string(p.components) + " for each of " +
              std::to_string(channels) + " forced channels) but only " + std::to_string(k_max) +
              " multiples of 1/measurement_time lie at or below band_hz: raise band_hz or measurement_time");
  const std::vector<int> ks = log_spaced(needed, k_max);

  MultisineForcing f;
  f.p = p;
  std::vector<SineComponent>* chan[6];
  double rms[6];
  int c = 0;
  for (int m = 0; m < 3; ++m) {
    if (p.target(m) > 0) {
      chan[c] = &f.target[m];
      rms[c++] = p.target(m);
    }
    if (p.disturbance(m) > 0) {
      chan[c] = &f.disturbance[m];
      rms[c++] = p.disturbance(m);
    }
  }
  // allot the log-spaced k's round-robin, reversing the order every round (0 1 2 2 1 0 0 1 ...),
  // so every channel spans the whole band and none always takes the lowest k of a round
  for (int i = 0; i < needed; ++i) {
    const int round = i / channels, pos = i % channels;
    const int ch = round % 2 == 0 ? pos : channels - 1 - pos;
    chan[ch]->push_back({ks[std::size_t(i)], lowpass_amplitude(p, ks[std::size_t(i)] / p.measurement_time), 0.0});
  }
  Rng rng(p.seed);
  for (int i = 0; i < channels; ++i) {
    auto& comps = *chan[i];
    double power = 0;
    for (const auto& sc : comps) power += 0.5 * sc.amplitude * sc.amplitude;
    const double scale = rms[i] / std::sqrt(power);  // to the asked rms
    for (auto& sc : comps) sc.amplitude *= scale;
    design_phases(comps, p.measurement_time, p.dt, rng);
  }
  return f;
}

double multisine_value(const std::vector<SineComponent>& c, const MultisineForcing& f, double t) {
  const double w0 = 2 * kPi / f.p.measurement_time, tau = t - f.p.run_in;
  double v = 0;
  for (const auto& sc : c) v += sc.amplitude * std::sin(w0 * sc.k * tau + sc.phase);
  return v;
}

double multisine_rate(const std::vector<SineComponent>& c, const MultisineForcing& f, double t) {
  const double w0 = 2 * kPi / f.p.measurement_time, tau = t - f.p.run_in;
  double v = 0;
  for (const auto& sc : c) v += sc.amplitude * w0 * sc.k * std::cos(w0 * sc.k * tau + sc.phase);
  return v;
}

PathPoint multisine_target(const MultisineForcing& f, double t) {
  PathPoint out;
  // past the end (beyond rounding): held there, still
  const double end = f.duration();
  const bool past = t > end + 1e-9;
  const double tt = past ? end : std::max(t, 0.0);
  const double T_fade = std::min(f.p.run_in, kMultisineMaxFade);
  const double w = f.fade(tt);
  // d/dt of the raised cosine 0.5 (1 - cos(pi t / T))
  const double w_dot = tt > 0 && tt < T_fade ? 0.5 * kPi / T_fade * std::sin(kPi * tt / T_fade) : 0.0;
  for (int m = 0; m < 3; ++m) {
    if (f.target[m].empty()) continue;
    const double v = multisine_value(f.target[m], f, tt);
    out.pose(m) = w * v;
    out.rate(m) = past ? 0.0 : w_dot * v + w * multisine_rate(f.target[m], f, tt);
  }
  return out;
}

IntendedPath build_multisine_path(const MultisineForcing& f) {
  const double dt = f.p.dt;
  const auto n = static_cast<std::size_t>(std::lround(f.duration() / dt)) + 1;
  std::vector<PathPoint> samples(n);
  for (std::size_t i = 0; i < n; ++i) samples[i] = multisine_target(f, double(i) * dt);
  return IntendedPath(dt, std::move(samples), f.p.depth);
}

Vec3 multisine_disturbance(const MultisineForcing& f, double t) {
  const double w = f.fade(t);
  Vec3 out = Vec3::Zero();
  if (w == 0.0) return out;
  for (int m = 0; m < 3; ++m)
    if (!f.disturbance[m].empty()) out(m) = w * multisine_value(f.disturbance[m], f, t);
  return out;
}

double crest_factor(const std::vector<SineComponent>& c, double T_m, double dt) {
  if (c.empty()) return 0.0;
  std::vector<double> phase, x;
  for (const auto& sc : c) phase.push_back(sc.phase);
  return PhaseDesign(c, T_m, dt).crest(phase, x);
}

Vec6 open_loop_tau(const std::vector<OpenLoopStep>& schedule, double t) {
  Vec6 tau = Vec6::Zero();
  for (const auto& s : schedule) {
    if (s.t > t) break;
    tau = s.tau;
  }
  return tau;
}

}  // namespace rovlab

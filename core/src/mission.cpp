// Missions: the intended path of marks (§3), the band-limited random path (§3.1), open loop.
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

Vec6 open_loop_tau(const std::vector<OpenLoopStep>& schedule, double t) {
  Vec6 tau = Vec6::Zero();
  for (const auto& s : schedule) {
    if (s.t > t) break;
    tau = s.tau;
  }
  return tau;
}

}  // namespace rovlab

// A recorded run prepared for identification: checks, unwrapping, the rebuilt intended path.
#include "rovlab/core/ident/run.hpp"

#include <cmath>
#include <sstream>

namespace rovlab::ident {
namespace {

std::string at_sample(const std::vector<Sample>& s, std::size_t n) {
  std::ostringstream o;
  o << "sample " << n;
  if (std::isfinite(s[n].t)) o << " (t = " << s[n].t << " s)";
  return o.str();
}

template <class V>
void require_finite(const std::vector<Sample>& s, std::size_t n, const V& v, const char* field) {
  for (int i = 0; i < int(v.size()); ++i)
    if (!std::isfinite(v(i)))
      throw IdentError(IdentError::Kind::kNotFinite,
                       at_sample(s, n) + ": " + field + "[" + std::to_string(i) + "] is " +
                           (std::isnan(v(i)) ? "NaN" : "infinite"));
}

void require_setup(bool ok, const std::string& message) {
  if (!ok) throw IdentError(IdentError::Kind::kBadOption, message);
}

// continuous angle sequence: add the multiple of 2 pi that keeps each step below pi
void unwrap(double& angle, double previous) { angle = previous + wrap_angle(angle - previous); }

}  // namespace

Vec3 PreparedRun::pose(int n) const {
  const Sample& s = samples[std::size_t(n)];
  return Vec3(s.eta(kX), s.eta(kY), s.eta(kYaw));
}

RunSetup setup_from_scenario(std::shared_ptr<const Scenario> s) {
  RunSetup r;
  r.camera = s->camera;
  r.video_delay = s->video_delay;
  r.gamma = s->model_operator.gamma;
  r.delta_max = s->model_operator.delta_max;
  r.K_p = Vec3(s->controller.K_p(kX), s->controller.K_p(kY), s->controller.K_p(kYaw));
  r.max_lead = s->controller.max_lead;
  r.max_lead_psi = s->controller.max_lead_psi;
  r.path = s->path;
  r.scenario = std::move(s);
  return r;
}

PreparedRun prepare_run(std::vector<Sample> samples, RunSetup setup) {
  using K = IdentError::Kind;
  if (samples.size() < 2)
    throw IdentError(K::kTooShort, "the run has " + std::to_string(samples.size()) +
                                       " sample(s); identification needs a recorded run");
  // every recorded value the identification reads must be finite
  for (std::size_t n = 0; n < samples.size(); ++n) {
    const Sample& s = samples[n];
    if (!std::isfinite(s.t))
      throw IdentError(K::kNotFinite, "sample " + std::to_string(n) + ": t is not a finite time");
    require_finite(samples, n, s.eta, "eta");
    require_finite(samples, n, s.nu, "nu");
    require_finite(samples, n, s.eta_hr, "eta_hr");
    require_finite(samples, n, s.delta, "delta");
    require_finite(samples, n, s.command, "command");
    require_finite(samples, n, s.v_c, "v_c");
    require_finite(samples, n, s.tau_c, "tau_c");
  }
  // uniform time: every step is the control period, no gaps, never backwards
  const double h = samples[1].t - samples[0].t;
  if (!(h > 0))
    throw IdentError(K::kNonUniformTime, at_sample(samples, 1) + ": time does not increase (step " +
                                             std::to_string(h) + " s)");
  const double tol = 1e-6 * std::max(1.0, h) + 1e-9 * std::abs(samples.back().t);
  for (std::size_t n = 1; n < samples.size(); ++n) {
    const double dt = samples[n].t - samples[n - 1].t;
    if (std::abs(dt - h) <= tol + 1e-9 * std::abs(samples[n].t)) continue;
    std::ostringstream o;
    const double k = dt / h;
    if (dt > 0 && k > 1.5 && std::abs(k - std::round(k)) < 0.01) {
      o << "gap in the record before " << at_sample(samples, n) << ": " << std::round(k) - 1
        << " sample(s) missing (step " << dt << " s, the run's period is " << h << " s)";
      throw IdentError(K::kGap, o.str());
    }
    o << "non-uniform time at " << at_sample(samples, n) << ": step " << dt << " s where the run's period is "
      << h << " s";
    throw IdentError(K::kNonUniformTime, o.str());
  }
  if (setup.scenario && std::abs(setup.scenario->controller.h - h) > tol)
    throw IdentError(K::kNonUniformTime, "the samples are " + std::to_string(h) + " s apart but the scenario's h is " +
                                             std::to_string(setup.scenario->controller.h) + " s");
  // the setup
  require_setup(std::isfinite(setup.video_delay) && setup.video_delay >= 0 && setup.video_delay <= 10,
                "video delay T_d must be between 0 and 10 s");
  for (int i = 0; i < 3; ++i) {
    require_setup(std::isfinite(setup.gamma(i)) && setup.gamma(i) > 0,
                  "joystick gain Gamma[" + std::to_string(i) + "] must be positive");
    require_setup(std::isfinite(setup.K_p(i)) && setup.K_p(i) > 0 && setup.K_p(i) < 2.0 / h,
                  "inner-loop K_p[" + std::to_string(i) + "] must lie in (0, 2/h) (13)");
  }
  require_setup(std::isfinite(setup.delta_max) && setup.delta_max > 0, "delta_max must be positive [deg]");

  // headings continuous (a record may carry psi wrapped to (-pi, pi])
  for (std::size_t n = 1; n < samples.size(); ++n) {
    unwrap(samples[n].eta(kYaw), samples[n - 1].eta(kYaw));
    unwrap(samples[n].eta_hr(2), samples[n - 1].eta_hr(2));
  }

  PreparedRun run;
  run.h = h;
  run.path = setup.path;
  if (!run.path) {
    run.path = std::make_shared<const IntendedPath>(path_from_samples(samples, h));
    run.path_rebuilt = true;
  }
  run.setup = std::move(setup);
  run.samples = std::move(samples);
  return run;
}

IntendedPath path_from_samples(const std::vector<Sample>& samples, double h) {
  // sample k of the path is at time k h; times before the first record hold its pose
  const double t0 = samples.front().t;
  const auto lead = static_cast<std::size_t>(std::max(0.0, std::round(t0 / h)));
  const std::size_t n = samples.size();
  std::vector<PathPoint> pts(lead + n);
  Vec3 prev = samples.front().eta_hr;
  std::vector<Vec3> pose(n);
  for (std::size_t i = 0; i < n; ++i) {
    pose[i] = samples[i].eta_hr;
    if (i > 0) unwrap(pose[i](2), prev(2));
    prev = pose[i];
  }
  for (std::size_t i = 0; i < n; ++i) {
    PathPoint& p = pts[lead + i];
    p.pose = pose[i];
    // central differences inside, one-sided at the ends
    const std::size_t a = i == 0 ? 0 : i - 1, b = i + 1 == n ? n - 1 : i + 1;
    p.rate = (pose[b] - pose[a]) / (h * double(b - a));
  }
  for (std::size_t i = 0; i < lead; ++i) pts[i] = {pose[0], Vec3::Zero()};
  return IntendedPath(h, std::move(pts), samples.front().eta(kZ));
}

Vec3 gamma_from_samples(const std::vector<Sample>& samples, const Vec3& fallback) {
  Vec3 num = Vec3::Zero(), den = Vec3::Zero();
  for (const Sample& s : samples) {
    Vec3 c = s.command;
    c(2) /= kDeg;  // rad/s -> deg/s
    num += c.cwiseProduct(s.delta);
    den += s.delta.cwiseProduct(s.delta);
  }
  Vec3 g = fallback;
  for (int i = 0; i < 3; ++i)
    if (den(i) > 0 && num(i) / den(i) > 0) g(i) = num(i) / den(i);
  return g;
}

}  // namespace rovlab::ident

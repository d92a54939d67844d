// The forcing functions of a run as the manual-control analysis reads them (issue 14): a
// multisine mission's excited frequencies per mode and channel, its measurement window; and the
// paper's PID identified on the same run checked against the FRF.
#include "rovlab/core/ident/manual_control.hpp"
#include "rovlab/core/ident/identify.hpp"

#include <cmath>

namespace rovlab::ident {

std::optional<ForcingSpec> forcing_of(const Scenario& s) {
  if (s.mission != MissionKind::kMultisine || !s.multisine) return std::nullopt;
  const MultisineForcing& m = *s.multisine;
  ForcingSpec f;
  f.measurement_time = m.p.measurement_time;
  f.start = m.start();
  f.periods = m.p.periods;
  for (int i = 0; i < 3; ++i) {
    for (const SineComponent& c : m.target[i]) f.target_k[i].push_back(c.k);
    for (const SineComponent& c : m.disturbance[i]) f.disturbance_k[i].push_back(c.k);
  }
  return f;
}

}  // namespace rovlab::ident

namespace rovlab::ident {

std::complex<double> pid_describing_function(const PidParams& pid, int mode, double video_delay, double omega) {
  const std::complex<double> s(0.0, omega);
  std::complex<double> h = pid.K_P(mode) + pid.K_I(mode) / s + pid.K_D(mode) * s;
  if (pid.lag == 1) h /= pid.T_n * s + 1.0;
  if (pid.lag == 2)
    h *= pid.omega_nm * pid.omega_nm / (s * s + 2.0 * pid.zeta_nm * pid.omega_nm * s + pid.omega_nm * pid.omega_nm);
  return h * std::exp(-s * (video_delay + pid.T_dh));
}

FittedModel pid_against_frf(const ModeAnalysis& m, const PidParams& pid, double video_delay, const std::string& domain) {
  FittedModel fm;
  fm.model = "pid";
  fm.domain = domain;
  const int i = m.mode;
  auto fixed = [](const std::string& name, double v) {
    FittedParam p;
    p.name = name;
    p.value = p.lo = p.hi = v;
    return p;
  };
  fm.params = {fixed("K_P", pid.K_P(i)), fixed("K_I", pid.K_I(i)), fixed("K_D", pid.K_D(i)),
               fixed("tau", video_delay + pid.T_dh)};
  if (pid.lag == 1) fm.params.push_back(fixed("T_n", pid.T_n));
  if (pid.lag == 2) fm.params.push_back(fixed("omega_nm", pid.omega_nm)), fm.params.push_back(fixed("zeta_nm", pid.zeta_nm));
  double err = 0, tot = 0;
  int inside = 0;
  for (const FrfPoint& pt : m.points) {
    const std::complex<double> d = pid_describing_function(pid, i, video_delay, pt.omega) - pt.H_p;
    err += std::norm(d);
    tot += std::norm(pt.H_p);
    inside += std::abs(d) <= pt.H_p_radius;
  }
  if (m.points.empty() || !(tot > 0)) {
    fm.message = "no FRF point to compare with";
    return fm;
  }
  fm.ok = true;
  fm.cost = err;
  fm.vaf = 100.0 * (1.0 - err / tot);
  fm.message = "the " + domain + "-domain PID of the same run, not fitted to the FRF: inside the confidence circle at " +
               std::to_string(inside) + " of " + std::to_string(m.points.size()) + " points";
  return fm;
}

}  // namespace rovlab::ident

namespace rovlab::ident {

void add_pid_checks(ManualControlResult& mc, const IdentificationResult& r) {
  for (ModeAnalysis& m : mc.modes) {
    if (!(r.fitted_modes & mode_bit(m.mode))) continue;
    if (r.time) m.models.push_back(pid_against_frf(m, r.time->pid, r.video_delay, "time"));
    if (r.frequency_complex) m.models.push_back(pid_against_frf(m, r.frequency_complex->pid, r.video_delay, "frequency"));
  }
}

}  // namespace rovlab::ident

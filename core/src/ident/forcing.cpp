// The forcing functions of a run as the manual-control analysis reads them (issue 14): a
// multisine mission's excited frequencies per mode and channel, its measurement window.
#include "rovlab/core/ident/manual_control.hpp"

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

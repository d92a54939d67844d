// The trial-order rule (rovlab/app/trials.hpp).
#include "rovlab/app/trials.hpp"

#include <algorithm>

namespace rovlab::app {

std::vector<TrialState> trial_states(std::size_t n_trials, const std::vector<TrialRun>& runs) {
  std::vector<TrialState> out(n_trials);
  for (std::size_t i = 0; i < n_trials; ++i) out[i].index = int(i);
  std::vector<const TrialRun*> sorted;
  for (const auto& r : runs) sorted.push_back(&r);
  std::stable_sort(sorted.begin(), sorted.end(),
                   [](const TrialRun* a, const TrialRun* b) { return a->created_at < b->created_at; });
  for (const TrialRun* r : sorted) {
    if (r->trial_index < 0 || std::size_t(r->trial_index) >= n_trials) continue;
    TrialState& t = out[std::size_t(r->trial_index)];
    // a completed run settles the trial; a later attempt (there should be none) does not undo it
    if (t.status == "completed" && r->status != "completed") continue;
    t.status = r->status;
    t.run_id = r->run_id;
  }
  return out;
}

std::optional<int> next_trial(const std::vector<TrialState>& states) {
  for (const auto& t : states)
    if (t.status != "completed") return t.index;
  return std::nullopt;
}

}  // namespace rovlab::app

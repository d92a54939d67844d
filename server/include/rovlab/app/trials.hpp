// The trial-order rule of an experiment: each trial's status from its runs, and which trial a
// participant runs next (server/src/app/trials.cpp). Plain functions of the records the
// experiment store returns: no SQL.
#pragma once

#include <cstddef>
#include <optional>
#include <string>
#include <vector>

#include "rovlab/storage/experiments.hpp"

namespace rovlab::app {

using storage::TrialRun;

struct TrialState {
  int index = 0;
  // pending (no run yet) | running | completed | aborted | interrupted | failed
  std::string status = "pending";
  std::optional<std::string> run_id;  // the run the status is of
};

// each trial's status from its runs (of one participant): completed if any run completed (the
// latest completed one), else the status of the latest run, else pending
std::vector<TrialState> trial_states(std::size_t n_trials, const std::vector<TrialRun>& runs);
// the first trial not completed; none when all are
std::optional<int> next_trial(const std::vector<TrialState>& states);

}  // namespace rovlab::app

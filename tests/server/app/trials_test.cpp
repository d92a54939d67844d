// The trial-order rule (server/src/app/trials.cpp): each trial's status from its runs, and which
// trial a participant runs next. In process, on plain records.
#include <gtest/gtest.h>

#include "rovlab/app/trials.hpp"

namespace rovlab::app {
namespace {

TEST(TrialOrder, StatusFollowsTheRuns) {
  // no runs: every trial pending, the first next
  auto s = trial_states(3, {});
  EXPECT_EQ(s[2].status, "pending");
  EXPECT_FALSE(s[2].run_id.has_value());
  EXPECT_EQ(next_trial(s), 0);
  // an interrupted trial stays next; a completed one is not undone by a later attempt
  s = trial_states(3, {{"P", 0, "r1", "completed", "inboard", 1},
                       {"P", 1, "r2", "interrupted", "inboard", 2},
                       {"P", 0, "r3", "aborted", "inboard", 3},
                       {"P", 7, "r4", "completed", "inboard", 4}});  // out of range: ignored
  EXPECT_EQ(s[0].status, "completed");
  EXPECT_EQ(s[0].run_id, "r1");
  EXPECT_EQ(s[1].status, "interrupted");
  EXPECT_EQ(next_trial(s), 1);
  // the latest run decides among the not completed
  s = trial_states(1, {{"P", 0, "late", "failed", "inboard", 9}, {"P", 0, "early", "aborted", "inboard", 1}});
  EXPECT_EQ(s[0].status, "failed");
  EXPECT_EQ(s[0].run_id, "late");
  // all completed: no next
  s = trial_states(1, {{"P", 0, "r", "completed", "inboard", 1}});
  EXPECT_FALSE(next_trial(s).has_value());
}

TEST(TrialOrder, TheStoresRunsOfAParticipant) {
  // runs as ExperimentStore::trial_runs returns them (oldest first): trial 0 aborted then
  // completed, trial 1 running
  const std::vector<TrialRun> mine = {{"P1", 0, "a", "aborted", "inboard", 1},
                                      {"P1", 0, "b", "completed", "inboard", 2},
                                      {"P1", 1, "c", "running", "external", 3}};
  const auto states = trial_states(2, mine);
  EXPECT_EQ(states[0].status, "completed");
  EXPECT_EQ(states[0].run_id, "b");
  EXPECT_EQ(states[1].status, "running");
  EXPECT_EQ(next_trial(states), 1);
}

}  // namespace
}  // namespace rovlab::app

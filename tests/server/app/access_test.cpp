// Who may read a stored run (server/src/app/access.cpp), in process: its session's token, the
// participant who ran it as a trial, nobody else; and an access code is found whole, never by
// its selector alone.
#include <gtest/gtest.h>

#include "../temp_db.hpp"
#include "trial_run.hpp"
#include "rovlab/app/access.hpp"

namespace rovlab::app {
namespace {

storage::RunHeader trial_run() { return test::trial_run_header('t'); }

storage::ParticipantRecord participant(const std::string& experiment, const std::string& code) {
  return {experiment, code, std::string(64, 'a'), 1};
}

TEST(RunAccess, TheSessionTokenReadsItsOwnRun) {
  int lookups = 0;
  auto none = [&]() -> std::optional<storage::ParticipantRecord> {
    ++lookups;
    return std::nullopt;
  };
  EXPECT_TRUE(may_read_run(trial_run(), std::string(64, 't'), none));
  EXPECT_EQ(lookups, 0) << "the token decides without reading the participants";
  EXPECT_FALSE(may_read_run(trial_run(), std::string(63, 't'), none));
  EXPECT_FALSE(may_read_run(trial_run(), std::string(64, 't') + "x", none));
  EXPECT_FALSE(may_read_run(trial_run(), "", none));
}

TEST(RunAccess, TheParticipantReadsTheirTrialsOnly) {
  const auto me = [] { return std::optional(participant("e1", "P01")); };
  const auto other_code = [] { return std::optional(participant("e1", "P02")); };
  const auto other_experiment = [] { return std::optional(participant("e2", "P01")); };
  EXPECT_TRUE(may_read_run(trial_run(), "access", me));
  EXPECT_FALSE(may_read_run(trial_run(), "access", other_code));
  EXPECT_FALSE(may_read_run(trial_run(), "access", other_experiment));
  // a free run labelled with the same code is not theirs
  storage::RunHeader free = trial_run();
  free.experiment_id.reset();
  EXPECT_FALSE(may_read_run(free, "access", me));
  // no lookup given: only the token counts
  EXPECT_FALSE(may_read_run(trial_run(), "access", {}));
}

TEST(RunAccess, AnAccessCodeIsFoundWholeNotByItsSelector) {
  test::TempDb tmp("rovlab-access-test-");
  storage::Storage st(tmp.path());
  storage::ExperimentStore store(tmp.path());
  storage::ExperimentRecord e;
  e.id = "e1";
  e.name = "cameras";
  e.created_at = 1;
  store.create(e);
  const std::string code = std::string(storage::kSelectorLength, 's') + std::string(48, 'c');
  ASSERT_EQ(store.add_participant({"e1", "P01", code, 2}), storage::AddParticipant::kAdded);
  const auto found = participant_of(store, code);
  ASSERT_TRUE(found.has_value());
  EXPECT_EQ(found->code, "P01");
  EXPECT_FALSE(participant_of(store, code.substr(0, storage::kSelectorLength)).has_value());
  EXPECT_FALSE(participant_of(store, code.substr(0, code.size() - 1) + "d").has_value());
  EXPECT_FALSE(participant_of(store, "short").has_value());
}

}  // namespace
}  // namespace rovlab::app

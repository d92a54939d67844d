// ExperimentStore (server/src/storage/experiments.cpp) on a real, migrated SQLite database:
// experiments round-trip with their resolved trials, participant codes are unique per
// experiment, access codes are found by their selector, and runs carry their trial.
#include <gtest/gtest.h>

#include "rovlab/storage/experiments.hpp"
#include "../temp_db.hpp"

namespace rovlab::storage {
namespace {

using nlohmann::json;
using test::TempDb;

ExperimentRecord experiment(const std::string& id, double created_at) {
  ExperimentRecord e;
  e.id = id;
  e.name = "cameras " + id;
  e.instructions = "follow the marks";
  e.consent = "ok?";
  e.break_seconds = 12;
  e.created_at = created_at;
  for (int i = 0; i < 2; ++i) {
    ExperimentTrial t;
    t.index = i;
    t.label = i ? "external" : "inboard";
    t.scenario_name = "paper_marks_" + t.label;
    t.camera = t.label;
    t.duration = 20 + i;
    t.scenario = {{"name", t.scenario_name}, {"duration", t.duration}};
    e.trials.push_back(t);
  }
  return e;
}

TEST(ExperimentStore, ExperimentsRoundTrip) {
  TempDb tmp;
  Storage st(tmp.path());  // migrates
  ExperimentStore store(tmp.path());
  store.create(experiment("e1", 1000));
  store.create(experiment("e2", 2000));
  std::int64_t total = 0;
  const auto list = store.list(10, 0, total);
  EXPECT_EQ(total, 2);
  ASSERT_EQ(list.size(), 2u);
  EXPECT_EQ(list[0].id, "e2");  // newest first
  EXPECT_EQ(store.list(1, 1, total).at(0).id, "e1");
  const auto e = store.get("e1");
  ASSERT_TRUE(e.has_value());
  EXPECT_EQ(e->name, "cameras e1");
  EXPECT_EQ(e->instructions, "follow the marks");
  EXPECT_EQ(e->consent, "ok?");
  EXPECT_EQ(e->break_seconds, 12);
  ASSERT_EQ(e->trials.size(), 2u);
  EXPECT_EQ(e->trials[1].index, 1);
  EXPECT_EQ(e->trials[1].camera, "external");
  EXPECT_EQ(e->trials[1].duration, 21);
  EXPECT_EQ(e->trials[1].scenario["name"], "paper_marks_external");
  EXPECT_EQ(e->participants, 0);
  EXPECT_FALSE(store.get("nope").has_value());
}

TEST(ExperimentStore, ParticipantsAndAccessCodes) {
  TempDb tmp;
  Storage st(tmp.path());
  ExperimentStore store(tmp.path());
  store.create(experiment("e1", 1000));
  store.create(experiment("e2", 2000));
  const std::string code_a(64, 'a'), code_b = std::string(16, 'a') + std::string(48, 'b');
  EXPECT_EQ(store.add_participant({"e1", "P01", code_a, 1}), AddParticipant::kAdded);
  // the same code in another experiment is another participant; in the same one it is taken
  EXPECT_EQ(store.add_participant({"e2", "P01", code_b, 2}), AddParticipant::kAdded);
  EXPECT_EQ(store.add_participant({"e1", "P01", std::string(64, 'c'), 3}), AddParticipant::kDuplicateCode);
  EXPECT_EQ(store.add_participant({"missing", "P02", std::string(64, 'd'), 4}), AddParticipant::kNoExperiment);
  EXPECT_EQ(store.add_participant({"e1", "P02", std::string(64, 'e'), 5}), AddParticipant::kAdded);

  const auto ps = store.participants("e1");
  ASSERT_EQ(ps.size(), 2u);
  EXPECT_EQ(ps[0].code, "P01");
  EXPECT_EQ(ps[1].code, "P02");
  EXPECT_TRUE(ps[0].access_code.empty());  // lists never carry the secret
  EXPECT_EQ(store.get("e1")->participants, 2);

  // both codes share a selector: both are candidates, the caller compares the whole code
  const auto cands = store.candidates(std::string(16, 'a'));
  ASSERT_EQ(cands.size(), 2u);
  for (const auto& c : cands) EXPECT_TRUE(c.access_code == code_a || c.access_code == code_b);
  EXPECT_TRUE(store.candidates(std::string(16, 'z')).empty());
}

TEST(ExperimentStore, RunsCarryTheirTrial) {
  TempDb tmp;
  Storage st(tmp.path());
  ExperimentStore store(tmp.path());
  store.create(experiment("e1", 1000));
  ASSERT_EQ(store.add_participant({"e1", "P01", std::string(64, 'a'), 1}), AddParticipant::kAdded);
  auto start = [&](const std::string& id, const std::optional<std::string>& participant, std::optional<std::int64_t> trial,
                   double t) {
    RunLink link;
    if (trial) link.experiment_id = "e1";
    link.trial_index = trial;
    link.session_token = "tok-" + id;
    st.start_run({id, "s", trial && *trial == 1 ? "external" : "inboard", "human", participant, "{}", t}, link);
  };
  start("a", "P01", 0, 10);
  start("b", "P01", 0, 20);
  start("c", "P01", 1, 30);
  start("free", "P01", std::nullopt, 40);  // a free run of someone with the same code
  start("other", "P02", 0, 50);
  RunEnd aborted{"aborted", 11, std::nullopt, "{}"};
  RunEnd completed{"completed", 21, std::nullopt, "{}"};
  st.finish_run({"a", 0, 0, {}, {}, "{}", 1}, aborted);
  st.finish_run({"b", 0, 0, {}, {}, "{}", 1}, completed);
  ASSERT_TRUE(st.flush(std::chrono::seconds(10)));

  const auto mine = store.trial_runs("e1", std::string("P01"));
  ASSERT_EQ(mine.size(), 3u);
  EXPECT_EQ(mine[0].run_id, "a");
  EXPECT_EQ(mine[0].status, "aborted");
  EXPECT_EQ(mine[2].trial_index, 1);
  EXPECT_EQ(mine[2].camera, "external");
  EXPECT_EQ(store.trial_runs("e1").size(), 4u);

  // (what the trial-order rule makes of these runs: tests/server/app/trials_test.cpp)
  // the run's header has the link (the token too, for the server's checks only)
  StorageReader r(tmp.path());
  const auto h = r.get_header("c");
  ASSERT_TRUE(h.has_value());
  EXPECT_EQ(h->experiment_id, "e1");
  EXPECT_EQ(h->trial_index, 1);
  EXPECT_EQ(h->session_token, "tok-c");
  const auto free = r.get_header("free");
  EXPECT_FALSE(free->experiment_id.has_value());
  EXPECT_FALSE(free->trial_index.has_value());
  // the runs list filters by experiment and participant
  RunFilter f;
  f.experiment = "e1";
  std::int64_t total = 0;
  EXPECT_EQ(r.list_runs(f, total).size(), 4u);
  EXPECT_EQ(total, 4);
  f.participant = "P02";
  const auto p2 = r.list_runs(f, total);
  ASSERT_EQ(p2.size(), 1u);
  EXPECT_EQ(p2[0].id, "other");
  EXPECT_EQ(total, 1);
  f.experiment.reset();
  f.participant = "P01";
  EXPECT_EQ(r.list_runs(f, total).size(), 4u);  // a, b, c and the free run
}

TEST(ExperimentStore, ADatabaseFromBeforeExperimentsKeepsItsRunsAsFreeRuns) {
  ROVLAB_SQLITE_ONLY();  // SQLite's history: a database of version 3, whose trigger queued jobs
  // a database at the version just before the experiments migration (whatever its number), with
  // a completed human run and its queued jobs, migrates forward with nothing lost
  const auto all = io::embedded_migrations();  // in file-name order
  std::size_t before = all.size();
  for (std::size_t i = 0; i < all.size(); ++i)
    if (std::string_view(all[i].name).ends_with("_experiments.sql")) before = i;
  ASSERT_LT(before, all.size()) << "no *_experiments.sql migration";
  TempDb tmp;
  {
    SqliteDb db(tmp.path());
    ASSERT_EQ(migrate(db, all.subspan(0, before)), int(before));
    db.exec("INSERT INTO runs (id, status, scenario_name, camera, operator, participant, scenario_json, created_at)"
            " VALUES ('old', 'running', 's', 'inboard', 'human', 'P01', '{}', 1);"
            "UPDATE runs SET status = 'completed', ended_at = 2 WHERE id = 'old';",
            "an old run");
  }
  Storage st(tmp.path());
  EXPECT_EQ(st.version(), int(all.size()));
  StorageReader r(tmp.path());
  const auto h = r.get_header("old");
  ASSERT_TRUE(h.has_value());
  EXPECT_EQ(h->status, "completed");
  EXPECT_EQ(h->participant, "P01");
  EXPECT_FALSE(h->experiment_id.has_value());
  EXPECT_FALSE(h->trial_index.has_value());
  EXPECT_FALSE(h->session_token.has_value());
  SqliteDb db(tmp.path(), /*read_only=*/true);
  Stmt& jobs = db.statement("jobs", "SELECT count(*) FROM jobs WHERE run_id = 'old'");
  Released rj(jobs);
  ASSERT_TRUE(jobs.step());
  EXPECT_EQ(jobs.int64(0), 2);  // the trigger of the job queue fired before; its jobs are kept
  ExperimentStore store(tmp.path());
  std::int64_t total = -1;
  EXPECT_TRUE(store.list(10, 0, total).empty());
  EXPECT_EQ(total, 0);
}

}  // namespace
}  // namespace rovlab::storage

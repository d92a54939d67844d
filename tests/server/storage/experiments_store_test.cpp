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

// online studies (0011): enrolment by external id, consent once, answers once per questionnaire
// and trial, comprehension attempts, validity judged once, the study block replaced
TEST(ExperimentStore, StudyRecordsRoundTrip) {
  TempDb tmp;
  Storage st(tmp.path());  // migrates
  ExperimentStore store(tmp.path());
  ExperimentRecord e = experiment("e1", 1000);
  e.consent_version = "v7";
  e.study = {{"order", "latin_square"}, {"enrolment", {{"open", true}, {"quota", 2}}}};
  store.create(e);
  const auto back = store.get("e1");
  ASSERT_TRUE(back.has_value());
  EXPECT_EQ(back->consent_version, "v7");
  EXPECT_EQ(back->study["order"], "latin_square");
  store.create(experiment("plain", 1001));
  EXPECT_TRUE(store.get("plain")->study.is_null());  // no study: null, as before 0011
  EXPECT_EQ(store.get("plain")->consent_version, "1");

  std::vector<std::int64_t> assigned;
  auto assign = [&assigned](ParticipantRecord& p, std::int64_t n) {
    assigned.push_back(n);
    p.order = {1, 0};
    p.latin_row = n % 2;
  };
  auto enrol = [&](const std::string& ext, bool open, std::optional<std::int64_t> quota, ParticipantRecord& p) {
    p = ParticipantRecord("e1", "", std::string(64, ext[0]), 5);
    p.external_id = ext;
    p.params = {{"STUDY_ID", "s1"}};
    return store.enrol(p, open, quota, assign);
  };
  ParticipantRecord a, again, b, c;
  ASSERT_EQ(store.add_participant(ParticipantRecord("e1", "P01", std::string(64, 'p'), 1)), AddParticipant::kAdded);
  EXPECT_EQ(enrol("a-1", true, 2, a), Enrol::kAdded);
  EXPECT_EQ(a.code, "S0001");
  EXPECT_EQ(a.source, "public");
  EXPECT_EQ(a.order, (std::vector<int>{1, 0}));
  EXPECT_EQ(a.latin_row, 1);  // P01 came first
  EXPECT_EQ(a.params["STUDY_ID"], "s1");
  EXPECT_GT(a.id, 0);
  EXPECT_EQ(enrol("a-1", true, 2, again), Enrol::kRejoined);
  EXPECT_EQ(again.access_code, std::string(64, 'a'));  // the first one's code, not the new one
  EXPECT_EQ(again.id, a.id);
  EXPECT_EQ(enrol("b-2", false, 2, b), Enrol::kClosed);
  EXPECT_EQ(enrol("b-2", true, 2, b), Enrol::kAdded);
  EXPECT_EQ(b.code, "S0002");
  EXPECT_EQ(enrol("c-3", true, 2, c), Enrol::kFull);
  EXPECT_EQ(enrol("a-1", false, 1, again), Enrol::kRejoined);  // a known id always rejoins
  EXPECT_EQ(assigned, (std::vector<std::int64_t>{1, 2}));
  store.set_state(b.id, "withdrawn");
  EXPECT_EQ(enrol("b-2", true, std::nullopt, c), Enrol::kWithdrawn);
  store.set_state(b.id, "enrolled");  // a withdrawn participant stays withdrawn
  EXPECT_EQ(store.participant("e1", "S0002")->state, "withdrawn");

  // consent: once
  EXPECT_TRUE(store.add_consent(a.id, {10, "v7", "abc"}));
  EXPECT_FALSE(store.add_consent(a.id, {20, "v7", "def"}));
  const auto pa = store.participant("e1", "S0001");
  ASSERT_TRUE(pa->consent.has_value());
  EXPECT_EQ(pa->consent->at, 10);
  EXPECT_EQ(pa->consent->text_sha256, "abc");
  EXPECT_FALSE(store.participant("e1", "P01")->consent.has_value());
  store.set_prechecks(a.id, {{"passed", true}}, "consented");
  EXPECT_EQ(store.participant("e1", "S0001")->prechecks["passed"], true);
  EXPECT_EQ(store.participant("e1", "S0001")->state, "consented");

  // answers: once per questionnaire and trial (null counts as one trial)
  AnswerRecord ans;
  ans.questionnaire = "demo";
  ans.answers = {{"age", "18-24"}};
  ans.at = 30;
  const auto first = store.add_answer(a.id, ans);
  ASSERT_TRUE(first.has_value());
  EXPECT_FALSE(store.add_answer(a.id, ans).has_value());
  ans.questionnaire = "tlx";
  ans.scores = {{"raw_tlx", 40.0}};
  for (std::int64_t t : {1, 2}) {
    ans.trial_index = t;
    const auto id = store.add_answer(a.id, ans);
    ASSERT_TRUE(id.has_value());
    EXPECT_GT(*id, *first);
  }
  EXPECT_FALSE(store.add_answer(a.id, ans).has_value());
  ans.trial_index.reset();
  EXPECT_TRUE(store.add_answer(b.id, ans).has_value());  // another participant's
  const auto mine = store.answers(a.id);
  ASSERT_EQ(mine.size(), 3u);
  EXPECT_EQ(mine[0].questionnaire, "demo");
  EXPECT_FALSE(mine[0].trial_index.has_value());
  EXPECT_EQ(mine[2].trial_index, 2);
  EXPECT_EQ(mine[2].scores["raw_tlx"], 40.0);
  EXPECT_EQ(mine[2].participant, "S0001");
  EXPECT_EQ(store.experiment_answers("e1").size(), 4u);

  // comprehension
  EXPECT_FALSE(store.comprehension_passed(a.id).has_value());
  EXPECT_EQ(store.add_comprehension(a.id, 2, false, 40), 1);
  EXPECT_EQ(store.comprehension_passed(a.id), false);
  EXPECT_EQ(store.add_comprehension(a.id, 0, true, 41), 2);
  EXPECT_EQ(store.comprehension_passed(a.id), true);

  // validity of a run of the experiment: judged once
  RunStart r;
  r.id = "run-1";
  r.scenario_name = "s";
  r.camera = "inboard";
  r.operator_kind = "human";
  r.participant = "S0001";
  r.scenario_json = "{}";
  r.created_at = 50;
  RunLink link;
  link.experiment_id = "e1";
  link.trial_index = 1;
  st.start_run(r, link);
  ASSERT_TRUE(st.flush(std::chrono::seconds(10)));
  store.set_validity({"run-1", false, std::string("too_short"), 1.5, 0.4});
  store.set_validity({"run-1", true, std::nullopt, 9, 9});  // ignored
  const auto v = store.validity("e1");
  ASSERT_EQ(v.size(), 1u);
  EXPECT_FALSE(v[0].valid);
  EXPECT_EQ(v[0].reason, "too_short");
  EXPECT_EQ(v[0].sim_seconds, 1.5);
  EXPECT_TRUE(store.validity("plain").empty());

  // the study block replaced (PATCH .../study)
  json s = back->study;
  s["enrolment"]["open"] = false;
  store.set_study("e1", s);
  EXPECT_EQ(store.get("e1")->study["enrolment"]["open"], false);
}

TEST(ExperimentStore, AnExperimentFromBeforeStudiesReadsWithTheDefaults) {
  ROVLAB_SQLITE_ONLY();
  const auto all = io::embedded_migrations();
  std::size_t before = all.size();
  for (std::size_t i = 0; i < all.size(); ++i)
    if (std::string_view(all[i].name).ends_with("_studies.sql")) before = i;
  ASSERT_LT(before, all.size()) << "no *_studies.sql migration";
  TempDb tmp;
  {
    SqliteDb db(tmp.path());
    ASSERT_EQ(migrate(db, all.subspan(0, before)), int(before));
    db.exec("INSERT INTO experiments (id, name, instructions, consent, break_seconds, trials_json, created_at)"
            " VALUES ('old', 'n', 'i', 'c', 30, '[{\"index\":0,\"label\":\"\",\"scenario_name\":\"s\","
            "\"camera\":\"inboard\",\"duration\":20,\"scenario\":{}}]', 1);"
            "INSERT INTO participants (experiment_id, code, selector, access_code, created_at)"
            " VALUES ('old', 'P01', 'aaaaaaaaaaaaaaaa', 'aaaaaaaaaaaaaaaaaaaa', 2);",
            "an old experiment");
  }
  Storage st(tmp.path());
  EXPECT_EQ(st.version(), int(all.size()));
  ExperimentStore store(tmp.path());
  const auto e = store.get("old");
  ASSERT_TRUE(e.has_value());
  EXPECT_EQ(e->consent_version, "1");
  EXPECT_TRUE(e->study.is_null());
  EXPECT_FALSE(e->trials[0].practice);
  const auto p = store.participant("old", "P01");
  ASSERT_TRUE(p.has_value());
  EXPECT_EQ(p->source, "personal");
  EXPECT_EQ(p->state, "enrolled");
  EXPECT_TRUE(p->order.empty());
  EXPECT_FALSE(p->external_id.has_value());
  EXPECT_FALSE(p->consent.has_value());
  EXPECT_TRUE(p->prechecks.is_null());
}

}  // namespace
}  // namespace rovlab::storage

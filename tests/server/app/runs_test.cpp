// The documents of a stored run (server/src/app/runs.cpp), in process: GET /api/runs lists the
// header with its summary parsed and never the session's token; GET /api/runs/{id} is the run's
// samples with the header's fields, the error, the live figures and the inputs.
#include <gtest/gtest.h>

#include "rovlab/app/runs.hpp"
#include "trial_run.hpp"

namespace rovlab::app {
namespace {

storage::RunHeader header() {
  storage::RunHeader h = test::trial_run_header('s');
  h.status = "completed";
  h.scenario_name = "paper_random_external";
  h.camera = "external";
  h.operator_kind = "human";
  h.created_at = 1000;
  h.ended_at = 2000;
  h.duration = 12.5;
  h.summary_json = R"({"ticks": 125})";
  h.live_json = R"({"frames_sent": 375})";
  h.trial_index = 2;
  return h;
}

storage::StoredRun stored() {
  storage::StoredRun r;
  r.header = header();
  r.scenario_json = R"({"name": "paper_random_external"})";
  for (int n = 0; n < 3; ++n) {
    Sample s;
    s.t = 0.1 * n;
    s.delta = Vec3(n, 0, 0);
    r.samples.push_back(s);
  }
  return r;
}

TEST(RunDocuments, TheHeaderCarriesTheRunsFieldsAndItsSummaryButNeverTheToken) {
  const auto j = run_header_json(header());
  EXPECT_EQ(j["id"], "r1");
  EXPECT_EQ(j["operator"], "human");
  EXPECT_EQ(j["participant"], "P01");
  EXPECT_EQ(j["experiment_id"], "e1");
  EXPECT_EQ(j["trial_index"], 2);
  EXPECT_EQ(j["ended_at"], 2000.0);
  EXPECT_EQ(j["summary"]["ticks"], 125);
  EXPECT_EQ(j.dump().find(std::string(64, 's')), std::string::npos) << "the session token is a secret";
  EXPECT_FALSE(j.contains("session_token"));
}

TEST(RunDocuments, AbsentOrUnreadableFieldsAreNull) {
  storage::RunHeader h = header();
  h.participant.reset();
  h.experiment_id.reset();
  h.trial_index.reset();
  h.ended_at.reset();
  h.summary_json = "{not json";
  const auto j = run_header_json(h);
  EXPECT_TRUE(j["participant"].is_null());
  EXPECT_TRUE(j["experiment_id"].is_null());
  EXPECT_TRUE(j["trial_index"].is_null());
  EXPECT_TRUE(j["ended_at"].is_null());
  EXPECT_TRUE(j["summary"].is_null()) << "a stored summary that cannot be read is not passed on as text";
}

TEST(RunDocuments, InputsSayWhichTickAppliedThem) {
  storage::InputRecord a;
  a.seq = 1;
  a.t_sim = 0.05;
  a.tick = 1;
  a.axes = {0.5, -0.25, 0};
  storage::InputRecord b = a;
  b.seq = 2;
  b.tick.reset();
  const auto j = run_inputs_json({a, b});
  ASSERT_EQ(j.size(), 2u);
  EXPECT_EQ(j[0]["tick"], 1);
  EXPECT_EQ(j[0]["axes"][1], -0.25);
  EXPECT_TRUE(j[1]["tick"].is_null()) << "an input superseded before a tick applied it";
}

TEST(RunDocuments, TheWholeRunIsTheSamplesWithTheHeaderLiveFiguresAndInputs) {
  storage::InputRecord in;
  in.seq = 7;
  const auto doc = run_document(stored(), {in});
  EXPECT_EQ(doc["id"], "r1");
  EXPECT_EQ(doc["status"], "completed");
  EXPECT_EQ(doc["summary"]["ticks"], 125) << "the stored summary, not one recomputed from the samples";
  EXPECT_EQ(doc["live"]["frames_sent"], 375);
  EXPECT_TRUE(doc["error"].is_null());
  ASSERT_EQ(doc["inputs"].size(), 1u);
  EXPECT_EQ(doc["inputs"][0]["seq"], 7);
  EXPECT_EQ(doc["scenario"]["name"], "paper_random_external");
  EXPECT_EQ(doc["operator"], "human");
  EXPECT_FALSE(doc.contains("session_token"));
  EXPECT_EQ(doc.dump().find(std::string(64, 's')), std::string::npos);
}

TEST(RunDocuments, AnUnreadableStoredScenarioBecomesNull) {
  storage::StoredRun r = stored();
  r.scenario_json = "[1, 2";
  EXPECT_TRUE(run_data(r).scenario.is_null());
  EXPECT_EQ(run_data(r).samples.size(), 3u);
  EXPECT_EQ(run_data(r).operator_kind, "human");
}

}  // namespace
}  // namespace rovlab::app

// The batch rules (server/src/app/batches.cpp), in process: the sweep's expansion into its
// combinations, the checks that name the field (including values the scenario parser refuses,
// mapped back to the sweep value they came from), a batch's status and progress from its jobs,
// and the service over a real, migrated job queue (create, cancel, the 409 of an ended batch).
#include <gtest/gtest.h>

#include <algorithm>

#include "../temp_db.hpp"
#include "rovlab/app/batches.hpp"
#include "rovlab/storage/storage.hpp"

namespace rovlab::app {
namespace {

using nlohmann::json;

// the ServiceError that fn throws (fails the test if it throws nothing or something else)
template <class F>
ServiceError refusal(F&& fn) {
  try {
    fn();
  } catch (const ServiceError& e) {
    return e;
  }
  ADD_FAILURE() << "no ServiceError thrown";
  return ServiceError(ServiceError::Kind::kInvalid, "none", "none");
}

void expect_invalid(const json& body, const std::string& code, const std::string& field) {
  const ServiceError e = refusal([&] { (void)plan_batch(body); });
  EXPECT_EQ(e.kind(), ServiceError::Kind::kInvalid) << body.dump();
  EXPECT_EQ(e.code(), code) << body.dump() << ": " << e.what();
  EXPECT_EQ(e.field(), field) << body.dump() << ": " << e.what();
  if (code == "invalid_batch" || code == "invalid_document") {  // the others name the option or the limit
    EXPECT_NE(std::string(e.what()).find(field), std::string::npos) << "the message names the field: " << e.what();
  }
}

json with_sweep(const json& sweep) {
  return {{"scenarios", {"paper_marks_inboard"}}, {"duration", 20}, {"sweep", sweep}};
}

TEST(BatchPlan, EveryCombinationTheLastParameterFastest) {
  const BatchPlan plan = plan_batch({{"name", "grid"},
                                     {"scenarios", {"paper_marks_inboard", "paper_random_external"}},
                                     {"duration", 30},
                                     {"sweep", {{"K_P", {{"from", 0.5}, {"to", 1.5}, {"steps", 3}}},
                                                {"camera", {"inboard", "external"}}}},
                                     {"timeout_s", 60}});
  EXPECT_EQ(plan.name, "grid");
  ASSERT_TRUE(plan.timeout.has_value());
  EXPECT_EQ(*plan.timeout, 60);
  EXPECT_TRUE(plan.identify.is_object());  // identified by default, with the time domain
  EXPECT_EQ(plan.identify["method"], "time");
  ASSERT_EQ(plan.job_options.size(), 2u * 3u * 2u);
  const json first = json::parse(plan.job_options[0]), second = json::parse(plan.job_options[1]);
  const json seventh = json::parse(plan.job_options[6]), last = json::parse(plan.job_options.back());
  EXPECT_EQ(first["index"], 0);
  EXPECT_EQ(first["scenario"]["name"], "paper_marks_inboard");
  EXPECT_EQ(first["parameters"]["K_P"], json::array({0.5, 0.5, 0.5}));  // one number: all modes
  EXPECT_EQ(first["parameters"]["camera"], "inboard");
  EXPECT_EQ(second["parameters"]["camera"], "external");  // the last parameter moves fastest
  EXPECT_EQ(second["parameters"]["K_P"], json::array({0.5, 0.5, 0.5}));
  EXPECT_EQ(seventh["scenario"]["name"], "paper_random_external");
  EXPECT_EQ(last["index"], 11);
  EXPECT_EQ(last["parameters"]["K_P"], json::array({1.5, 1.5, 1.5}));
  EXPECT_EQ(last["scenario"]["duration"], 30);  // the batch's duration applied to each scenario
  EXPECT_EQ(last["scenario"]["operator"]["K_P"], json::array({1.5, 1.5, 1.5}));
}

TEST(BatchPlan, APerModeGainKeepsTheOtherModes) {
  const BatchPlan plan = plan_batch(with_sweep({{"K_P_y", {0.3, 0.6}}}));
  ASSERT_EQ(plan.job_options.size(), 2u);
  const json k = json::parse(plan.job_options[1])["scenario"]["operator"]["K_P"];
  ASSERT_TRUE(k.is_array());
  EXPECT_EQ(k[1], 0.6);
  EXPECT_NE(k[0], 0.6);  // x and psi keep the scenario's own gains
}

TEST(BatchPlan, RefusalsNameTheField) {
  expect_invalid({{"scenarios", {"paper_marks_inboard"}}, {"bogus", 1}}, "invalid_batch", "/bogus");
  expect_invalid({{"scenarios", json::array()}}, "invalid_batch", "/scenarios");
  expect_invalid({{"scenarios", {"no_such_preset"}}}, "invalid_document", "/scenarios/0");
  expect_invalid(with_sweep({{"K_P", {1.0, "high"}}}), "invalid_batch", "/sweep/K_P/1");
  expect_invalid(with_sweep({{"K_Q", {1}}}), "invalid_batch", "/sweep/K_Q");
  expect_invalid(with_sweep({{"K_P", {{"from", 1}, {"to", 2}}}}), "invalid_batch", "/sweep/K_P/steps");
  // values the scenario parser refuses, mapped to the sweep value they came from
  expect_invalid(with_sweep({{"T_dh", {0.2, 25.0}}}), "invalid_document", "/sweep/T_dh/1");
  expect_invalid(with_sweep({{"K_P", {1.0, -1.0}}}), "invalid_document", "/sweep/K_P/1");
  expect_invalid(with_sweep({{"video_delay", {{"from", -1}, {"to", 1}, {"steps", 3}}}}), "invalid_document",
                 "/sweep/video_delay");
  // 11 x 10 x 10 = 1100 combinations
  expect_invalid(with_sweep({{"K_P", {{"from", 0.5}, {"to", 1.5}, {"steps", 11}}},
                             {"K_D", {{"from", 0.1}, {"to", 0.5}, {"steps", 10}}},
                             {"seed", {{"from", 1u}, {"to", 10u}}}}),
                 "batch_too_large", "/sweep");
  // the identification must fit the run, and the time limit must be one
  expect_invalid({{"scenarios", {"paper_marks_inboard"}}, {"duration", 30}, {"identify", {{"window", 50}}}},
                 "invalid_option", "/identify/window");
  expect_invalid({{"scenarios", {"paper_marks_inboard"}}, {"identify", {{"method", "fourier"}}}}, "invalid_option",
                 "/identify/method");
  expect_invalid({{"scenarios", {"paper_marks_inboard"}}, {"timeout_s", 0}}, "invalid_option", "/timeout_s");
}

storage::BatchCount count(const char* kind, const char* status, int n, double progress = 0) {
  return {kind, status, n, progress};
}

TEST(BatchProgress, StatusAndProgressFollowTheJobs) {
  storage::BatchRecord b;
  b.id = 1;
  b.combinations = 4;
  b.identify = true;
  // nothing started
  BatchProgress p = batch_progress(b, {count("simulate", "queued", 4)});
  EXPECT_EQ(p.status, "queued");
  EXPECT_EQ(p.progress, 0);
  EXPECT_EQ(p.counts["simulate"]["queued"], 4);
  EXPECT_EQ(p.counts["identify"]["done"], 0);
  EXPECT_FALSE(p.ended());
  // two simulated and identified, one simulating half-way, one failed (nothing to identify):
  // 8 units of work, 2 + 2 + 0.5 + 1 + 1 done
  p = batch_progress(b, {count("simulate", "done", 2), count("simulate", "running", 1, 0.5),
                         count("simulate", "failed", 1), count("identify", "done", 2)});
  EXPECT_EQ(p.status, "running");
  EXPECT_NEAR(p.progress, 6.5 / 8.0, 1e-12);
  // all ended, failures included: done
  p = batch_progress(b, {count("simulate", "done", 3), count("simulate", "failed", 1), count("identify", "done", 2),
                         count("identify", "failed", 1)});
  EXPECT_EQ(p.status, "done");
  EXPECT_EQ(p.progress, 1.0);
  EXPECT_TRUE(p.ended());
  // a job that failed on storage fails the batch once every job has ended, with its reason; a
  // failure of another kind (a scenario the model refused, a fit that did not converge) does not
  int asked = 0;
  auto storage_failure = [&]() -> std::optional<std::string> {
    ++asked;
    return "job 3: storage: the run could not be stored (the disk is full)";
  };
  p = batch_progress(b, {count("simulate", "done", 3), count("simulate", "failed", 1), count("identify", "done", 3)},
                     storage_failure);
  EXPECT_EQ(p.status, "failed");
  EXPECT_EQ(p.error, "job 3: storage: the run could not be stored (the disk is full)");
  EXPECT_TRUE(p.ended());
  p = batch_progress(b, {count("simulate", "done", 3), count("simulate", "failed", 1), count("identify", "done", 3)},
                     [] { return std::optional<std::string>(); });
  EXPECT_EQ(p.status, "done");
  EXPECT_TRUE(p.error.is_null());
  asked = 0;
  p = batch_progress(b, {count("simulate", "done", 2), count("simulate", "running", 1, 0.5),
                         count("simulate", "failed", 1)},
                     storage_failure);
  EXPECT_EQ(p.status, "running");  // not before every job has ended
  EXPECT_EQ(asked, 0);
  // cancelled wins over whatever still runs
  b.cancelled_at = 5;
  p = batch_progress(b, {count("simulate", "running", 1, 0.2), count("simulate", "cancelled", 3)});
  EXPECT_EQ(p.status, "cancelled");
  EXPECT_TRUE(p.ended());
}

TEST(Batches, CreateCancelAndTheConflictOfAnEndedBatch) {
  test::TempDb tmp("rovlab-batches-test-");
  storage::Storage st(tmp.path());  // migrates
  storage::JobStore jobs(tmp.path());
  int wakes = 0;
  Batches batches(jobs, [&] { ++wakes; });
  const json created = batches.create(with_sweep({{"seed", {1u, 2u, 3u}}}), 1000);
  EXPECT_EQ(wakes, 1);
  EXPECT_EQ(created["status"], "queued");
  EXPECT_EQ(created["combinations"], 3);
  EXPECT_EQ(created["counts"]["simulate"]["queued"], 3);
  const std::int64_t id = created["id"].get<std::int64_t>();
  const json got = batches.get(id);
  ASSERT_EQ(got["summary"].size(), 3u);
  EXPECT_EQ(got["summary"][2]["parameters"]["seed"], 3u);
  EXPECT_EQ(batches.list(10, 0)["total"], 1);
  EXPECT_FALSE(batches.list(10, 0)["batches"][0].contains("request"));

  const json cancelled = batches.cancel(id, 2000);
  EXPECT_EQ(cancelled["status"], "cancelled");
  EXPECT_EQ(cancelled["cancelled_jobs"], 3);
  const ServiceError again = refusal([&] { (void)batches.cancel(id, 3000); });
  EXPECT_EQ(again.kind(), ServiceError::Kind::kConflict);
  EXPECT_EQ(again.code(), "batch_ended");

  EXPECT_EQ(refusal([&] { (void)batches.get(id + 1); }).kind(), ServiceError::Kind::kNotFound);
  EXPECT_EQ(refusal([&] { (void)parse_batch_id("abc"); }).kind(), ServiceError::Kind::kNotFound);
  EXPECT_EQ(refusal([&] { (void)parse_batch_id("0"); }).kind(), ServiceError::Kind::kNotFound);
  EXPECT_EQ(parse_batch_id("12"), 12);
}

TEST(Batches, TheCsvHasOneLineARowAndTheSweptColumns) {
  test::TempDb tmp("rovlab-batches-test-");
  storage::Storage st(tmp.path());
  storage::JobStore jobs(tmp.path());
  Batches batches(jobs, {});
  const std::int64_t id = batches.create(with_sweep({{"K_P", {0.5, 1.0}}}), 1000)["id"].get<std::int64_t>();
  const std::string csv = batches.results_csv(id);
  EXPECT_EQ(csv.rfind("index,scenario,camera,sweep_K_P,job_id,status,", 0), 0u) << csv;
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 3);  // header + 2 rows
  EXPECT_NE(csv.find("0.5;0.5;0.5"), std::string::npos) << csv;
}

}  // namespace
}  // namespace rovlab::app

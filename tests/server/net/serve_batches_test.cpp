// Integration: batches of the real `rovlab serve`. A sweep of 24 model-operator runs completes
// with every run stored and identified (and the identified gains close to the swept ones); a
// batch cancelled mid-way stops; the admin key is enforced; bad sweeps get errors naming the
// field; jobs over their time limit fail with the reason after their attempts.
#include <gtest/gtest.h>

#include <functional>
#include <set>
#include <sstream>
#include <thread>

#include "rovlab/core/operator.hpp"
#include "rovlab/core/simulation.hpp"
#include "rovlab/io/documents.hpp"
#include "rovlab/io/run_io.hpp"
#include "rovlab/storage/storage.hpp"
#include "../seed_run.hpp"
#include "../http_expect.hpp"

namespace rovlab::test {
namespace {

namespace fs = std::filesystem;

const std::string kKey = "test-admin-key-0123456789abcdef";

const AdminApi api{kKey, 120s};  // poll_until within 120 s unless told

bool batch_over(const json& b) { return b.value("status", "") == "done" || b.value("status", "") == "cancelled"; }

int count_of(const json& b, const std::string& kind, const std::string& status) {
  return b["counts"][kind][status].get<int>();
}

TEST(ServeBatches, ASweepOfTwentyFourRunsCompletesStoredAndIdentified) {
  TempDir dir;
  ServerProcess server(dir.path(), {"--workers", "2", "--admin-key", kKey});
  const unsigned short p = server.port();
  // 4 K_P x 2 cameras x 3 seeds = 24 runs of 25 s, each identified in the time domain
  const json body = {{"name", "K_P sweep"},
                     {"scenarios", {"paper_marks_inboard"}},
                     {"duration", 25},
                     {"sweep", {{"K_P", {{"from", 0.8}, {"to", 1.7}, {"steps", 4}}},
                                {"camera", {"inboard", "external"}},
                                {"seed", {{"from", 1}, {"to", 3}}}}},
                     {"identify", {{"method", "time"}}}};
  const HttpResult r = api(p, "POST", "/api/batches", body.dump());
  ASSERT_EQ(r.status, 201) << r.body;
  const json created = r.body_json();
  EXPECT_EQ(created["combinations"], 24);
  EXPECT_EQ(created["name"], "K_P sweep");
  EXPECT_TRUE(created["status"] == "queued" || created["status"] == "running") << created["status"];
  const std::string target = "/api/batches/" + std::to_string(created["id"].get<std::int64_t>());

  const json b = api.poll_until(p, target, batch_over, 240s);
  ASSERT_EQ(b["status"], "done") << b.dump().substr(0, 800);
  EXPECT_EQ(b["progress"], 1.0);
  EXPECT_EQ(count_of(b, "simulate", "done"), 24);
  EXPECT_EQ(count_of(b, "identify", "done"), 24);
  for (const char* s : {"queued", "running", "failed", "cancelled"}) {
    EXPECT_EQ(count_of(b, "simulate", s), 0) << s;
    EXPECT_EQ(count_of(b, "identify", s), 0) << s;
  }

  // the summary table: one row per combination, in order, each with its run and its gains
  const json& rows = b["summary"];
  ASSERT_EQ(rows.size(), 24u);
  std::set<std::string> run_ids;
  std::set<std::string> combos;
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const json& row = rows[i];
    EXPECT_EQ(row["index"], int(i));
    EXPECT_EQ(row["status"], "done");
    EXPECT_EQ(row["run_status"], "completed");
    EXPECT_EQ(row["scenario"], "paper_marks_inboard");
    EXPECT_EQ(row["camera"], row["parameters"]["camera"]);
    EXPECT_NEAR(row["summary"]["duration"].get<double>(), 25.0, 0.11);
    const double kp = row["parameters"]["K_P"][0].get<double>();
    combos.insert(row["parameters"].dump());
    ASSERT_TRUE(row["run_id"].is_string());
    run_ids.insert(row["run_id"].get<std::string>());
    const json& id = row["identification"];
    ASSERT_TRUE(id.is_object()) << row.dump();
    EXPECT_EQ(id["status"], "done");
    EXPECT_EQ(id["model"], "time");
    ASSERT_EQ(id["K_P"].size(), 3u);
    // the model operator's own gains come back from its run
    for (int m = 0; m < 3; ++m) EXPECT_NEAR(id["K_P"][m].get<double>(), kp, 0.1 * kp) << row.dump();
  }
  EXPECT_EQ(run_ids.size(), 24u);
  EXPECT_EQ(combos.size(), 24u);  // every combination once
  EXPECT_EQ(rows[0]["parameters"]["K_P"], json({0.8, 0.8, 0.8}));
  EXPECT_EQ(rows[23]["parameters"]["K_P"], json({1.7, 1.7, 1.7}));
  EXPECT_EQ(rows[23]["parameters"]["seed"], 3);

  // every run stored as a model-operator run, identified on its own page too
  for (const std::string& id : {*run_ids.begin(), *run_ids.rbegin()}) {
    const HttpResult run = api(p, "GET", "/api/runs/" + id);
    ASSERT_EQ(run.status, 200) << id;
    const json doc = run.body_json();
    EXPECT_EQ(doc["operator"], "model");
    EXPECT_EQ(doc["status"], "completed");
    EXPECT_EQ(doc["live"]["batch"]["batch_id"], created["id"]);
    ASSERT_EQ(doc["identification"].size(), 1u);
    EXPECT_EQ(doc["identification"][0]["domain"], "time");
    EXPECT_EQ(doc["identification"][0]["status"], "done");
  }
  const json list = api(p, "GET", "/api/runs?limit=1").body_json();
  EXPECT_EQ(list["total"], 24);
  const json batch_jobs = api(p, "GET", "/api/jobs?batch=" + created["id"].dump() + "&limit=1").body_json();
  EXPECT_EQ(batch_jobs["total"], 48);
  EXPECT_EQ(batch_jobs["jobs"][0]["batch_id"], created["id"]);

  // downloads
  const HttpResult csv = api(p, "GET", target + "/results?format=csv");
  ASSERT_EQ(csv.status, 200);
  EXPECT_NE(csv.content_type.find("text/csv"), std::string::npos);
  std::istringstream lines(csv.body);
  std::string header, line;
  std::getline(lines, header);
  EXPECT_EQ(header.rfind("index,scenario,camera,sweep_K_P,sweep_camera,sweep_seed,job_id,", 0), 0u) << header;
  EXPECT_NE(header.find(",K_P_x,"), std::string::npos) << header;
  int n = 0;
  while (std::getline(lines, line)) {
    EXPECT_NE(line.find(",done,"), std::string::npos) << line;
    ++n;
  }
  EXPECT_EQ(n, 24);
  const HttpResult js = api(p, "GET", target + "/results?format=json");
  ASSERT_EQ(js.status, 200);
  EXPECT_EQ(js.body_json()["rows"], rows);
  EXPECT_EQ(api(p, "GET", target + "/results").body_json()["rows"].size(), 24u);  // json by default

  // the list, and a batch that is over cannot be cancelled
  const json batches = api(p, "GET", "/api/batches").body_json();
  EXPECT_EQ(batches["total"], 1);
  EXPECT_EQ(batches["batches"][0]["status"], "done");
  expect_error(api(p, "POST", target + "/cancel"), 409, "batch_ended", "");
}

// issue 14: a sweep of the multisine preset's gain-only operator; each row's crossover is the
// gain times the joystick gain (w_c = K_P Gamma, Gamma 0.033 (m/s)/deg on x, y), in the summary
// and the CSV: the check a batch user makes that the analysis recovers an operator of known form
TEST(ServeBatches, AMultisineSweepShowsEachRunsCrossoverAtItsGainTimesGamma) {
  TempDir dir;
  ServerProcess server(dir.path(), {"--workers", "2", "--admin-key", kKey});
  const unsigned short p = server.port();
  const json body = {{"scenarios", {"multisine_target_external"}},
                     {"sweep", {{"K_P", {{6.0, 6.0, 1.2}, {12.0, 12.0, 1.2}}}}},
                     {"identify", {{"method", "time"}}}};
  const HttpResult r = api(p, "POST", "/api/batches", body.dump());
  ASSERT_EQ(r.status, 201) << r.body;
  const std::string target = "/api/batches/" + std::to_string(r.body_json()["id"].get<std::int64_t>());
  const json b = api.poll_until(p, target, batch_over, 240s);
  ASSERT_EQ(b["status"], "done") << b.dump().substr(0, 800);
  const json& rows = b["summary"];
  ASSERT_EQ(rows.size(), 2u);
  for (const json& row : rows) {
    const json& id = row["identification"];
    ASSERT_EQ(id["status"], "done") << row.dump();
    const double kp = row["parameters"]["K_P"][0].get<double>();
    ASSERT_TRUE(id["omega_c"][0].is_number()) << id.dump();
    EXPECT_NEAR(id["omega_c"][0].get<double>(), kp * 0.033, 0.05 * kp * 0.033) << id.dump();
    EXPECT_NEAR(id["omega_c"][2].get<double>(), 1.2 * 0.75, 0.05 * 0.9) << id.dump();
    EXPECT_GT(id["phase_margin_deg"][0].get<double>(), 0.0);
  }
  // the stiffer operator crosses over higher with less phase margin
  EXPECT_GT(rows[1]["identification"]["omega_c"][0].get<double>(), rows[0]["identification"]["omega_c"][0].get<double>());
  EXPECT_LT(rows[1]["identification"]["phase_margin_deg"][0].get<double>(),
            rows[0]["identification"]["phase_margin_deg"][0].get<double>());
  const HttpResult csv = api(p, "GET", target + "/results?format=csv");
  ASSERT_EQ(csv.status, 200);
  EXPECT_NE(csv.body.find(",omega_c_x,omega_c_y,omega_c_psi,phase_margin_x_deg,"), std::string::npos) << csv.body;
}

TEST(ServeBatches, CancelStopsABatchMidWay) {
  TempDir dir;
  ServerProcess server(dir.path(), {"--workers", "1", "--admin-key", kKey});
  const unsigned short p = server.port();
  // 40 runs, each identified in both domains with the nonlinear plant: minutes of work for one worker
  const json body = {{"scenarios", {"paper_marks_inboard"}},
                     {"duration", 40},
                     {"sweep", {{"K_D", {{"from", 0.2}, {"to", 0.6}, {"steps", 20}}}, {"seed", {1, 2}}}},
                     {"identify", {{"method", "both"}, {"plant", "nonlinear"}}}};
  const HttpResult r = api(p, "POST", "/api/batches", body.dump());
  ASSERT_EQ(r.status, 201) << r.body;
  const std::string target = "/api/batches/" + r.body_json()["id"].dump();
  // some work done, most not
  const json started = api.poll_until(p, target, [](const json& b) { return count_of(b, "simulate", "done") >= 1; });
  ASSERT_GE(count_of(started, "simulate", "done"), 1);
  const HttpResult c = api(p, "POST", target + "/cancel");
  ASSERT_EQ(c.status, 200) << c.body;
  const json cancelled = c.body_json();
  EXPECT_EQ(cancelled["status"], "cancelled");
  EXPECT_GT(cancelled["cancelled_jobs"].get<int>(), 0);
  EXPECT_TRUE(cancelled["cancelled_at"].is_number());

  // nothing of the batch runs any more, and nothing new is queued for it
  std::this_thread::sleep_for(1s);
  const json after = api(p, "GET", target).body_json();
  for (const char* kind : {"simulate", "identify"}) {
    EXPECT_EQ(count_of(after, kind, "queued"), 0) << kind;
    EXPECT_EQ(count_of(after, kind, "running"), 0) << kind;
  }
  const int sims_done = count_of(after, "simulate", "done");
  EXPECT_EQ(sims_done + count_of(after, "simulate", "cancelled"), 40);
  // the workers run the oldest job first, so the simulations may all have ended; the slow
  // identifications (one at a time) cannot have
  EXPECT_LT(count_of(after, "identify", "done"), 40);
  EXPECT_GT(count_of(after, "simulate", "cancelled") + count_of(after, "identify", "cancelled"), 0);
  // every run stored is in the table: those of the simulations that ended, and one cancelled
  // while it was being stored, if any
  int with_run = 0;
  for (const auto& row : after["summary"])
    if (row["run_id"].is_string()) ++with_run;
  EXPECT_GE(with_run, sims_done);
  EXPECT_LE(with_run, sims_done + 1);
  EXPECT_EQ(api(p, "GET", "/api/runs?limit=1").body_json()["total"], with_run);
  const json queued = api(p, "GET", "/api/jobs?status=queued").body_json();
  EXPECT_EQ(queued["total"], 0);
  expect_error(api(p, "POST", target + "/cancel"), 409, "batch_ended", "");
  expect_error(api(p, "POST", "/api/batches/999/cancel"), 404, "not_found", "");
}

TEST(ServeBatches, TheAdminKeyIsRequired) {
  TempDir dir;
  ServerProcess server(dir.path(), {"--workers", "0", "--admin-key", kKey});
  const unsigned short p = server.port();
  const std::string body = json({{"scenarios", {"paper_marks_inboard"}}}).dump();
  for (const auto& [m, target] : std::vector<std::pair<std::string, std::string>>{
           {"POST", "/api/batches"}, {"GET", "/api/batches"}, {"GET", "/api/batches/1"},
           {"GET", "/api/batches/1/results?format=csv"}, {"POST", "/api/batches/1/cancel"}}) {
    SCOPED_TRACE(m + " " + target);
    expect_error(http(p, m, target, body), 401, "unauthorized", "");
    const HttpResult w = http(p, m, target, body, {{"Authorization", "Bearer wrong-key-0123456789"}});
    expect_error(w, 403, "forbidden", "");
    EXPECT_NE(w.body_json()["error"]["message"].get<std::string>().find("admin key"), std::string::npos);
  }
  // nothing was created; with the key it works
  EXPECT_EQ(api(p, "GET", "/api/batches").body_json()["total"], 0);
  EXPECT_EQ(api(p, "POST", "/api/batches", body).status, 201);
  EXPECT_EQ(api(p, "GET", "/api/batches/1").status, 200);
}

TEST(ServeBatches, BadSweepsGetErrorsNamingTheField) {
  TempDir dir;
  ServerProcess server(dir.path(), {"--workers", "0", "--admin-key", kKey});
  const unsigned short p = server.port();
  auto post = [&](const json& b) { return api(p, "POST", "/api/batches", b.dump()); };
  auto with_sweep = [](const json& sweep) {
    return json({{"scenarios", {"paper_marks_inboard"}}, {"duration", 20}, {"sweep", sweep}});
  };
  expect_error(api(p, "POST", "/api/batches", "{nope"), 400, "invalid_json", "");
  expect_error(post(json::array()), 400, "invalid_document", "/");
  expect_error(post(json::object()), 400, "invalid_batch", "/scenarios");
  expect_error(post({{"scenarios", json::array()}}), 400, "invalid_batch", "/scenarios");  // empty
  expect_error(post({{"scenarios", {"no_such_preset"}}}), 400, "invalid_document", "/scenarios/0");
  expect_error(post({{"scenarios", {"paper_marks_inboard", 7}}}), 400, "invalid_batch", "/scenarios/1");
  expect_error(post({{"scenarios", {"paper_marks_inboard"}}, {"colour", "red"}}), 400, "invalid_batch", "/colour");
  expect_error(post({{"scenarios", {"paper_marks_inboard"}}, {"duration", -5}}), 400, "invalid_document", "/duration");
  // an inline scenario's own error, at its place in the body
  json inline_doc = api(p, "GET", "/api/scenarios/paper_marks_inboard").body_json();
  inline_doc["video_delay"] = "slow";
  expect_error(post({{"scenarios", {"paper_marks_inboard", inline_doc}}}), 400, "invalid_document",
               "/scenarios/1/video_delay");
  // the sweep: empty lists, unknown parameters, wrong types, bad ranges
  expect_error(post(with_sweep({{"K_P", json::array()}})), 400, "invalid_batch", "/sweep/K_P");
  expect_error(post(with_sweep({{"K_Q", {1}}})), 400, "invalid_batch", "/sweep/K_Q");
  expect_error(post(with_sweep({{"K_P", {1.0, "high"}}})), 400, "invalid_batch", "/sweep/K_P/1");
  expect_error(post(with_sweep({{"K_P", {{1.0, 2.0}}}})), 400, "invalid_batch", "/sweep/K_P/0");  // not [x, y, psi]
  expect_error(post(with_sweep({{"K_P", 1.0}})), 400, "invalid_batch", "/sweep/K_P");
  expect_error(post(with_sweep({{"K_P", {{"from", 1}, {"to", 2}}}})), 400, "invalid_batch", "/sweep/K_P/steps");
  expect_error(post(with_sweep({{"K_P", {{"from", 1}, {"to", 2}, {"steps", 0}}}})), 400, "invalid_batch",
               "/sweep/K_P/steps");
  expect_error(post(with_sweep({{"K_P", {{"to", 2}, {"steps", 3}}}})), 400, "invalid_batch", "/sweep/K_P/from");
  expect_error(post(with_sweep({{"camera", {"inboard", "sideways"}}})), 400, "invalid_batch", "/sweep/camera/1");
  expect_error(post(with_sweep({{"seed", {1, -2}}})), 400, "invalid_batch", "/sweep/seed/1");
  // values the scenario parser refuses, mapped to the sweep value they came from
  expect_error(post(with_sweep({{"T_dh", {0.2, 25.0}}})), 400, "invalid_document", "/sweep/T_dh/1");
  expect_error(post(with_sweep({{"video_delay", {{"from", -1}, {"to", 1}, {"steps", 3}}}})), 400,
               "invalid_document", "/sweep/video_delay");
  expect_error(post(with_sweep({{"feedforward_gain", {0.5, 3.0}}})), 400, "invalid_document",
               "/sweep/feedforward_gain/1");
  // invalid gains: a negative K_P steers away from the path, a huge one is bang-bang
  expect_error(post(with_sweep({{"K_P", {1.0, -1.0}}})), 400, "invalid_document", "/sweep/K_P/1");
  expect_error(post(with_sweep({{"K_D_psi", {0.1, 1e9}}})), 400, "invalid_document", "/sweep/K_D_psi/1");
  // too large: 11 x 10 x 10 = 1100 > 1000 runs
  const HttpResult big = post(with_sweep({{"K_P", {{"from", 0.5}, {"to", 1.5}, {"steps", 11}}},
                                          {"K_D", {{"from", 0.1}, {"to", 0.5}, {"steps", 10}}},
                                          {"seed", {{"from", 1}, {"to", 10}}}}));
  expect_error(big, 400, "batch_too_large", "/sweep");
  EXPECT_NE(big.body_json()["error"]["message"].get<std::string>().find("1000"), std::string::npos) << big.body;
  // identification options and the time limit
  expect_error(post({{"scenarios", {"paper_marks_inboard"}}, {"identify", {{"method", "fourier"}}}}), 400,
               "invalid_option", "/identify/method");
  expect_error(post({{"scenarios", {"paper_marks_inboard"}}, {"identify", "yes"}}), 400, "invalid_option", "/identify");
  expect_error(post({{"scenarios", {"paper_marks_inboard"}}, {"duration", 30}, {"identify", {{"window", 50}}}}), 400,
               "invalid_option", "/identify/window");
  expect_error(post({{"scenarios", {"paper_marks_inboard"}}, {"timeout_s", 0}}), 400, "invalid_option", "/timeout_s");
  expect_error(post({{"scenarios", {"paper_marks_inboard"}}, {"timeout_s", "long"}}), 400, "invalid_option",
               "/timeout_s");
  // the other routes' bad input
  expect_errors(api, p, 404, "not_found", {"GET /api/batches/abc", "GET /api/batches/99", "GET /api/batches/99/other"});
  expect_field_errors(api, p, 400, "invalid_parameter",
                      {{"GET /api/batches?limit=0", "limit"},
                       {"GET /api/batches/1/results?format=xml", "format"},
                       {"GET /api/jobs?batch=x", "batch"}});
  expect_errors(api, p, 405, "method_not_allowed", {"DELETE /api/batches", "GET /api/batches/1/cancel"});
  // none of them queued anything
  EXPECT_EQ(api(p, "GET", "/api/batches").body_json()["total"], 0);
  EXPECT_EQ(api(p, "GET", "/api/jobs").body_json()["total"], 0);
}


TEST(ServeBatches, JobsOverTheirTimeLimitFailWithTheReason) {
  TempDir dir;
  seed_completed_run(dir.path(), "seeded-300", 300.0);
  ServerProcess server(dir.path(), {"--workers", "2", "--admin-key", kKey});
  const unsigned short p = server.port();
  // an identification that takes far longer than 50 ms: three attempts, then failed
  const HttpResult r = api(p, "POST", "/api/jobs",
                           json({{"run_id", "seeded-300"}, {"method", "both"}, {"plant", "nonlinear"},
                                 {"estimate_delays", true}, {"timeout_s", 0.05}})
                               .dump());
  ASSERT_EQ(r.status, 201) << r.body;
  EXPECT_EQ(r.body_json()["timeout_s"], 0.05);
  EXPECT_FALSE(r.body_json()["options"].contains("timeout_s"));  // the queue's, not the identification's
  const std::string job = "/api/jobs/" + r.body_json()["id"].dump();
  const json failed = api.poll_until(p, job, [](const json& j) { return j["status"] == "failed"; }, 60s);
  ASSERT_EQ(failed["status"], "failed") << failed.dump().substr(0, 500);
  EXPECT_EQ(failed["error"], "timed out after 0.05 s");
  EXPECT_EQ(failed["attempts"], 3);
  EXPECT_TRUE(failed["result"].is_null());
  // the same identification with the default limit finishes
  const HttpResult ok = api(p, "POST", "/api/jobs", json({{"run_id", "seeded-300"}, {"method", "time"}, {"window", 100}}).dump());
  ASSERT_EQ(ok.status, 201);
  EXPECT_EQ(ok.body_json()["timeout_s"], 600.0);
  const json done = api.poll_until(p, "/api/jobs/" + ok.body_json()["id"].dump(),
                               [](const json& j) { return j["status"] == "done" || j["status"] == "failed"; }, 60s);
  EXPECT_EQ(done["status"], "done") << done.dump().substr(0, 300);
  expect_error(api(p, "POST", "/api/jobs", json({{"run_id", "seeded-300"}, {"timeout_s", -1}}).dump()), 400,
               "invalid_option", "/timeout_s");
  expect_error(api(p, "POST", "/api/jobs", json({{"run_id", "seeded-300"}, {"timeout_s", 1e9}}).dump()), 400,
               "invalid_option", "/timeout_s");

  // a batch's simulation over its limit (10000 s of simulation, 50 ms allowed): failed, no run
  const HttpResult b = api(p, "POST", "/api/batches",
                           json({{"scenarios", {"paper_marks_inboard"}}, {"duration", 10000}, {"identify", false},
                                 {"timeout_s", 0.05}})
                               .dump());
  ASSERT_EQ(b.status, 201) << b.body;
  const json over = api.poll_until(p, "/api/batches/" + b.body_json()["id"].dump(), batch_over, 60s);
  ASSERT_EQ(over["status"], "done");
  EXPECT_EQ(count_of(over, "simulate", "failed"), 1);
  ASSERT_EQ(over["summary"].size(), 1u);
  EXPECT_EQ(over["summary"][0]["error"], "timed out after 0.05 s");
  EXPECT_TRUE(over["summary"][0]["run_id"].is_null());
  EXPECT_EQ(over["progress"], 1.0);
}

}  // namespace
}  // namespace rovlab::test

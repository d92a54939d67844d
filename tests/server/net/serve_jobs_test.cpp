// Integration: the job queue of the real `rovlab serve`. A human-style live run (driven over
// WebSocket) is identified automatically in the time and frequency domain and the results appear
// on the run; jobs are queued, listed, read and cancelled over REST; bad input gets errors naming
// the field; a kill -9 while a job runs leaves it to be queued again and finished on restart.
#include <gtest/gtest.h>

#include <fstream>
#include <functional>
#include <map>
#include <set>
#include <thread>

#include "../live_driver.hpp"
#include "../seed_run.hpp"
#include "rovlab/core/operator.hpp"
#include "rovlab/core/simulation.hpp"
#include "rovlab/io/documents.hpp"
#include "rovlab/io/run_io.hpp"
#include "rovlab/storage/storage.hpp"
#include "../http_expect.hpp"

namespace rovlab::test {
namespace {

namespace fs = std::filesystem;

const std::string kKey = "test-admin-key-0123456789abcdef";

const AdminApi api{kKey};  // poll_until within 60 s unless told

TEST(ServeJobs, HumanRunIsIdentifiedAutomatically) {
  TempDir dir;
  ServerProcess server(dir.path(), {"--workers", "2", "--admin-key", kKey});
  const double duration = 15.0;
  const json created = create_session(server.port(), short_scenario(server.port(), "paper_marks_inboard", duration));
  LiveDriver d(server.port(), created);
  d.begin();
  stream_together({&d}, duration + 3.0);
  ASSERT_TRUE(d.wait_end(10s));
  ASSERT_EQ((*d.end)["status"], "completed");
  const std::string run_id = (*d.end)["run_id"];

  // both jobs appear on the run and end done, with their results
  std::set<std::string> statuses_seen;
  const json doc = api.poll_until(server.port(), "/api/runs/" + run_id, [&](const json& b) {
    if (!b.contains("identification") || !b["identification"].is_array()) return false;
    for (const auto& e : b["identification"]) statuses_seen.insert(e.value("status", ""));
    if (b["identification"].size() != 2) return false;
    for (const auto& e : b["identification"])
      if (!job_ended(e)) return false;
    return true;
  });
  ASSERT_TRUE(doc.contains("identification")) << doc.dump().substr(0, 500);
  ASSERT_EQ(doc["identification"].size(), 2u);
  std::set<std::string> domains;
  for (const auto& e : doc["identification"]) {
    domains.insert(e["domain"].get<std::string>());
    EXPECT_EQ(e["status"], "done") << e.dump().substr(0, 1000);
    EXPECT_EQ(e["progress"], 1.0);
    EXPECT_TRUE(e["job_id"].is_number_integer());
    ASSERT_TRUE(e["result"].is_object());
    EXPECT_EQ(e["result"]["request"]["method"], e["domain"]);
    EXPECT_FALSE(e["result"]["models"].empty());
    // the window defaults to the whole run when it is shorter than the paper's 250 s
    EXPECT_NEAR(e["result"]["request"]["window"][1].get<double>(), duration, 0.2);
    // a person's share g of the cruise feed-forward is unknown: it is estimated
    EXPECT_EQ(e["result"]["request"]["estimate_feedforward_gain"], true);
    // and the fields the run page reads (web/README.md), from the first model
    const json& w = e["result"];
    EXPECT_EQ(w["model"], e["domain"] == "time" ? "time" : "frequency_complex");
    // arrays in mode order x, y, psi (the page indexes them), equal to the model's per-mode gains
    ASSERT_TRUE(w["K_P"].is_array());
    ASSERT_EQ(w["K_P"].size(), 3u);
    EXPECT_EQ(w["K_P"][0], w["models"][0]["pid"]["K_P"]["x"]);
    EXPECT_EQ(w["K_P"][2], w["models"][0]["pid"]["K_P"]["psi"]);
    EXPECT_TRUE(w["mse"]["identified"].is_array());
    // a fitted mode's gain is a number; a mode the data withheld is not fitted: null
    for (int i = 0; i < 3; ++i) {
      const char* mode = i == 0 ? "x" : i == 1 ? "y" : "psi";
      if (w["mode_status"][mode] == "fitted") EXPECT_TRUE(w["K_P"][std::size_t(i)].is_number()) << w["K_P"];
      else EXPECT_TRUE(w["K_P"][std::size_t(i)].is_null()) << mode << " " << w["mode_status"] << w["K_P"];
    }
    EXPECT_EQ(w["K_D"].size(), 3u);
    EXPECT_EQ(w["mse"]["identified"].size(), 3u);
    EXPECT_EQ(w["window"]["t1"], w["request"]["window"][1]);
    EXPECT_EQ(w["vaf"].size(), 3u);
  }
  EXPECT_EQ(domains, (std::set<std::string>{"time", "frequency"}));
  for (const auto& s : statuses_seen)
    EXPECT_TRUE(s == "queued" || s == "running" || s == "done") << s;

  // the same jobs in the job list, marked as queued by the server
  const json list = api(server.port(), "GET", "/api/jobs?run_id=" + run_id).body_json();
  EXPECT_EQ(list["total"], 2);
  for (const auto& j : list["jobs"]) {
    EXPECT_EQ(j["origin"], "auto");
    EXPECT_EQ(j["attempts"], 1);
    EXPECT_FALSE(j.contains("result"));
  }
}

TEST(ServeJobs, QueueReadListAndCancel) {
  TempDir dir;
  const std::string run_id = seed_completed_run(dir.path(), "seeded-60", 60.0);
  ServerProcess server(dir.path(), {"--workers", "1", "--admin-key", kKey});

  // a model-operator run is not identified without asking
  EXPECT_EQ(api(server.port(), "GET", "/api/jobs").body_json()["total"], 0);

  const HttpResult r = api(server.port(), "POST", "/api/jobs",
                            json({{"run_id", run_id}, {"method", "both"}, {"window", 50}, {"modes", {"x", "y", "psi"}},
                                  {"estimate_delays", true}, {"plant", "linear"}})
                                .dump());
  ASSERT_EQ(r.status, 201) << r.body;
  const json job = r.body_json();
  EXPECT_EQ(job["run_id"], run_id);
  EXPECT_EQ(job["origin"], "api");
  EXPECT_EQ(job["options"]["window"], 50.0);
  EXPECT_EQ(job["kind"], "identify");
  EXPECT_EQ(job["timeout_s"], 600.0);  // the default time limit per attempt
  EXPECT_TRUE(job["batch_id"].is_null());
  const std::string target = "/api/jobs/" + std::to_string(job["id"].get<std::int64_t>());
  const json done = api.poll_until(server.port(), target, job_ended);
  ASSERT_EQ(done["status"], "done") << done.dump().substr(0, 1000);
  EXPECT_EQ(done["result"]["request"]["method"], "both");
  EXPECT_EQ(done["result"]["request"]["window"][1], 50.0);
  // a model run keeps its operator's own g unless asked
  EXPECT_EQ(done["result"]["request"]["estimate_feedforward_gain"], false);
  EXPECT_TRUE(done["result"].contains("time_domain"));
  EXPECT_EQ(done["result"]["models"].size(), 3u);  // time, frequency complex, frequency magnitude
  // and on the run
  const json run = api(server.port(), "GET", "/api/runs/" + run_id).body_json();
  ASSERT_EQ(run["identification"].size(), 1u);
  EXPECT_EQ(run["identification"][0]["domain"], "both");
  EXPECT_EQ(run["identification"][0]["status"], "done");

  // a done job cannot be cancelled
  expect_error(api(server.port(), "DELETE", target), 409, "job_ended", "");

  // cancel: queue several behind the one worker and cancel the last
  std::vector<std::int64_t> ids;
  for (int i = 0; i < 4; ++i) {
    const HttpResult q = api(server.port(), "POST", "/api/jobs",
                              json({{"run_id", run_id}, {"plant", "nonlinear"}, {"window", 55}}).dump());
    ASSERT_EQ(q.status, 201) << q.body;
    ids.push_back(q.body_json()["id"]);
  }
  const std::string last = "/api/jobs/" + std::to_string(ids.back());
  const HttpResult c = api(server.port(), "DELETE", last);
  if (c.status == 200) {
    EXPECT_EQ(c.body_json()["status"], "cancelled");
    const json after = api.poll_until(server.port(), "/api/jobs/" + std::to_string(ids[2]), job_ended);
    EXPECT_EQ(after["status"], "done");
    const json cancelled = api(server.port(), "GET", last).body_json();
    EXPECT_EQ(cancelled["status"], "cancelled");
    EXPECT_TRUE(cancelled["result"].is_null());
  } else {
    // the worker was faster than the request: then the job had ended
    expect_error(c, 409, "job_ended", "");
  }

  // the list: filters and pages
  const json all = api(server.port(), "GET", "/api/jobs?limit=2").body_json();
  EXPECT_EQ(all["total"], 5);
  EXPECT_EQ(all["jobs"].size(), 2u);
  EXPECT_EQ(all["jobs"][0]["id"], ids.back());  // newest first
  const json page2 = api(server.port(), "GET", "/api/jobs?limit=2&offset=4").body_json();
  EXPECT_EQ(page2["jobs"].size(), 1u);
  EXPECT_EQ(page2["jobs"][0]["id"], job["id"]);
  api.poll_until(server.port(), "/api/jobs?status=queued", [](const json& b) { return b["total"] == 0; });
  api.poll_until(server.port(), "/api/jobs?status=running", [](const json& b) { return b["total"] == 0; });
  const json dn = api(server.port(), "GET", "/api/jobs?status=done").body_json();
  const json cn = api(server.port(), "GET", "/api/jobs?status=cancelled").body_json();
  EXPECT_EQ(dn["total"].get<int>() + cn["total"].get<int>(), 5);
  EXPECT_EQ(api(server.port(), "GET", "/api/jobs?run_id=nope").body_json()["total"], 0);
}

TEST(ServeJobs, BadInputNamesTheField) {
  TempDir dir;
  const std::string run_id = seed_completed_run(dir.path(), "seeded-30", 30.0);
  ServerProcess server(dir.path(), {"--workers", "1", "--admin-key", kKey});
  const unsigned short p = server.port();
  auto post = [&](const std::string& body) { return api(p, "POST", "/api/jobs", body); };
  auto with = [&](const std::string& k, const json& v) { return json({{"run_id", run_id}, {k, v}}).dump(); };
  expect_error(post("{not json"), 400, "invalid_json", "");
  expect_error(post("[1]"), 400, "invalid_document", "/");
  expect_error(post("{}"), 400, "invalid_document", "/run_id");
  expect_error(post(json({{"run_id", 7}}).dump()), 400, "invalid_document", "/run_id");
  expect_error(post(json({{"run_id", "no-such-run"}}).dump()), 404, "unknown_run", "/run_id");
  expect_error(post(with("method", "fourier")), 400, "invalid_option", "/method");
  expect_error(post(with("window", -5)), 400, "invalid_option", "/window");
  expect_error(post(with("window", "long")), 400, "invalid_option", "/window");
  expect_error(post(with("window", 31)), 400, "invalid_option", "/window");  // past the 30 s run
  expect_error(post(with("window_start", 40)), 400, "invalid_option", "/window_start");
  expect_error(post(with("modes", {"x", "z"})), 400, "invalid_option", "/modes");
  expect_error(post(with("modes", json::array())), 400, "invalid_option", "/modes");
  expect_error(post(with("estimate_delays", "yes")), 400, "invalid_option", "/estimate_delays");
  expect_error(post(with("estimate_feedforward_gain", 1)), 400, "invalid_option", "/estimate_feedforward_gain");
  expect_error(post(with("plant", "quadratic")), 400, "invalid_option", "/plant");
  expect_error(post(with("colour", "red")), 400, "invalid_option", "/colour");
  expect_field_errors(api, p, 400, "invalid_parameter",
                      {{"GET /api/jobs?status=sleeping", "status"},
                       {"GET /api/jobs?limit=0", "limit"},
                       {"GET /api/jobs?colour=red", "colour"}});
  expect_errors(api, p, 404, "not_found", {"GET /api/jobs/999", "GET /api/jobs/abc", "DELETE /api/jobs/999"});
  expect_errors(api, p, 405, "method_not_allowed", {"PUT /api/jobs"});
  // none of them queued anything
  EXPECT_EQ(api(p, "GET", "/api/jobs").body_json()["total"], 0);
}

// the jobs table as the database holds it (the server is not running)
std::map<std::int64_t, std::pair<std::string, int>> jobs_in_db(const fs::path& dir) {
  auto db = storage::open_db(database_target(dir), /*read_only=*/true);
  storage::Stmt& s = db->statement("t", "SELECT id, status, attempts FROM jobs ORDER BY id");
  storage::Released r(s);
  std::map<std::int64_t, std::pair<std::string, int>> out;
  while (s.step()) out[s.int64(0)] = {s.text(1), int(s.int64(2))};
  return out;
}

TEST(ServeJobs, KilledWhileAJobRunsThenRequeuedAndFinished) {
  TempDir dir;
  const std::string run_id = seed_completed_run(dir.path(), "seeded-300", 300.0);
  std::vector<std::int64_t> ids;
  {
    ServerProcess server(dir.path(), {"--workers", "1", "--admin-key", kKey, "--job-lease", "3"});
    // one worker, a queue of jobs back to back (time domain, delays estimated: a third of a second
    // each in a release build): at almost every moment one of them is running
    for (int i = 0; i < 6; ++i) {
      const HttpResult q = api(server.port(), "POST", "/api/jobs",
                                json({{"run_id", run_id}, {"method", "time"}, {"estimate_delays", true}}).dump());
      ASSERT_EQ(q.status, 201) << q.body;
      ids.push_back(q.body_json()["id"]);
    }
    // the first job done and stored, a later one running
    const json first = api.poll_until(server.port(), "/api/jobs/" + std::to_string(ids[0]), job_ended, 300s);
    ASSERT_EQ(first["status"], "done") << first.dump().substr(0, 300);
    const json running = api.poll_until(server.port(), "/api/jobs?status=running",
                                    [](const json& j) { return j["total"] == 1; }, 300s);
    ASSERT_EQ(running["total"], 1) << running.dump().substr(0, 300);
    server.kill();
  }
  const auto before = jobs_in_db(dir.path());
  ASSERT_EQ(before.size(), ids.size());
  EXPECT_EQ(before.at(ids[0]).first, "done");
  std::vector<std::int64_t> left_running;
  for (const auto& [id, st] : before)
    if (st.first == "running") left_running.push_back(id);
  ASSERT_EQ(left_running.size(), 1u);  // one worker: one job in hand when killed

  // the killed server's attempt is leased for 3 s: the new server's sweeper takes it back after
  ServerProcess server(dir.path(), {"--workers", "2", "--admin-key", kKey, "--job-lease", "3"});
  for (const auto id : ids) {
    const json j = api.poll_until(server.port(), "/api/jobs/" + std::to_string(id), job_ended, 300s);
    EXPECT_EQ(j["status"], "done") << j.dump().substr(0, 500);
    if (id == left_running[0]) {
      EXPECT_EQ(j["attempts"], 2);  // claimed again after its lease ran out
    }
    EXPECT_TRUE(j["result"].is_object());
  }
  EXPECT_NE(server.log().find("jobs whose worker stopped answering were taken back"), std::string::npos)
      << server.log();
  // the run is still there, complete, with its six identifications
  const HttpResult run = api(server.port(), "GET", "/api/runs/" + run_id);
  ASSERT_EQ(run.status, 200);
  const json doc = run.body_json();
  EXPECT_EQ(doc["status"], "completed");
  EXPECT_NEAR(double(doc["samples"]["t"].size()), 3000.0, 1.0);
  EXPECT_EQ(doc["identification"].size(), ids.size());
}

TEST(ServeJobs, TheAdminKeyIsRequiredGeneratedOnceAndKept) {
  TempDir dir;
  const std::string run_id = seed_completed_run(dir.path(), "seeded-20", 20.0);
  std::string key;
  {
    ServerProcess server(dir.path(), {"--workers", "0"});
    const unsigned short p = server.port();
    // generated at the first start, printed once, kept in DIR/admin_key
    std::ifstream in(dir.path() / "admin_key");
    std::getline(in, key);
    ASSERT_GE(key.size(), 16u);
    EXPECT_NE(server.log().find("admin key"), std::string::npos);
    EXPECT_NE(server.log().find(key), std::string::npos);
    EXPECT_EQ(fs::status(dir.path() / "admin_key").permissions() & fs::perms::others_read, fs::perms::none);
    const std::string body = json({{"run_id", run_id}}).dump();
    for (const auto& [m, target] : std::vector<std::pair<std::string, std::string>>{
             {"POST", "/api/jobs"}, {"GET", "/api/jobs"}, {"GET", "/api/jobs/1"}, {"DELETE", "/api/jobs/1"}}) {
      expect_error(http(p, m, target, body), 401, "unauthorized", "");
      expect_error(http(p, m, target, body, {{"Authorization", "Bearer wrong-key-0123456789"}}), 403, "forbidden", "");
      expect_error(http(p, m, target, body, {{"Authorization", "Basic " + key}}), 401, "unauthorized", "");
    }
    EXPECT_EQ(http(p, "GET", "/api/jobs", {}, {{"Authorization", "Bearer " + key}}).status, 200);
    EXPECT_EQ(http(p, "POST", "/api/jobs", body, {{"Authorization", "Bearer " + key}}).status, 201);
    // the runs need it too (a participant's access code or a session's token reach their own)
    expect_error(http(p, "GET", "/api/runs/" + run_id), 401, "unauthorized", "");
    expect_error(http(p, "GET", "/api/runs", {}, {{"Authorization", "Bearer wrong-key-0123456789"}}), 403, "forbidden",
                 "");
    EXPECT_EQ(http(p, "GET", "/api/runs/" + run_id, {}, {{"Authorization", "Bearer " + key}}).status, 200);
  }
  // the next start keeps the key and does not print it again
  ServerProcess server(dir.path(), {"--workers", "0"});
  EXPECT_EQ(server.log().find(key), std::string::npos);
  const HttpResult r = http(server.port(), "GET", "/api/jobs", {}, {{"Authorization", "Bearer " + key}});
  EXPECT_EQ(r.status, 200);
  EXPECT_EQ(r.body_json()["total"], 1);
}

}  // namespace
}  // namespace rovlab::test

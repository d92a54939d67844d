// Integration: several `rovlab serve` processes on one PostgreSQL database (the .postgres
// variant; the SQLite variant skips, as an SQLite file has one server). Each answers every
// REST route for all the data, the session list included; a session lives on the server that
// created it, whose name prefixes its id (a reverse proxy's rule) and whose --public-url starts
// its ws_url, and a DELETE sent to another server is answered 421 other_server; a job
// queued on one is run by another's worker; when one is killed (-9) during live sessions, its
// runs become `interrupted` with their data once its heartbeat is missed, while the other's
// session goes on untouched. And the deployment at once: two servers, two worker processes, a
// 1,000-run batch and live sessions.
#include <gtest/gtest.h>

#include <thread>

#include "../http_expect.hpp"
#include "../live_driver.hpp"
#include "../seed_run.hpp"
#include "../test_pg.hpp"

namespace rovlab::test {
namespace {

const std::string kKey = "test-admin-key-0123456789abcdef";
const AdminApi api{kKey, 120s};

json create_session(unsigned short port) {
  const HttpResult r = http(port, "POST", "/api/sessions", json({{"scenario", "paper_marks_inboard"}}).dump());
  EXPECT_EQ(r.status, 201) << r.body;
  return r.body_json();
}

TEST(ServeServers, TwoServersShareOneDatabaseAndAKilledOnesRunsAreInterrupted) {
  if (!postgres_mode()) GTEST_SKIP() << "servers share a PostgreSQL database (see the .postgres variant)";
  TempDir dir;
  const std::string seeded = seed_completed_run(dir.path(), "seeded-60", 60.0);
  ServerProcess a(dir.path(), {"--instance", "a", "--admin-key", kKey, "--workers", "0", "--checkpoint-interval", "1"});
  ServerProcess b(dir.path(), {"--instance", "b", "--admin-key", kKey, "--workers", "1", "--checkpoint-interval", "1"});
  const json ca = create_session(a.port()), cb = create_session(b.port());
  const std::string ida = ca["id"], idb = cb["id"];
  EXPECT_TRUE(ida.starts_with("a-")) << ida;  // the proxy's rule: /ws/sessions/a-* goes to a
  EXPECT_TRUE(idb.starts_with("b-")) << idb;
  LiveDriver da(a.port(), ca), db(b.port(), cb);
  da.begin();
  db.begin();
  stream_together({&da, &db}, 3.0);
  ASSERT_FALSE(da.frames.empty());
  ASSERT_FALSE(db.frames.empty());

  // either server answers for both runs, and for the job queue
  for (unsigned short p : {a.port(), b.port()}) {
    for (const std::string& id : {ida, idb}) {
      const HttpResult r = api(p, "GET", "/api/runs/" + id);
      ASSERT_EQ(r.status, 200) << r.body;
      EXPECT_EQ(r.body_json()["status"], "running");
    }
    EXPECT_EQ(api(p, "GET", "/api/runs?status=running").body_json()["total"], 2);
  }
  // the session list spans the servers: each lists its own and the other's, with its server
  for (unsigned short p : {a.port(), b.port()}) {
    const json list = http(p, "GET", "/api/sessions").body_json()["sessions"];
    ASSERT_EQ(list.size(), 2u) << list.dump();
    for (const auto& s : list) {
      EXPECT_EQ(s["state"], "running") << s.dump();
      EXPECT_EQ(s["server"], s["id"].get<std::string>().substr(0, 1)) << s.dump();
      EXPECT_FALSE(s.contains("token")) << s.dump();
    }
  }
  const HttpResult remote = http(b.port(), "GET", "/api/sessions/" + ida);
  ASSERT_EQ(remote.status, 200) << remote.body;
  EXPECT_EQ(remote.body_json()["server"], "a");
  EXPECT_EQ(http(a.port(), "GET", "/api/sessions/" + ida).body_json()["server"], "a");  // its own says so too
  EXPECT_EQ(remote.body_json()["scenario_name"], "paper_marks_inboard");
  // a DELETE goes to the server that holds the session
  const HttpResult misdirected = http(b.port(), "DELETE", "/api/sessions/" + ida, {},
                                      {{"Authorization", "Bearer " + ca["token"].get<std::string>()}});
  EXPECT_EQ(misdirected.status, 421) << misdirected.body;
  EXPECT_EQ(misdirected.body_json()["error"]["code"], "other_server") << misdirected.body;
  EXPECT_EQ(http(b.port(), "GET", "/api/sessions/b-0000000000000000").status, 404);

  // queued on a (no workers), run by b's worker
  const HttpResult q = api(a.port(), "POST", "/api/jobs", json({{"run_id", seeded}, {"method", "time"}}).dump());
  ASSERT_EQ(q.status, 201) << q.body;
  const json job = api.poll_until(a.port(), "/api/jobs/" + q.body_json()["id"].dump(), job_ended, 120s);
  EXPECT_EQ(job["status"], "done") << job.dump().substr(0, 300);

  // a dies; b's heartbeat sweep interrupts a's run once a has missed its beats, while b's own
  // session streams on
  a.kill();
  const std::size_t b_frames = db.frames.size();
  std::string status_a;
  const auto until = std::chrono::steady_clock::now() + 40s;
  while (std::chrono::steady_clock::now() < until) {
    stream_together({&db}, 1.0);
    status_a = api(b.port(), "GET", "/api/runs/" + ida).body_json().value("status", "");
    if (status_a == "interrupted") break;
  }
  EXPECT_EQ(status_a, "interrupted") << b.log();
  EXPECT_NE(b.log().find("runs of a server that stopped answering are now interrupted"), std::string::npos)
      << b.log();
  const json run_a = api(b.port(), "GET", "/api/runs/" + ida).body_json();
  EXPECT_GE(run_a["samples"]["t"].size(), 10u);  // its checkpoints are kept
  EXPECT_EQ(api(b.port(), "GET", "/api/runs/" + idb).body_json()["status"], "running");
  EXPECT_GT(db.frames.size(), b_frames + 100);  // b's session went on the whole time
  EXPECT_FALSE(db.end.has_value());
  EXPECT_TRUE(db.errors.empty()) << db.errors.front().dump();
  // and ends normally (a stop: completed with what was simulated)
  db.ws.send({{"type", "stop"}});
  ASSERT_TRUE(db.wait_end(20s));
  EXPECT_EQ((*db.end)["status"], "completed");
  EXPECT_EQ(api(b.port(), "GET", "/api/runs/" + idb).body_json()["status"], "completed");
}

// issue 16's deployment at once: two servers and two worker processes on one PostgreSQL run a
// 1,000-run batch (posted to one server, followed on the other) while people drive live sessions
// on both servers; every combination ends with one run, every job is claimed once, both
// workers share the batch, and the live runs lose no input
TEST(ServeServers, TwoServersAndTwoWorkersRunAThousandRunBatchBesideLiveSessions) {
  if (!postgres_mode()) GTEST_SKIP() << "servers share a PostgreSQL database (see the .postgres variant)";
  TempDir dir;
  ServerProcess a(dir.path(), {"--instance", "a", "--admin-key", kKey, "--workers", "0"});
  ServerProcess b(dir.path(), {"--instance", "b", "--admin-key", kKey, "--workers", "0"});
  WorkerProcess w1(dir.path(), {"--workers", "1", "--name", "w1"});
  WorkerProcess w2(dir.path(), {"--workers", "1", "--name", "w2"});
  std::vector<std::unique_ptr<LiveDriver>> live;
  for (unsigned short p : {a.port(), b.port(), a.port(), b.port()}) {
    live.push_back(std::make_unique<LiveDriver>(p, test::create_session(p, short_scenario(p, "paper_marks_inboard", 600.0))));
    live.back()->begin();
  }
  std::vector<LiveDriver*> drivers;
  for (auto& d : live) drivers.push_back(d.get());
  stream_together(drivers, 1.0);
  // 500 disturbance seeds x 2 cameras of a 20 s run, each identified in the time domain
  const json body = {{"name", "thousand"},
                     {"scenarios", {"paper_marks_inboard"}},
                     {"duration", 20},
                     {"sweep", {{"seed", {{"from", 1}, {"to", 500}}}, {"camera", {"inboard", "external"}}}},
                     {"identify", {{"method", "time"}, {"plant", "linear"}}}};
  const HttpResult posted = api(a.port(), "POST", "/api/batches", body.dump());
  ASSERT_EQ(posted.status, 201) << posted.body;
  const std::string batch = posted.body_json()["id"].dump();
  const auto t0 = std::chrono::steady_clock::now();
  json done;
  while (std::chrono::steady_clock::now() - t0 < 600s) {
    stream_together(drivers, 2.0);
    done = api(b.port(), "GET", "/api/batches/" + batch).body_json();
    if (done.value("status", "") == "done" || done.value("status", "") == "failed") break;
  }
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_EQ(done.value("status", ""), "done") << done.dump().substr(0, 600) << w1.log() << w2.log();
  std::printf("1,000 runs simulated, stored and identified in %.0f s (%.1f runs/s) beside 4 live sessions\n", wall,
              1000.0 / wall);
  EXPECT_EQ(done["counts"]["simulate"]["done"], 1000);
  EXPECT_EQ(done["counts"]["identify"]["done"], 1000);
  // the live sessions: still running on their servers, listed by both; stopped, every input kept
  for (unsigned short p : {a.port(), b.port()}) {
    const json list = http(p, "GET", "/api/sessions").body_json()["sessions"];
    EXPECT_EQ(list.size(), 4u) << list.dump().substr(0, 400);
  }
  for (LiveDriver* d : drivers) {
    EXPECT_FALSE(d->end.has_value());
    EXPECT_TRUE(d->errors.empty()) << d->errors.front().dump();
    d->sync();
    d->ws.send({{"type", "stop"}});
    ASSERT_TRUE(d->wait_end(30s));
    EXPECT_EQ((*d->end)["status"], "completed");
    const std::string id = d->hello["session"];
    const json run = api(a.port(), "GET", "/api/runs/" + id).body_json();
    EXPECT_EQ(run["status"], "completed") << id;
    EXPECT_EQ(std::int64_t(run["inputs"].size()), d->seq) << id << ": an input was lost";
    EXPECT_GT(run["samples"]["t"].size(), 10u * std::size_t(wall)) << id;
  }
  // one run per combination, every job claimed once, by both workers
  const auto db = storage::open_db(database_target(dir.path()), /*read_only=*/true);
  storage::Stmt& runs = db->statement("r", "SELECT count(*), count(DISTINCT id) FROM runs WHERE batch_id = ?1");
  runs.bind(1, std::int64_t(std::stoll(batch)));
  ASSERT_TRUE(runs.step());
  EXPECT_EQ(runs.int64(0), 1000);
  runs.reset();
  storage::Stmt& jobs = db->statement(
      "j", "SELECT count(*), max(attempts), count(DISTINCT split_part(worker, '/', 1)) FROM jobs WHERE batch_id = ?1");
  jobs.bind(1, std::int64_t(std::stoll(batch)));
  ASSERT_TRUE(jobs.step());
  EXPECT_EQ(jobs.int64(0), 2000);
  EXPECT_EQ(jobs.int64(1), 1);
  EXPECT_EQ(jobs.int64(2), 2) << "both worker processes took part";
  jobs.reset();
  EXPECT_EQ(w1.stop(), 0) << w1.log();
  EXPECT_EQ(w2.stop(), 0) << w2.log();
}

TEST(ServeServers, APublicUrlStartsTheWsUrlAndBadNamesAreRefused) {
  TempDir dir;
  ServerProcess s(dir.path(), {"--instance", "lab2", "--public-url", "http://lab.example:8443/b/"});
  const json c = create_session(s.port());
  EXPECT_TRUE(c["id"].get<std::string>().starts_with("lab2-")) << c;
  EXPECT_EQ(c["ws_url"], "http://lab.example:8443/b/ws/sessions/" + c["id"].get<std::string>() + "?token=" +
                             c["token"].get<std::string>());
  s.stop();
  const std::string exe = std::string(ROVLAB_BINARY_DIR) + "/server/rovlab serve --port 0 --data-dir " +
                          dir.path().string();
  for (const std::string& bad : {std::string("--instance A"), std::string("--instance a-b"),
                                 std::string("--instance 01234567890123456"), std::string("--public-url lab.example"),
                                 std::string("--public-url 'http://x/?a=1'"), std::string("--database mysql://x")}) {
    const int rc = std::system((exe + " " + bad + " >/dev/null 2>&1").c_str());
    EXPECT_TRUE(WIFEXITED(rc) && WEXITSTATUS(rc) == 2) << bad << ": " << rc;
  }
}

}  // namespace
}  // namespace rovlab::test

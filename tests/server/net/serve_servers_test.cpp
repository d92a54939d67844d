// Integration: several `rovlab serve` processes on one PostgreSQL database (the .postgres
// variant; the SQLite variant skips, as an SQLite file has one server). Each answers every
// REST route for all the data, the session list included; a session lives on the server that
// created it, whose name prefixes its id (a reverse proxy's rule) and whose --public-url starts
// its ws_url, and a DELETE sent to another server is answered 421 other_server; a job
// queued on one is run by another's worker; when one is killed (-9) during live sessions, its
// runs become `interrupted` with their data once its heartbeat is missed, while the other's
// session goes on untouched.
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

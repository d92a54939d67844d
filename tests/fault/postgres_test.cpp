// Fault: PostgreSQL restarted under load (the .postgres variant; the SQLite one skips). A server
// with two workers and a `rovlab worker` process run a batch and a live session on a private
// PostgreSQL cluster (restarting the shared one would break the tests running beside this one);
// the cluster is stopped the hard way (pg_ctl -m immediate: a crash of PostgreSQL) and started
// again mid-batch. The processes reconnect on their own: the batch ends done, every run that
// was complete before the restart is still whole, the health returns to ok, new sessions are
// taken, and nothing was run twice.
#include <gtest/gtest.h>

#include <cstdio>
#include <thread>

#include "../server/http_expect.hpp"
#include "../server/live_driver.hpp"
#include "../server/test_pg.hpp"

namespace rovlab::test {
namespace {

namespace fs = std::filesystem;
const std::string kKey = "test-admin-key-0123456789abcdef";
const AdminApi api{kKey, 120s};

std::string sh(const std::string& cmd, int& rc) {
  std::string out;
  FILE* p = popen(cmd.c_str(), "r");
  if (!p) {
    rc = -1;
    return out;
  }
  char buf[256];
  while (fgets(buf, sizeof buf, p)) out += buf;
  rc = pclose(p);
  while (!out.empty() && (out.back() == '\n' || out.back() == ' ')) out.pop_back();
  return out;
}

// a cluster of this test's own, stopped and removed at scope end
struct PrivateCluster {
  std::string dir, base;
  std::string script = std::string(ROVLAB_SOURCE_DIR) + "/tests/pg/cluster.sh";
  explicit PrivateCluster(const std::string& d) : dir(d) {
    int rc = 0;
    base = sh(script + " start " + dir, rc);
    if (rc != 0) base.clear();
  }
  ~PrivateCluster() {
    int rc = 0;
    sh(script + " stop " + dir, rc);
  }
  bool restart() {
    int rc = 0;
    sh(script + " restart " + dir, rc);
    return rc == 0;
  }
};

bool batch_over(const json& b) { return b.value("status", "") == "done" || b.value("status", "") == "cancelled"; }

TEST(FaultPostgres, ARestartUnderLoadLosesNothingCompletedAndEveryoneReconnects) {
  if (!postgres_mode()) GTEST_SKIP() << "about a PostgreSQL server (see the .postgres variant)";
  TempDir dir;
  PrivateCluster pg("/tmp/rovlab-pg-restart-" + std::to_string(getpid()));
  ASSERT_FALSE(pg.base.empty()) << "the private cluster did not start";
  const std::string uri = pg.base + "/rovlab";
  storage::open_db(pg.base + "/postgres")->exec("CREATE DATABASE rovlab", "create");
  ServerProcess server(dir.path(), {"--database", uri, "--admin-key", kKey, "--workers", "1", "--worker-sched",
                                    "nice", "--checkpoint-interval", "1", "--idle-timeout", "600"});
  WorkerProcess worker(dir.path(), {"--database", uri, "--workers", "1", "--poll", "0.05"});
  const unsigned short p = server.port();
  const json body = {{"scenarios", {"paper_marks_inboard"}},
                     {"duration", 100},
                     {"sweep", {{"seed", {{"from", 1}, {"to", 24}}}}},
                     {"identify", {{"method", "time"}}}};
  const HttpResult r = api(p, "POST", "/api/batches", body.dump());
  ASSERT_EQ(r.status, 201) << r.body;
  const std::string target = "/api/batches/" + r.body_json()["id"].dump();
  const HttpResult cs = http(p, "POST", "/api/sessions", json({{"scenario", "paper_marks_inboard"}}).dump());
  ASSERT_EQ(cs.status, 201) << cs.body;
  const std::string live_id = cs.body_json()["id"];
  LiveDriver live(p, cs.body_json());
  live.begin();
  // some of the batch done, then the crash of PostgreSQL
  json before;
  for (int i = 0; i < 600; ++i) {
    stream_together({&live}, 0.1);
    before = api(p, "GET", target).body_json();
    if (before["counts"]["identify"]["done"].get<int>() >= 3) break;
  }
  ASSERT_GE(before["counts"]["identify"]["done"].get<int>(), 3) << before.dump().substr(0, 400);
  std::vector<std::string> completed;
  for (const auto& row : before["summary"])
    if (row["status"] == "done" && row["run_id"].is_string()) completed.push_back(row["run_id"]);
  ASSERT_FALSE(completed.empty());
  ASSERT_TRUE(pg.restart());
  stream_together({&live}, 3.0);

  const json after = api.poll_until(p, target, batch_over, 300s);
  EXPECT_EQ(after["status"], "done") << after.dump().substr(0, 800) << "\n" << server.log() << worker.log();
  EXPECT_EQ(after["counts"]["simulate"]["done"], 24);
  EXPECT_EQ(after["counts"]["identify"]["done"], 24);
  for (const std::string& id : completed) {
    const HttpResult run = api(p, "GET", "/api/runs/" + id);
    ASSERT_EQ(run.status, 200) << id;
    EXPECT_EQ(run.body_json()["status"], "completed") << id;
    EXPECT_NEAR(double(run.body_json()["samples"]["t"].size()), 1000.0, 1.0) << id;
  }
  // one run per combination and the live one: a simulation retried after the restart did not
  // store a second run
  EXPECT_EQ(api(p, "GET", "/api/runs?limit=1").body_json()["total"], 25);
  // the health comes back to ok with the next write that succeeds
  const json health = poll_until(p, "", "/api/health",
                                 [](const json& h) { return h["database"]["status"] == "ok"; }, 60s);
  EXPECT_EQ(health["database"]["status"], "ok") << health.dump();
  // the live run: still going, or ended with its data (a checkpoint that could not be stored
  // through the outage ends it failed, PROTOCOL.md "Storage errors")
  const json run = api(p, "GET", "/api/runs/" + live_id).body_json();
  const std::string st = run.value("status", "");
  std::printf("restart: the live run is %s with %zu samples; the batch done, %d completed runs checked\n",
              st.c_str(), run["samples"]["t"].size(), int(completed.size()));
  EXPECT_TRUE(st == "running" || st == "failed" || st == "completed") << st;
  EXPECT_FALSE(run["samples"]["t"].empty());
  // and new sessions are taken
  const HttpResult again = http(p, "POST", "/api/sessions", json({{"scenario", "paper_marks_inboard"}}).dump());
  EXPECT_EQ(again.status, 201) << again.body;
  EXPECT_EQ(worker.stop(), 0) << worker.log();
}

}  // namespace
}  // namespace rovlab::test

// Integration: `rovlab worker` processes beside a server that runs no workers of its own, on the
// same database (SQLite here; PostgreSQL in the .postgres variant). Two worker processes run a
// batch to the end, each job claimed once; a worker killed (-9) in the middle of an
// identification loses nothing: its lease runs out, the server's sweeper queues the job again
// and another worker finishes it, once; a worker stopped by SIGTERM gives its attempt back
// (queued, uncounted) once its drain is over, and exits 0; a worker killed in the middle of a
// simulation leaves one run per combination (the retry stores it again, once).
#include <gtest/gtest.h>

#include <fstream>
#include <map>
#include <set>
#include <thread>

#include "../http_expect.hpp"
#include "../seed_run.hpp"
#include "../test_pg.hpp"
#include "rovlab/storage/storage.hpp"

namespace rovlab::test {
namespace {

namespace fs = std::filesystem;

const std::string kKey = "test-admin-key-0123456789abcdef";
const AdminApi api{kKey, 120s};

bool batch_over(const json& b) { return b.value("status", "") == "done" || b.value("status", "") == "cancelled"; }

// worker column -> jobs, read straight from the database
std::map<std::string, int> jobs_by_worker(const fs::path& dir) {
  auto db = storage::open_db(database_target(dir), /*read_only=*/true);
  storage::Stmt& s = db->statement("w", "SELECT coalesce(worker, ''), count(*) FROM jobs GROUP BY worker");
  std::map<std::string, int> out;
  for (const auto& [w, n] : storage::read_rows(s, [](const storage::Stmt& r) {
         return std::pair<std::string, int>(r.text(0), int(r.int64(1)));
       }))
    out[w] = n;
  return out;
}

// a job slow enough to be caught running: both domains, the nonlinear plant, delays estimated
std::int64_t queue_slow_job(unsigned short port, const std::string& run_id) {
  const HttpResult q = api(port, "POST", "/api/jobs",
                           json({{"run_id", run_id}, {"method", "both"}, {"plant", "nonlinear"},
                                 {"estimate_delays", true}})
                               .dump());
  EXPECT_EQ(q.status, 201) << q.body;
  return q.body_json()["id"].get<std::int64_t>();
}

TEST(ServeWorkers, TwoWorkerProcessesRunABatchEachJobOnceAndStopCleanly) {
  TempDir dir;
  ServerProcess server(dir.path(), {"--workers", "0", "--admin-key", kKey});
  WorkerProcess a(dir.path(), {"--workers", "1", "--name", "wA", "--poll", "0.05"});
  WorkerProcess b(dir.path(), {"--workers", "2", "--name", "wB", "--poll", "0.05"});
  const json body = {{"scenarios", {"paper_marks_inboard"}},
                     {"duration", 40},
                     {"sweep", {{"K_P", {{"from", 0.8}, {"to", 1.7}, {"steps", 4}}}, {"camera", {"inboard", "external"}}}},
                     {"identify", {{"method", "time"}}}};
  const HttpResult r = api(server.port(), "POST", "/api/batches", body.dump());
  ASSERT_EQ(r.status, 201) << r.body;
  const json done = api.poll_until(server.port(), "/api/batches/" + r.body_json()["id"].dump(), batch_over, 240s);
  ASSERT_EQ(done["status"], "done") << done.dump().substr(0, 600) << "\n" << a.log() << b.log();
  EXPECT_EQ(done["counts"]["simulate"]["done"], 8);
  EXPECT_EQ(done["counts"]["identify"]["done"], 8);
  // every job claimed once (no second attempt), and only by the worker processes
  const json listed = api(server.port(), "GET", "/api/jobs?limit=100").body_json();
  ASSERT_EQ(listed["total"], 16);
  for (const auto& j : listed["jobs"]) EXPECT_EQ(j["attempts"], 1) << j.dump();
  int total = 0;
  for (const auto& [w, n] : jobs_by_worker(dir.path())) {
    EXPECT_TRUE(w.starts_with("wA/") || w.starts_with("wB/")) << w;
    std::printf("worker %s ran %d jobs\n", w.c_str(), n);
    total += n;
  }
  EXPECT_EQ(total, 16);
  // the batch's runs are stored whole, as with the server's own workers
  for (const auto& row : done["summary"]) {
    const HttpResult run = api(server.port(), "GET", "/api/runs/" + row["run_id"].get<std::string>());
    ASSERT_EQ(run.status, 200);
    EXPECT_NEAR(double(run.body_json()["samples"]["t"].size()), 400.0, 1.0);
  }
  EXPECT_EQ(a.stop(), 0) << a.log();
  EXPECT_EQ(b.stop(), 0) << b.log();
  EXPECT_NE(a.log().find("rovlab worker: stopped"), std::string::npos) << a.log();
}

TEST(ServeWorkers, AWorkerKilledInAFitLosesNothingAndTheJobEndsOnce) {
  TempDir dir;
  const std::string run_id = seed_completed_run(dir.path(), "seeded-300", 300.0);
  // the server's sweeper takes the killed worker's attempt back 1.5 s after its last renewal
  ServerProcess server(dir.path(), {"--workers", "0", "--admin-key", kKey, "--job-lease", "1.5"});
  std::int64_t id = 0;
  {
    WorkerProcess doomed(dir.path(), {"--workers", "1", "--job-lease", "1.5", "--poll", "0.05", "--name", "doomed"});
    id = queue_slow_job(server.port(), run_id);
    const json running = api.poll_until(server.port(), "/api/jobs/" + std::to_string(id),
                                        [](const json& j) { return j["status"] != "queued"; }, 60s);
    ASSERT_EQ(running["status"], "running") << running.dump().substr(0, 300);
    std::this_thread::sleep_for(300ms);  // inside the fit
    doomed.kill();
  }
  EXPECT_EQ(api(server.port(), "GET", "/api/jobs/" + std::to_string(id)).body_json()["status"], "running");
  WorkerProcess rescuer(dir.path(), {"--workers", "1", "--poll", "0.05", "--name", "rescuer"});
  const json j = api.poll_until(server.port(), "/api/jobs/" + std::to_string(id), job_ended, 240s);
  EXPECT_EQ(j["status"], "done") << j.dump().substr(0, 500) << server.log() << rescuer.log();
  EXPECT_EQ(j["attempts"], 2);  // the killed one's and the rescuer's
  EXPECT_TRUE(j["result"].is_object());
  EXPECT_TRUE(j["error"].is_null());
  EXPECT_NE(server.log().find("jobs whose worker stopped answering were taken back"), std::string::npos)
      << server.log();
  // one job, one result: nothing was queued twice
  EXPECT_EQ(api(server.port(), "GET", "/api/jobs?run_id=" + run_id).body_json()["total"], 1);
  const auto by = jobs_by_worker(dir.path());
  EXPECT_EQ(by.size(), 1u);
  EXPECT_TRUE(by.begin()->first.starts_with("rescuer/")) << by.begin()->first;
}

// the runs a batch stored, read straight from the database
int batch_runs_in_db(const fs::path& dir, std::int64_t batch) {
  auto db = storage::open_db(database_target(dir), /*read_only=*/true);
  storage::Stmt& s = db->statement("n", "SELECT count(*) FROM runs WHERE batch_id = ?1");
  s.bind(1, batch);
  return s.step() ? int(s.int64(0)) : -1;
}

TEST(ServeWorkers, AWorkerKilledInASimulationLeavesOneRunPerCombination) {
  TempDir dir;
  ServerProcess server(dir.path(), {"--workers", "0", "--admin-key", kKey, "--job-lease", "1.5"});
  // 20-minute runs: about a hundred ms of simulation each, progress reported every 20 s simulated
  const json body = {{"scenarios", {"paper_random_inboard"}},
                     {"duration", 1200},
                     {"sweep", {{"K_P", {{"from", 0.8}, {"to", 1.8}, {"steps", 4}}}}},
                     {"identify", false}};
  std::int64_t batch = 0, killed = 0;
  double progress_at_kill = -1;
  {
    WorkerProcess doomed(dir.path(), {"--workers", "1", "--job-lease", "1.5", "--poll", "0.05", "--name", "doomed"});
    const HttpResult r = api(server.port(), "POST", "/api/batches", body.dump());
    ASSERT_EQ(r.status, 201) << r.body;
    batch = r.body_json()["id"].get<std::int64_t>();
    // killed while a simulation is under way (after its first report, before it stores)
    const auto until = std::chrono::steady_clock::now() + 60s;
    while (std::chrono::steady_clock::now() < until && killed == 0) {
      const json l = api(server.port(), "GET", "/api/jobs?status=running").body_json();
      for (const auto& j : l.value("jobs", json::array()))
        if (j.value("kind", "") == "simulate" && j.value("progress", 0.0) > 0.0 && j.value("progress", 1.0) < 0.9) {
          doomed.kill();
          killed = j["id"].get<std::int64_t>();
          progress_at_kill = j["progress"].get<double>();
          break;
        }
    }
    ASSERT_NE(killed, 0) << "no simulation was seen under way\n" << doomed.log();
  }
  std::printf("killed the worker in job %lld at progress %.2f (the last it reported)\n",
              static_cast<long long>(killed), progress_at_kill);
  WorkerProcess rescuer(dir.path(), {"--workers", "1", "--poll", "0.05", "--name", "rescuer"});
  const json done = api.poll_until(server.port(), "/api/batches/" + std::to_string(batch), batch_over, 240s);
  ASSERT_EQ(done["status"], "done") << done.dump().substr(0, 600) << "\n" << rescuer.log();
  EXPECT_EQ(done["counts"]["simulate"]["done"], 4);
  // the killed job was tried twice, every other once; each combination has one run, stored whole
  const json listed = api(server.port(), "GET", "/api/jobs?batch=" + std::to_string(batch)).body_json();
  ASSERT_EQ(listed["total"], 4) << listed.dump().substr(0, 400);
  for (const auto& j : listed["jobs"])
    EXPECT_EQ(j["attempts"], j["id"] == killed ? 2 : 1) << j.dump().substr(0, 300);
  std::set<std::string> runs;
  for (const auto& row : done["summary"]) {
    const std::string id = row["run_id"].get<std::string>();
    runs.insert(id);
    const HttpResult run = api(server.port(), "GET", "/api/runs/" + id);
    ASSERT_EQ(run.status, 200) << id;
    EXPECT_EQ(run.body_json()["status"], "completed") << id;
    EXPECT_NEAR(double(run.body_json()["samples"]["t"].size()), 12000.0, 1.0) << id;
  }
  EXPECT_EQ(runs.size(), 4u);
  EXPECT_EQ(batch_runs_in_db(dir.path(), batch), 4);
}

TEST(ServeWorkers, SigtermGivesTheAttemptBackAfterTheDrainAndExitsZero) {
  TempDir dir;
  const std::string run_id = seed_completed_run(dir.path(), "seeded-300", 300.0);
  ServerProcess server(dir.path(), {"--workers", "0", "--admin-key", kKey});
  WorkerProcess w(dir.path(), {"--workers", "1", "--drain", "0.1", "--poll", "0.05", "--name", "leaving"});
  const std::int64_t id = queue_slow_job(server.port(), run_id);
  const json running = api.poll_until(server.port(), "/api/jobs/" + std::to_string(id),
                                      [](const json& j) { return j["status"] != "queued"; }, 60s);
  ASSERT_EQ(running["status"], "running") << running.dump().substr(0, 300);
  EXPECT_EQ(w.stop(30s), 0) << w.log();
  const std::string log = w.log();
  // it finished within the drain (a fast machine) or gave the attempt back
  const json after = api(server.port(), "GET", "/api/jobs/" + std::to_string(id)).body_json();
  if (after["status"] == "done") {
    GTEST_SKIP() << "the job ended within the 0.1 s drain";
  }
  EXPECT_NE(log.find("given back (shutting down)"), std::string::npos) << log;
  EXPECT_EQ(after["status"], "queued") << after.dump().substr(0, 300);
  EXPECT_EQ(after["attempts"], 0);  // the attempt given back is not counted
  WorkerProcess next(dir.path(), {"--workers", "1", "--poll", "0.05"});
  const json j = api.poll_until(server.port(), "/api/jobs/" + std::to_string(id), job_ended, 240s);
  EXPECT_EQ(j["status"], "done") << j.dump().substr(0, 300);
  EXPECT_EQ(j["attempts"], 1);
}

// on PostgreSQL a worker process that polls once a minute starts a job queued through a server
// at once: the queue's trigger NOTIFYs, its listening connection hears it (and hears it again
// after PostgreSQL dropped that connection)
TEST(ServeWorkers, AJobQueuedOnAServerWakesAnIdleWorkerProcess) {
  if (!postgres_mode()) GTEST_SKIP() << "NOTIFY wake-ups are PostgreSQL's (see the .postgres variant)";
  TempDir dir;
  const std::string run_id = seed_completed_run(dir.path(), "seeded-60", 60.0);
  ServerProcess server(dir.path(), {"--workers", "0", "--admin-key", kKey});
  WorkerProcess w(dir.path(), {"--workers", "1", "--poll", "60", "--name", "sleepy"});
  // its first look at the queue (at start) is over, and it listens
  std::this_thread::sleep_for(1500ms);
  const auto queue_and_time = [&] {
    const HttpResult q = api(server.port(), "POST", "/api/jobs",
                             json({{"run_id", run_id}, {"method", "time"}, {"plant", "linear"}}).dump());
    EXPECT_EQ(q.status, 201) << q.body;
    const auto t0 = std::chrono::steady_clock::now();
    const json j = api.poll_until(server.port(), "/api/jobs/" + std::to_string(q.body_json()["id"].get<std::int64_t>()),
                                  [](const json& d) { return d["status"] != "queued"; }, 30s);
    const double waited = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    EXPECT_NE(j["status"], "queued") << "not claimed within 30 s (the worker polls every 60 s)\n" << w.log();
    return waited;
  };
  const double first = queue_and_time();
  std::printf("claimed %.2f s after it was queued (the worker polls every 60 s)\n", first);
  EXPECT_LT(first, 20.0);
  // PostgreSQL ends the listening connection (as a restart would): made again, it hears the next
  {
    auto db = storage::open_db(database_target(dir.path()));
    storage::Stmt& k = db->statement(
        "k", "SELECT count(pg_terminate_backend(pid)) FROM pg_stat_activity WHERE query LIKE 'LISTEN%'");
    ASSERT_TRUE(k.step());
    EXPECT_GE(k.int64(0), 1);
    k.reset();
  }
  std::this_thread::sleep_for(2500ms);  // it notices, and connects again within a second or two
  const double second = queue_and_time();
  std::printf("after the connection was ended: claimed %.2f s after it was queued\n", second);
  EXPECT_LT(second, 20.0);
}

TEST(ServeWorkers, BadWorkerCommandLinesAreUsageErrors) {
  TempDir dir;
  const std::string exe = std::string(ROVLAB_BINARY_DIR) + "/server/rovlab";
  for (const std::string& args : {std::string("worker"), std::string("worker --database mysql://x"),
                                  std::string("worker --database sqlite:/tmp/x.db --workers 0"),
                                  std::string("worker --database sqlite:/tmp/x.db --colour red")}) {
    const int rc = std::system((exe + " " + args + " >/dev/null 2>&1").c_str());
    EXPECT_TRUE(WIFEXITED(rc) && WEXITSTATUS(rc) == 2) << args << ": " << rc;
  }
  // an unreachable database: exit 1, the password left out of the message
  const std::string out = (dir.path() / "err.txt").string();
  const int rc = std::system(
      (exe + " worker --database 'postgresql://u:s3cret@127.0.0.1:1/x?connect_timeout=2' 2>" + out).c_str());
  EXPECT_TRUE(WIFEXITED(rc) && WEXITSTATUS(rc) == 1) << rc;
  std::ifstream in(out);
  const std::string said((std::istreambuf_iterator<char>(in)), {});
  EXPECT_NE(said.find("cannot connect"), std::string::npos) << said;
  EXPECT_EQ(said.find("s3cret"), std::string::npos) << said;
}

}  // namespace
}  // namespace rovlab::test

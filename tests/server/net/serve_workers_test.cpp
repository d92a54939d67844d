// Integration: `rovlab worker` processes beside a server that runs no workers of its own, on the
// same database (SQLite here; PostgreSQL in the .postgres variant). Two worker processes run a
// batch to the end, each job claimed once; a worker killed (-9) in the middle of an
// identification loses nothing: its lease runs out, the server's sweeper queues the job again
// and another worker finishes it, once; a worker stopped by SIGTERM gives its attempt back
// (queued, uncounted) once its drain is over, and exits 0.
#include <gtest/gtest.h>

#include <fstream>
#include <map>
#include <thread>

#include "../http_expect.hpp"
#include "../seed_run.hpp"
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

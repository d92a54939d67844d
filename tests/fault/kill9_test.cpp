// Fault test: kill -9 the real `rovlab serve` under load (live sessions driven over WebSocket,
// identification jobs queued and one running), restart it on the same database and count what
// was lost. The goal (issue 5, issue 7): no completed run and no job lost; each live run is
// `interrupted` with its samples and inputs up to its last checkpoint, so it loses at most one
// checkpoint interval; the job that was running is queued again and finishes.
#include <gtest/gtest.h>

#include <cstdio>
#include <functional>
#include <map>
#include <thread>

#include "../server/live_driver.hpp"
#include "../server/http_expect.hpp"
#include "fault_util.hpp"

namespace rovlab::test {
namespace {

const std::string kKey = "fault-admin-key-0123456789abcdef";
constexpr double kCheckpoint = 1.0;  // [s] of simulated time, --checkpoint-interval

const AdminApi api{kKey};

struct LiveAtKill {
  std::string id;
  double t_start = 0;       // [Unix ms] of t_sim = 0, as the client last learnt it
  double last_frame_t = 0;  // t_sim of the last frame the client received [s]
  std::int64_t inputs_sent = 0;
};

TEST(FaultKill9, UnderLoadNothingCompletedIsLostAndLiveRunsLoseAtMostOneCheckpoint) {
  TempDir dir;
  seed_completed_run(dir.path(), "seeded-300", 300.0);
  // a short job lease: the restarted server takes the killed one's attempt back 3 s after its last renewal
  const std::vector<std::string> args = {"--workers", "1", "--admin-key", kKey, "--checkpoint-interval",
                                         std::to_string(kCheckpoint), "--idle-timeout", "600", "--job-lease", "3"};
  std::string completed_id;
  std::map<std::string, std::size_t> completed;  // run id -> samples, read before the kill
  std::vector<std::int64_t> jobs;
  std::vector<LiveAtKill> live;
  double kill_ms = 0;
  {
    ServerProcess server(dir.path(), args);
    const auto port = server.port();
    // a live run that completes before the kill (its two automatic jobs are queued with it)
    {
      LiveDriver d(port, create_session(port, short_scenario(port, "paper_marks_inboard", 2.0)));
      d.begin();
      stream_together({&d}, 6.0);
      ASSERT_TRUE(d.wait_end(10s));
      ASSERT_EQ((*d.end)["status"], "completed");
      completed_id = (*d.end)["run_id"];
    }
    for (const std::string& id : std::vector<std::string>{"seeded-300", completed_id}) {
      const HttpResult r = api(port, "GET", "/api/runs/" + id);
      ASSERT_EQ(r.status, 200);
      completed[id] = r.body_json()["samples"]["t"].size();
      ASSERT_GT(completed[id], 0u);
    }
    // the load: four live sessions streaming input at 30 Hz, long enough not to end
    std::vector<std::unique_ptr<LiveDriver>> drivers;
    for (int i = 0; i < 4; ++i) {
      drivers.push_back(std::make_unique<LiveDriver>(
          port, create_session(port, short_scenario(port, "paper_marks_inboard", 120.0))));
      drivers.back()->begin();
    }
    std::vector<LiveDriver*> raw;
    for (auto& d : drivers) raw.push_back(d.get());
    stream_together(raw, 4.0);
    // jobs on the seeded run: with one worker, one of them is in hand from now until the queue
    // is empty (the kill comes as soon as one is seen running)
    for (int i = 0; i < 6; ++i) {
      const HttpResult q = api(port, "POST", "/api/jobs",
                               json({{"run_id", "seeded-300"}, {"method", "time"}, {"plant", "linear"}}).dump());
      ASSERT_EQ(q.status, 201) << q.body;
      jobs.push_back(q.body_json()["id"]);
    }
    const json running = api.poll_until(port, "/api/jobs?status=running",
                                    [](const json& l) { return l.value("total", 0) > 0; }, 60s);
    ASSERT_GT(running.value("total", 0), 0) << running.dump().substr(0, 300);
    for (auto& d : drivers) {
      d->drain();
      ASSERT_FALSE(d->frames.empty());
      ASSERT_FALSE(d->end.has_value());
      live.push_back({d->hello["session"], d->t_start, d->frames.back()["t_sim"].get<double>(), d->seq});
    }
    kill_ms = now_ms();
    server.kill();
  }

  // what the crash left in the database: the job in hand still `running`, nothing else lost
  const auto left = jobs_in_db(dir.path());
  std::vector<std::int64_t> left_running;
  for (const auto& [id, st] : left)
    if (st.first == "running") left_running.push_back(id);
  EXPECT_EQ(left.size(), jobs.size() + 2);  // ours and the completed live run's two automatic ones
  ASSERT_EQ(left_running.size(), 1u);       // one worker: one job in hand

  ServerProcess server(dir.path(), args);
  const auto port = server.port();
  EXPECT_NE(server.log().find("runs left running are now interrupted"), std::string::npos) << server.log();
  // the completed runs: whole
  for (const auto& [id, samples] : completed) {
    const HttpResult r = api(port, "GET", "/api/runs/" + id);
    ASSERT_EQ(r.status, 200) << id;
    const json doc = r.body_json();
    EXPECT_EQ(doc["status"], "completed") << id;
    EXPECT_NEAR(double(doc["samples"]["t"].size()), double(samples), 1.0) << id;
  }
  // the live runs: interrupted, with their data up to the last checkpoint
  double worst = 0;
  for (const LiveAtKill& l : live) {
    const HttpResult r = api(port, "GET", "/api/runs/" + l.id);
    ASSERT_EQ(r.status, 200) << l.id;
    const json doc = r.body_json();
    EXPECT_EQ(doc["status"], "interrupted") << l.id;
    const auto& t = doc["samples"]["t"];
    ASSERT_FALSE(t.empty()) << l.id;
    const double stored = t.back().get<double>();
    const double at_kill = (kill_ms - l.t_start) / 1000.0;  // simulated time when killed
    const double lost = at_kill - stored;
    const std::size_t inputs = doc["inputs"].size();
    std::printf("kill -9: run %s: simulated %.2f s at the kill, %.2f s stored (%zu samples), lost %.2f s; "
                "inputs sent %lld, stored %zu, lost %lld\n",
                l.id.c_str(), at_kill, stored, t.size(), lost, static_cast<long long>(l.inputs_sent), inputs,
                static_cast<long long>(l.inputs_sent) - static_cast<long long>(inputs));
    worst = std::max(worst, lost);
    // at most one checkpoint interval behind what the client had already seen simulated
    // (its last frame, a video delay old), plus the storage writer's commit in flight
    EXPECT_GE(stored, l.last_frame_t - kCheckpoint - 0.5) << l.id;
    EXPECT_GE(stored, kCheckpoint) << l.id;
    // every stored input precedes the stored samples' end (a checkpoint writes both)
    EXPECT_LE(inputs, std::size_t(l.inputs_sent));
    EXPECT_GT(inputs, 0u);
  }
  std::printf("kill -9: worst loss %.2f s of simulated time (checkpoint interval %.1f s)\n", worst, kCheckpoint);
  // the jobs: every one ends done; the one running at the kill is claimed a second time
  for (const auto id : jobs) {
    const json j = api.poll_until(port, "/api/jobs/" + std::to_string(id), job_ended, 240s);
    EXPECT_EQ(j["status"], "done") << j.dump().substr(0, 400);
  }
  const json requeued = api.poll_until(port, "/api/jobs/" + std::to_string(left_running[0]), job_ended, 240s);
  EXPECT_TRUE(job_ended(requeued)) << requeued.dump().substr(0, 400);
  EXPECT_EQ(requeued["attempts"], left.at(left_running[0]).second + 1) << requeued.dump().substr(0, 400);
  // the completed live run's automatic jobs are still there, and end
  const HttpResult listed = api(port, "GET", "/api/jobs?run_id=" + completed_id);
  ASSERT_EQ(listed.status, 200);
  EXPECT_EQ(listed.body_json()["total"], 2) << listed.body;
  for (const auto& j : listed.body_json()["jobs"]) {
    const json e = api.poll_until(port, "/api/jobs/" + std::to_string(j["id"].get<std::int64_t>()), job_ended, 120s);
    EXPECT_TRUE(job_ended(e)) << e.dump().substr(0, 300);
  }
}

}  // namespace
}  // namespace rovlab::test

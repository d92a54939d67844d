// Fault tests of issue 11, clients: a dropped connection rejoins its running session within the
// reconnect grace (one run, the gap recorded), or the run ends aborted after it; a client that
// stops reading and sending (frozen) is dropped within the stall limit and the stretch after its
// last message is recorded as a gap, not as driven.
#include <gtest/gtest.h>

#include <optional>
#include <thread>

#include "../server/live_driver.hpp"
#include "fault_util.hpp"

namespace rovlab::test {
namespace {

const std::string kKey = "fault-admin-key-0123456789abcdef";
const std::vector<std::pair<std::string, std::string>> kAdmin = {{"Authorization", "Bearer " + kKey}};

json run_doc(unsigned short port, const std::string& id) {
  // the session's run, once stored (the end is written before the session leaves the registry)
  for (int i = 0; i < 100; ++i) {
    const HttpResult r = http(port, "GET", "/api/runs/" + id, {}, kAdmin);
    if (r.status == 200 && r.body_json()["status"] != "running") return r.body_json();
    std::this_thread::sleep_for(100ms);
  }
  return http(port, "GET", "/api/runs/" + id, {}, kAdmin).body_json();
}

// each test: a server (the admin key, no job workers, then the test's flags) and one session of
// a 60 s marks scenario on it, driven for a while by a client that then misbehaves
class FaultClients : public ::testing::Test {
 protected:
  void start(std::vector<std::string> flags) {
    flags.insert(flags.begin(), {"--admin-key", kKey, "--workers", "0"});
    server.emplace(dir.path(), flags);
    p = server->port();
    created = create_session(p, short_scenario(p, "paper_marks_inboard", 60));
    id = created["id"];
  }
  // hello and start, then inputs at 30 Hz for `seconds`
  static void drive(LiveDriver& d, double seconds) {
    d.begin();
    stream_together({&d}, seconds);
  }

  TempDir dir;
  std::optional<ServerProcess> server;
  unsigned short p = 0;
  json created;
  std::string id;
};

TEST_F(FaultClients, AClientThatDropsReconnectsWithinTheGraceOneRunTheGapRecorded) {
  start({"--reconnect-grace", "3"});
  std::int64_t last_seq = 0;
  {
    LiveDriver d(p, created);
    drive(d, 1.5);
    d.sync();
    last_seq = d.seq - 1;
    d.ws.drop();  // the network goes away
  }
  std::this_thread::sleep_for(1s);
  // meanwhile the session is still running
  EXPECT_EQ(http(p, "GET", "/api/sessions/" + id).body_json()["state"], "running");
  LiveDriver again(p, created);
  ASSERT_EQ(again.ws.upgrade_status(), 101) << again.ws.refusal_body();
  const auto hello = again.ws.next_of_type("hello");
  ASSERT_TRUE(hello);
  EXPECT_EQ((*hello)["state"], "running");
  EXPECT_EQ((*hello)["last_seq"], last_seq);
  again.seq = last_seq + 1;  // seq goes on rising across the reconnect
  stream_together({&again}, 1.0);
  again.sync();
  EXPECT_TRUE(again.errors.empty()) << again.errors.front().dump();
  again.ws.send({{"type", "stop"}});
  ASSERT_TRUE(again.wait_end(10s));
  EXPECT_EQ((*again.end)["status"], "completed");
  EXPECT_EQ((*again.end)["run_id"], id);

  const json doc = run_doc(p, id);
  EXPECT_EQ(doc["status"], "completed");
  const json runs = http(p, "GET", "/api/runs", {}, kAdmin).body_json();
  EXPECT_EQ(runs["total"], 1);  // one session, one run
  ASSERT_TRUE(doc["live"]["gaps"].is_array()) << doc["live"].dump();
  ASSERT_EQ(doc["live"]["gaps"].size(), 1u) << doc["live"].dump();
  const json gap = doc["live"]["gaps"][0];
  EXPECT_EQ(gap["reason"], "disconnected");
  const double t0 = gap["t_start"], t1 = gap["t_end"];
  EXPECT_GT(t1 - t0, 0.7) << gap.dump();  // about the second without a connection
  EXPECT_LT(t1 - t0, 3.0) << gap.dump();
  // the stick held at zero in the gap: the samples inside it have no deflection
  int inside = 0;
  const json& smp = doc["samples"];
  for (std::size_t i = 0; i < smp["t"].size(); ++i) {
    const double t = smp["t"][i];
    if (t > t0 + 0.25 && t < t1 - 0.05) {
      ++inside;
      for (const char* c : {"delta_x_deg", "delta_y_deg", "delta_psi_deg"})
        EXPECT_EQ(smp[c][i].get<double>(), 0.0) << c << " at t = " << t;
    }
  }
  EXPECT_GE(inside, 5);
  // every input of both connections is recorded, in one increasing sequence
  EXPECT_EQ(doc["inputs"].size(), std::size_t(again.seq));
  std::printf("reconnect: gap %.2f s .. %.2f s, %d samples at zero stick, %zu inputs\n", t0, t1, inside,
              doc["inputs"].size());
}

TEST_F(FaultClients, AfterTheGraceTheRunIsAbortedAndTheSessionGone) {
  start({"--reconnect-grace", "1"});
  {
    LiveDriver d(p, created);
    drive(d, 1.0);
    d.ws.drop();
  }
  std::this_thread::sleep_for(2500ms);
  EXPECT_EQ(http(p, "GET", "/api/sessions/" + id).status, 404);
  WsClient late(p, created["ws_url"].get<std::string>());
  EXPECT_EQ(late.upgrade_status(), 404);
  const json doc = run_doc(p, id);
  EXPECT_EQ(doc["status"], "aborted");
  ASSERT_EQ(doc["live"]["gaps"].size(), 1u);
  EXPECT_TRUE(doc["live"]["gaps"][0]["t_end"].is_null());
  // the run ends about a grace after the loss
  const double after = doc["duration"].get<double>() - doc["live"]["gaps"][0]["t_start"].get<double>();
  EXPECT_GT(after, 0.8);
  EXPECT_LT(after, 2.0);
}

TEST_F(FaultClients, AFrozenClientIsDroppedWithinTheStallLimitAndItsSilenceIsAGap) {
  start({"--stall-timeout", "1", "--reconnect-grace", "0", "--idle-timeout", "120"});
  // after 1.5 s of driving and acking, no reading nor sending at all (a stopped process)
  LiveDriver d(p, created);
  drive(d, 1.5);
  const auto frozen = std::chrono::steady_clock::now();
  // frozen: nothing read, nothing sent; the session must end by itself
  json doc;
  for (int i = 0; i < 60; ++i) {
    std::this_thread::sleep_for(100ms);
    if (http(p, "GET", "/api/sessions/" + id).status == 404) break;
  }
  const double ended_after = std::chrono::duration<double>(std::chrono::steady_clock::now() - frozen).count();
  EXPECT_LT(ended_after, 3.0) << "a frozen client kept its session for " << ended_after << " s";
  doc = run_doc(p, id);
  EXPECT_EQ(doc["status"], "aborted");
  ASSERT_EQ(doc["live"]["gaps"].size(), 1u) << doc["live"].dump();
  const json gap = doc["live"]["gaps"][0];
  EXPECT_EQ(gap["reason"], "stalled");
  // the gap starts at the last message the client sent: what came after is not driven
  const double driven = gap["t_start"];
  EXPECT_GT(driven, 1.0);
  EXPECT_LT(driven, 2.0);
  EXPECT_LT(doc["duration"].get<double>() - driven, 1.8);
  std::printf("frozen client: session ended %.2f s after the freeze; gap from t = %.2f s, run %.2f s\n",
              ended_after, driven, doc["duration"].get<double>());
}

}  // namespace
}  // namespace rovlab::test

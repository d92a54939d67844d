// Integration: the real `rovlab serve` on 127.0.0.1, driven over HTTP and WebSocket. A live run
// from start to end with two sessions at once; abort; stop; restart and crash keep the runs.
#include <gtest/gtest.h>

#include <algorithm>
#include <deque>
#include <thread>

#include "../live_driver.hpp"
#include "../test_client.hpp"

namespace rovlab::test {
namespace {

// the runs need the admin key (PROTOCOL.md, "Authorisation")
const std::string kKey = "test-admin-key-0123456789";
const std::vector<std::pair<std::string, std::string>> kAdmin = {{"Authorization", "Bearer " + kKey}};

// delay of each frame after it was simulated on the schedule [ms]
std::vector<double> frame_delays(const LiveDriver& d) {
  std::vector<double> out;
  for (std::size_t i = 0; i < d.frames.size(); ++i) {
    const json& f = d.frames[i];
    out.push_back(f["t_server"].get<double>() - (d.frame_t_start[i] + f["t_sim"].get<double>() * 1000.0));
  }
  return out;
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0 : v[v.size() / 2];
}

// the frames of a session: in order, none missing, never early, the median delay T_d within one
// frame period
void check_frames(const LiveDriver& d, double duration) {
  const double T_d = d.hello["scenario"]["video_delay"].get<double>() * 1000.0;
  const double rate = d.hello["scenario"]["frame_rate"].get<double>();
  const std::size_t expected = std::size_t(std::llround(duration * rate)) + 1;  // k = 0 .. duration*rate
  ASSERT_EQ(d.frames.size(), expected);
  for (std::size_t i = 0; i < d.frames.size(); ++i) {
    ASSERT_EQ(d.frames[i]["k"].get<std::int64_t>(), std::int64_t(i)) << "frames out of order or missing";
    EXPECT_NEAR(d.frames[i]["t_sim"].get<double>(), double(i) / rate, 1e-3);
  }
  const auto delays = frame_delays(d);
  if (d.t_start_changes == 0) {
    // the server never sends a frame before its time. 0.1 ms of slack: the schedule runs on the
    // steady clock while t_server and t_start are wall-clock stamps rounded to microseconds, and
    // the two clocks drift apart by some microseconds over a run (seen: 13 us on a loaded VM). A
    // real early frame is early by a tick or more (>= 3.3 ms).
    for (std::size_t i = 0; i < delays.size(); ++i) EXPECT_GE(delays[i], T_d - 0.1) << "frame " << i << " early";
  }
  const double med = median(delays);
  EXPECT_GE(med, T_d - 0.1);
  EXPECT_LE(med, T_d + 1000.0 / rate) << "median frame delay " << med << " ms, T_d " << T_d << " ms";
}

// every input sent is in the run, with its axes, in order, with arrival times
void check_inputs(unsigned short port, const std::string& run_id, const LiveDriver& d) {
  const HttpResult r = http(port, "GET", "/api/runs/" + run_id + "/inputs", {}, kAdmin);
  ASSERT_EQ(r.status, 200) << r.body;
  const json inputs = r.body_json()["inputs"];
  ASSERT_EQ(inputs.size(), d.sent.size()) << "inputs lost";
  double last_t_server = 0;
  for (std::size_t i = 0; i < inputs.size(); ++i) {
    const json& in = inputs[i];
    ASSERT_EQ(in["seq"].get<std::int64_t>(), std::int64_t(i));
    for (int a = 0; a < 3; ++a) EXPECT_DOUBLE_EQ(in["axes"][a].get<double>(), d.sent[i][std::size_t(a)]);
    EXPECT_GE(in["t_server"].get<double>(), last_t_server);
    last_t_server = in["t_server"].get<double>();
    EXPECT_GE(in["t_sim"].get<double>(), 0.0);
  }
}

// each stored input names the control tick that applied it: ticks increase with seq, a tick
// applies at most one input, and the deflection of every tick is delta_max times the axes of the
// last input applied at or before it (none before the first: zero)
void check_input_ticks(const json& doc, std::size_t ticks) {
  const double delta_max = doc["scenario"]["operator"]["delta_max"].get<double>();
  const json& inputs = doc["inputs"];
  std::vector<int> applied(ticks, -1);  // the input each tick applied
  std::int64_t last_tick = -1;
  std::size_t with_tick = 0;
  for (std::size_t i = 0; i < inputs.size(); ++i) {
    const json& t = inputs[i]["tick"];
    if (t.is_null()) continue;
    ++with_tick;
    const std::int64_t n = t.get<std::int64_t>();
    ASSERT_GT(n, last_tick) << "input " << i << ": ticks must increase, one input per tick";
    last_tick = n;
    ASSERT_LT(n, std::int64_t(ticks));
    applied[std::size_t(n)] = int(i);
  }
  EXPECT_GT(with_tick, ticks / 2) << "inputs are sent at 30 Hz and ticks run at 10 Hz";
  int held = -1;
  const char* cols[3] = {"delta_x_deg", "delta_y_deg", "delta_psi_deg"};
  for (std::size_t n = 0; n < ticks; ++n) {
    if (applied[n] >= 0) held = applied[n];
    for (int a = 0; a < 3; ++a) {
      const double want = held < 0 ? 0.0 : delta_max * inputs[std::size_t(held)]["axes"][a].get<double>();
      EXPECT_NEAR(doc["samples"][cols[a]][n].get<double>(), want, 1e-6) << "tick " << n << " axis " << a;
    }
  }
}

// the measured delay reads the client's display time on the server's clock: a client whose
// clock is 5 s behind and that shows each frame 200 ms after it arrives (a slow renderer) is
// measured at video_delay + ~200 ms, not at the midway guess (video_delay + ~100 ms)
TEST(ServeLive, TheMeasuredDelayUsesTheClientsDisplayTimeAndClockOffset) {
  TempDir dir;
  ServerProcess server(dir.path(), {"--admin-key", kKey});
  const double skew = -5000.0, render = 200.0;  // client clock - server clock; display lag [ms]
  const json created = create_session(server.port(), short_scenario(server.port(), "paper_marks_external", 3.0));
  LiveDriver d(server.port(), created);
  d.ack = false;  // acknowledged below, late and on the skewed clock
  d.begin();
  ASSERT_FALSE(HasFatalFailure());
  auto client_now = [&] { return now_ms() + skew; };
  std::deque<std::pair<double, json>> shown;  // (display time, frame k) in arrival order
  double pong_at = -1;  // client clock when the pong of the last ping came (< 0: none yet)
  double last_ping = 0, last_ping_sent = 0;
  const auto deadline = std::chrono::steady_clock::now() + 20s;
  while (!d.end && std::chrono::steady_clock::now() < deadline) {
    for (const json& m : d.ws.poll()) {
      const std::string type = m.value("type", "");
      if (type == "frame") shown.emplace_back(client_now() + render, m["k"]);
      if (type == "pong" && m["t_client"].get<double>() == last_ping) pong_at = client_now();
      d.handle(m);
    }
    while (!shown.empty() && shown.front().first <= client_now()) {
      if (d.ws.is_open()) d.ws.send({{"type", "frame_ack"}, {"k", shown.front().second}, {"t_client", shown.front().first}});
      shown.pop_front();
    }
    if (now_ms() - last_ping_sent > 100 && d.ws.is_open() && !d.ended) {
      json ping = {{"type", "ping"}, {"t_client", client_now()}};
      if (pong_at >= 0) ping["t_pong"] = pong_at;
      pong_at = -1;
      last_ping = ping["t_client"].get<double>();
      last_ping_sent = now_ms();
      d.ws.send(ping);
    }
    std::this_thread::sleep_for(2ms);
  }
  ASSERT_TRUE(d.end.has_value());
  const HttpResult run = http(server.port(), "GET", "/api/runs/" + (*d.end)["run_id"].get<std::string>(), {}, kAdmin);
  ASSERT_EQ(run.status, 200);
  const json live = run.body_json()["live"];
  EXPECT_EQ(live["clock_offset"]["method"], "ntp") << live.dump();
  // on loopback the offset comes back within a few ms
  EXPECT_NEAR(live["clock_offset"]["offset_ms"].get<double>(), -skew, 5.0) << live.dump();
  const json& eff = live["effective_delay_ms"];
  ASSERT_TRUE(eff.is_object()) << live.dump();
  EXPECT_GT(eff["count"].get<int>(), 30);
  // video delay 500 ms + the 200 ms render lag (+ the send lateness, a few ms)
  EXPECT_GE(eff["p50"].get<double>(), 500.0 + render - 5.0) << live.dump();
  EXPECT_LE(eff["p50"].get<double>(), 500.0 + render + 40.0) << live.dump();
}

TEST(ServeLive, TwoSessionsRunToTheEndWithDelayedFramesAndEveryInputStored) {
  TempDir dir;
  ServerProcess server(dir.path(), {"--admin-key", kKey});
  const double duration = 4.0;
  const json scenario = short_scenario(server.port(), "paper_marks_inboard", duration);
  const json a_created = create_session(server.port(), scenario);
  json b_scenario = short_scenario(server.port(), "paper_marks_external", duration);
  const json b_created = create_session(server.port(), b_scenario);
  EXPECT_NE(a_created["id"], b_created["id"]);
  EXPECT_EQ(a_created["token"].get<std::string>().size(), 64u);

  LiveDriver a(server.port(), a_created), b(server.port(), b_created);
  a.begin();
  b.begin();
  ASSERT_FALSE(HasFatalFailure());
  EXPECT_EQ(a.hello["v"], 1);
  EXPECT_EQ(a.hello["scenario"]["camera"], "inboard");
  EXPECT_EQ(b.hello["scenario"]["camera"], "external");

  // both sessions are listed while live, without their tokens
  const HttpResult list = http(server.port(), "GET", "/api/sessions");
  ASSERT_EQ(list.status, 200);
  EXPECT_EQ(list.body_json()["sessions"].size(), 2u);
  EXPECT_EQ(list.body.find(a_created["token"].get<std::string>()), std::string::npos);

  stream_together({&a, &b}, duration + 3.0);
  ASSERT_TRUE(a.wait_end(10s));
  ASSERT_TRUE(b.wait_end(10s));
  EXPECT_TRUE(a.errors.empty()) << a.errors.front().dump();
  EXPECT_EQ((*a.end)["status"], "completed");
  EXPECT_EQ((*b.end)["status"], "completed");
  EXPECT_EQ(a.ws.wait_closed(5s), 1000);

  check_frames(a, duration);
  check_frames(b, duration);
  // marks as the inboard camera sees them: the first mark is where the vehicle starts
  const json& f0 = a.frames.front();
  EXPECT_EQ(f0["marks"].size(), a.hello["scenario"]["marks"].size());
  EXPECT_EQ(f0["hud"]["camera"], "inboard");

  for (LiveDriver* d : {&a, &b}) {
    const std::string run_id = (*d->end)["run_id"].get<std::string>();
    check_inputs(server.port(), run_id, *d);
    const HttpResult run = http(server.port(), "GET", "/api/runs/" + run_id, {}, kAdmin);
    ASSERT_EQ(run.status, 200);
    const json doc = run.body_json();
    EXPECT_EQ(doc["status"], "completed");
    EXPECT_EQ(doc["operator"], "human");
    EXPECT_EQ(doc["format"], "rovlab-run");
    const std::size_t ticks = std::size_t(std::llround(duration / 0.1));
    EXPECT_EQ(doc["samples"]["t"].size(), ticks);
    EXPECT_EQ(doc["summary"]["ticks"].get<std::size_t>(), ticks);
    EXPECT_EQ(doc["inputs"].size(), d->sent.size());
    // the delay a person experiences, measured from the acks: at least T_d
    const json& eff = doc["live"]["effective_delay_ms"];
    ASSERT_TRUE(eff.is_object()) << doc["live"].dump();
    EXPECT_GT(eff["count"].get<int>(), 0);
    EXPECT_GE(eff["p50"].get<double>(), 500.0 - 0.01);
    EXPECT_EQ(doc["live"]["frames_dropped"], 0);
    // the joystick moved the vehicle: the deflection recorded is the one sent, scaled
    const auto& delta = doc["samples"]["delta_x_deg"];
    EXPECT_TRUE(std::any_of(delta.begin(), delta.end(), [](const json& v) { return std::abs(v.get<double>()) > 1.0; }));
    check_input_ticks(doc, ticks);
    // every frame carries the tracked reference, as of its t_sim
    for (const json& f : d->frames) ASSERT_TRUE(f["target"].is_object()) << f.dump();

    const HttpResult csv = http(server.port(), "GET", "/api/runs/" + run_id + "/samples.csv", {}, kAdmin);
    ASSERT_EQ(csv.status, 200);
    EXPECT_EQ(csv.content_type.rfind("text/csv", 0), 0u);
    EXPECT_EQ(std::count(csv.body.begin(), csv.body.end(), '\n'), std::ptrdiff_t(ticks + 1));
  }
  const HttpResult runs = http(server.port(), "GET", "/api/runs?status=completed&camera=inboard", {}, kAdmin);
  ASSERT_EQ(runs.status, 200);
  EXPECT_EQ(runs.body_json()["total"], 1);
  EXPECT_EQ(server.stop(), 0);
}

// --phase-slot: every run starts when its frames fall on a lattice all sessions share, so frames
// of sessions on one I/O thread go out together. The frame period (33.3 ms at 30 Hz) in
// round(33.3 / 4) = 8 slots of 4.17 ms: the first frame of every run is due a whole number of
// slots from every other's, whatever the instant of its start message and its video delay.
TEST(ServeLive, RunsStartSoThatTheirFramesShareTheSlotsOfOnePhaseLattice) {
  TempDir dir;
  ServerProcess server(dir.path(), {"--admin-key", kKey, "--phase-slot", "0.004"});
  const double slot_ms = 1000.0 / 30.0 / 8.0;
  const std::vector<double> video_delays = {0.5, 0.2371, 0.5, 0.0123, 0.3};
  std::vector<std::unique_ptr<LiveDriver>> drivers;
  std::vector<double> sent_ms, first_due_ms;
  for (std::size_t i = 0; i < video_delays.size(); ++i) {
    json scenario = short_scenario(server.port(), "paper_marks_external", 3.0);
    scenario["video_delay"] = video_delays[i];
    drivers.push_back(std::make_unique<LiveDriver>(server.port(), create_session(server.port(), scenario)));
    // the start messages at instants with no relation to the lattice
    std::this_thread::sleep_for(std::chrono::microseconds(1700 + 2900 * i));
    sent_ms.push_back(now_ms());
    drivers.back()->begin();
    ASSERT_FALSE(HasFatalFailure());
    drivers.back()->sync();
    LiveDriver& d = *drivers.back();
    ASSERT_NE(d.t_start, 0.0) << "no status with t_start before the pong";
    // not before the start message (0.5 ms: the wall clock's stamps are rounded, the two ends'
    // clocks the same machine's)
    EXPECT_GE(d.t_start, sent_ms.back() - 0.5) << "session " << i;
    first_due_ms.push_back(d.t_start + 1000.0 * video_delays[i]);
  }
  for (std::size_t i = 0; i < first_due_ms.size(); ++i)
    for (std::size_t j = i + 1; j < first_due_ms.size(); ++j) {
      const double d = (first_due_ms[j] - first_due_ms[i]) / slot_ms;
      // 0.05 of a slot (0.2 ms): t_start is the steady clock's instant stamped on the wall clock
      // a few microseconds after it was read; by chance a pair would land this close 10 % of the
      // time, all ten pairs never
      EXPECT_NEAR(d, std::round(d), 0.05) << "sessions " << i << " and " << j << ": first frames "
                                          << first_due_ms[j] - first_due_ms[i] << " ms apart";
    }
  // and the frames are sent on that schedule, never before it
  LiveDriver& a = *drivers.front();
  const auto deadline = std::chrono::steady_clock::now() + 3s;
  while (a.frames.size() < 10 && std::chrono::steady_clock::now() < deadline) {
    a.send_input();
    std::this_thread::sleep_for(20ms);
    a.drain();
  }
  ASSERT_GE(a.frames.size(), 10u);
  for (const json& f : a.frames)
    EXPECT_GE(f["t_server"].get<double>(), a.t_start + 1000.0 * (f["t_sim"].get<double>() + video_delays[0]) - 0.1)
        << "frame " << f["k"] << " early";
  EXPECT_EQ(server.stop(), 0);
}

TEST(ServeLive, StopEndsTheRunEarlyAsCompleted) {
  TempDir dir;
  ServerProcess server(dir.path(), {"--admin-key", kKey});
  const json created = create_session(server.port(), short_scenario(server.port(), "paper_marks_inboard", 60));
  LiveDriver d(server.port(), created);
  d.begin();
  ASSERT_FALSE(HasFatalFailure());
  stream_together({&d}, 1.0);
  d.ws.send({{"type", "stop"}});  // after the inputs on the same connection: all are recorded
  ASSERT_TRUE(d.wait_end(10s));
  EXPECT_EQ((*d.end)["status"], "completed");
  const std::string run_id = (*d.end)["run_id"];
  const json doc = http(server.port(), "GET", "/api/runs/" + run_id, {}, kAdmin).body_json();
  EXPECT_EQ(doc["status"], "completed");
  EXPECT_LT(doc["duration"].get<double>(), 10.0);
  EXPECT_GT(doc["samples"]["t"].size(), 3u);
  check_inputs(server.port(), run_id, d);
  // the session is gone from the live list
  EXPECT_EQ(http(server.port(), "GET", "/api/sessions/" + created["id"].get<std::string>()).status, 404);
}

TEST(ServeLive, AbortNeedsTheTokenAndStoresTheRunAsAborted) {
  TempDir dir;
  ServerProcess server(dir.path(), {"--admin-key", kKey});
  const json created = create_session(server.port(), short_scenario(server.port(), "paper_marks_inboard", 60));
  const std::string id = created["id"];
  LiveDriver d(server.port(), created);
  d.begin();
  ASSERT_FALSE(HasFatalFailure());
  stream_together({&d}, 1.0);
  d.sync();  // every input sent has reached the session

  const HttpResult no_token = http(server.port(), "DELETE", "/api/sessions/" + id);
  EXPECT_EQ(no_token.status, 401);
  EXPECT_EQ(no_token.body_json()["error"]["code"], "unauthorized");
  const HttpResult wrong = http(server.port(), "DELETE", "/api/sessions/" + id, "",
                                {{"Authorization", "Bearer " + std::string(64, '0')}});
  EXPECT_EQ(wrong.status, 401);
  EXPECT_EQ(http(server.port(), "GET", "/api/sessions/" + id).body_json()["state"], "running");

  const HttpResult ok = http(server.port(), "DELETE", "/api/sessions/" + id, "",
                             {{"Authorization", "Bearer " + created["token"].get<std::string>()}});
  ASSERT_EQ(ok.status, 200) << ok.body;
  EXPECT_EQ(ok.body_json()["status"], "aborted");
  EXPECT_EQ(ok.body_json()["run_id"], id);
  ASSERT_TRUE(d.wait_end(5s));
  EXPECT_EQ((*d.end)["status"], "aborted");

  const json doc = http(server.port(), "GET", "/api/runs/" + id, {}, kAdmin).body_json();
  EXPECT_EQ(doc["status"], "aborted");
  check_inputs(server.port(), id, d);
  EXPECT_EQ(http(server.port(), "DELETE", "/api/sessions/" + id).status, 404);
}

TEST(ServeLive, RestartKeepsRunsAndShutdownStoresLiveOnesAsInterrupted) {
  TempDir dir;
  std::string done_id, live_id;
  std::size_t live_inputs = 0;
  std::unique_ptr<LiveDriver> keep;
  {
    ServerProcess server(dir.path(), {"--checkpoint-interval", "0.5", "--admin-key", kKey});
    const json a = create_session(server.port(), short_scenario(server.port(), "paper_marks_inboard", 1.5));
    LiveDriver da(server.port(), a);
    da.begin();
    ASSERT_FALSE(HasFatalFailure());
    stream_together({&da}, 3.0);
    ASSERT_TRUE(da.wait_end(10s));
    done_id = (*da.end)["run_id"];

    const json b = create_session(server.port(), short_scenario(server.port(), "paper_marks_inboard", 60));
    live_id = b["id"];
    keep = std::make_unique<LiveDriver>(server.port(), b);
    keep->begin();
    ASSERT_FALSE(HasFatalFailure());
    stream_together({keep.get()}, 1.5);
    keep->sync();
    live_inputs = keep->sent.size();
    // SIGTERM: the live session is told, closed with 1012, and stored as interrupted
    EXPECT_EQ(server.stop(), 0) << server.log();
    bool told = false;
    for (const auto& m : keep->ws.poll())
      if (m.value("type", "") == "error" && m.value("code", "") == "shutting_down") told = true;
    for (const auto& m : keep->ws.skipped())
      if (m.value("type", "") == "error" && m.value("code", "") == "shutting_down") told = true;
    EXPECT_EQ(keep->ws.wait_closed(2s), 1012);
    for (const auto& m : keep->ws.skipped())
      if (m.value("type", "") == "error" && m.value("code", "") == "shutting_down") told = true;
    EXPECT_TRUE(told);
  }
  ServerProcess again(dir.path(), {"--admin-key", kKey});
  const json done = http(again.port(), "GET", "/api/runs/" + done_id, {}, kAdmin).body_json();
  EXPECT_EQ(done["status"], "completed");
  EXPECT_EQ(done["samples"]["t"].size(), 15u);
  const json live = http(again.port(), "GET", "/api/runs/" + live_id, {}, kAdmin).body_json();
  EXPECT_EQ(live["status"], "interrupted");
  EXPECT_GT(live["samples"]["t"].size(), 5u);
  // checkpoints every 0.5 s and the final write: every tick once, in order (the session lets
  // each stored chunk go, and the next one starts where it ended)
  for (const json* run : {&done, &live})
    for (std::size_t k = 0; k < (*run)["samples"]["t"].size(); ++k)
      ASSERT_NEAR((*run)["samples"]["t"][k].get<double>(), 0.1 * double(k), 1e-9) << (*run)["id"] << " sample " << k;
  EXPECT_EQ(live["inputs"].size(), live_inputs);
  EXPECT_EQ(http(again.port(), "GET", "/api/runs", {}, kAdmin).body_json()["total"], 2);
}

TEST(ServeLive, ACrashLosesAtMostTheLastCheckpointAndTheRunComesBackInterrupted) {
  TempDir dir;
  std::string id;
  {
    ServerProcess server(dir.path(), {"--checkpoint-interval", "0.5", "--admin-key", kKey});
    const json s = create_session(server.port(), short_scenario(server.port(), "paper_marks_inboard", 60));
    id = s["id"];
    LiveDriver d(server.port(), s);
    d.begin();
    ASSERT_FALSE(HasFatalFailure());
    stream_together({&d}, 2.0);
    server.kill();  // SIGKILL: no shutdown at all
  }
  ServerProcess again(dir.path(), {"--admin-key", kKey});
  EXPECT_NE(again.log().find("now interrupted"), std::string::npos) << again.log();
  const json run = http(again.port(), "GET", "/api/runs/" + id, {}, kAdmin).body_json();
  EXPECT_EQ(run["status"], "interrupted");
  EXPECT_GE(run["samples"]["t"].size(), 5u);  // checkpoints every 0.5 s of a 2 s run
  EXPECT_GT(run["inputs"].size(), 10u);
}

TEST(ServeLive, ANumericalFailureEndsTheSessionWithAnErrorAndASavedRecord) {
  TempDir dir;
  ServerProcess server(dir.path(), {"--admin-key", kKey});
  // open loop with a pitch moment far beyond the restoring one: pitch passes the +-89 deg
  // singularity of the Euler-angle kinematics within a few seconds
  json doc = short_scenario(server.port(), "open_loop_surge", 30);
  doc["mission"]["schedule"] = json::array({{{"t", 0.0}, {"tau", {0, 0, 0, 0, 20, 0}}}});
  const json created = create_session(server.port(), doc);
  LiveDriver d(server.port(), created);
  d.begin();
  ASSERT_FALSE(HasFatalFailure());
  stream_together({&d}, 15.0);
  ASSERT_TRUE(d.wait_end(10s));
  ASSERT_GE(d.errors.size(), 1u);
  EXPECT_EQ(d.errors[0]["code"], "numerical_failure") << d.errors[0].dump();
  // inputs in flight when it failed are answered session_ended; all others are stored
  std::size_t refused = 0;
  for (std::size_t i = 1; i < d.errors.size(); ++i) {
    EXPECT_EQ(d.errors[i]["code"], "session_ended");
    ++refused;
  }
  EXPECT_EQ((*d.end)["status"], "failed");
  EXPECT_EQ((*d.end)["summary"]["failed"], true);

  const json run = http(server.port(), "GET", "/api/runs/" + (*d.end)["run_id"].get<std::string>(), {}, kAdmin).body_json();
  EXPECT_EQ(run["status"], "failed");
  EXPECT_EQ(run["error"], d.errors[0]["message"]);
  EXPECT_GT(run["samples"]["t"].size(), 2u);  // the record up to the failure
  EXPECT_LT(run["duration"].get<double>(), 30.0);
  // (one more may have crossed the end message on the wire: then it is neither stored nor refused)
  EXPECT_LE(run["inputs"].size() + refused, d.sent.size());
  EXPECT_GE(run["inputs"].size() + refused + 1, d.sent.size());
  EXPECT_EQ(http(server.port(), "GET", "/api/health").status, 200);
}

// issue 12: the admin's session clock at k x real time (scripted operators): ticks, frames and
// the video delay on the scaled clock, recorded in the run; refused without the admin key
TEST(ServeLive, AnAdminSessionClockAtTenTimesRealTimeScalesTicksFramesAndTheVideoDelay) {
  TempDir dir;
  // frames come 10x as fast: a deeper send queue, so a test client that reads at 30 Hz loses none
  ServerProcess server(dir.path(), {"--admin-key", kKey, "--send-queue", "256"});
  const double duration = 20.0, k = 10.0;
  const json scenario = short_scenario(server.port(), "paper_random_external", duration);
  const std::string body = json({{"scenario", scenario}, {"time_scale", k}}).dump();

  // without the admin key (or with another credential): 403 naming /time_scale
  for (const auto& headers : {std::vector<std::pair<std::string, std::string>>{},
                              std::vector<std::pair<std::string, std::string>>{{"Authorization", "Bearer not-the-admin-key-0000"}}}) {
    const HttpResult r = http(server.port(), "POST", "/api/sessions", body, headers);
    EXPECT_EQ(r.status, 403) << r.body;
    EXPECT_EQ(r.body_json()["error"]["code"], "forbidden");
    EXPECT_EQ(r.body_json()["error"]["field"], "/time_scale");
    EXPECT_NE(r.body_json()["error"]["message"].get<std::string>().find("/time_scale"), std::string::npos);
  }
  // out of range or not a number: 400 naming the field
  for (const json& bad : {json(0.5), json(21), json("fast"), json(nullptr)}) {
    const HttpResult r = http(server.port(), "POST", "/api/sessions",
                              json({{"scenario", scenario}, {"time_scale", bad}}).dump(), kAdmin);
    EXPECT_EQ(r.status, 400) << bad.dump() << " " << r.body;
    EXPECT_EQ(r.body_json()["error"]["field"], "/time_scale");
  }
  EXPECT_EQ(http(server.port(), "GET", "/api/health").body_json()["sessions"], 0);

  const HttpResult created = http(server.port(), "POST", "/api/sessions", body, kAdmin);
  ASSERT_EQ(created.status, 201) << created.body;
  EXPECT_EQ(created.body_json()["time_scale"], k);
  LiveDriver d(server.port(), created.body_json());
  d.begin();
  ASSERT_FALSE(HasFatalFailure());
  const auto t0 = std::chrono::steady_clock::now();
  stream_together({&d}, duration / k + 3.0);
  ASSERT_TRUE(d.wait_end(10s));
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_EQ((*d.end)["status"], "completed");
  // 20 s simulated (and its last video delay) in about 2 s of wall time, not 20
  EXPECT_LT(wall, duration / 2) << "the session clock did not run faster than real time";

  // every frame, its video delay included, on the scaled clock: sent at t_start + (t_sim + T_d) / k
  const double T_d = d.hello["scenario"]["video_delay"].get<double>();
  const double rate = d.hello["scenario"]["frame_rate"].get<double>();
  // every frame of the run in order (a loaded machine may still drop a few old ones: k skips)
  const std::size_t expected = std::size_t(std::llround(duration * rate)) + 1;
  ASSERT_GE(d.frames.size(), expected * 95 / 100);
  for (std::size_t i = 1; i < d.frames.size(); ++i)
    ASSERT_GT(d.frames[i]["k"].get<std::int64_t>(), d.frames[i - 1]["k"].get<std::int64_t>());
  EXPECT_EQ(d.frames.back()["k"].get<std::int64_t>(), std::int64_t(expected) - 1);
  std::vector<double> lateness;
  for (std::size_t i = 0; i < d.frames.size(); ++i) {
    const json& f = d.frames[i];
    const double due = d.frame_t_start[i] + (f["t_sim"].get<double>() + T_d) * 1000.0 / k;
    lateness.push_back(f["t_server"].get<double>() - due);
  }
  if (d.t_start_changes == 0) {
    for (std::size_t i = 0; i < lateness.size(); ++i) EXPECT_GE(lateness[i], -0.1) << "frame " << i << " early";
  }
  EXPECT_LE(median(lateness), 1000.0 / rate / k) << "frames later than the scaled schedule";

  const std::string run_id = (*d.end)["run_id"].get<std::string>();
  const HttpResult run = http(server.port(), "GET", "/api/runs/" + run_id, {}, kAdmin);
  ASSERT_EQ(run.status, 200);
  const json doc = run.body_json();
  EXPECT_EQ(doc["samples"]["t"].size(), std::size_t(std::llround(duration / 0.1)));
  EXPECT_EQ(doc["live"]["time_scale"], k);
  // the measured delay is in simulated time: T_d, not T_d / k
  EXPECT_GE(doc["live"]["effective_delay_ms"]["p50"].get<double>(), T_d * 1000.0 - 0.1);
  // inputs carry simulated times across the whole run
  const json& inputs = doc["inputs"];
  ASSERT_FALSE(inputs.empty());
  EXPECT_GT(inputs.back()["t_sim"].get<double>(), duration / 2);
  EXPECT_LE(inputs.back()["t_sim"].get<double>(), duration + T_d + 1.0);
}

}  // namespace
}  // namespace rovlab::test

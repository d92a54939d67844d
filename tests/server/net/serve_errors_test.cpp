// Integration: bad input of every kind gets its stable error (a JSON error document over HTTP,
// an error message or a documented close code over WebSocket), and the server keeps serving the
// other sessions meanwhile.
#include <gtest/gtest.h>

#include <iostream>
#include <tuple>

#include <regex>
#include <thread>

#include "../live_driver.hpp"
#include "../http_expect.hpp"

namespace rovlab::test {
namespace {

// the runs need the admin key (PROTOCOL.md, "Authorisation")
const std::string kKey = "test-admin-key-0123456789";
const std::vector<std::pair<std::string, std::string>> kAdmin = {{"Authorization", "Bearer " + kKey}};

// the next error message of a WebSocket: its code and (when given) field
void expect_ws_error(WsClient& ws, const std::string& code, const std::string& field = {}) {
  const auto m = ws.next_of_type("error", 5s);
  ASSERT_TRUE(m.has_value()) << "no error message for " << code;
  EXPECT_EQ((*m)["code"], code) << m->dump();
  if (!field.empty()) {
    EXPECT_EQ(m->value("field", ""), field) << m->dump();
  }
}

void expect_alive(WsClient& ws) {
  ws.send({{"type", "ping"}, {"t_client", 12.5}});
  const auto pong = ws.next_of_type("pong", 5s);
  ASSERT_TRUE(pong.has_value()) << "the session stopped answering";
  EXPECT_EQ((*pong)["t_client"], 12.5);
}

TEST(ServeErrors, HttpBadInputGetsStableErrorDocuments) {
  TempDir dir;
  ServerProcess server(dir.path(), {"--max-body", "4096", "--max-sessions", "2", "--admin-key", kKey});
  const auto port = server.port();
  expect_error(http(port, "POST", "/api/sessions", "{not json"), 400, "invalid_json");
  expect_error(http(port, "POST", "/api/sessions", "[1,2]"), 400, "invalid_document", "/");
  expect_error(http(port, "POST", "/api/sessions", R"({"scenario":"paper_marks_inboard","warp":1})"), 400,
               "invalid_document", "/warp");
  expect_error(http(port, "POST", "/api/sessions", R"({"scenario":"no_such_preset"})"), 400,
               "invalid_document", "/scenario");
  expect_error(http(port, "POST", "/api/sessions", R"({"scenario":42})"), 400, "invalid_document", "/scenario");
  expect_error(http(port, "POST", "/api/sessions", R"({"scenario":"paper_marks_inboard","camera":"drone"})"), 400,
               "invalid_document", "/camera");
  expect_error(http(port, "POST", "/api/sessions", R"({"scenario":"paper_marks_inboard","participant":"a b"})", kAdmin),
               400, "invalid_document", "/participant");
  // an inline scenario: the field points into /scenario
  json bad = short_scenario(port, "paper_marks_inboard", 10);
  bad["controller"]["K_v"] = -3;
  const HttpResult inl = http(port, "POST", "/api/sessions", json({{"scenario", bad}}).dump());
  expect_error(inl, 400, "invalid_document");
  EXPECT_EQ(inl.body_json()["error"]["field"].get<std::string>().rfind("/scenario/controller", 0), 0u) << inl.body;
  expect_error(http(port, "POST", "/api/sessions", std::string(8000, ' ')), 413, "payload_too_large");

  expect_error(http(port, "GET", "/api/runs?limit=0", {}, kAdmin), 400, "invalid_parameter", "limit");
  expect_error(http(port, "GET", "/api/runs?limit=abc", {}, kAdmin), 400, "invalid_parameter", "limit");
  expect_error(http(port, "GET", "/api/runs?status=lost", {}, kAdmin), 400, "invalid_parameter", "status");
  expect_error(http(port, "GET", "/api/runs?color=red", {}, kAdmin), 400, "invalid_parameter", "color");
  expect_error(http(port, "GET", "/api/runs/nope", {}, kAdmin), 404, "not_found");
  expect_error(http(port, "GET", "/api/runs/nope/inputs", {}, kAdmin), 404, "not_found");
  expect_error(http(port, "GET", "/api/runs/nope/samples.csv", {}, kAdmin), 404, "not_found");
  expect_error(http(port, "GET", "/api/vehicles/nope"), 404, "not_found");
  expect_error(http(port, "GET", "/api/nothing"), 404, "not_found");
  expect_error(http(port, "PUT", "/api/health"), 405, "method_not_allowed");
  expect_error(http(port, "DELETE", "/api/runs"), 405, "method_not_allowed");
  // a 405's Allow names the methods of that resource, not of some other
  for (const auto& [method, target, allow] : std::vector<std::tuple<std::string, std::string, std::string>>{
           {"PUT", "/api/health", "GET"},
           {"DELETE", "/api/runs", "GET"},
           {"POST", "/index.html", "GET"},
           {"PUT", "/api/sessions", "GET, POST"},
           {"PUT", "/api/sessions/nope", "GET, DELETE"},
           {"PUT", "/api/jobs", "GET, POST"},
           {"POST", "/api/jobs/1", "GET, DELETE"},
           {"DELETE", "/api/batches", "GET, POST"},
           {"GET", "/api/batches/1/cancel", "POST"},
           {"PUT", "/api/experiments", "GET, POST"}}) {
    const HttpResult r = http(port, method, target, {}, kAdmin);
    EXPECT_EQ(r.status, 405) << method << " " << target << ": " << r.body;
    EXPECT_EQ(r.allow, allow) << method << " " << target;
  }
  expect_error(http(port, "GET", "/api/sessions/nope"), 404, "not_found");
  // static files never leave the web root
  expect_error(http(port, "GET", "/../CMakeLists.txt"), 404, "not_found");
  expect_error(http(port, "GET", "/%2e%2e/CMakeLists.txt"), 404, "not_found");
  expect_error(http(port, "GET", "/..%2fapi/PROTOCOL.md"), 404, "not_found");
  expect_error(http(port, "GET", "/a%00b"), 400, "invalid_parameter");

  // the session limit: 503 server_full, and the server still answers
  create_session(port, "paper_marks_inboard");
  create_session(port, "paper_marks_inboard");
  expect_error(http(port, "POST", "/api/sessions", R"({"scenario":"paper_marks_inboard"})"), 503, "server_full");
  EXPECT_EQ(http(port, "GET", "/api/health").status, 200);
}

TEST(ServeErrors, EveryRouteOfTheOpenApiDocumentAnswers) {
  TempDir dir;
  ServerProcess server(dir.path(), {"--checkpoint-interval", "0.5", "--admin-key", kKey});
  const auto port = server.port();
  const HttpResult doc = http(port, "GET", "/api/openapi.yaml");
  ASSERT_EQ(doc.status, 200);
  // the schema of the identification result that job results and runs carry is served too
  const HttpResult ident_schema = http(port, "GET", "/api/identification.schema.json");
  ASSERT_EQ(ident_schema.status, 200);
  EXPECT_EQ(ident_schema.body_json()["title"].is_string(), true) << ident_schema.body.substr(0, 200);
  // a stored run and a live session to name in the paths
  const json s = create_session(port, short_scenario(port, "paper_marks_inboard", 0.5));
  LiveDriver d(port, s);
  d.begin();
  ASSERT_FALSE(HasFatalFailure());
  stream_together({&d}, 1.5);
  ASSERT_TRUE(d.wait_end(5s));
  const std::string run_id = (*d.end)["run_id"];
  const json live = create_session(port, "paper_marks_inboard");
  // an experiment with a participant, for /api/experiments/... and /api/participant/...
  const HttpResult ex = http(port, "POST", "/api/experiments",
                             json({{"name", "e"}, {"instructions", "i"}, {"trials", {{{"scenario", "paper_marks_inboard"}}}}})
                                 .dump(),
                             kAdmin);
  ASSERT_EQ(ex.status, 201) << ex.body;
  const std::string experiment = ex.body_json()["id"];
  const HttpResult pa =
      http(port, "POST", "/api/experiments/" + experiment + "/participants", json({{"code", "P01"}}).dump(), kAdmin);
  ASSERT_EQ(pa.status, 201) << pa.body;
  const std::vector<std::pair<std::string, std::string>> participant = {
      {"Authorization", "Bearer " + pa.body_json()["access_code"].get<std::string>()}};
  // an online study with a public link, for /api/studies/{id} (issue 15)
  const HttpResult st = http(port, "POST", "/api/experiments",
                             json({{"name", "s"}, {"instructions", "i"}, {"trials", {{{"scenario", "paper_marks_inboard"}}}},
                                   {"study", {{"enrolment", json::object()}}}})
                                 .dump(),
                             kAdmin);
  ASSERT_EQ(st.status, 201) << st.body;
  const std::string study = st.body_json()["id"];

  // a batch to name (issue 5): one short run, not identified
  const HttpResult batch = http(port, "POST", "/api/batches",
                                R"({"scenarios":["paper_marks_inboard"],"duration":1,"identify":false})",
                                {{"Authorization", "Bearer test-admin-key-0123456789"}});
  ASSERT_EQ(batch.status, 201) << batch.body;

  const std::regex path_line(R"(^  (/api/[^:\s]+):\s*$)");
  std::istringstream in(doc.body);
  std::vector<std::string> lines;
  for (std::string l; std::getline(in, l);) lines.push_back(l);
  int checked = 0;
  for (std::size_t i = 0; i < lines.size(); ++i) {
    std::smatch m;
    if (!std::regex_match(lines[i], m, path_line)) continue;
    // only the paths with a GET (POST-only actions such as /api/batches/{id}/cancel are not)
    bool has_get = false;
    for (std::size_t j = i + 1; j < lines.size() && !std::regex_match(lines[j], path_line) &&
                                lines[j].rfind("components:", 0) != 0;
         ++j)
      has_get = has_get || lines[j] == "    get:";
    if (!has_get) continue;
    std::string p = m[1];
    p = std::regex_replace(p, std::regex(R"(/vehicles/\{name\})"), "/vehicles/bluerov2_heavy");
    p = std::regex_replace(p, std::regex(R"(/scenarios/\{name\})"), "/scenarios/paper_marks_inboard");
    p = std::regex_replace(p, std::regex(R"(/sessions/\{id\})"), "/sessions/" + live["id"].get<std::string>());
    p = std::regex_replace(p, std::regex(R"(/runs/\{id\})"), "/runs/" + run_id);
    p = std::regex_replace(p, std::regex(R"(\{message\})"), "frame");
    p = std::regex_replace(p, std::regex(R"(/jobs/\{id\})"), "/jobs/1");  // the run's identification job
    p = std::regex_replace(p, std::regex(R"(/experiments/\{id\})"), "/experiments/" + experiment);
    p = std::regex_replace(p, std::regex(R"(/studies/\{id\})"), "/studies/" + study);
    p = std::regex_replace(p, std::regex(R"(/participants/\{code\})"), "/participants/P01");
    p = std::regex_replace(p, std::regex(R"(/trials/\{index\})"), "/trials/0");
    p = std::regex_replace(p, std::regex(R"(/batches/\{id\})"), "/batches/" + batch.body_json()["id"].dump());
    ASSERT_EQ(p.find('{'), std::string::npos) << "a path parameter the test does not know: " << p;
    // the participant's own routes take their access code; the session route is a POST
    const bool theirs = p.rfind("/api/participant/", 0) == 0 || p == "/api/participant";
    const bool post = p.ends_with("/session");
    const HttpResult r = http(port, post ? "POST" : "GET", p, {}, theirs ? participant : kAdmin);
    EXPECT_EQ(r.status, post ? 201 : 200) << p << ": " << r.body.substr(0, 200);
    ++checked;
  }
  EXPECT_GE(checked, 14);
}

TEST(ServeErrors, UpgradeChecksSessionTokenAndOrigin) {
  TempDir dir;
  ServerProcess server(dir.path(), {"--allowed-origin", "http://lab.example:9000", "--admin-key", kKey});
  const auto port = server.port();
  const json s = create_session(port, "paper_marks_inboard");
  const std::string id = s["id"], token = s["token"];
  {
    WsClient ws(port, "/ws/sessions/" + id);
    EXPECT_EQ(ws.upgrade_status(), 401);
    EXPECT_NE(ws.refusal_body().find("unauthorized"), std::string::npos);
  }
  {
    std::string wrong = token;
    wrong[10] = wrong[10] == 'a' ? 'b' : 'a';
    WsClient ws(port, "/ws/sessions/" + id + "?token=" + wrong);
    EXPECT_EQ(ws.upgrade_status(), 401);
  }
  {
    WsClient ws(port, "/ws/sessions/nope?token=" + token);
    EXPECT_EQ(ws.upgrade_status(), 404);
  }
  {
    WsClient ws(port, s["ws_url"].get<std::string>(), {.origin = "http://evil.example"});
    EXPECT_EQ(ws.upgrade_status(), 403);
    EXPECT_NE(ws.refusal_body().find("forbidden"), std::string::npos);
  }
  {
    WsClient ws(port, s["ws_url"].get<std::string>(), {.origin = "http://lab.example:9000"});
    EXPECT_EQ(ws.upgrade_status(), 101);
    // one connection per session
    WsClient second(port, s["ws_url"].get<std::string>(), {.origin = "http://127.0.0.1:" + std::to_string(port)});
    EXPECT_EQ(second.upgrade_status(), 409);
    ASSERT_TRUE(ws.next_of_type("hello").has_value());
  }
}

TEST(ServeErrors, BadMessagesGetErrorsAndTheSessionGoesOn) {
  TempDir dir;
  ServerProcess server(dir.path(), {"--max-message", "1024", "--admin-key", kKey});
  const auto port = server.port();
  const json s = create_session(port, "paper_marks_inboard");
  WsClient ws(port, s["ws_url"].get<std::string>());
  ASSERT_EQ(ws.upgrade_status(), 101);
  ASSERT_TRUE(ws.next_of_type("hello").has_value());
  ws.send({{"type", "start"}});

  ws.send_text("{this is not json");
  expect_ws_error(ws, "invalid_json");
  ws.send_text(R"({"type":"input","seq":1,"t_client":1,"axes":[NaN,0,0]})");
  expect_ws_error(ws, "invalid_json");
  ws.send_text("[1,2,3]");
  expect_ws_error(ws, "invalid_message", "/");
  ws.send_text(R"({"kind":"input"})");
  expect_ws_error(ws, "invalid_message", "/type");
  ws.send({{"type", "teleport"}});
  expect_ws_error(ws, "unknown_type");
  ws.send({{"type", "input"}, {"t_client", 1.0}, {"axes", {0, 0, 0}}});
  expect_ws_error(ws, "invalid_message", "/seq");
  ws.send({{"type", "input"}, {"seq", 1.5}, {"t_client", 1.0}, {"axes", {0, 0, 0}}});
  expect_ws_error(ws, "invalid_message", "/seq");
  ws.send({{"type", "input"}, {"seq", 1}, {"axes", {0, 0, 0}}});
  expect_ws_error(ws, "invalid_message", "/t_client");
  ws.send({{"type", "input"}, {"seq", 1}, {"t_client", 1.0}, {"axes", {0, 0}}});
  expect_ws_error(ws, "invalid_message", "/axes");
  ws.send({{"type", "input"}, {"seq", 1}, {"t_client", 1.0}, {"axes", {0, 1.5, 0}}});
  expect_ws_error(ws, "invalid_message", "/axes/1");
  ws.send({{"type", "input"}, {"seq", 1}, {"t_client", 1.0}, {"axes", {0, 0, "left"}}});
  expect_ws_error(ws, "invalid_message", "/axes/2");
  ws.send_text(R"({"type":"input","seq":1,"t_client":1,"axes":[1e999,0,0]})");
  expect_ws_error(ws, "invalid_json");  // out of the range of a double: not a JSON number we take
  ws.send({{"type", "input"}, {"seq", 5}, {"t_client", 1.0}, {"axes", {0.5, 0, 0}}});
  ws.send({{"type", "input"}, {"seq", 5}, {"t_client", 2.0}, {"axes", {0.5, 0, 0}}});
  expect_ws_error(ws, "invalid_message", "/seq");
  ws.send({{"type", "start"}});
  expect_ws_error(ws, "invalid_message", "/type");
  ws.send_binary("\x01\x02\x03");
  expect_ws_error(ws, "invalid_message", "/");
  expect_alive(ws);

  // too large: an error, then close 1009
  ws.send_text(std::string(1500, ' '));
  expect_ws_error(ws, "message_too_large");
  EXPECT_EQ(ws.wait_closed(5s), 1009);

  // only the valid input was recorded; the run was stored as aborted when the client left
  const std::string id = s["id"];
  json run;
  for (int i = 0; i < 100; ++i) {
    run = http(port, "GET", "/api/runs/" + id, {}, kAdmin).body_json();
    if (run.value("status", "running") != "running") break;
    std::this_thread::sleep_for(50ms);
  }
  EXPECT_EQ(run["status"], "aborted");
  ASSERT_EQ(run["inputs"].size(), 1u) << run["inputs"].dump();
  EXPECT_EQ(run["inputs"][0]["seq"], 5);

  // far too large: Beast closes with 1009 by itself
  const json s2 = create_session(port, "paper_marks_inboard");
  WsClient ws2(port, s2["ws_url"].get<std::string>());
  ASSERT_TRUE(ws2.next_of_type("hello").has_value());
  ws2.send_text(std::string(5000, ' '));
  EXPECT_EQ(ws2.wait_closed(5s), 1009);
}

// a server started with `flags` (and the admin key) and on it a well-behaved session of
// `duration` s, begun (hello, then start): the one a misbehaving client must not disturb
struct BesideAGoodSession {
  TempDir dir;
  ServerProcess server;
  unsigned short port;
  LiveDriver good;
  BesideAGoodSession(std::vector<std::string> flags, double duration)
      : server(dir.path(), with_key(std::move(flags))),
        port(server.port()),
        good(port, create_session(port, short_scenario(port, "paper_marks_inboard", duration))) {
    good.begin();
  }
  static std::vector<std::string> with_key(std::vector<std::string> flags) {
    flags.insert(flags.end(), {"--admin-key", kKey});
    return flags;
  }
};

TEST(ServeErrors, InputFloodIsCutOffAndOthersAreNotDisturbed) {
  const double duration = 3.0;
  BesideAGoodSession g({"--input-rate", "60"}, duration);
  ASSERT_FALSE(HasFatalFailure());
  const json bad_s = create_session(g.port, "paper_marks_inboard");
  WsClient flood(g.port, bad_s["ws_url"].get<std::string>());
  ASSERT_TRUE(flood.next_of_type("hello").has_value());
  flood.send({{"type", "start"}});
  // 60/s with a burst of 60: 400 at once is a flood
  int sent = 0;
  for (; sent < 400 && flood.is_open(); ++sent) {
    try {
      flood.send({{"type", "input"}, {"seq", sent}, {"t_client", now_ms()}, {"axes", {1, 0, 0}}});
    } catch (const std::exception&) {
      break;
    }
  }
  expect_ws_error(flood, "input_rate_exceeded");
  EXPECT_EQ(flood.wait_closed(5s), 1008);

  stream_together({&g.good}, duration + 2.0);
  ASSERT_TRUE(g.good.wait_end(10s));
  EXPECT_EQ((*g.good.end)["status"], "completed");
  const std::size_t expected = std::size_t(duration * 30) + 1;
  ASSERT_EQ(g.good.frames.size(), expected);
  for (std::size_t i = 0; i < g.good.frames.size(); ++i) ASSERT_EQ(g.good.frames[i]["k"], i);
  const json inputs = http(g.port, "GET", "/api/runs/" + (*g.good.end)["run_id"].get<std::string>() + "/inputs", {}, kAdmin).body_json();
  EXPECT_EQ(inputs["inputs"].size(), g.good.sent.size());
  // the flood's accepted inputs are stored with its aborted run: at most the burst
  const json flood_run = http(g.port, "GET", "/api/runs/" + bad_s["id"].get<std::string>(), {}, kAdmin).body_json();
  EXPECT_EQ(flood_run["status"], "aborted");
  EXPECT_LE(flood_run["inputs"].size(), 70u);
  EXPECT_GE(flood_run["inputs"].size(), 1u);
}

TEST(ServeErrors, AClientThatNeverReadsLosesFramesNotInputsAndOthersGoOn) {
  const double duration = 6.0;
  BesideAGoodSession g({"--write-timeout", "30"}, duration);
  ASSERT_FALSE(HasFatalFailure());
  const json slow_s = create_session(g.port, short_scenario(g.port, "paper_marks_inboard", 60));
  WsClient slow(g.port, slow_s["ws_url"].get<std::string>(), {.origin = "", .receive_buffer = 2048});
  ASSERT_EQ(slow.upgrade_status(), 101);
  slow.send({{"type", "start"}});
  // the slow client sends at 30 Hz and never reads; the good one streams as usual
  std::int64_t slow_seq = 0;
  const auto t0 = std::chrono::steady_clock::now();
  for (int i = 0; std::chrono::steady_clock::now() - t0 < std::chrono::duration<double>(duration + 1.5); ++i) {
    std::this_thread::sleep_until(t0 + i * std::chrono::microseconds(33333));
    g.good.drain();
    if (!g.good.end && g.good.ws.is_open()) g.good.send_input();
    slow.send({{"type", "input"}, {"seq", slow_seq++}, {"t_client", now_ms()}, {"axes", {0.2, 0.1, 0}}});
  }
  ASSERT_TRUE(g.good.wait_end(10s));
  ASSERT_EQ(g.good.frames.size(), std::size_t(duration * 30) + 1);
  for (std::size_t i = 0; i < g.good.frames.size(); ++i) ASSERT_EQ(g.good.frames[i]["k"], i);

  slow.send({{"type", "stop"}});
  const std::string id = slow_s["id"];
  // dropping a socket with unread data resets it (the stop could be lost): drop once it is seen
  for (int i = 0; i < 100; ++i) {
    const json st = http(g.port, "GET", "/api/sessions/" + id).body_json();
    if (!st.contains("state") || st["state"] == "ended") break;
    std::this_thread::sleep_for(50ms);
  }
  slow.drop();
  json run;
  for (int i = 0; i < 100; ++i) {
    run = http(g.port, "GET", "/api/runs/" + id, {}, kAdmin).body_json();
    if (run.contains("status") && run["status"] != "running") break;
    std::this_thread::sleep_for(100ms);
  }
  ASSERT_EQ(run["status"], "completed") << http(g.port, "GET", "/api/sessions").body << g.server.log();
  EXPECT_EQ(run["inputs"].size(), std::size_t(slow_seq));  // every input, although it never read
  ASSERT_TRUE(run["live"].is_object());
  EXPECT_GT(run["live"]["frames_dropped"].get<int>(), 0) << run["live"].dump();
}

TEST(ServeErrors, AnIdleSessionEndsWithIdleTimeout) {
  TempDir dir;
  ServerProcess server(dir.path(), {"--idle-timeout", "1", "--admin-key", kKey});
  const json s = create_session(server.port(), "paper_marks_inboard");
  WsClient ws(server.port(), s["ws_url"].get<std::string>());
  ASSERT_TRUE(ws.next_of_type("hello").has_value());
  ws.send({{"type", "start"}});
  expect_ws_error(ws, "idle_timeout");
  EXPECT_EQ(ws.wait_closed(5s), 4000);
  EXPECT_EQ(http(server.port(), "GET", "/api/runs/" + s["id"].get<std::string>(), {}, kAdmin).body_json()["status"], "aborted");
  // a session nobody connects to goes away too
  const json lonely = create_session(server.port(), "paper_marks_inboard");
  for (int i = 0; i < 50 && http(server.port(), "GET", "/api/sessions/" + lonely["id"].get<std::string>()).status == 200; ++i)
    std::this_thread::sleep_for(100ms);
  EXPECT_EQ(http(server.port(), "GET", "/api/sessions/" + lonely["id"].get<std::string>()).status, 404);
}

// issue 11: at SIGTERM a client still sending inputs got session_ended errors for them (while its
// run was being stored) before shutting_down; it is told shutting_down first now
TEST(ServeErrors, AtShutdownTheClientIsToldShuttingDownBeforeAnythingElse) {
  TempDir dir;
  ServerProcess server(dir.path(), {"--admin-key", kKey, "--checkpoint-interval", "60"});
  const json c = create_session(server.port(), short_scenario(server.port(), "paper_marks_inboard", 120));
  LiveDriver d(server.port(), c);
  d.begin();
  ASSERT_FALSE(HasFatalFailure());
  stream_together({&d}, 1.5);
  d.sync();
  int rc = -2;
  std::thread stopper([&] { rc = server.stop(); });
  // inputs go on through the shutdown: one every 2 ms (100 at most, within the burst allowance)
  std::vector<json> errors;
  const auto until = std::chrono::steady_clock::now() + 5s;
  int sent_after = 0;
  while (std::chrono::steady_clock::now() < until) {
    if (sent_after < 100 && d.ws.is_open()) {
      try {
        d.send_input();
        ++sent_after;
      } catch (const std::exception&) {
      }
    }
    for (const auto& m : d.ws.poll())
      if (m.value("type", "") == "error") errors.push_back(m);
    if (!d.ws.is_open()) break;
    std::this_thread::sleep_for(2ms);
  }
  stopper.join();
  EXPECT_EQ(rc, 0) << server.log();
  EXPECT_EQ(d.ws.close_code(), 1012);
  ASSERT_FALSE(errors.empty()) << "no shutting_down";
  EXPECT_EQ(errors.front()["code"], "shutting_down") << errors.front().dump() << " (of " << errors.size() << " errors)";
  std::size_t ended = 0;
  for (const auto& e : errors) ended += e["code"] == "session_ended";
  std::cout << "shutdown: " << sent_after << " inputs sent after SIGTERM, " << errors.size() << " errors ("
            << ended << " session_ended), the first " << errors.front()["code"] << std::endl;
}

}  // namespace
}  // namespace rovlab::test

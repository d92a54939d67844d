// Security review (issue 7), as tests against the real server where a server is involved:
// tokens from the CSPRNG compared in constant time; the admin key on every job endpoint; static
// files that cannot leave web/ (encoded "..", symlinks, absolute paths); size limits on requests,
// headers, bodies and WebSocket messages; no database error text in a response; hostile bytes in
// a path that must not bring the server down. docs/SECURITY.md maps each threat to these tests.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sqlite3.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <fstream>
#include <set>
#include <thread>

#include "rovlab/live/live.hpp"
#include "../test_client.hpp"

namespace rovlab::test {
namespace {

namespace fs = std::filesystem;

const std::string kKey = "security-admin-key-0123456789abcdef";

// one raw request on a fresh connection: the whole answer as bytes (nothing in between decodes it)
std::string raw_request(unsigned short port, const std::string& request) {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(port);
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  std::string out;
  if (::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0 &&
      ::send(fd, request.data(), request.size(), MSG_NOSIGNAL) == ssize_t(request.size())) {
    const auto deadline = std::chrono::steady_clock::now() + 5s;
    while (std::chrono::steady_clock::now() < deadline) {
      pollfd p{fd, POLLIN, 0};
      if (::poll(&p, 1, 200) <= 0) continue;
      char buf[4096];
      const ssize_t n = ::recv(fd, buf, sizeof buf, 0);
      if (n <= 0) break;
      out.append(buf, std::size_t(n));
    }
  }
  ::close(fd);
  return out;
}

std::string get_raw(unsigned short port, const std::string& target, const std::string& extra = {}) {
  return raw_request(port, "GET " + target + " HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n" + extra + "\r\n");
}

void expect_serving(unsigned short port) {
  const HttpResult h = http(port, "GET", "/api/health");
  ASSERT_EQ(h.status, 200) << "the server stopped serving";
}

TEST(Security, TokensAreRandomHexAndComparedWholly) {
  std::set<std::string> seen;
  for (int i = 0; i < 1000; ++i) {
    const std::string t = live::make_token();
    ASSERT_EQ(t.size(), 64u);  // 256 bits
    ASSERT_EQ(t.find_first_not_of("0123456789abcdef"), std::string::npos);
    seen.insert(t);
  }
  EXPECT_EQ(seen.size(), 1000u);
  // every nibble value appears at every position over 1000 draws (a broken generator, e.g. a
  // constant or a counter, does not)
  for (std::size_t pos = 0; pos < 64; ++pos) {
    std::set<char> at;
    for (const auto& t : seen) at.insert(t[pos]);
    EXPECT_EQ(at.size(), 16u) << "position " << pos;
  }
  const std::string k = live::make_token();
  EXPECT_TRUE(live::token_equal(k, k));
  std::string last = k, first = k;
  last.back() = last.back() == 'a' ? 'b' : 'a';
  first.front() = first.front() == 'a' ? 'b' : 'a';
  EXPECT_FALSE(live::token_equal(last, k));
  EXPECT_FALSE(live::token_equal(first, k));
  EXPECT_FALSE(live::token_equal(k.substr(0, 63), k));  // a prefix is not the key
  EXPECT_FALSE(live::token_equal(k + "0", k));
  EXPECT_FALSE(live::token_equal("", k));
}

TEST(Security, EveryJobEndpointNeedsTheAdminKeyAndSessionsNeverShowTheirToken) {
  TempDir dir;
  ServerProcess server(dir.path(), {"--admin-key", kKey, "--workers", "0"});
  const auto port = server.port();
  const std::vector<std::pair<std::string, std::string>> routes = {
      {"GET", "/api/jobs"}, {"POST", "/api/jobs"}, {"GET", "/api/jobs/1"}, {"DELETE", "/api/jobs/1"}};
  for (const auto& [method, target] : routes) {
    const std::string body = method == "POST" ? R"({"run_id":"x"})" : "";
    EXPECT_EQ(http(port, method, target, body).status, 401) << method << " " << target;
    EXPECT_EQ(http(port, method, target, body, {{"Authorization", "Basic " + kKey}}).status, 401) << target;
    EXPECT_EQ(http(port, method, target, body, {{"Authorization", "Bearer " + kKey.substr(1)}}).status, 403) << target;
    EXPECT_EQ(http(port, method, target, body, {{"Authorization", "Bearer " + kKey + "x"}}).status, 403) << target;
    EXPECT_EQ(http(port, method, target, body, {{"Authorization", "Bearer"}}).status, 401) << target;
    const int ok = http(port, method, target, body, {{"Authorization", "Bearer " + kKey}}).status;
    EXPECT_NE(ok, 401);
    EXPECT_NE(ok, 403);
  }
  // a generated key is kept readable by its owner only
  TempDir dir2;
  {
    ServerProcess generated(dir2.path());
    struct stat st {};
    ASSERT_EQ(::stat((dir2.path() / "admin_key").c_str(), &st), 0);
    EXPECT_EQ(st.st_mode & 0777, 0600u);
  }
  // a session's token is in its creation answer only
  const json c = create_session(port, "paper_marks_inboard");
  const std::string token = c["token"];
  for (const std::string& target : std::vector<std::string>{"/api/sessions", "/api/sessions/" + c["id"].get<std::string>()}) {
    const HttpResult r = http(port, "GET", target);
    EXPECT_EQ(r.status, 200);
    EXPECT_EQ(r.body.find(token), std::string::npos) << target;
  }
  EXPECT_EQ(http(port, "DELETE", "/api/sessions/" + c["id"].get<std::string>()).status, 401);
  EXPECT_EQ(http(port, "DELETE", "/api/sessions/" + c["id"].get<std::string>(), {},
                 {{"Authorization", "Bearer " + std::string(64, '0')}})
                .status,
            401);
}

TEST(Security, StaticFilesCannotLeaveTheWebRoot) {
  TempDir dir;
  const fs::path web = dir.path() / "web", outside = dir.path() / "outside";
  fs::create_directories(web / "sub");
  fs::create_directories(outside);
  const std::string secret = "SECRET-" + live::make_id();
  std::ofstream(outside / "secret.txt") << secret;
  std::ofstream(web / "index.html") << "<!doctype html><title>rovlab</title>";
  std::ofstream(web / "sub" / "page.txt") << "inside";
  fs::create_symlink(outside / "secret.txt", web / "leak.txt");  // a file link out of the root
  fs::create_symlink(outside, web / "out");                       // a folder link out of the root
  fs::create_symlink(web / "sub" / "page.txt", web / "alias.txt");  // a link inside: fine
  fs::create_directories(dir.path() / "data");
  ServerProcess server(dir.path() / "data", {"--web-root", web.string()});
  const auto port = server.port();
  EXPECT_EQ(http(port, "GET", "/").status, 200);
  EXPECT_EQ(http(port, "GET", "/sub/page.txt").body, "inside");
  EXPECT_EQ(http(port, "GET", "/alias.txt").body, "inside");
  const std::string rel = "../outside/secret.txt";
  const std::vector<std::string> attacks = {
      "/" + rel,
      "/sub/../../outside/secret.txt",
      "/%2e%2e/outside/secret.txt",
      "/%2E%2E%2Foutside%2Fsecret.txt",
      "/sub/%2e%2e/%2e%2e/outside/secret.txt",
      "/..%2foutside%2fsecret.txt",
      "/.%2e/outside/secret.txt",
      "/%252e%252e/outside/secret.txt",  // double encoding decodes once: a file named "%2e%2e"
      "/..\\outside\\secret.txt",
      "/%5c..%5coutside%5csecret.txt",
      "/leak.txt",
      "/out/secret.txt",
      "//" + (outside / "secret.txt").string().substr(1),
      "/%2f" + (outside / "secret.txt").string().substr(1),
      (outside / "secret.txt").string(),
      "/sub/page.txt%00.html",
      "/" + std::string(5000, 'a'),
  };
  for (const auto& target : attacks) {
    const std::string answer = get_raw(port, target);
    EXPECT_EQ(answer.find(secret), std::string::npos) << target;
    const auto sp = answer.find(' ');
    ASSERT_NE(sp, std::string::npos) << "no answer to " << target;
    const int status = std::stoi(answer.substr(sp + 1, 3));
    EXPECT_TRUE(status == 404 || status == 400) << target << " -> " << status;
    EXPECT_NE(answer.find("\"error\""), std::string::npos) << target;
  }
  expect_serving(port);
}

TEST(Security, RequestHeaderBodyAndMessageSizesAreLimited) {
  TempDir dir;
  ServerProcess server(dir.path(), {"--max-body", "4096", "--max-message", "1024"});
  const auto port = server.port();
  // body: 413 with its error document
  const HttpResult big = http(port, "POST", "/api/sessions", std::string(5000, ' '));
  EXPECT_EQ(big.status, 413);
  EXPECT_EQ(big.body_json()["error"]["code"], "payload_too_large");
  // one header line, and the whole head: cut at 16 KiB with a 400
  for (const std::string& extra :
       {"X-Big: " + std::string(20000, 'a') + "\r\n", [] {
          std::string many;
          for (int i = 0; i < 400; ++i) many += "X-H" + std::to_string(i) + ": " + std::string(60, 'b') + "\r\n";
          return many;
        }()}) {
    const std::string answer = get_raw(port, "/api/health", extra);
    EXPECT_EQ(answer.rfind("HTTP/1.1 400", 0), 0u) << answer.substr(0, 100);
    EXPECT_NE(answer.find("invalid_parameter"), std::string::npos);
  }
  // a request target longer than the head limit
  EXPECT_EQ(get_raw(port, "/api/runs?x=" + std::string(20000, 'c')).rfind("HTTP/1.1 400", 0), 0u);
  // WebSocket: a message over the limit is answered message_too_large and closed 1009; far over,
  // closed 1009 by the WebSocket layer without reading it whole
  //
  // Far over, Beast 1.74 fails the read, sends the 1009 close frame and tears the connection
  // down. Its teardown (websocket/impl/teardown.hpp) leaves its drain loop after the first
  // successful read_some: the loop tests the coroutine's `bytes_transferred`, which is always 0
  // there, not the read's result. The socket is then closed with the rest of the 64 KB unread,
  // the kernel answers with a reset, and a reset can destroy the close frame in the client's
  // receive queue. The client then sees the connection end without a code (0). That happened
  // once under load in a fresh check (session 14). So an attempt that ends in a reset is made
  // again, up to three times; any close code it does read must be 1009.
  for (const std::size_t size : {std::size_t(1500), std::size_t(64 * 1024)}) {
    int code = 0;
    for (int attempt = 0; attempt < (size < 2048 ? 1 : 3) && code == 0; ++attempt) {
      const json c = create_session(port, "paper_marks_inboard");
      WsClient ws(port, c["ws_url"].get<std::string>());
      ASSERT_EQ(ws.upgrade_status(), 101);
      ASSERT_TRUE(ws.next_of_type("hello").has_value());
      ws.send_text(R"({"type":"ping","t_client":1,"pad":")" + std::string(size, 'p') + "\"}");
      if (size < 2048) {
        const auto e = ws.next_of_type("error");
        ASSERT_TRUE(e.has_value());
        EXPECT_EQ((*e)["code"], "message_too_large");
      }
      code = ws.wait_closed(5s);
    }
    EXPECT_EQ(code, 1009) << size;
  }
  expect_serving(port);
}

TEST(Security, ADatabaseErrorGivesAStableInternalErrorWithoutItsText) {
  TempDir dir;
  ServerProcess server(dir.path(), {"--admin-key", kKey, "--workers", "0"});
  const auto port = server.port();
  ASSERT_EQ(http(port, "GET", "/api/runs", {}, {{"Authorization", "Bearer " + kKey}}).status, 200);
  // another process breaks the schema under the running server
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open((dir.path() / "rovlab.db").c_str(), &db), SQLITE_OK);
  sqlite3_busy_timeout(db, 5000);
  char* err = nullptr;
  const int rc = sqlite3_exec(db, "ALTER TABLE runs RENAME TO runs_gone; ALTER TABLE jobs RENAME TO jobs_gone;",
                              nullptr, nullptr, &err);
  ASSERT_EQ(rc, SQLITE_OK) << (err ? err : "");
  sqlite3_close(db);
  const std::vector<std::pair<std::string, std::string>> reads = {
      {"/api/runs", kKey}, {"/api/runs/abc", kKey}, {"/api/runs/abc/inputs", kKey}, {"/api/jobs", kKey}};
  for (const auto& [target, key] : reads) {
    std::vector<std::pair<std::string, std::string>> h;
    if (!key.empty()) h.push_back({"Authorization", "Bearer " + key});
    const HttpResult r = http(port, "GET", target, {}, h);
    EXPECT_EQ(r.status, 500) << target << " " << r.body;
    const json b = r.body_json();
    ASSERT_TRUE(b.is_object() && b.contains("error")) << r.body;
    EXPECT_EQ(b["error"]["code"], "internal");
    for (const char* leak : {"runs", "jobs", "table", "sqlite", "SQL", "no such"})
      EXPECT_EQ(b["error"]["message"].get<std::string>().find(leak), std::string::npos) << r.body;
  }
  // the detail went to the log, for the operator
  EXPECT_NE(server.log().find("no such table"), std::string::npos) << server.log();
  expect_serving(port);
}

// found in this review: a path whose %-escapes decode to invalid UTF-8 was echoed into the
// error document, whose serialisation threw, and the server died of one request
TEST(Security, InvalidUtf8InAPathIsAnErrorNotACrash) {
  TempDir dir;
  ServerProcess server(dir.path());
  const auto port = server.port();
  for (const std::string& target : std::vector<std::string>{"/%ff", "/api/runs/%c3", "/api/scenarios/%e2%82", "/api/%80%80",
                                   "/no%fe%ffsuch"}) {
    const std::string answer = get_raw(port, target);
    ASSERT_FALSE(answer.empty()) << "no answer to " << target;
    const int status = std::stoi(answer.substr(answer.find(' ') + 1, 3));
    EXPECT_EQ(status, 400) << target << " -> " << answer.substr(0, 300);
    expect_serving(port);
  }
  // and the WebSocket upgrade path, which echoes the session id
  const std::string upgrade =
      "GET /ws/sessions/%ff%fe?token=x HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: Upgrade\r\nUpgrade: websocket\r\n"
      "Sec-WebSocket-Version: 13\r\nSec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\n\r\n";
  const std::string answer = raw_request(port, upgrade);
  EXPECT_EQ(answer.rfind("HTTP/1.1 400", 0), 0u) << answer.substr(0, 300);
  EXPECT_NE(answer.find("invalid_parameter"), std::string::npos) << answer.substr(0, 300);
  // an Origin of invalid UTF-8 on an upgrade: refused, not echoed
  const json c = create_session(port, "paper_marks_inboard");
  // a WebSocket message of an unknown type whose 64-byte echo would cut a UTF-8 sequence (it
  // threw in the session's strand and terminated the server)
  {
    const json s = create_session(port, "paper_marks_inboard");
    WsClient ws(port, s["ws_url"].get<std::string>());
    ASSERT_EQ(ws.upgrade_status(), 101);
    std::string type = "a";
    for (int i = 0; i < 40; ++i) type += "\xc3\xa9";
    ws.send({{"type", type}});
    const auto e = ws.next_of_type("error");
    ASSERT_TRUE(e.has_value()) << "no answer: the server died?";
    EXPECT_EQ((*e)["code"], "unknown_type");
    expect_serving(port);
  }
  const std::string bad_origin = raw_request(
      port, "GET " + c["ws_url"].get<std::string>() +
                " HTTP/1.1\r\nHost: 127.0.0.1\r\nOrigin: http://\xff\xfe\r\nConnection: Upgrade\r\n"
                "Upgrade: websocket\r\nSec-WebSocket-Version: 13\r\nSec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\n\r\n");
  EXPECT_EQ(bad_origin.rfind("HTTP/1.1 403", 0), 0u) << bad_origin.substr(0, 300);
  expect_serving(port);
}

// levels of {"a": ...} around 1, as a text
std::string nested_objects(std::size_t levels) {
  std::string t;
  t.reserve(levels * 6 + 1);
  for (std::size_t i = 0; i < levels; ++i) t += "{\"a\":";
  t += "1";
  t.append(levels, '}');
  return t;
}

// issue 11: 58,000 nested objects inside a field value (under the body limit) overflowed the
// stack and killed the server without a log line, with no credential; the same at the top level
// was refused. Every JSON text is now parsed with a depth limit (64 levels) enforced while parsing.
TEST(Security, DeeplyNestedBodiesAreRefusedNotACrash) {
  TempDir dir;
  ServerProcess server(dir.path(), {"--admin-key", kKey, "--workers", "0"});
  const auto port = server.port();
  const std::string deep = nested_objects(100000);  // 600 kB, under the 1 MiB body limit
  ASSERT_LT(deep.size() + 100, std::size_t(1) << 20);
  struct Case {
    std::string target, body, key;
  };
  const std::vector<Case> cases = {
      {"/api/sessions", "{\"scenario\": " + deep + "}", ""},  // no credential at all
      {"/api/experiments", "{\"name\": \"e\", \"trials\": [{\"scenario\": " + deep + "}]}", kKey},
      {"/api/batches", "{\"scenarios\": [" + deep + "]}", kKey},
      {"/api/jobs", "{\"run_id\": \"r\", \"modes\": " + deep + "}", kKey},
      {"/api/sessions", "[" + deep + "]", ""},  // at the top level as well
  };
  for (const auto& c : cases) {
    std::vector<std::pair<std::string, std::string>> h;
    if (!c.key.empty()) h.push_back({"Authorization", "Bearer " + c.key});
    const HttpResult r = http(port, "POST", c.target, c.body, h, 30s);
    EXPECT_EQ(r.status, 400) << c.target << " " << r.body.substr(0, 300);
    const json b = r.body_json();
    ASSERT_TRUE(b.is_object() && b.contains("error")) << c.target << " " << r.body.substr(0, 300);
    EXPECT_EQ(b["error"]["code"], "invalid_json") << c.target;
    EXPECT_NE(b["error"]["message"].get<std::string>().find("deeper than 64 levels"), std::string::npos)
        << c.target << " " << r.body;
    expect_serving(port);
  }
  // a WebSocket message nested as deep as its size limit allows (8 KiB of '[')
  const json s = create_session(port, "paper_marks_inboard");
  WsClient ws(port, s["ws_url"].get<std::string>());
  ASSERT_EQ(ws.upgrade_status(), 101);
  ws.send_text("{\"type\":\"ping\",\"t_client\":" + std::string(4000, '[') + std::string(4000, ']') + "}");
  const auto e = ws.next_of_type("error");
  ASSERT_TRUE(e.has_value()) << "no answer: the server died?";
  EXPECT_EQ((*e)["code"], "invalid_json");
  EXPECT_NE((*e)["message"].get<std::string>().find("deeper than 64 levels"), std::string::npos) << e->dump();
  // the session goes on
  ws.send({{"type", "ping"}, {"t_client", 1.0}});
  EXPECT_TRUE(ws.next_of_type("pong").has_value());
  // documents of real depth still work: an inline scenario (vehicle, thrusters, positions)
  json inline_doc = http(port, "GET", "/api/scenarios/paper_marks_inboard").body_json();
  inline_doc["vehicle"] = http(port, "GET", "/api/vehicles/bluerov2_heavy").body_json();
  inline_doc["duration"] = 5;
  EXPECT_EQ(http(port, "POST", "/api/sessions", json({{"scenario", inline_doc}}).dump()).status, 201);
  expect_serving(port);
  EXPECT_EQ(server.stop(), 0) << server.log();
}

// issue 11: anyone could label a free run with a participant code (then it appeared under
// ?participant=P1 beside that participant's trials). Only the admin key may now; a participant's
// own runs come from their access code (POST /api/participant/trials/{index}/session).
TEST(Security, OnlyTheAdminKeyLabelsAFreeRunWithAParticipantCode) {
  TempDir dir;
  ServerProcess server(dir.path(), {"--admin-key", kKey, "--workers", "0"});
  const auto port = server.port();
  const std::string body = R"({"scenario": "paper_marks_inboard", "participant": "P1"})";
  for (const auto& h : std::vector<std::vector<std::pair<std::string, std::string>>>{
           {}, {{"Authorization", "Bearer not-the-key-0123456789abcdef"}}, {{"Authorization", "Basic " + kKey}}}) {
    const HttpResult r = http(port, "POST", "/api/sessions", body, h);
    EXPECT_EQ(r.status, 403) << r.body;
    const json b = r.body_json();
    ASSERT_TRUE(b.is_object() && b.contains("error")) << r.body;
    EXPECT_EQ(b["error"]["code"], "forbidden");
    EXPECT_EQ(b["error"]["field"], "/participant");
    EXPECT_NE(b["error"]["message"].get<std::string>().find("admin key"), std::string::npos) << r.body;
  }
  EXPECT_EQ(http(port, "GET", "/api/sessions").body_json()["sessions"].size(), 0u) << "a refused session was opened";
  // free play without a code needs no credential; with the admin key the code is taken
  EXPECT_EQ(http(port, "POST", "/api/sessions", R"({"scenario": "paper_marks_inboard"})").status, 201);
  EXPECT_EQ(http(port, "POST", "/api/sessions", body, {{"Authorization", "Bearer " + kKey}}).status, 201);
}

}  // namespace
}  // namespace rovlab::test

// Fault tests: hostile or broken clients against the real `rovlab serve`. A WebSocket client that
// never reads, or a connection that sends half an HTTP request and stalls, cannot grow the
// server's memory without bound (per-connection send queues, timeouts); 1,000 attempts past the
// session limit are refused cleanly, and the server goes on serving. Idle connections past the
// file-descriptor limit neither spin the accept loop nor flood the log, and the server still
// answers; past --max-connections new connections get 503; silent ones are closed early.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <atomic>
#include <cstdio>
#include <thread>

#include "../server/live_driver.hpp"
#include "fault_util.hpp"

namespace rovlab::test {
namespace {

// the runs need the admin key (PROTOCOL.md, "Authorisation")
const std::string kKey = "fault-admin-key-0123456789abcdef";
const std::vector<std::pair<std::string, std::string>> kAdmin = {{"Authorization", "Bearer " + kKey}};

// a raw loopback TCP connection (no HTTP client in the way), closed on destruction
struct RawConn {
  int fd = -1;
  explicit RawConn(unsigned short port) {
    fd = ::socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(port);
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    if (::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
      ::close(fd);
      fd = -1;
    }
  }
  ~RawConn() {
    if (fd >= 0) ::close(fd);
  }
  RawConn(const RawConn&) = delete;
  RawConn& operator=(const RawConn&) = delete;
  bool send_all(const std::string& s) const {
    std::size_t off = 0;
    while (off < s.size()) {
      const ssize_t n = ::send(fd, s.data() + off, s.size() - off, MSG_NOSIGNAL);
      if (n <= 0) return false;
      off += std::size_t(n);
    }
    return true;
  }
  // what the server sends until it closes (or timeout); closed = true if it closed
  std::string read_until_closed(std::chrono::milliseconds timeout, bool& closed) const {
    std::string out;
    closed = false;
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    while (true) {
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now());
      if (left.count() <= 0) return out;
      pollfd p{fd, POLLIN, 0};
      if (::poll(&p, 1, int(left.count())) <= 0) return out;
      char buf[4096];
      const ssize_t n = ::recv(fd, buf, sizeof buf, 0);
      if (n <= 0) {
        closed = true;
        return out;
      }
      out.append(buf, std::size_t(n));
    }
  }
};

void expect_serving(unsigned short port) {
  const HttpResult h = http(port, "GET", "/api/health");
  EXPECT_EQ(h.status, 200) << h.body;
  EXPECT_EQ(h.body_json().value("status", ""), "ok") << h.body;
}

TEST(FaultLimits, WebSocketClientsThatNeverReadCannotGrowServerMemory) {
  TempDir dir;
  // no reconnect grace: the stalled write ends the session at once (the grace is fault_clients_test's)
  ServerProcess server(dir.path(), {"--send-queue", "16", "--write-timeout", "2", "--idle-timeout", "600",
                                    "--reconnect-grace", "0", "--admin-key", kKey});
  const auto port = server.port();
  const int pid = child_server_pid();
  ASSERT_GT(pid, 0);
  // eight clients that connect, start their session and never read a frame
  WsClient::Options opt;
  opt.receive_buffer = 4096;
  std::vector<std::string> ids;
  std::vector<std::unique_ptr<WsClient>> silent;
  for (int i = 0; i < 8; ++i) {
    const json c = create_session(port, short_scenario(port, "paper_marks_external", 120.0));
    ids.push_back(c["id"]);
    silent.push_back(std::make_unique<WsClient>(port, c["ws_url"].get<std::string>(), opt));
    ASSERT_EQ(silent.back()->upgrade_status(), 101);
    silent.back()->send({{"type", "start"}});
  }
  const long rss0 = rss_kib(pid);
  // the frames back up: queues drop old frames, then the stalled write closes the connection and
  // the session ends as aborted; memory meanwhile stays put
  long peak = rss0;
  for (int i = 0; i < 40; ++i) {
    std::this_thread::sleep_for(100ms);
    peak = std::max(peak, rss_kib(pid));
  }
  std::vector<std::string> statuses;
  for (const auto& id : ids) {
    json run;
    for (int i = 0; i < 100; ++i) {
      const HttpResult r = http(port, "GET", "/api/runs/" + id, {}, kAdmin);
      if (r.status == 200 && r.body_json().value("status", "") != "running") {
        run = r.body_json();
        break;
      }
      std::this_thread::sleep_for(100ms);
    }
    ASSERT_TRUE(run.is_object()) << "session " << id << " did not end after its writes stalled";
    EXPECT_EQ(run["status"], "aborted");
    EXPECT_GT(run["live"]["frames_dropped"].get<std::int64_t>(), 0) << run["live"].dump();
  }
  std::printf("silent WebSocket clients: 8 sessions, server RSS %ld KiB at start, peak %ld KiB (+%ld KiB)\n",
              rss0, peak, peak - rss0);
  EXPECT_LT(peak - rss0, 32 * 1024);
  expect_serving(port);
}

TEST(FaultLimits, HalfSentHttpRequestsAreTimedOutAndBounded) {
  TempDir dir;
  ServerProcess server(dir.path(), {"--http-timeout", "1.5"});
  const auto port = server.port();
  const int pid = child_server_pid();
  ASSERT_GT(pid, 0);
  const long rss0 = rss_kib(pid);
  // 300 connections that send half a request head, 100 that announce a body and send a part
  std::vector<std::unique_ptr<RawConn>> stalled;
  for (int i = 0; i < 300; ++i) {
    stalled.push_back(std::make_unique<RawConn>(port));
    ASSERT_GE(stalled.back()->fd, 0);
    ASSERT_TRUE(stalled.back()->send_all("GET /api/health HTTP/1.1\r\nHost: 127.0.0.1\r\nX-Slow: "));
  }
  for (int i = 0; i < 100; ++i) {
    stalled.push_back(std::make_unique<RawConn>(port));
    ASSERT_GE(stalled.back()->fd, 0);
    ASSERT_TRUE(stalled.back()->send_all(
        "POST /api/sessions HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\n"
        "Content-Length: 900000\r\n\r\n{\"scenario\":\"" + std::string(60000, 'x')));
  }
  expect_serving(port);  // meanwhile: served
  const long mid = rss_kib(pid);
  // every stalled connection is closed by the server after the timeout, without an answer
  int closed_count = 0;
  for (auto& c : stalled) {
    bool closed = false;
    c->read_until_closed(5s, closed);
    if (closed) ++closed_count;
  }
  EXPECT_EQ(closed_count, int(stalled.size()));
  const long after = rss_kib(pid);
  std::printf("half-sent HTTP requests: %zu connections, server RSS %ld KiB before, %ld KiB with them open, "
              "%ld KiB after the timeout; %d closed by the server\n",
              stalled.size(), rss0, mid, after, closed_count);
  EXPECT_LT(mid - rss0, 96 * 1024);
  // an endless header is cut at the header limit with a 400, not buffered
  RawConn big(port);
  ASSERT_TRUE(big.send_all("GET /api/health HTTP/1.1\r\nHost: 127.0.0.1\r\nX-Big: " + std::string(64 * 1024, 'a')));
  bool closed = false;
  const std::string answer = big.read_until_closed(5s, closed);
  EXPECT_TRUE(closed);
  EXPECT_NE(answer.find("HTTP/1.1 400"), std::string::npos) << answer.substr(0, 200);
  EXPECT_NE(answer.find("invalid_parameter"), std::string::npos) << answer.substr(0, 400);
  expect_serving(port);
}

TEST(FaultLimits, AThousandAttemptsPastTheSessionLimitAreRefusedCleanly) {
  TempDir dir;
  ServerProcess server(dir.path(), {"--max-sessions", "2", "--idle-timeout", "600"});
  const auto port = server.port();
  const int pid = child_server_pid();
  ASSERT_GT(pid, 0);
  std::vector<json> held;
  for (int i = 0; i < 2; ++i) held.push_back(create_session(port, "paper_marks_inboard"));
  const long rss0 = rss_kib(pid);
  // 1,000 POST /api/sessions from four threads, each on a fresh connection
  std::atomic<int> refused{0}, other{0};
  std::vector<std::thread> threads;
  for (int t = 0; t < 4; ++t) {
    threads.emplace_back([&] {
      for (int i = 0; i < 250; ++i) {
        const HttpResult r = http(port, "POST", "/api/sessions", R"({"scenario":"paper_marks_inboard"})");
        const json b = r.body_json();
        if (r.status == 503 && b.is_object() && b.contains("error") && b["error"].value("code", "") == "server_full" &&
            !b["error"].value("message", "").empty())
          ++refused;
        else
          ++other;
      }
    });
  }
  for (auto& t : threads) t.join();
  // and 1,000 WebSocket upgrades onto a session that already has its connection, or a wrong token
  LiveDriver owner(port, held[0]);
  ASSERT_EQ(owner.ws.upgrade_status(), 101);
  int ws_refused = 0;
  for (int i = 0; i < 1000; ++i) {
    const std::string url = i % 2 ? held[0]["ws_url"].get<std::string>()
                                  : "/ws/sessions/" + held[1]["id"].get<std::string>() + "?token=" + std::string(64, 'f');
    WsClient c(port, url);
    if (c.upgrade_status() == (i % 2 ? 409 : 401)) ++ws_refused;
  }
  const long after = rss_kib(pid);
  std::printf("past the session limit: %d of 1000 POST /api/sessions refused 503 server_full (%d otherwise); "
              "%d of 1000 extra WebSocket upgrades refused (409/401); server RSS %ld -> %ld KiB\n",
              refused.load(), other.load(), ws_refused, rss0, after);
  EXPECT_EQ(refused.load(), 1000);
  EXPECT_EQ(ws_refused, 1000);
  EXPECT_LT(after - rss0, 32 * 1024);
  // still serving: the held sessions work, and a freed slot is taken again
  expect_serving(port);
  auto h = owner.ws.next_of_type("hello");
  ASSERT_TRUE(h.has_value());
  owner.ws.send({{"type", "ping"}, {"t_client", 1.0}});
  EXPECT_TRUE(owner.ws.next_of_type("pong").has_value());
  const HttpResult del = http(port, "DELETE", "/api/sessions/" + held[1]["id"].get<std::string>(), {},
                              {{"Authorization", "Bearer " + held[1]["token"].get<std::string>()}});
  EXPECT_EQ(del.status, 200) << del.body;
  const HttpResult again = http(port, "POST", "/api/sessions", R"({"scenario":"paper_marks_inboard"})");
  EXPECT_EQ(again.status, 201) << again.body;
}

// Issue 11: under `prlimit --nofile=256` with 300 idle connections held, the accept loop spun on
// EMFILE (a core, "accept: Too many open files" over a million times in 8 s) and answered no one.
// Now: at --max-connections (by default derived from the descriptor limit) the longest-idle
// connection makes room for a new one; past the descriptor limit itself (--max-connections set
// above it) idle connections are closed for new ones too, the accept loop backs off, and its
// errors are logged at most once a second.
TEST(FaultLimits, AnFdLimitedServerWith300IdleConnectionsAnswersWithoutSpinning) {
  for (const bool derived : {true, false}) {
    TempDir dir;
    // the idle connections would not time out during the test: the server must cope with them held
    std::vector<std::string> args = {"--first-byte-timeout", "120", "--http-timeout", "120", "--workers", "0"};
    if (!derived) args.insert(args.end(), {"--max-connections", "100000"});
    const char* mode = derived ? "default --max-connections" : "--max-connections 100000 (EMFILE)";
    std::unique_ptr<ServerProcess> server;
    {
      ScopedFdLimit limit(256);  // as `prlimit --nofile=256 rovlab serve ...`
      server = std::make_unique<ServerProcess>(dir.path(), args);
    }
    const auto port = server->port();
    const int pid = child_server_pid();
    ASSERT_GT(pid, 0);
    ASSERT_EQ(fd_limit_of(pid), 256);
    std::vector<std::unique_ptr<RawConn>> idle;
    for (int i = 0; i < 300; ++i) {
      idle.push_back(std::make_unique<RawConn>(port));
      ASSERT_GE(idle.back()->fd, 0);
    }
    std::this_thread::sleep_for(1s);  // the server takes them in (and, the second time, runs out of descriptors)
    const std::size_t log0 = server->log().size();
    const double cpu0 = cpu_seconds(pid);
    const auto t0 = std::chrono::steady_clock::now();
    double worst_ms = 0, sum_ms = 0;
    int answered = 0;
    const int n = 10;
    for (int i = 0; i < n; ++i) {
      const auto a = std::chrono::steady_clock::now();
      const HttpResult h = http(port, "GET", "/api/health", {}, {}, 5s);
      const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - a).count();
      worst_ms = std::max(worst_ms, ms);
      sum_ms += ms;
      if (h.status == 200) ++answered;
      std::this_thread::sleep_for(300ms);
    }
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const double cpu = cpu_seconds(pid) - cpu0;
    const std::size_t logged = server->log().size() - log0;
    std::printf("fd limit 256, 300 idle connections held, %s: /api/health %d of %d answered 200, mean %.1f ms, "
                "worst %.1f ms; server CPU %.3f s over %.1f s (%.1f %% of a core); %zu bytes logged\n",
                mode, answered, n, sum_ms / n, worst_ms, cpu, wall, 100 * cpu / wall, logged);
    EXPECT_EQ(answered, n);
    EXPECT_LT(worst_ms, 2000.0);  // the goal is 100 ms; this bound holds on a loaded 2-core machine
    EXPECT_LT(cpu / wall, 0.25);  // an idle server; the spinning loop took a whole core
    EXPECT_LT(logged, 4096u);     // at most a line a second (the loop logged 2.7 MB/s)
    idle.clear();
    expect_serving(port);
    EXPECT_EQ(server->stop(), 0) << server->log().substr(0, 2000);
  }
}

TEST(FaultLimits, PastMaxConnectionsIdleOnesMakeRoomBusyOnesGet503AndItRecovers) {
  TempDir dir;
  ServerProcess server(dir.path(), {"--max-connections", "8", "--first-byte-timeout", "60", "--http-timeout", "60"});
  const auto port = server.port();
  EXPECT_NE(server.log().find("at most 8 connections"), std::string::npos) << server.log();
  // eight idle connections: a ninth takes the place of the one idle longest
  std::vector<std::unique_ptr<RawConn>> idle;
  for (int i = 0; i < 8; ++i) {
    idle.push_back(std::make_unique<RawConn>(port));
    ASSERT_GE(idle.back()->fd, 0);
    std::this_thread::sleep_for(20ms);
  }
  std::this_thread::sleep_for(300ms);
  expect_serving(port);
  bool first_closed = false;
  idle.front()->read_until_closed(2s, first_closed);
  EXPECT_TRUE(first_closed) << "the longest-idle connection was not the one closed";
  idle.clear();
  std::this_thread::sleep_for(300ms);
  // eight busy connections (half a request each): the next ones get 503 and are closed
  std::vector<std::unique_ptr<RawConn>> busy;
  for (int i = 0; i < 8; ++i) {
    busy.push_back(std::make_unique<RawConn>(port));
    ASSERT_TRUE(busy.back()->send_all("GET /api/health HTTP/1.1\r\nHost: 127.0.0.1\r\nX-Slow: "));
  }
  std::this_thread::sleep_for(300ms);
  int refused = 0;
  for (int i = 0; i < 20; ++i) {
    RawConn extra(port);
    ASSERT_TRUE(extra.send_all("GET /api/health HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n"));
    bool closed = false;
    const std::string answer = extra.read_until_closed(5s, closed);
    EXPECT_TRUE(closed);
    if (answer.rfind("HTTP/1.1 503", 0) == 0 && answer.find("\"too_many_connections\"") != std::string::npos &&
        answer.find("Retry-After: 1") != std::string::npos)
      ++refused;
    else
      ADD_FAILURE() << answer.substr(0, 400);
  }
  EXPECT_EQ(refused, 20);
  // the busy ones go: the server serves again
  busy.clear();
  std::this_thread::sleep_for(300ms);
  expect_serving(port);
  std::printf("past --max-connections 8: %d of 20 new connections refused 503 too_many_connections while 8 were "
              "busy; served again once they closed\n",
              refused);
}

TEST(FaultLimits, AConnectionThatSendsNothingIsClosedAfterTheFirstByteTimeout) {
  TempDir dir;
  ServerProcess server(dir.path(), {"--first-byte-timeout", "0.5", "--http-timeout", "10"});
  const auto port = server.port();
  RawConn silent(port), slow(port);
  ASSERT_TRUE(slow.send_all("GET /api/health HTTP/1.1\r\n"));
  const auto t0 = std::chrono::steady_clock::now();
  bool closed = false;
  silent.read_until_closed(5s, closed);
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_TRUE(closed);
  EXPECT_GT(s, 0.3);
  EXPECT_LT(s, 4.0);
  // a request begun is under --http-timeout: still open, and answered when it is finished
  closed = false;
  slow.read_until_closed(1s, closed);
  EXPECT_FALSE(closed) << "a request in progress was cut by the first-byte timeout";
  ASSERT_TRUE(slow.send_all("Host: 127.0.0.1\r\n\r\n"));
  pollfd p{slow.fd, POLLIN, 0};
  ASSERT_EQ(::poll(&p, 1, 5000), 1);
  char buf[512];
  const ssize_t n = ::recv(slow.fd, buf, sizeof buf, 0);
  ASSERT_GT(n, 0);
  EXPECT_EQ(std::string(buf, std::size_t(n)).rfind("HTTP/1.1 200", 0), 0u);
  // kept alive afterwards: the wait for the next request is --http-timeout, not the first byte's
  closed = false;
  slow.read_until_closed(1500ms, closed);
  EXPECT_FALSE(closed) << "a kept-alive connection was closed by the first-byte timeout";
  std::printf("first-byte timeout 0.5 s: a silent connection closed after %.2f s\n", s);
}

}  // namespace
}  // namespace rovlab::test

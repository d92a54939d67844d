// Test helpers for the server integration tests: the real `rovlab serve` as a child process on
// 127.0.0.1 with port 0 and a temporary data folder, and small HTTP and WebSocket clients (Beast)
// whose every wait is bounded.
#pragma once

#include <chrono>
#include <cstdint>
#include <deque>
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

namespace rovlab::test {

using namespace std::chrono_literals;
using nlohmann::json;

// a fresh folder under the system temp folder, removed on destruction
class TempDir {
 public:
  TempDir();
  ~TempDir();
  const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_;
};

// the database the servers of a data folder use: sqlite:DIR/rovlab.db, or in postgres mode
// (test_db.hpp) the folder's own PostgreSQL database (made at the first call; its URI)
std::string database_target(const std::filesystem::path& data_dir);

// A child process of the rovlab binary, its stderr in a log file: started and waited for (the
// rest of the line its stdout prints after `marker`); stopped with SIGTERM on stop() or
// destruction.
class ChildProcess {
 public:
  ChildProcess(std::vector<std::string> argv, const std::filesystem::path& log, const std::string& marker);
  ~ChildProcess();
  ChildProcess(const ChildProcess&) = delete;
  ChildProcess& operator=(const ChildProcess&) = delete;

  int pid() const { return pid_; }  // -1 once stopped
  const std::string& line() const { return line_; }
  // SIGTERM, then waits (SIGKILL after timeout); the exit status, or -1 if it had to be killed
  int stop(std::chrono::milliseconds timeout = 20s);
  // SIGKILL: a crash
  void kill();
  std::string log_text() const;  // what it wrote on stderr

 private:
  int pid_ = -1;
  std::string line_;
  std::filesystem::path log_;
};

// `rovlab serve --host 127.0.0.1 --port 0 --data-dir DIR ARGS...`, started and waited for (its
// printed URL); stopped with SIGTERM on stop() or destruction. exe: the rovlab binary (empty: the
// build's). Also the server of the soak and the load benchmark (rovlab_soak, load_bench).
// In postgres mode (ROVLAB_TEST_BACKEND=postgres, test_db.hpp) and unless ARGS name a
// --database, it serves a PostgreSQL database of the data folder's own (made at the first start
// in it, so a restart finds the same data; dropped with the TempDir), named `--instance t` unless
// ARGS name one (so that a restart takes over the runs its crash left, as on SQLite).
class ServerProcess {
 public:
  ServerProcess(const std::filesystem::path& data_dir, std::vector<std::string> args = {}, std::string exe = {});

  unsigned short port() const { return port_; }
  int pid() const { return child_.pid(); }  // -1 once stopped
  const std::string& url() const { return url_; }
  // SIGTERM, then waits (SIGKILL after timeout); the exit status, or -1 if it had to be killed
  int stop(std::chrono::milliseconds timeout = 20s);
  // SIGKILL: a crash
  void kill();
  std::string log() const;  // what it wrote on stderr

 private:
  ChildProcess child_;
  unsigned short port_ = 0;
  std::string url_;
};

// `rovlab worker --database DB ARGS...` on the data folder's database (database_target) unless
// ARGS name a --database,
// started and waited for (its "running" line); stopped with SIGTERM on stop() or destruction.
class WorkerProcess {
 public:
  WorkerProcess(const std::filesystem::path& data_dir, std::vector<std::string> args = {}, std::string exe = {});

  int pid() const { return child_.pid(); }
  int stop(std::chrono::milliseconds timeout = 20s) { return child_.stop(timeout); }
  void kill() { child_.kill(); }
  std::string log() const { return child_.log_text(); }

 private:
  ChildProcess child_;
};

struct HttpResult {
  int status = 0;
  std::string body;
  std::string content_type;
  std::string allow;  // the Allow header (a 405 names the resource's methods)
  std::string disposition;  // the Content-Disposition header (a download names its file)
  json body_json() const { return json::parse(body, nullptr, false); }
};

// one request on a fresh connection, bounded by timeout; headers as name/value pairs
HttpResult http(unsigned short port, const std::string& method, const std::string& target,
                const std::string& body = {},
                const std::vector<std::pair<std::string, std::string>>& headers = {},
                std::chrono::milliseconds timeout = 15s);

// A WebSocket client. Messages are read only while a call waits (next, poll, ...), so a client
// that never calls them is a client that never reads.
class WsClient {
 public:
  struct Options {
    std::string origin;        // Origin header (none if empty)
    int receive_buffer = 0;    // SO_RCVBUF before connecting (0: the kernel's)
    // TCP_NODELAY, as browsers set it on a WebSocket: without it Nagle's algorithm holds a small
    // message while an earlier one is unacknowledged, i.e. until the server's next frame carries
    // the ACK (on average half a frame interval of simulated time at any time scale)
    bool no_delay = false;
  };
  WsClient(unsigned short port, const std::string& target);
  WsClient(unsigned short port, const std::string& target, const Options& opt);
  ~WsClient();

  int upgrade_status() const;      // 101 when accepted, else the HTTP status of the refusal
  const std::string& refusal_body() const;
  bool is_open() const;

  void send_text(const std::string& text, std::chrono::milliseconds timeout = 5s);
  void send_binary(const std::string& data, std::chrono::milliseconds timeout = 5s);
  void send(const json& j) { send_text(j.dump()); }
  // the next message, or nullopt on timeout or when closed
  std::optional<json> next(std::chrono::milliseconds timeout = 5s);
  // the next message of that type (others are kept in skipped()), or nullopt
  std::optional<json> next_of_type(const std::string& type, std::chrono::milliseconds timeout = 5s);
  // reads what has arrived without waiting; returns the messages
  std::vector<json> poll();
  // waits until the server closes (or timeout); the close code, or 0
  int wait_closed(std::chrono::milliseconds timeout = 5s);
  int close_code() const;
  void close();  // our close handshake, bounded
  void drop();   // abrupt: close the socket

  const std::vector<json>& skipped() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// wall clock now [Unix ms]
double now_ms();

// GET /api/scenarios/{name} with duration set: a short live scenario
json short_scenario(unsigned short port, const std::string& name, double duration);

// POST /api/sessions {"scenario": scenario}; the 201 body (asserts the status)
json create_session(unsigned short port, const json& scenario);

}  // namespace rovlab::test

// The server: one port for HTTP (REST, static files of web/) and WebSocket (live sessions), shaped
// like Beast's chat-multi/advanced examples (listener -> http_session -> websocket_session, a
// registry of live sessions). Beast stays behind this header (pimpl): only the net TUs see it.
#pragma once

#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "rovlab/live/live.hpp"

namespace rovlab::net {

struct ServerConfig {
  std::string host = "127.0.0.1";
  unsigned short port = 8080;                  // 0: an ephemeral port
  std::filesystem::path data_dir = "data";     // the admin key; the default database data_dir/rovlab.db
  // the database (storage::open_db's target): "sqlite:PATH", "postgresql://..."; empty:
  // sqlite:data_dir/rovlab.db
  std::string database;
  int io_threads = 2;                          // threads running the I/O and the sessions
  int pack_sessions = 500;                     // live sessions a thread takes before the next (live::IoPool)
  int blocking_threads = 2;                    // database reads and scenario building
  int workers = 1;                             // job worker threads (identification); 0: none
  bool worker_sched_idle = true;               // workers SCHED_IDLE (else only niced)
  double job_lease = 30;                       // [s] a claimed job's lease (renewed while held)
  int io_priority = 0;                         // SCHED_RR priority of the I/O threads (0: normal)
  std::string admin_key;                       // required by the job endpoints (Bearer); empty: none
  std::filesystem::path web_root;              // static files (empty: none)
  std::vector<std::string> allowed_origins;    // besides the same host; "*" allows any
  std::size_t max_body = 1 << 20;              // HTTP request body [bytes]
  double http_timeout = 30;                    // reading one HTTP request, from its first byte [s]
  double first_byte_timeout = 5;               // a new connection's wait for its first byte [s]
  std::size_t max_connections = 0;             // open HTTP + WebSocket connections at once;
                                               // 0: default_max_connections(), from RLIMIT_NOFILE
  double write_timeout = 10;                   // one WebSocket write in flight at most [s]
  int socket_send_buffer = 32 * 1024;          // SO_SNDBUF of a WebSocket (0: the kernel's)
  double shutdown_timeout = 10;                // graceful shutdown deadline [s]
  bool check_db_full = false;                  // start-up: PRAGMA integrity_check, not quick_check
  std::string version = "0.1.0";
  live::LiveConfig live;
};

// The default of --max-connections: the soft RLIMIT_NOFILE (`ulimit -n`) less a margin for the
// descriptors that are not connections (the database and its WAL for each reader, writer and
// worker, the listening socket, the reserve descriptor, epoll, stdio), at least 16, at most 65,536.
std::size_t default_max_connections(const ServerConfig& cfg);

// the database a configuration names: cfg.database, else data_dir/rovlab.db
std::string database_target(const ServerConfig& cfg);

class Server {
 public:
  // opens and migrates the database, turns runs left running into interrupted, binds the port;
  // throws (storage::MigrationError, std::system_error, ...) with a clear message
  explicit Server(ServerConfig cfg);
  ~Server();
  Server(const Server&) = delete;
  Server& operator=(const Server&) = delete;

  unsigned short port() const;  // the bound port
  std::string url() const;      // http://host:port
  int recovered_runs() const;   // runs turned interrupted at start-up
  std::size_t max_connections() const;  // the connection limit in force
  // serves until SIGINT/SIGTERM (or shutdown()), then shuts down gracefully; returns 0 if the
  // shutdown finished within its deadline, 1 otherwise
  int run();
  // begins the graceful shutdown (thread-safe)
  void shutdown();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace rovlab::net

// rovlab serve: flags and environment variables -> ServerConfig, then the server until a signal.
#include <fcntl.h>
#include <unistd.h>

#include <charconv>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <optional>
#include <thread>

#include "rovlab/cli/commands.hpp"
#include "rovlab/net/server.hpp"
#include "rovlab/storage/storage.hpp"

namespace rovlab::cli {

namespace {

namespace fs = std::filesystem;

constexpr const char* kHelp =
    "usage: rovlab serve [options]\n"
    "\n"
    "Serves the REST API (/api/...), the live-session WebSockets (/ws/sessions/{id}) and the web\n"
    "client (web/) on one port, with runs stored in SQLite (or PostgreSQL: --database). Prints\n"
    "  rovlab: listening on http://HOST:PORT\n"
    "once it accepts connections. SIGINT/SIGTERM shut it down gracefully: live runs are stored as\n"
    "`interrupted` and their WebSockets closed with 1012 (service restart); a second signal stops\n"
    "at once. Every option can also be set by the environment variable in brackets; an option\n"
    "on the command line wins.\n"
    "\n"
    "  --host ADDR              address to listen on (default 127.0.0.1) [ROVLAB_HOST]\n"
    "  --port N                 port; 0 picks a free one (default 8080) [ROVLAB_PORT]\n"
    "  --data-dir DIR           data folder: the admin key and, unless --database names another, the\n"
    "                           database DIR/rovlab.db (default ./data) [ROVLAB_DATA_DIR]\n"
    "  --database TARGET        sqlite:PATH (an SQLite file, the default sqlite:DIR/rovlab.db) or\n"
    "                           postgresql://USER[:PASSWORD]@HOST[:PORT]/DB[?...] (a PostgreSQL\n"
    "                           server, libpq's URI; the password better in ~/.pgpass or\n"
    "                           PGPASSWORD) [ROVLAB_DATABASE]\n"
    "  --instance NAME          this server's name when several share a --database (1-16 of a-z,\n"
    "                           0-9): its session and run ids start with NAME-, so a reverse proxy\n"
    "                           can send /ws/sessions/NAME-* to it (docs/SCALING.md) [ROVLAB_INSTANCE]\n"
    "  --public-url URL         where clients reach this server's WebSockets (http[s]:// or ws[s]://,\n"
    "                           e.g. https://lab.example/a): the start of the ws_url of its sessions;\n"
    "                           default: a path on the host the client used [ROVLAB_PUBLIC_URL]\n"
    "  --io-threads N           threads for I/O and session ticking (default: cores) [ROVLAB_IO_THREADS]\n"
    "  --pack-sessions N        live sessions an I/O thread takes before the next one is used (they\n"
    "                           share its wake-ups: less CPU per session, a little more lateness);\n"
    "                           past N on every thread, the one with the fewest; 0: always the one\n"
    "                           with the fewest (default 500) [ROVLAB_PACK_SESSIONS]\n"
    "  --workers N              job worker threads (identifications, batch simulations), below the\n"
    "                           I/O threads (see --worker-sched); 0 runs no jobs (default 1)\n"
    "                           [ROVLAB_WORKERS]\n"
    "  --worker-sched idle|nice the workers' scheduling: idle (SCHED_IDLE: they run only on a core\n"
    "                           no I/O thread wants) or nice (+10) (default idle) [ROVLAB_WORKER_SCHED]\n"
    "  --job-lease S            a claimed job's lease: renewed every S/3 while its worker lives; a job\n"
    "                           whose lease runs out (its worker killed, its host lost) is queued\n"
    "                           again by the sweeper of any server or worker (default 30)\n"
    "                           [ROVLAB_JOB_LEASE]\n"
    "  --io-priority N          run the I/O threads (which tick the live sessions) SCHED_RR at\n"
    "                           priority N (1-99), above every normal process of the machine; needs\n"
    "                           CAP_SYS_NICE; 0: normal threads (default 0) [ROVLAB_IO_PRIORITY]\n"
    "  --admin-key KEY          the key the job, batch, experiment and run endpoints require\n"
    "                           (Bearer KEY), at least 16 characters; default: generated at the\n"
    "                           first start, printed once and kept in DIR/admin_key (mode 0600)\n"
    "                           [ROVLAB_ADMIN_KEY]\n"
    "  --web-root DIR           static files to serve (default: the repository's web/, found next to\n"
    "                           the executable) [ROVLAB_WEB_ROOT]\n"
    "  --allowed-origin ORIGIN  a WebSocket Origin allowed besides the server's own host; repeatable;\n"
    "                           \"*\" allows any [ROVLAB_ALLOWED_ORIGINS, comma-separated]\n"
    "limits:\n"
    "  --max-sessions N         live sessions at once; past it POST /api/sessions answers 503\n"
    "                           server_full (default 64) [ROVLAB_MAX_SESSIONS]\n"
    "  --max-message BYTES      largest WebSocket message (default 8192) [ROVLAB_MAX_MESSAGE]\n"
    "  --max-body BYTES         largest HTTP request body (default 1048576) [ROVLAB_MAX_BODY]\n"
    "  --input-rate HZ          input messages per second per session, with a burst of one second's\n"
    "                           worth; other messages get twice that (default 120) [ROVLAB_INPUT_RATE]\n"
    "  --idle-timeout S         a session with no client message for S seconds ends (close 4000)\n"
    "                           (default 120) [ROVLAB_IDLE_TIMEOUT]\n"
    "  --send-queue N           messages queued per WebSocket before old frames are dropped\n"
    "                           (default 16) [ROVLAB_SEND_QUEUE]\n"
    "  --write-timeout S        a WebSocket write stalled this long closes the connection (default 10)\n"
    "                           [ROVLAB_WRITE_TIMEOUT]\n"
    "  --http-timeout S         reading one HTTP request (headers and body, from its first byte),\n"
    "                           writing one answer, or waiting for the next request on a kept-alive\n"
    "                           connection takes at most S seconds, then the connection is closed\n"
    "                           (default 30) [ROVLAB_HTTP_TIMEOUT]\n"
    "  --first-byte-timeout S   a new connection that sends nothing for S seconds is closed\n"
    "                           (default 5) [ROVLAB_FIRST_BYTE_TIMEOUT]\n"
    "  --max-connections N      HTTP and WebSocket connections open at once; past it the connection\n"
    "                           idle longest is closed for the new one, or, if none is idle, the new\n"
    "                           one is answered 503 too_many_connections and closed (default: the\n"
    "                           soft `ulimit -n` less a margin for the database and the workers,\n"
    "                           e.g. 197 of 256) [ROVLAB_MAX_CONNECTIONS]\n"
    "sessions:\n"
    "  --frame-rate HZ          frames per second sent to the client (default 30) [ROVLAB_FRAME_RATE]\n"
    "  --checkpoint-interval S  simulated seconds between checkpoints of a live run (default 5)\n"
    "                           [ROVLAB_CHECKPOINT_INTERVAL]\n"
    "  --timer-grid S           a session's ticks and frames are due on a shared grid of S seconds\n"
    "                           of session time, so that sessions due together wake their I/O\n"
    "                           thread once; each is up to S late; 0: exact (default 0.001)\n"
    "                           [ROVLAB_TIMER_GRID]\n"
    "  --phase-slot S           the frame period is cut into slots of about S seconds of session\n"
    "                           time that all sessions share, and a run starts when its frames fall\n"
    "                           on one, so that an I/O thread sends its sessions' frames in a few\n"
    "                           bursts a period; a run starts up to a slot (about S, at most a\n"
    "                           frame period) after its start message; 0: at once (default 0.004)\n"
    "                           [ROVLAB_PHASE_SLOT]\n"
    "  --reconnect-grace S      a running session whose WebSocket drops (or stalls) waits S seconds\n"
    "                           for its client to reconnect (same URL and token), the stick at zero\n"
    "                           and the gap recorded in the run, then ends as aborted; 0: at once\n"
    "                           (default 10) [ROVLAB_RECONNECT_GRACE]\n"
    "  --stall-timeout S        a running client that stops reading (a write pending S seconds with\n"
    "                           nothing received) or, having acknowledged frames, sends nothing for\n"
    "                           S seconds is dropped into the reconnect grace (default 5)\n"
    "                           [ROVLAB_STALL_TIMEOUT]\n"
    "  --shutdown-timeout S     graceful shutdown deadline (default 10) [ROVLAB_SHUTDOWN_TIMEOUT]\n"
    "database:\n"
    "  --check-db               check the database with PRAGMA integrity_check at start-up instead\n"
    "                           of the quicker quick_check (both read every page; integrity_check\n"
    "                           also checks every index), then serve [ROVLAB_CHECK_DB=1]\n"
    "  --help                   this text\n"
    "\n"
    "exit status: 0 after a graceful shutdown; 1 a failure to start (or a shutdown past its deadline);\n"
    "2 a usage error; 3 the database is damaged (the check failed or the file is not a database):\n"
    "the message names the file and what the check said; restore it from a backup.\n";

struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

double number(const std::string& name, const std::string& v, double lo, double hi) {
  double out = 0;
  const auto r = std::from_chars(v.data(), v.data() + v.size(), out);
  if (r.ec != std::errc() || r.ptr != v.data() + v.size() || !(out >= lo && out <= hi))
    throw UsageError(name + " must be a number in [" + std::to_string(lo) + ", " + std::to_string(hi) +
                     "], not '" + v + "'");
  return out;
}

long integer(const std::string& name, const std::string& v, long lo, long hi) {
  long out = 0;
  const auto r = std::from_chars(v.data(), v.data() + v.size(), out);
  if (r.ec != std::errc() || r.ptr != v.data() + v.size() || out < lo || out > hi)
    throw UsageError(name + " must be an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) +
                     "], not '" + v + "'");
  return out;
}

// the repository's web/ (a folder that has api/ beside it) near the executable
fs::path default_web_root() {
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    if (fs::is_directory(exe.parent_path().parent_path() / "share/rovlab/web", ec))
      return exe.parent_path().parent_path() / "share/rovlab/web";
    for (fs::path p = exe.parent_path(); !p.empty() && p != p.root_path(); p = p.parent_path()) {
      if (fs::is_directory(p / "web", ec) && fs::exists(p / "api/PROTOCOL.md", ec)) return p / "web";
    }
  }
#ifdef ROVLAB_DEFAULT_WEB_ROOT
  if (fs::is_directory(ROVLAB_DEFAULT_WEB_ROOT, ec)) return ROVLAB_DEFAULT_WEB_ROOT;
#endif
  return {};
}

}  // namespace

int cmd_serve(const Args& args, std::ostream& out, std::ostream& err) {
  net::ServerConfig cfg;
  cfg.io_threads = int(std::max(1u, std::thread::hardware_concurrency()));
  std::optional<fs::path> web_root;
  try {
    // each option: its flag and its environment variable
    auto apply = [&](const std::string& name, const std::string& v) {
      auto& lim = cfg.live.limits;
      if (name == "--host") {
        if (v.empty()) throw UsageError("--host must not be empty");
        cfg.host = v;
      } else if (name == "--port") cfg.port = static_cast<unsigned short>(integer(name, v, 0, 65535));
      else if (name == "--data-dir") {
        if (v.empty()) throw UsageError("--data-dir must not be empty");
        cfg.data_dir = v;
      } else if (name == "--database") {
        if (v.empty()) throw UsageError("--database must not be empty");
        if (const std::string why = storage::target_problem(v); !why.empty()) throw UsageError("--database " + why);
        cfg.database = v;
      } else if (name == "--instance") {
        if (v.empty() || v.size() > 16 ||
            v.find_first_not_of("abcdefghijklmnopqrstuvwxyz0123456789") != std::string::npos)
          throw UsageError("--instance is 1 to 16 of a-z and 0-9, not '" + v + "'");
        cfg.live.instance_name = v;
      } else if (name == "--public-url") {
        std::string u = v;
        while (!u.empty() && u.back() == '/') u.pop_back();
        if (!(u.starts_with("http://") || u.starts_with("https://") || u.starts_with("ws://") ||
              u.starts_with("wss://")) ||
            u.find_first_of(" \t\r\n?#") != std::string::npos)
          throw UsageError("--public-url is http[s]://HOST[:PORT][/PATH] or ws[s]://..., not '" + v + "'");
        cfg.live.public_url = u;
      } else if (name == "--io-threads") cfg.io_threads = int(integer(name, v, 1, 256));
      else if (name == "--pack-sessions") cfg.pack_sessions = int(integer(name, v, 0, 1000000));
      else if (name == "--workers") cfg.workers = int(integer(name, v, 0, 256));
      else if (name == "--job-lease") cfg.job_lease = number(name, v, 0.3, 3600);
      else if (name == "--io-priority") cfg.io_priority = int(integer(name, v, 0, 99));
      else if (name == "--worker-sched") {
        if (v != "idle" && v != "nice") throw UsageError("--worker-sched is idle or nice, not '" + v + "'");
        cfg.worker_sched_idle = v == "idle";
      }
      else if (name == "--admin-key") {
        if (v.size() < 16 || v.find_first_of(" \t\r\n") != std::string::npos)
          throw UsageError("--admin-key must be at least 16 characters without spaces");
        cfg.admin_key = v;
      }
      else if (name == "--web-root") web_root = fs::path(v);
      else if (name == "--allowed-origin") {
        std::size_t pos = 0;
        while (pos <= v.size()) {
          const std::size_t next = std::min(v.find(',', pos), v.size());
          if (next > pos) cfg.allowed_origins.push_back(v.substr(pos, next - pos));
          pos = next + 1;
        }
      } else if (name == "--max-sessions") lim.max_sessions = std::size_t(integer(name, v, 1, 100000));
      else if (name == "--max-message") lim.max_message = std::size_t(integer(name, v, 256, 16 << 20));
      else if (name == "--max-body") cfg.max_body = std::size_t(integer(name, v, 1024, 256 << 20));
      else if (name == "--input-rate") lim.input_rate = number(name, v, 1, 100000);
      else if (name == "--idle-timeout") lim.idle_timeout = number(name, v, 0.1, 86400);
      else if (name == "--send-queue") lim.send_queue = std::size_t(integer(name, v, 2, 100000));
      else if (name == "--write-timeout") cfg.write_timeout = number(name, v, 0.1, 3600);
      else if (name == "--http-timeout") cfg.http_timeout = number(name, v, 0.1, 3600);
      else if (name == "--first-byte-timeout") cfg.first_byte_timeout = number(name, v, 0.1, 3600);
      else if (name == "--max-connections") cfg.max_connections = std::size_t(integer(name, v, 1, 1000000));
      else if (name == "--frame-rate") cfg.live.frame_rate = number(name, v, 1, 240);
      else if (name == "--checkpoint-interval") cfg.live.checkpoint_interval = number(name, v, 0.1, 3600);
      else if (name == "--timer-grid") cfg.live.timer_grid = number(name, v, 0, 0.01);
      else if (name == "--phase-slot") cfg.live.phase_slot = number(name, v, 0, 0.1);
      else if (name == "--shutdown-timeout") cfg.shutdown_timeout = number(name, v, 0.1, 3600);
      else if (name == "--reconnect-grace") lim.reconnect_grace = number(name, v, 0, 3600);
      else if (name == "--stall-timeout") lim.stall_timeout = number(name, v, 0.1, 3600);
      else if (name == "--check-db") {
        if (v != "0" && v != "1" && v != "true" && v != "false") throw UsageError("--check-db takes no value");
        cfg.check_db_full = v == "1" || v == "true";
      }
      else throw UsageError("unknown option '" + name + "' (see rovlab serve --help)");
    };
    const std::pair<const char*, const char*> env[] = {
        {"ROVLAB_HOST", "--host"},
        {"ROVLAB_PORT", "--port"},
        {"ROVLAB_DATA_DIR", "--data-dir"},
        {"ROVLAB_DATABASE", "--database"},
        {"ROVLAB_INSTANCE", "--instance"},
        {"ROVLAB_PUBLIC_URL", "--public-url"},
        {"ROVLAB_IO_THREADS", "--io-threads"},
        {"ROVLAB_PACK_SESSIONS", "--pack-sessions"},
        {"ROVLAB_WORKERS", "--workers"},
        {"ROVLAB_WORKER_SCHED", "--worker-sched"},
        {"ROVLAB_JOB_LEASE", "--job-lease"},
        {"ROVLAB_IO_PRIORITY", "--io-priority"},
        {"ROVLAB_ADMIN_KEY", "--admin-key"},
        {"ROVLAB_WEB_ROOT", "--web-root"},
        {"ROVLAB_ALLOWED_ORIGINS", "--allowed-origin"},
        {"ROVLAB_MAX_SESSIONS", "--max-sessions"},
        {"ROVLAB_MAX_MESSAGE", "--max-message"},
        {"ROVLAB_MAX_BODY", "--max-body"},
        {"ROVLAB_INPUT_RATE", "--input-rate"},
        {"ROVLAB_IDLE_TIMEOUT", "--idle-timeout"},
        {"ROVLAB_SEND_QUEUE", "--send-queue"},
        {"ROVLAB_WRITE_TIMEOUT", "--write-timeout"},
        {"ROVLAB_HTTP_TIMEOUT", "--http-timeout"},
        {"ROVLAB_FIRST_BYTE_TIMEOUT", "--first-byte-timeout"},
        {"ROVLAB_MAX_CONNECTIONS", "--max-connections"},
        {"ROVLAB_FRAME_RATE", "--frame-rate"},
        {"ROVLAB_CHECKPOINT_INTERVAL", "--checkpoint-interval"},
        {"ROVLAB_TIMER_GRID", "--timer-grid"},
        {"ROVLAB_PHASE_SLOT", "--phase-slot"},
        {"ROVLAB_SHUTDOWN_TIMEOUT", "--shutdown-timeout"},
        {"ROVLAB_RECONNECT_GRACE", "--reconnect-grace"},
        {"ROVLAB_STALL_TIMEOUT", "--stall-timeout"},
        {"ROVLAB_CHECK_DB", "--check-db"},
    };
    for (const auto& [var, flag] : env) {
      if (const char* v = std::getenv(var)) {
        try {
          apply(flag, v);
        } catch (const UsageError& e) {
          throw UsageError(std::string(var) + ": " + e.what());
        }
      }
    }
    bool origins_from_flags = false;
    for (std::size_t i = 0; i < args.size(); ++i) {
      std::string a = args[i];
      if (a == "--help" || a == "-h") {
        out << kHelp;
        return 0;
      }
      if (a == "--check-db") {  // a switch: no value
        apply(a, "1");
        continue;
      }
      std::string value;
      const auto eq = a.find('=');
      if (a.rfind("--", 0) == 0 && eq != std::string::npos) {
        value = a.substr(eq + 1);
        a = a.substr(0, eq);
      } else {
        if (i + 1 >= args.size()) throw UsageError(a + " needs a value (see rovlab serve --help)");
        value = args[++i];
      }
      if (a == "--allowed-origin" && !origins_from_flags) {
        cfg.allowed_origins.clear();  // the command line replaces the environment's list
        origins_from_flags = true;
      }
      apply(a, value);
    }
  } catch (const UsageError& e) {
    err << "rovlab serve: " << e.what() << "\n";
    return 2;
  }
  cfg.web_root = web_root ? *web_root : default_web_root();
  if (cfg.web_root.empty() || !fs::is_directory(cfg.web_root))
    err << "rovlab serve: no web root found (" << cfg.web_root.string()
        << "); static files are not served (see --web-root)\n";

  if (cfg.admin_key.empty()) {
    // the admin key of this data folder: generated at the first start and printed once
    const fs::path key_file = cfg.data_dir / "admin_key";
    std::error_code ec;
    if (fs::exists(key_file, ec)) {
      std::ifstream in(key_file);
      std::getline(in, cfg.admin_key);
      if (!in || cfg.admin_key.size() < 16) {
        err << "rovlab serve: cannot read the admin key from " << key_file.string()
            << " (remove it to generate a new one, or pass --admin-key)\n";
        return 1;
      }
    } else {
      cfg.admin_key = live::make_token();
      fs::create_directories(cfg.data_dir, ec);
      const int fd = ::open(key_file.c_str(), O_WRONLY | O_CREAT | O_EXCL, 0600);
      const std::string line = cfg.admin_key + "\n";
      if (fd < 0 || ::write(fd, line.data(), line.size()) != ssize_t(line.size())) {
        if (fd >= 0) ::close(fd);
        err << "rovlab serve: cannot write the admin key to " << key_file.string() << "\n";
        return 1;
      }
      ::close(fd);
      err << "rovlab: admin key (shown this once; kept in " << key_file.string()
          << "): " << cfg.admin_key << "\n";
    }
  }

  const std::string db = storage::redacted(net::database_target(cfg));
  std::unique_ptr<net::Server> server;
  try {
    server = std::make_unique<net::Server>(cfg);
  } catch (const storage::DamagedDatabase& e) {
    err << "rovlab serve: the database is damaged: " << e.what() << "\n"
        << "rovlab serve: refusing to serve it. Stop here and restore " << storage::sqlite_path(db)
        << " (with its -wal file, if any) from a backup; `sqlite3 FILE .recover` may save what is left.\n";
    return 3;
  } catch (const storage::MigrationError& e) {
    err << "rovlab serve: database " << db << ": " << e.what() << "\n";
    return 1;
  } catch (const std::exception& e) {
    err << "rovlab serve: cannot start: " << e.what() << "\n";
    return 1;
  }
  err << "rovlab: database " << db;
  if (server->recovered_runs() > 0)
    err << " (" << server->recovered_runs() << " runs left running are now interrupted)";
  err << "\n";
  err << "rovlab: at most " << server->max_connections() << " connections at once (--max-connections)\n";
  out << "rovlab: listening on " << server->url() << std::endl;
  const int rc = server->run();
  err << "rovlab: stopped\n";
  return rc;
}

}  // namespace rovlab::cli

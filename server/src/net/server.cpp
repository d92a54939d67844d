// The Server: the I/O threads' io_contexts (live::IoPool: one each), storage, the blocking pool,
// the listener, signals, and the graceful shutdown by cancellation (boostorg/beast#1795;
// server-flex-awaitable): stop accepting, store every live run as interrupted and close its
// WebSocket with service_restart (1012), close the idle HTTP connections, and let the
// io_contexts run out of work, with a deadline.
#include <boost/asio/io_context.hpp>
#include <boost/asio/signal_set.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/asio/thread_pool.hpp>
#include <csignal>
#include <sched.h>
#include <sys/resource.h>
#include <iostream>
#include <thread>

#include "listener.hpp"
#include "rovlab/app/job_options.hpp"
#include "rovlab/storage/data_rights.hpp"
#include "rovlab/storage/experiments.hpp"
#include "rovlab/jobs/jobs.hpp"
#include "rovlab/net/server.hpp"

namespace rovlab::net {

namespace asio = boost::asio;

std::string database_target(const ServerConfig& cfg) {
  return cfg.database.empty() ? "sqlite:" + (cfg.data_dir / "rovlab.db").string() : cfg.database;
}

struct Server::Impl {
  ServerConfig cfg;
  live::IoPool io;
  asio::io_context& ioc;  // io.main(): the listener, the signals, the shutdown's timers, the heartbeat
  std::unique_ptr<storage::Storage> storage;
  std::unique_ptr<storage::StorageReaders> readers;
  std::unique_ptr<storage::JobStore> jobstore;
  std::unique_ptr<jobs::WorkerPool> workers;
  std::unique_ptr<storage::ExperimentStore> experiments;
  std::unique_ptr<storage::DataStore> data;
  asio::thread_pool blocking;
  live::Registry registry;
  live::Services services;
  std::unique_ptr<Router> router;
  std::unique_ptr<ServerState> state;
  std::shared_ptr<listener> lst;
  asio::signal_set signals;
  asio::steady_timer deadline;  // the whole shutdown
  asio::steady_timer grace;     // close handshakes, then sockets are closed
  asio::steady_timer beat;      // this server's heartbeat in the database (storage::kHeartbeat)
  int recovered = 0;
  std::atomic<bool> forced{false};
  std::atomic<int> pending_sessions{0};

  explicit Impl(ServerConfig c)
      : cfg(std::move(c)),
        io(std::max(1, cfg.io_threads), cfg.pack_sessions),
        ioc(io.main()),
        storage(make_storage(cfg)),
        readers(std::make_unique<storage::StorageReaders>(storage->path())),
        blocking(std::size_t(std::max(1, cfg.blocking_threads))),
        registry(cfg.live.limits.max_sessions),
        services{io, *storage, registry, cfg.live, app::jobs_on_end},
        signals(ioc, SIGINT, SIGTERM),
        deadline(ioc),
        grace(ioc),
        beat(ioc) {
    // this process in the database's list of servers, so that servers sharing it (PostgreSQL)
    // leave each other's live runs alone and take over those of one that stopped beating
    storage->register_instance(live::make_token().substr(0, 24),
                               cfg.live.instance_name.empty() ? std::nullopt : std::optional(cfg.live.instance_name),
                               cfg.live.public_url.empty() ? std::nullopt : std::optional(cfg.live.public_url),
                               live::unix_ms());
    recovered = storage->recover_interrupted(live::unix_ms());
    jobstore = std::make_unique<storage::JobStore>(storage->path());
    // jobs left running by a crash are taken back by the pool's sweeper once their lease runs out
    // (at once for those without one), whichever process held them
    jobs::PoolConfig pool;
    pool.workers = cfg.workers;
    pool.sched_idle = cfg.worker_sched_idle;
    pool.lease = cfg.job_lease;
    workers = std::make_unique<jobs::WorkerPool>(*jobstore, storage->path(), pool, storage.get());
    experiments = std::make_unique<storage::ExperimentStore>(storage->path());
    data = std::make_unique<storage::DataStore>(storage->path());
    router = std::make_unique<Router>(RouterContext{services, *readers, blocking, cfg.web_root, cfg.version,
                                                    jobstore.get(), [w = workers.get()] { w->wake(); },
                                                    cfg.admin_key, experiments.get(), data.get()});
    state = std::make_unique<ServerState>(cfg, registry, *router);
    state->max_connections = cfg.max_connections > 0 ? cfg.max_connections : default_max_connections(cfg);
    const auto address = asio::ip::make_address(cfg.host);
    lst = std::make_shared<listener>(io, asio::ip::tcp::endpoint(address, cfg.port), *state);
  }

  static std::unique_ptr<storage::Storage> make_storage(const ServerConfig& cfg) {
    return std::make_unique<storage::Storage>(database_target(cfg), std::span<const io::EmbeddedFile>{},
                                              cfg.check_db_full ? storage::Check::kFull : storage::Check::kQuick);
  }

  // the heartbeat, through the writer's queue; on PostgreSQL it also interrupts the runs of
  // servers that stopped beating
  void heartbeat() {
    beat.expires_after(std::chrono::milliseconds(std::int64_t(storage::kHeartbeat)));
    beat.async_wait([this](const boost::system::error_code& ec) {
      if (ec || state->shutting_down.load()) return;
      storage->heartbeat(live::unix_ms(), [](int n) {
        std::cerr << "rovlab: " << n << " runs of a server that stopped answering are now interrupted" << std::endl;
      });
      heartbeat();
    });
  }

  void wait_signal() {
    signals.async_wait([this](const boost::system::error_code& ec, int sig) {
      if (ec) return;
      if (state->shutting_down.load()) {
        // a second signal: stop now
        std::cerr << "rovlab: second signal (" << sig << "): stopping at once" << std::endl;
        forced = true;
        io.stop();
        return;
      }
      std::cerr << "rovlab: signal " << sig << ": shutting down" << std::endl;
      wait_signal();  // before: begin_shutdown may end the shutdown (and cancel it) at once
      begin_shutdown();
    });
  }

  void begin_shutdown() {
    if (state->shutting_down.exchange(true)) return;
    beat.cancel();
    lst->stop();
    registry.close();
    deadline.expires_after(std::chrono::milliseconds(std::int64_t(cfg.shutdown_timeout * 1000)));
    deadline.async_wait([this](const boost::system::error_code& ec) {
      if (ec) return;
      std::cerr << "rovlab: shutdown deadline passed with " << registry.size()
                << " sessions unsaved; stopping" << std::endl;
      forced = true;
      io.stop();
    });
    const auto sessions = registry.all();
    pending_sessions = int(sessions.size());
    if (sessions.empty()) return end_shutdown();
    for (const auto& s : sessions) {
      s->interrupt([this](const live::EndResult&) {
        if (--pending_sessions == 0) asio::post(ioc, [this] { end_shutdown(); });
      });
    }
  }

  // every live run is stored: close what is left (a close handshake first, a short grace for
  // it, then the sockets) and let the io_context run dry
  void end_shutdown() {
    state->connections.close_all(false);
    grace.expires_after(std::chrono::milliseconds(1500));
    grace.async_wait([this](const boost::system::error_code& ec) {
      if (ec) return;
      state->connections.close_all(true);
      signals.cancel();
      deadline.cancel();
      io.release();  // the other I/O threads' contexts end with their work, as the first does
    });
  }
};

std::size_t default_max_connections(const ServerConfig& cfg) {
  rlimit lim{};
  if (getrlimit(RLIMIT_NOFILE, &lim) != 0) return 1024;
  const rlim_t soft = lim.rlim_cur == RLIM_INFINITY ? rlim_t(1) << 20 : lim.rlim_cur;
  // each SQLite connection (the writer, the readers, the job store, the experiments, a worker's
  // own) may hold the database, its WAL and its shared-memory file; plus stdio, epoll, timers,
  // signals, the listening socket, the reserve descriptor and the web root's files in flight
  const rlim_t sqlite = 3 * rlim_t(6 + std::max(1, cfg.blocking_threads) + std::max(0, cfg.workers));
  const rlim_t margin = 32 + sqlite;
  const rlim_t n = soft > margin + 16 ? soft - margin : 16;
  return std::size_t(std::min<rlim_t>(n, 65536));
}

Server::Server(ServerConfig cfg) : impl_(std::make_unique<Impl>(std::move(cfg))) {}

Server::~Server() {
  if (impl_) {
    impl_->blocking.join();
    impl_->workers->stop();
  }
}

unsigned short Server::port() const { return impl_->lst->port(); }

std::string Server::url() const {
  const std::string& h = impl_->cfg.host;
  const bool v6 = h.find(':') != std::string::npos;
  return "http://" + (v6 ? "[" + h + "]" : h) + ":" + std::to_string(port());
}

int Server::recovered_runs() const { return impl_->recovered; }

std::size_t Server::max_connections() const { return impl_->state->max_connections; }

void Server::shutdown() {
  asio::post(impl_->ioc, [impl = impl_.get()] { impl->begin_shutdown(); });
}

int Server::run() {
  Impl& m = *impl_;
  m.wait_signal();
  m.heartbeat();
  m.lst->run();
  // the I/O threads (they tick the live sessions) above everything else on the machine when asked:
  // SCHED_RR needs CAP_SYS_NICE; without it they stay normal threads (said once)
  m.io.run([&m](bool say) {
    if (m.cfg.io_priority <= 0) return;
    sched_param p{};
    p.sched_priority = m.cfg.io_priority;
    if (sched_setscheduler(0, SCHED_RR, &p) != 0 && say)
      std::cerr << "rovlab: --io-priority: SCHED_RR refused (needs CAP_SYS_NICE); I/O threads stay normal" << std::endl;
  });
  m.blocking.join();
  m.workers->stop();  // the jobs in hand end (a job cut short by a crash is queued again at start)
  // the writer drains what is queued (the interrupted runs) before the process ends
  const bool flushed = m.storage->flush(std::chrono::milliseconds(std::int64_t(m.cfg.shutdown_timeout * 1000)));
  if (!flushed) std::cerr << "rovlab: storage did not finish writing within the deadline" << std::endl;
  return (m.forced.load() || !flushed) ? 1 : 0;
}

}  // namespace rovlab::net

// rovlab worker: the job loop (identifications, batch simulations) as its own process, with no
// HTTP, against a database that `rovlab serve` processes share: any number of them on any
// number of hosts (PostgreSQL; or one machine's SQLite file). SIGTERM/SIGINT: no new claims,
// the jobs in hand finish within --drain, then each gives its attempt back (queued again,
// uncounted); a second signal stops at once (the attempts' leases then run out and any
// server's or worker's sweeper queues them again).
#include <signal.h>
#include <unistd.h>

#include <atomic>
#include <charconv>
#include <cstdlib>
#include <iostream>
#include <thread>

#include "command.hpp"
#include "rovlab/cli/commands.hpp"
#include "rovlab/jobs/jobs.hpp"
#include "rovlab/storage/jobs.hpp"

namespace rovlab::cli {

namespace {

constexpr const char* kHelp =
    "usage: rovlab worker --database TARGET [options]\n"
    "\n"
    "Claims and runs the jobs of a rovlab database (identifications, batch simulations) with no\n"
    "HTTP server: start as many as the machines have cores for, beside one or more `rovlab serve`\n"
    "on the same database. Migrates the database first, as the server does. Prints\n"
    "  rovlab worker: running N workers on TARGET\n"
    "when it claims. SIGTERM/SIGINT stop it cleanly: no new claims, the jobs in hand finish (at\n"
    "most --drain seconds, then their attempts are given back, queued again and not counted); a\n"
    "second signal stops at once (the attempts are taken back when their lease runs out).\n"
    "Every option can also be set by the environment variable in brackets.\n"
    "\n"
    "  --database TARGET        postgresql://USER@HOST[:PORT]/DB (or sqlite:PATH, a file of this\n"
    "                           machine) [ROVLAB_DATABASE]\n"
    "  --workers N              job threads (default 1) [ROVLAB_WORKERS]\n"
    "  --worker-sched idle|nice SCHED_IDLE or nice +10 (default nice: a worker host has no live\n"
    "                           sessions to yield to) [ROVLAB_WORKER_SCHED]\n"
    "  --job-lease S            a claimed job's lease, renewed every S/3 (default 30) [ROVLAB_JOB_LEASE]\n"
    "  --poll S                 seconds between looks at an empty queue (default 0.5) [ROVLAB_POLL]\n"
    "  --drain S                on SIGTERM, how long the jobs in hand may take to finish (default 30)\n"
    "                           [ROVLAB_DRAIN]\n"
    "  --name NAME              the workers' name in the queue's `worker` column (default host:pid)\n"
    "  --help                   this text\n"
    "\n"
    "exit status: 0 after a clean stop; 1 the database cannot be opened or migrated; 2 a usage\n"
    "error.\n";

double seconds(const std::string& flag, const std::string& v, double lo, double hi) {
  const double x = parse_number(flag, v);
  if (!(x >= lo && x <= hi))
    throw BadArgument(flag + " must be in [" + std::to_string(lo) + ", " + std::to_string(hi) + "], not '" + v + "'");
  return x;
}

}  // namespace

int cmd_worker(const Args& args, std::ostream& out, std::ostream& err) {
  std::string database;
  jobs::PoolConfig pool;
  pool.workers = 1;
  pool.sched_idle = false;
  pool.poll_interval = 0.5;
  double drain = 30;
  try {
    auto apply = [&](const std::string& a, const std::string& v) {
      if (a == "--database") {
        if (const std::string why = storage::target_problem(v); !why.empty()) throw BadArgument("--database " + why);
        database = v;
      } else if (a == "--workers") {
        pool.workers = int(seconds(a, v, 1, 256));
        if (double(pool.workers) != parse_number(a, v)) throw BadArgument("--workers must be a whole number");
      } else if (a == "--worker-sched") {
        if (v != "idle" && v != "nice") throw BadArgument("--worker-sched is idle or nice, not '" + v + "'");
        pool.sched_idle = v == "idle";
      } else if (a == "--job-lease") pool.lease = seconds(a, v, 0.3, 3600);
      else if (a == "--poll") pool.poll_interval = seconds(a, v, 0.01, 60);
      else if (a == "--drain") drain = seconds(a, v, 0, 86400);
      else if (a == "--name") {
        if (v.empty()) throw BadArgument("--name must not be empty");
        pool.name = v;
      } else throw BadArgument("unknown option '" + a + "' (see rovlab worker --help)");
    };
    const std::pair<const char*, const char*> env[] = {
        {"ROVLAB_DATABASE", "--database"}, {"ROVLAB_WORKERS", "--workers"}, {"ROVLAB_WORKER_SCHED", "--worker-sched"},
        {"ROVLAB_JOB_LEASE", "--job-lease"}, {"ROVLAB_POLL", "--poll"},     {"ROVLAB_DRAIN", "--drain"},
    };
    for (const auto& [var, flag] : env)
      if (const char* v = std::getenv(var)) {
        try {
          apply(flag, v);
        } catch (const BadArgument& e) {
          throw BadArgument(std::string(var) + ": " + e.what());
        }
      }
    if (!walk_options(args, out, kHelp, [&](const std::string& a, auto value) { apply(a, value()); })) return 0;
    if (database.empty()) throw BadArgument("--database is required (see rovlab worker --help)");
  } catch (const BadArgument& e) {
    err << "rovlab worker: " << e.what() << "\n";
    return 2;
  }

  // the signals are taken by sigwait below, so every thread started from here has them blocked
  sigset_t stop_signals;
  sigemptyset(&stop_signals);
  sigaddset(&stop_signals, SIGINT);
  sigaddset(&stop_signals, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &stop_signals, nullptr);

  const std::string shown = storage::redacted(database);
  std::unique_ptr<storage::Storage> writer;
  std::unique_ptr<storage::JobStore> store;
  try {
    writer = std::make_unique<storage::Storage>(database);  // migrates; simulate jobs store runs here
    store = std::make_unique<storage::JobStore>(database);
  } catch (const std::exception& e) {
    err << "rovlab worker: database " << shown << ": " << e.what() << "\n";
    return 1;
  }
  auto workers = std::make_unique<jobs::WorkerPool>(*store, database, pool, writer.get());
  out << "rovlab worker: running " << pool.workers << " workers on " << shown << std::endl;

  int sig = 0;
  sigwait(&stop_signals, &sig);
  err << "rovlab worker: signal " << sig << ": no new claims; the jobs in hand may take " << drain << " s" << std::endl;
  std::atomic<bool> stopped{false};
  std::thread stopper([&] {
    workers->stop(std::chrono::duration<double>(drain));
    stopped = true;
    kill(getpid(), SIGTERM);  // wakes the sigwait below
  });
  sigwait(&stop_signals, &sig);
  if (!stopped) {
    err << "rovlab worker: second signal (" << sig << "): stopping at once" << std::endl;
    std::_Exit(1);
  }
  stopper.join();
  workers.reset();
  writer->flush(std::chrono::seconds(10));
  err << "rovlab worker: stopped" << std::endl;
  return 0;
}

}  // namespace rovlab::cli

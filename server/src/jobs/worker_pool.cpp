// The workers: threads (SCHED_IDLE or niced below the I/O threads) that claim the oldest queued
// job, run it, and store its result or its failure. Idle workers look at the queue every
// poll_interval, or at once when woken: a job queued through this process's API, or (on
// PostgreSQL) one queued by any process, whose NOTIFY a listening connection hears. A job past its time
// limit is abandoned at its next progress report and counts as a failed attempt.
#include <sched.h>
#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <iostream>

#include "rovlab/core/clock.hpp"
#include "rovlab/core/ident/run.hpp"
#include "rovlab/io/documents.hpp"
#include "rovlab/jobs/jobs.hpp"

namespace rovlab::jobs {

std::string describe(storage::Failure f) {
  switch (f) {
    case storage::Failure::kFull: return "the disk is full";
    case storage::Failure::kIo: return "the disk fails (I/O error)";
    case storage::Failure::kCorrupt: return "the database is damaged";
    case storage::Failure::kReadOnly: return "the database is read-only";
    case storage::Failure::kBusy: return "the database is busy";
    case storage::Failure::kOther: break;
  }
  return "a database error";
}

RunNotStored::RunNotStored(storage::Failure f)
    : std::runtime_error(std::string(kStorageReason) + "the run could not be stored (" + describe(f) + ")"),
      failure(f) {}

namespace {
// at most one line per kLogEvery of the same trouble, with the count of those left out
constexpr auto kLogEvery = std::chrono::seconds(30);
// the longest wait between tries while the database refuses claims or outcomes
constexpr double kMaxBackoff = 10.0;  // [s]
}  // namespace

std::string timeout_reason(double timeout_s) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "timed out after %g s", timeout_s);
  return buf;
}

namespace {
std::string default_name() {
  char host[256] = {};
  if (gethostname(host, sizeof host - 1) != 0) std::snprintf(host, sizeof host, "localhost");
  return std::string(host) + ":" + std::to_string(getpid());
}
}  // namespace

WorkerPool::WorkerPool(storage::JobStore& store, std::string db_path, PoolConfig cfg, storage::Storage* writer)
    : store_(store), db_path_(std::move(db_path)), writer_(writer), cfg_(cfg) {
  name_ = cfg_.name.empty() ? default_name() : cfg_.name;
  const int n = std::max(0, cfg_.workers);
  held_.resize(std::size_t(n));
  running_ = n;
  for (int i = 0; i < n; ++i) threads_.emplace_back([this, i] { loop(i); });
  if (n > 0 || cfg_.sweep_interval > 0) maintainer_ = std::thread([this] { maintain(); });
  if (n > 0 && storage::is_postgres(db_path_)) listener_ = std::thread([this] { listen(); });
}

void WorkerPool::listen() {
  storage::JobWakeups wakeups(db_path_);
  bool said = false;  // the trouble was logged (once until the connection is back)
  for (;;) {
    {
      std::lock_guard lock(mutex_);
      if (stop_) return;
    }
    // short waits, so that stop() is seen within 0.2 s
    if (wakeups.wait(std::chrono::milliseconds(200))) wake();
    if (!wakeups.last_error().empty() && !said) {
      std::cerr << "rovlab: workers: no wake-ups from the queue (" << wakeups.last_error()
                << "); polling every " << cfg_.poll_interval << " s until it is back" << std::endl;
      said = true;
    } else if (wakeups.last_error().empty()) {
      said = false;
    }
  }
}

WorkerPool::~WorkerPool() { stop(); }

void WorkerPool::maintain() {
  using clock = std::chrono::steady_clock;
  const auto renew_every =
      std::chrono::duration_cast<clock::duration>(std::chrono::duration<double>(std::max(0.05, cfg_.lease / 3)));
  const auto sweep_every = std::chrono::duration_cast<clock::duration>(std::chrono::duration<double>(cfg_.sweep_interval));
  auto next_renew = clock::now() + renew_every;
  auto next_sweep = clock::now();  // at once: the jobs a crash left behind
  for (;;) {
    std::vector<storage::Attempt> in_hand;
    {
      std::unique_lock lock(mutex_);
      const auto next = cfg_.sweep_interval > 0 ? std::min(next_renew, next_sweep) : next_renew;
      cv_.wait_until(lock, next,
                     [&] { return stop_ && running_ == 0; });
      if (stop_ && running_ == 0) return;
      for (const auto& h : held_)
        if (h) in_hand.push_back(*h);
    }
    const auto now = clock::now();
    try {
      if (now >= next_renew) {
        // the heartbeat: a worker that lives keeps its attempts, however long a fit takes
        for (const auto& a : in_hand) store_.renew(a, wall_clock_ms() + cfg_.lease * 1000);
        next_renew = now + renew_every;
      }
      if (cfg_.sweep_interval > 0 && now >= next_sweep) {
        const int n = store_.expire_leases(wall_clock_ms());
        if (n > 0) std::cerr << "rovlab: " << n << " jobs whose worker stopped answering were taken back" << std::endl;
        next_sweep = now + sweep_every;
      }
    } catch (const std::exception& e) {
      // the database refuses now: the workers' own back-off says so; try again at the next turn
      next_renew = now + renew_every;
      next_sweep = now + sweep_every;
    }
  }
}

void WorkerPool::wake() {
  {
    std::lock_guard lock(mutex_);
    ++wakes_;
  }
  cv_.notify_all();
}

void WorkerPool::stop(std::chrono::duration<double> drain) {
  std::unique_lock lock(mutex_);
  stop_ = true;
  cv_.notify_all();
  if (drain != std::chrono::duration<double>::max()) {
    const auto until = std::chrono::steady_clock::now() + std::chrono::duration_cast<std::chrono::steady_clock::duration>(drain);
    if (!cv_.wait_until(lock, until, [&] { return running_ == 0; })) release_ = true;
  }
  lock.unlock();
  for (auto& t : threads_)
    if (t.joinable()) t.join();
  threads_.clear();
  cv_.notify_all();
  if (maintainer_.joinable()) maintainer_.join();
  if (listener_.joinable()) listener_.join();
}

void WorkerPool::loop(int index) {
  // below the I/O threads, so a busy pool never delays a live session's tick: SCHED_IDLE runs
  // the thread only on a core no normal thread wants; nice (also applied, and the fallback where
  // SCHED_IDLE is refused) only weights the share
  if (cfg_.nice > 0) setpriority(PRIO_PROCESS, id_t(syscall(SYS_gettid)), cfg_.nice);
  if (cfg_.sched_idle) {
    sched_param none{};
    if (sched_setscheduler(0, SCHED_IDLE, &none) != 0 && index == 0)
      std::cerr << "rovlab: workers: SCHED_IDLE refused; niced by " << cfg_.nice << " instead" << std::endl;
  }
  std::unique_ptr<storage::StorageReader> reader;
  std::vector<Owed> owed;
  double backoff = 0;  // [s] while the database refuses: doubles up to kMaxBackoff
  std::chrono::steady_clock::time_point last_log{};
  bool logged = false;  // a failure line since the queue last answered
  int unlogged = 0;
  struct Exit {
    WorkerPool* pool;
    ~Exit() {
      std::lock_guard lock(pool->mutex_);
      --pool->running_;
      pool->cv_.notify_all();
    }
  } on_exit{this};
  const std::string worker = name_ + "/" + std::to_string(index);
  for (;;) {
    std::uint64_t seen = 0;
    {
      std::lock_guard lock(mutex_);
      if (stop_) return;
      seen = wakes_;
    }
    std::optional<storage::JobRecord> job;
    bool refused = !settle(owed, index);
    if (!refused) {
      try {
        job = store_.claim(wall_clock_ms(), cfg_.lease * 1000, worker);
      } catch (const std::exception& e) {
        refused = true;
        // rate-limited: a full disk refuses every claim, and the log is on that disk too
        const auto now = std::chrono::steady_clock::now();
        if (!logged || now - last_log >= kLogEvery) {
          std::cerr << "rovlab: worker " << index << ": cannot claim a job: " << e.what();
          if (unlogged > 0) std::cerr << " (" << unlogged << " more such failures since the last line)";
          std::cerr << "; retrying with back-off" << std::endl;
          last_log = now;
          logged = true;
          unlogged = 0;
        } else {
          ++unlogged;
        }
      }
    }
    if (refused) {
      backoff = std::min(kMaxBackoff, backoff > 0 ? 2 * backoff : cfg_.poll_interval);
    } else {
      if (backoff > 0 && logged)
        std::cerr << "rovlab: worker " << index << ": the job queue answers again" << std::endl;
      backoff = 0;
      logged = false;
      unlogged = 0;
    }
    if (!job) {
      std::unique_lock lock(mutex_);
      // a wake (a job queued) does not cut a back-off short
      cv_.wait_for(lock, std::chrono::duration<double>(refused ? backoff : cfg_.poll_interval),
                   [&] { return stop_ || (!refused && wakes_ != seen); });
      continue;
    }
    const storage::Attempt attempt = storage::held(*job);
    struct Holding {
      WorkerPool* pool;
      int index;
      Holding(WorkerPool* p, int i, const storage::Attempt& a) : pool(p), index(i) {
        std::lock_guard lock(pool->mutex_);
        pool->held_[std::size_t(index)] = a;
      }
      ~Holding() {
        std::lock_guard lock(pool->mutex_);
        pool->held_[std::size_t(index)].reset();
      }
    } holding(this, index, attempt);
    std::string error;
    bool permanent = false;
    const double limit = job->timeout_s.value_or(storage::kDefaultTimeout);
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(limit);
    try {
      // every progress report checks the time limit (throws JobTimedOut) and the cancel (false)
      // (and, past a stop's drain, gives the attempt back); each report renews the lease
      auto progress = [&](double p) {
        if (std::chrono::steady_clock::now() > deadline) throw JobTimedOut(timeout_reason(limit));
        {
          std::lock_guard lock(mutex_);
          if (release_) throw AttemptReleased();
        }
        return store_.set_progress(attempt, p, wall_clock_ms() + cfg_.lease * 1000);
      };
      if (job->kind == "identify") {
        if (!reader) reader = std::make_unique<storage::StorageReader>(db_path_);
        const auto out = run_identify_job(*reader, *job, progress);
        // the identification calls the hook as it goes (at most every 0.2 s); its end is checked too
        if (out && std::chrono::steady_clock::now() > deadline) throw JobTimedOut(timeout_reason(limit));
        if (!out || !store_.complete(attempt, out->result_json, wall_clock_ms(), out->headline_json))
          std::cerr << "rovlab: job " << job->id << " was cancelled (or taken back) while it ran" << std::endl;
      } else if (job->kind == "simulate") {
        if (!writer_) {
          permanent = true;
          throw std::runtime_error("this server's workers cannot store runs");
        }
        const auto out = run_simulate_job(*writer_, *job, progress);
        if (!out || !store_.complete_simulation(attempt, out->run_id, out->result_json, out->identify_options,
                                                wall_clock_ms(), out->headline_json, out->attempts_prefix))
          std::cerr << "rovlab: job " << job->id << " was cancelled (or taken back) while it ran" << std::endl;
      } else {
        permanent = true;
        throw std::runtime_error("unknown job kind '" + job->kind + "'");
      }
      continue;
    } catch (const AttemptReleased&) {
      try {
        if (store_.release(attempt)) std::cerr << "rovlab: job " << job->id << " given back (shutting down)" << std::endl;
      } catch (const std::exception& e) {
        // its lease runs out instead, and the sweeper takes it back
        std::cerr << "rovlab: job " << job->id << " could not be given back (" << e.what() << ")" << std::endl;
      }
      continue;
    } catch (const JobTimedOut& e) {
      error = e.what();
    } catch (const BadJobOptions& e) {
      error = e.what();
      permanent = true;
    } catch (const RunNotStored& e) {
      // a storage failure ends the job (and its batch) with the reason, unless only busy
      error = e.what();
      permanent = e.failure != storage::Failure::kBusy;
    } catch (const ident::IdentError& e) {
      error = std::string("identification: ") + e.what();
      permanent = true;  // the same run and options fail the same way again
    } catch (const io::DocumentError& e) {
      error = std::string("the run's scenario: ") + e.what();
      permanent = true;
    } catch (const ModelError& e) {
      error = std::string("the scenario's model: ") + e.what();
      permanent = true;
    } catch (const storage::Error& e) {
      std::cerr << "rovlab: job " << job->id << ": database: " << e.what() << std::endl;
      error = std::string(kStorageReason) + "the job's run or result could not be read or written (" +
              describe(e.failure()) + ")";
      permanent = e.failure() != storage::Failure::kBusy && e.failure() != storage::Failure::kOther;
      reader.reset();
    } catch (const std::exception& e) {
      error = e.what();
    }
    std::cerr << "rovlab: job " << job->id << " attempt " << job->attempts << " failed (" << error << ")"
              << std::endl;
    owed.push_back({attempt, error, permanent});
    settle(owed, index);
  }
}

bool WorkerPool::settle(std::vector<Owed>& owed, int index) {
  while (!owed.empty()) {
    const Owed& o = owed.front();
    try {
      const std::string status = store_.fail_attempt(o.attempt, o.error, o.permanent, wall_clock_ms());
      std::cerr << "rovlab: job " << o.attempt.id << " now " << (status.empty() ? "cancelled" : status) << std::endl;
    } catch (const std::exception& e) {
      // kept: written again before the next claim (the job stays `running` meanwhile)
      std::cerr << "rovlab: worker " << index << ": cannot record job " << o.attempt.id
                << "'s failure yet: " << e.what() << std::endl;
      return false;
    }
    owed.erase(owed.begin());
  }
  return true;
}

}  // namespace rovlab::jobs

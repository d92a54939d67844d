// The workers: threads (SCHED_IDLE or niced below the I/O threads) that claim the oldest queued
// job, run it, and store its result or its failure. Idle workers look at the queue every
// poll_interval, or at once when woken (a job was queued through the API). A job past its time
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

WorkerPool::WorkerPool(storage::JobStore& store, std::string db_path, PoolConfig cfg, storage::Storage* writer)
    : store_(store), db_path_(std::move(db_path)), writer_(writer), cfg_(cfg) {
  for (int i = 0; i < std::max(0, cfg_.workers); ++i) threads_.emplace_back([this, i] { loop(i); });
}

WorkerPool::~WorkerPool() { stop(); }

void WorkerPool::wake() {
  {
    std::lock_guard lock(mutex_);
    ++wakes_;
  }
  cv_.notify_all();
}

void WorkerPool::stop() {
  {
    std::lock_guard lock(mutex_);
    stop_ = true;
  }
  cv_.notify_all();
  for (auto& t : threads_)
    if (t.joinable()) t.join();
  threads_.clear();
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
        job = store_.claim(wall_clock_ms());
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
    std::string error;
    bool permanent = false;
    const double limit = job->timeout_s.value_or(storage::kDefaultTimeout);
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(limit);
    try {
      // every progress report checks the time limit (throws JobTimedOut) and the cancel (false)
      auto progress = [&](double p) {
        if (std::chrono::steady_clock::now() > deadline) throw JobTimedOut(timeout_reason(limit));
        return store_.set_progress(job->id, p);
      };
      if (job->kind == "identify") {
        if (!reader) reader = std::make_unique<storage::StorageReader>(db_path_);
        const auto out = run_identify_job(*reader, *job, progress);
        // the identification calls the hook as it goes (at most every 0.2 s); its end is checked too
        if (out && std::chrono::steady_clock::now() > deadline) throw JobTimedOut(timeout_reason(limit));
        if (!out || !store_.complete(job->id, out->result_json, wall_clock_ms(), out->headline_json))
          std::cerr << "rovlab: job " << job->id << " was cancelled while it ran" << std::endl;
      } else if (job->kind == "simulate") {
        if (!writer_) {
          permanent = true;
          throw std::runtime_error("this server's workers cannot store runs");
        }
        const auto out = run_simulate_job(*writer_, *job, progress);
        if (!out || !store_.complete_simulation(job->id, out->run_id, out->result_json, out->identify_options,
                                                wall_clock_ms(), out->headline_json))
          std::cerr << "rovlab: job " << job->id << " was cancelled while it ran" << std::endl;
      } else {
        permanent = true;
        throw std::runtime_error("unknown job kind '" + job->kind + "'");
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
    owed.push_back({job->id, error, permanent});
    settle(owed, index);
  }
}

bool WorkerPool::settle(std::vector<Owed>& owed, int index) {
  while (!owed.empty()) {
    const Owed& o = owed.front();
    try {
      const std::string status = store_.fail_attempt(o.job_id, o.error, o.permanent, wall_clock_ms());
      std::cerr << "rovlab: job " << o.job_id << " now " << (status.empty() ? "cancelled" : status) << std::endl;
    } catch (const std::exception& e) {
      // kept: written again before the next claim (the job stays `running` meanwhile)
      std::cerr << "rovlab: worker " << index << ": cannot record job " << o.job_id
                << "'s failure yet: " << e.what() << std::endl;
      return false;
    }
    owed.erase(owed.begin());
  }
  return true;
}

}  // namespace rovlab::jobs

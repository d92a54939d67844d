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

#include "rovlab/core/ident/run.hpp"
#include "rovlab/io/documents.hpp"
#include "rovlab/jobs/jobs.hpp"

namespace rovlab::jobs {

namespace {
double now_ms() {
  return double(std::chrono::duration_cast<std::chrono::milliseconds>(
                    std::chrono::system_clock::now().time_since_epoch())
                    .count());
}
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
  for (;;) {
    std::uint64_t seen = 0;
    {
      std::lock_guard lock(mutex_);
      if (stop_) return;
      seen = wakes_;
    }
    std::optional<storage::JobRecord> job;
    try {
      job = store_.claim(now_ms());
    } catch (const std::exception& e) {
      std::cerr << "rovlab: worker " << index << ": cannot claim a job: " << e.what() << std::endl;
    }
    if (!job) {
      std::unique_lock lock(mutex_);
      cv_.wait_for(lock, std::chrono::duration<double>(cfg_.poll_interval),
                   [&] { return stop_ || wakes_ != seen; });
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
        const std::string result = run_identify_job(*reader, *job, progress);
        // the identification itself has no progress hook: its end is checked against the limit
        if (!result.empty() && std::chrono::steady_clock::now() > deadline) throw JobTimedOut(timeout_reason(limit));
        if (result.empty() || !store_.complete(job->id, result, now_ms()))
          std::cerr << "rovlab: job " << job->id << " was cancelled while it ran" << std::endl;
      } else if (job->kind == "simulate") {
        if (!writer_) {
          permanent = true;
          throw std::runtime_error("this server's workers cannot store runs");
        }
        const auto out = run_simulate_job(*writer_, *job, progress);
        if (!out || !store_.complete_simulation(job->id, out->run_id, out->result_json, out->identify_options,
                                                now_ms()))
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
    } catch (const ident::IdentError& e) {
      error = std::string("identification: ") + e.what();
      permanent = true;  // the same run and options fail the same way again
    } catch (const DocumentError& e) {
      error = std::string("the run's scenario: ") + e.what();
      permanent = true;
    } catch (const ModelError& e) {
      error = std::string("the scenario's model: ") + e.what();
      permanent = true;
    } catch (const storage::Error& e) {
      std::cerr << "rovlab: job " << job->id << ": database: " << e.what() << std::endl;
      error = "the run could not be read from the database";
      reader.reset();
    } catch (const std::exception& e) {
      error = e.what();
    }
    try {
      const std::string status = store_.fail_attempt(job->id, error, permanent, now_ms());
      std::cerr << "rovlab: job " << job->id << " attempt " << job->attempts << " failed (" << error
                << "); now " << (status.empty() ? "cancelled" : status) << std::endl;
    } catch (const std::exception& e) {
      std::cerr << "rovlab: worker " << index << ": cannot record a failure: " << e.what() << std::endl;
    }
  }
}

}  // namespace rovlab::jobs

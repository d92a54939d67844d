// The job queue's claims under contention (issue 16): T threads, each with its own JobStore (its
// own connection, as separate worker processes have), claim and complete N queued jobs until the
// queue is empty. Reports claims per second, the claim's latency (p50, p99, max) and how many
// jobs were claimed more than once (must be 0). On an SQLite file (the default, a temporary one)
// or on a PostgreSQL server (--postgres BASE: a new database made there, dropped after).
//   claims_bench [--threads 8] [--jobs 10000] [--postgres postgresql://USER@HOST:PORT]
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <string>
#include <thread>
#include <unistd.h>
#include <vector>

#include "../server/test_pg.hpp"
#include "rovlab/core/clock.hpp"
#include "rovlab/storage/jobs.hpp"

using namespace rovlab;
using Clock = std::chrono::steady_clock;

int main(int argc, char** argv) {
  int threads = 8, jobs = 10000;
  std::string postgres;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string a = argv[i], v = argv[i + 1];
    if (a == "--threads") threads = std::max(1, std::stoi(v));
    else if (a == "--jobs") jobs = std::max(1, std::stoi(v));
    else if (a == "--postgres") postgres = v;
    else {
      std::cerr << "claims_bench: unknown option " << a << "\n";
      return 2;
    }
  }
  std::string target, pg_name;
  const auto dir = std::filesystem::temp_directory_path() / ("rovlab-claims-" + std::to_string(getpid()));
  if (!postgres.empty()) {
    setenv("ROVLAB_TEST_POSTGRES", postgres.c_str(), 1);
    pg_name = test::random_database_name("rovlab_claims");
    target = test::create_postgres_database(pg_name);
  } else {
    std::filesystem::create_directories(dir);
    target = "sqlite:" + (dir / "rovlab.db").string();
  }
  int rc = 0;
  {
    storage::Storage st(target);  // migrates
    st.start_run({"r", "s", "inboard", "model", std::nullopt, "{}", 1.0});
    st.flush(std::chrono::seconds(30));
    std::int64_t first_id = 0;  // the ids are consecutive from it
    {
      storage::JobStore q(target);
      for (int i = 0; i < jobs; ++i) {
        const std::int64_t id = q.enqueue("identify", "r", "{}", "api", 3, wall_clock_ms());
        if (i == 0) first_id = id;
      }
    }
    std::vector<std::atomic<int>> claimed(static_cast<std::size_t>(jobs));
    std::vector<std::vector<double>> lat(static_cast<std::size_t>(threads));
    std::vector<std::thread> ts;
    const auto t0 = Clock::now();
    for (int k = 0; k < threads; ++k)
      ts.emplace_back([&, k] {
        storage::JobStore mine(target);
        for (;;) {
          const auto c0 = Clock::now();
          const auto j = mine.claim(wall_clock_ms(), 30000.0, "bench/" + std::to_string(k));
          lat[std::size_t(k)].push_back(std::chrono::duration<double, std::milli>(Clock::now() - c0).count());
          if (!j) break;
          const std::int64_t idx = j->id - first_id;
          if (idx >= 0 && idx < jobs) ++claimed[std::size_t(idx)];
          mine.complete(storage::held(*j), "{}", wall_clock_ms());
        }
      });
    for (auto& t : ts) t.join();
    const double wall = std::chrono::duration<double>(Clock::now() - t0).count();
    std::vector<double> all;
    for (const auto& l : lat) all.insert(all.end(), l.begin(), l.end());
    std::sort(all.begin(), all.end());
    auto q = [&](double p) { return all[std::min(all.size() - 1, std::size_t(p * double(all.size())))]; };
    int twice = 0, done = 0;
    for (const auto& c : claimed) {
      twice += c.load() > 1;
      done += c.load() > 0;
    }
    std::printf("claims_bench: %s, %d threads, %d jobs: %.0f claims/s (claim + complete), claim latency p50 %.3f ms, "
                "p99 %.3f ms, max %.3f ms; jobs claimed: %d, more than once: %d\n",
                postgres.empty() ? "SQLite" : "PostgreSQL", threads, jobs, double(jobs) / wall, q(0.5), q(0.99),
                all.back(), done, twice);
    rc = (twice == 0 && done == jobs) ? 0 : 1;
  }
  if (!pg_name.empty()) test::drop_postgres_database(pg_name);
  std::error_code ec;
  std::filesystem::remove_all(dir, ec);
  return rc;
}

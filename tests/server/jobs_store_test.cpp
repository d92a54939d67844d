// The job queue's storage: a database of schema version 1 (runs only) migrates forward to the
// jobs schema with its runs intact; claims are atomic and in order; failures retry up to the
// limit; cancelled jobs keep no result; jobs left running go back to the queue; a completed
// human run gets its two identification jobs in the same transaction as its end.
#include "rovlab/server/jobs.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <random>
#include <set>
#include <thread>

#include "temp_db.hpp"

namespace rovlab::storage {
namespace {

namespace fs = std::filesystem;
using namespace std::chrono_literals;

struct TempDb : test::TempDb {
  TempDb() : test::TempDb("rovlab-jobs-test-") {}
};

std::vector<EmbeddedFile> sorted_migrations() {
  std::vector<EmbeddedFile> v(embedded_migrations().begin(), embedded_migrations().end());
  std::sort(v.begin(), v.end(), [](const auto& a, const auto& b) { return a.name < b.name; });
  return v;
}

void store_run(Storage& st, const std::string& id, const std::string& op, const std::string& status) {
  st.start_run({id, "s", "inboard", op, std::nullopt, "{}", 1.0});
  Sample s;
  RunAppend a;
  a.id = id;
  a.samples = {s};
  a.summary_json = "{}";
  a.duration = 0.1;
  st.finish_run(std::move(a), {status, 2.0, std::nullopt, "{}"});
  ASSERT_TRUE(st.flush(10s));
}

TEST(JobsMigration, VersionOneDatabaseMigratesForward) {
  TempDb t;
  const auto all = sorted_migrations();
  ASSERT_GE(all.size(), 2u);
  ASSERT_EQ(all[1].name, "0002_jobs.sql");
  {
    // a database as the previous release left it: schema version 1, with a completed human run
    Storage v1(t.path(), std::span<const EmbeddedFile>(all).subspan(0, 1));
    ASSERT_EQ(v1.version(), 1);
    store_run(v1, "old-run", "human", "completed");
  }
  Storage now(t.path());
  EXPECT_EQ(now.version(), int(all.size()));
  StorageReader r(t.path());
  const auto run = r.get_run("old-run");
  ASSERT_TRUE(run.has_value());
  EXPECT_EQ(run->header.status, "completed");
  EXPECT_EQ(run->samples.size(), 1u);
  // runs completed before the migration are not identified retroactively; the queue works
  JobStore jobs(t.path());
  std::int64_t total = -1;
  EXPECT_TRUE(jobs.list({}, total).empty());
  EXPECT_EQ(total, 0);
  const auto id = jobs.enqueue("identify", "old-run", "{}", "api", 3, 5.0);
  const auto c = jobs.claim(6.0);
  ASSERT_TRUE(c.has_value());
  EXPECT_EQ(c->id, id);
}

TEST(JobStore, CompletedHumanRunsAreQueuedTwiceOthersNot) {
  TempDb t;
  Storage st(t.path());
  store_run(st, "human-ok", "human", "completed");
  store_run(st, "human-aborted", "human", "aborted");
  store_run(st, "model-ok", "model", "completed");
  JobStore jobs(t.path());
  const auto h = jobs.for_run("human-ok", false);
  ASSERT_EQ(h.size(), 2u);
  EXPECT_EQ(h[0].options_json, R"({"method":"time"})");
  EXPECT_EQ(h[1].options_json, R"({"method":"frequency"})");
  EXPECT_EQ(h[0].origin, "auto");
  EXPECT_EQ(h[0].status, "queued");
  EXPECT_GT(h[0].created_at, 1.6e12);  // Unix ms
  EXPECT_TRUE(jobs.for_run("human-aborted", false).empty());
  EXPECT_TRUE(jobs.for_run("model-ok", false).empty());
}

TEST(JobStore, ClaimsAreAtomicAndInOrder) {
  TempDb t;
  Storage st(t.path());
  store_run(st, "r", "model", "completed");
  JobStore jobs(t.path());
  constexpr int kJobs = 200;
  for (int i = 0; i < kJobs; ++i) jobs.enqueue("identify", "r", "{}", "api", 3, double(i));
  // four threads, each with its own connection, claim until the queue is empty
  std::vector<std::vector<std::int64_t>> got(4);
  std::vector<std::thread> threads;
  for (int k = 0; k < 4; ++k)
    threads.emplace_back([&, k] {
      JobStore mine(t.path());
      while (auto j = mine.claim(1.0)) got[std::size_t(k)].push_back(j->id);
    });
  for (auto& th : threads) th.join();
  std::set<std::int64_t> all;
  std::size_t n = 0;
  for (const auto& g : got) {
    EXPECT_TRUE(std::is_sorted(g.begin(), g.end()));
    n += g.size();
    all.insert(g.begin(), g.end());
  }
  EXPECT_EQ(n, std::size_t(kJobs));  // every job claimed once, none twice
  EXPECT_EQ(all.size(), std::size_t(kJobs));
}

TEST(JobStore, RetriesThenFailsCancelsAndRequeues) {
  TempDb t;
  Storage st(t.path());
  store_run(st, "r", "model", "completed");
  JobStore jobs(t.path());
  const auto a = jobs.enqueue("identify", "r", "{}", "api", 2, 1.0);
  ASSERT_EQ(jobs.claim(2.0)->id, a);
  EXPECT_TRUE(jobs.set_progress(a, 0.5));
  EXPECT_EQ(jobs.fail_attempt(a, "boom", false, 3.0), "queued");  // attempt 1 of 2
  ASSERT_EQ(jobs.claim(4.0)->attempts, 2);
  EXPECT_EQ(jobs.fail_attempt(a, "boom again", false, 5.0), "failed");
  auto ja = jobs.get(a, true);
  EXPECT_EQ(ja->status, "failed");
  EXPECT_EQ(ja->error, "boom again");
  EXPECT_EQ(ja->ended_at, 5.0);
  EXPECT_FALSE(jobs.claim(6.0).has_value());

  // bad input: failed at the first attempt
  const auto b = jobs.enqueue("identify", "r", "{}", "api", 3, 1.0);
  jobs.claim(2.0);
  EXPECT_EQ(jobs.fail_attempt(b, "bad window", true, 3.0), "failed");

  // cancelled while running: progress and the result are refused
  const auto c = jobs.enqueue("identify", "r", "{}", "api", 3, 1.0);
  jobs.claim(2.0);
  EXPECT_EQ(jobs.cancel(c, 3.0), CancelOutcome::kCancelled);
  EXPECT_FALSE(jobs.set_progress(c, 0.7));
  EXPECT_FALSE(jobs.complete(c, "{}", 4.0));
  EXPECT_FALSE(jobs.get(c, true)->result_json.has_value());
  EXPECT_EQ(jobs.cancel(c, 5.0), CancelOutcome::kAlreadyEnded);
  EXPECT_EQ(jobs.cancel(12345, 5.0), CancelOutcome::kNotFound);

  // left running (a crash): back to the queue, attempts kept
  const auto d = jobs.enqueue("identify", "r", "{}", "api", 3, 1.0);
  jobs.claim(2.0);
  EXPECT_EQ(jobs.requeue_running(), 1);
  const auto again = jobs.claim(3.0);
  ASSERT_TRUE(again.has_value());
  EXPECT_EQ(again->id, d);
  EXPECT_EQ(again->attempts, 2);
  EXPECT_TRUE(jobs.complete(d, R"({"ok":true})", 4.0));
  EXPECT_EQ(jobs.get(d, true)->result_json, R"({"ok":true})");
  EXPECT_EQ(jobs.get(d, true)->progress, 1.0);

  JobFilter f;
  f.status = "failed";
  std::int64_t total = 0;
  EXPECT_EQ(jobs.list(f, total).size(), 2u);
  EXPECT_EQ(total, 2);
}

}  // namespace
}  // namespace rovlab::storage

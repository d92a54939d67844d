// The job queue's storage: claims are atomic and in order; failures retry up to the limit;
// cancelled jobs keep no result; jobs left running go back to the queue; the jobs a run's end
// carries are queued in the same transaction as the end, once; a batch's simulate jobs
// queue their runs' identifications as they end, and a batch cancels as one. (Migrating older
// databases forward: migrations_test.cpp.)
#include "rovlab/storage/jobs.hpp"

#include <gtest/gtest.h>

#include <future>
#include <random>
#include <set>
#include <thread>

#include "../temp_db.hpp"
#include "rovlab/io/ident_json.hpp"

namespace rovlab::storage {
namespace {

using namespace std::chrono_literals;
using test::TempDb;

void store_run(Storage& st, const std::string& id, const std::string& op, const std::string& status,
               std::optional<std::int64_t> batch = std::nullopt, std::vector<QueuedJob> jobs = {}) {
  st.start_run({id, "s", "inboard", op, std::nullopt, "{}", 1.0, batch});
  Sample s;
  RunAppend a;
  a.id = id;
  a.samples = {s};
  a.summary_json = "{}";
  a.duration = 0.1;
  st.finish_run(std::move(a), {status, 1.7e12, std::nullopt, "{}", std::move(jobs)});
  ASSERT_TRUE(st.flush(10s));
}

// what app::jobs_on_end gives a person's completed run (the rule itself: job_options_test)
std::vector<QueuedJob> identify_twice() {
  return {{"identify", R"({"method":"time"})", "auto"}, {"identify", R"({"method":"frequency"})", "auto"}};
}

TEST(JobStore, ARunsEndQueuesTheJobsItCarriesOnceAndNoOthers) {
  TempDb t;
  Storage st(t.path());
  store_run(st, "human-ok", "human", "completed", std::nullopt, identify_twice());
  store_run(st, "human-bare", "human", "completed");  // no trigger queues anything behind the code
  store_run(st, "model-ok", "model", "completed");
  JobStore jobs(t.path());
  const auto h = jobs.for_run("human-ok", false);
  ASSERT_EQ(h.size(), 2u);
  EXPECT_EQ(h[0].options_json, R"({"method":"time"})");
  EXPECT_EQ(h[1].options_json, R"({"method":"frequency"})");
  EXPECT_EQ(h[0].origin, "auto");
  EXPECT_EQ(h[0].kind, "identify");
  EXPECT_EQ(h[0].status, "queued");
  EXPECT_EQ(h[0].max_attempts, 3);
  EXPECT_EQ(h[0].created_at, 1.7e12);  // the end's time [Unix ms]
  EXPECT_FALSE(h[0].timeout_s.has_value());
  EXPECT_TRUE(jobs.for_run("human-bare", false).empty());
  EXPECT_TRUE(jobs.for_run("model-ok", false).empty());
  // the final write repeated (a retry after a lost answer): the run is already completed, so its
  // jobs are not queued twice
  RunAppend again;
  again.id = "human-ok";
  again.summary_json = "{}";
  again.duration = 0.1;
  st.finish_run(std::move(again), {"completed", 1.8e12, std::nullopt, "{}", identify_twice()});
  ASSERT_TRUE(st.flush(10s));
  EXPECT_EQ(jobs.for_run("human-ok", false).size(), 2u);
}

TEST(JobStore, ARunsEndAndItsJobsCommitTogetherOrNotAtAll) {
  TempDb t;
  Storage st(t.path());
  // the second job breaks the jobs table's CHECK on kind: the whole end is rolled back
  std::vector<QueuedJob> bad = identify_twice();
  bad[1].kind = "no-such-kind";
  st.start_run({"r", "s", "inboard", "human", std::nullopt, "{}", 1.0});
  RunAppend a;
  a.id = "r";
  a.samples = {Sample{}};
  a.summary_json = "{}";
  a.duration = 0.1;
  std::promise<bool> outcome;
  st.finish_run(std::move(a), {"completed", 1.7e12, std::nullopt, "{}", bad},
                [&](bool ok) { outcome.set_value(ok); });
  EXPECT_FALSE(outcome.get_future().get());
  ASSERT_TRUE(st.flush(10s));
  StorageReader reader(t.path());
  const auto run = reader.get_run("r");
  ASSERT_TRUE(run.has_value());
  EXPECT_EQ(run->header.status, "running");  // not completed without its jobs
  EXPECT_TRUE(run->samples.empty());          // nor the final chunk
  JobStore jobs(t.path());
  EXPECT_TRUE(jobs.for_run("r", false).empty());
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

TEST(JobStore, RetriesThenFailsCancelsAndTakesBackExpiredLeases) {
  TempDb t;
  Storage st(t.path());
  store_run(st, "r", "model", "completed");
  JobStore jobs(t.path());
  const auto a = jobs.enqueue("identify", "r", "{}", "api", 2, 1.0);
  const auto a1 = jobs.claim(2.0);
  ASSERT_EQ(a1->id, a);
  EXPECT_TRUE(jobs.set_progress(held(*a1), 0.5, 1e6));
  EXPECT_EQ(jobs.fail_attempt(held(*a1), "boom", false, 3.0), "queued");  // attempt 1 of 2
  const auto a2 = jobs.claim(4.0);
  ASSERT_EQ(a2->attempts, 2);
  // the first attempt's late writes are refused: the second holds the job
  EXPECT_FALSE(jobs.set_progress(held(*a1), 0.9, 1e6));
  EXPECT_FALSE(jobs.complete(held(*a1), "{}", 4.5));
  EXPECT_EQ(jobs.fail_attempt(held(*a1), "late", false, 4.5), "");
  EXPECT_EQ(jobs.fail_attempt(held(*a2), "boom again", false, 5.0), "failed");
  auto ja = jobs.get(a, true);
  EXPECT_EQ(ja->status, "failed");
  EXPECT_EQ(ja->error, "boom again");
  EXPECT_EQ(ja->ended_at, 5.0);
  EXPECT_FALSE(jobs.claim(6.0).has_value());

  // bad input: failed at the first attempt
  const auto b = jobs.enqueue("identify", "r", "{}", "api", 3, 1.0);
  const auto b1 = jobs.claim(2.0);
  ASSERT_EQ(b1->id, b);
  EXPECT_EQ(jobs.fail_attempt(held(*b1), "bad window", true, 3.0), "failed");

  // cancelled while running: progress and the result are refused
  const auto c = jobs.enqueue("identify", "r", "{}", "api", 3, 1.0);
  const auto c1 = jobs.claim(2.0);
  ASSERT_EQ(c1->id, c);
  EXPECT_EQ(jobs.cancel(c, 3.0), CancelOutcome::kCancelled);
  EXPECT_FALSE(jobs.set_progress(held(*c1), 0.7, 1e6));
  EXPECT_FALSE(jobs.complete(held(*c1), "{}", 4.0));
  EXPECT_FALSE(jobs.get(c, true)->result_json.has_value());
  EXPECT_EQ(jobs.cancel(c, 5.0), CancelOutcome::kAlreadyEnded);
  EXPECT_EQ(jobs.cancel(12345, 5.0), CancelOutcome::kNotFound);

  // left running (a crash): the sweeper takes it back once its lease ran out, attempts kept
  const auto d = jobs.enqueue("identify", "r", "{}", "api", 3, 1.0);
  const auto d1 = jobs.claim(2.0, 1000.0, "host:1/0");
  ASSERT_EQ(d1->id, d);
  EXPECT_EQ(d1->lease_until, 1002.0);
  EXPECT_EQ(d1->worker, "host:1/0");
  EXPECT_EQ(jobs.expire_leases(1001.0), 0);  // still leased
  EXPECT_TRUE(jobs.renew(held(*d1), 5000.0));
  EXPECT_EQ(jobs.expire_leases(4000.0), 0);  // renewed
  EXPECT_EQ(jobs.expire_leases(5001.0), 1);
  EXPECT_EQ(jobs.get(d, false)->status, "queued");
  EXPECT_EQ(jobs.get(d, false)->error, "its worker stopped answering (its lease ran out)");
  EXPECT_FALSE(jobs.renew(held(*d1), 9000.0));  // taken back: no longer its holder's
  const auto again = jobs.claim(6000.0);
  ASSERT_TRUE(again.has_value());
  EXPECT_EQ(again->id, d);
  EXPECT_EQ(again->attempts, 2);
  EXPECT_FALSE(jobs.complete(held(*d1), R"({"late":true})", 6500.0));  // the first holder, back late
  EXPECT_TRUE(jobs.complete(held(*again), R"({"ok":true})", 7000.0));
  EXPECT_EQ(jobs.get(d, true)->result_json, R"({"ok":true})");
  EXPECT_EQ(jobs.get(d, true)->progress, 1.0);
  EXPECT_FALSE(jobs.get(d, false)->lease_until.has_value());

  JobFilter f;
  f.status = "failed";
  std::int64_t total = 0;
  EXPECT_EQ(jobs.list(f, total).size(), 2u);
  EXPECT_EQ(total, 2);
}

TEST(JobStore, BatchesQueueIdentificationsAsSimulationsEndAndCancelAsOne) {
  TempDb t;
  Storage st(t.path());
  JobStore jobs(t.path());
  const std::vector<std::string> options = {R"({"index":0})", R"({"index":1})", R"({"index":2})"};
  const auto b = jobs.create_batch(std::string("sweep"), R"({"scenarios":["x"]})", true, options, 30.0, 1.0);
  const auto rec = jobs.get_batch(b);
  ASSERT_TRUE(rec.has_value());
  EXPECT_EQ(rec->name, "sweep");
  EXPECT_EQ(rec->combinations, 3);
  EXPECT_TRUE(rec->identify);
  EXPECT_FALSE(rec->cancelled_at.has_value());
  JobFilter f;
  f.batch_id = b;
  std::int64_t total = 0;
  const auto listed = jobs.list(f, total);
  ASSERT_EQ(total, 3);
  for (const auto& j : listed) {
    EXPECT_EQ(j.kind, "simulate");
    EXPECT_EQ(j.origin, "batch");
    EXPECT_EQ(j.batch_id, b);
    EXPECT_EQ(j.timeout_s, 30.0);
    EXPECT_TRUE(j.run_id.empty());  // no run until it has stored one
  }

  // the first simulation ends: its run's identification is queued in the same batch
  const auto s0 = jobs.claim(2.0);
  ASSERT_TRUE(s0.has_value());
  EXPECT_EQ(s0->options_json, options[0]);
  store_run(st, "run-0", "model", "completed", b);
  EXPECT_TRUE(jobs.complete_simulation(held(*s0), "run-0", R"({"summary":{"duration":1}})", R"({"method":"time"})", 3.0,
                                       R"({"duration":1})"));
  const auto for_run = jobs.for_run("run-0", false);
  ASSERT_EQ(for_run.size(), 2u);  // the simulate job (its run) and the identification
  EXPECT_EQ(for_run[1].kind, "identify");
  EXPECT_EQ(for_run[1].batch_id, b);
  EXPECT_EQ(for_run[1].timeout_s, 30.0);
  EXPECT_EQ(for_run[1].options_json, R"({"method":"time"})");
  // the identification ends with a result: the summary row reads its first model's gains
  const auto id0 = jobs.claim(4.0);  // the oldest queued: simulate jobs 2 and 3 come first
  ASSERT_TRUE(id0.has_value());
  EXPECT_EQ(id0->kind, "simulate");
  const auto id1 = jobs.claim(4.0);
  ASSERT_TRUE(id1.has_value());
  EXPECT_EQ(id1->kind, "simulate");
  const auto ident = jobs.claim(4.0);
  ASSERT_TRUE(ident.has_value());
  ASSERT_EQ(ident->kind, "identify");
  const std::string result =
      R"({"models":[{"label":"time","pid":{"K_P":{"x":1,"y":2,"psi":3},"K_I":{"x":0,"y":0,"psi":0},)"
      R"("K_D":{"x":4,"y":5,"psi":6}},"metrics":{"mse_identified":{"x":0.1,"y":0.2,"psi":0.3}}}]})";
  EXPECT_TRUE(jobs.complete(held(*ident), result, 5.0, io::identification_headline(nlohmann::json::parse(result)).dump()));
  auto rows = jobs.batch_rows(b);
  ASSERT_EQ(rows.size(), 3u);
  EXPECT_EQ(rows[0].run_id, "run-0");
  EXPECT_EQ(rows[0].summary_json, R"({"duration":1})");
  EXPECT_EQ(rows[0].ident_status, "done");
  // the identification's headline, not its document
  ASSERT_TRUE(rows[0].ident_headline_json.has_value());
  const auto head = nlohmann::json::parse(*rows[0].ident_headline_json);
  EXPECT_EQ(head["model"], "time");
  EXPECT_EQ(head["K_P"], nlohmann::json::parse(R"({"x":1,"y":2,"psi":3})"));
  EXPECT_EQ(head["K_D"], nlohmann::json::parse(R"({"x":4,"y":5,"psi":6})"));
  EXPECT_EQ(head["mse_identified"]["psi"], 0.3);
  EXPECT_EQ(rows[1].sim_status, "running");
  EXPECT_FALSE(rows[1].ident_job.has_value());
  EXPECT_EQ(rows[2].sim_status, "running");

  // cancel: the two running simulations; the running one's end is then refused
  // and queues nothing
  EXPECT_EQ(jobs.cancel_batch(b, 6.0), 2);
  EXPECT_EQ(jobs.get_batch(b)->cancelled_at, 6.0);
  store_run(st, "run-1", "model", "completed", b);
  EXPECT_FALSE(jobs.complete_simulation(held(*id0), "run-1", "{}", R"({"method":"time"})", 7.0));
  const auto noted = jobs.for_run("run-1", false);  // the run it stored is named, nothing queued
  ASSERT_EQ(noted.size(), 1u);
  EXPECT_EQ(noted[0].kind, "simulate");
  EXPECT_EQ(noted[0].status, "cancelled");
  int cancelled = 0, done = 0;
  for (const auto& c : jobs.batch_counts(b)) {
    if (c.status == "cancelled") cancelled += c.count;
    if (c.status == "done") done += c.count;
  }
  EXPECT_EQ(cancelled, 2);
  EXPECT_EQ(done, 2);  // simulate 0 and its identification
  EXPECT_EQ(jobs.cancel_batch(b, 8.0), 0);
  EXPECT_EQ(jobs.get_batch(b)->cancelled_at, 6.0);  // the first cancel's time stays
  EXPECT_EQ(jobs.cancel_batch(999, 8.0), -1);
  std::int64_t nb = 0;
  EXPECT_EQ(jobs.list_batches(10, 0, nb).size(), 1u);
  EXPECT_EQ(nb, 1);
}

// the last attempt's lease runs out: failed with the reason; an attempt past its time limit by the
// grace is taken back even while its worker renews the lease (stuck inside a fit); a worker
// shutting down gives its attempt back uncounted
TEST(JobStore, LeasesFailTheLastAttemptEndStuckOnesAndReleasesAreUncounted) {
  TempDb t;
  Storage st(t.path());
  store_run(st, "r", "model", "completed");
  JobStore jobs(t.path());
  const auto a = jobs.enqueue("identify", "r", "{}", "api", 1, 1.0);
  const auto a1 = jobs.claim(10.0, 100.0);
  ASSERT_EQ(a1->id, a);
  EXPECT_EQ(jobs.expire_leases(200.0), 1);
  EXPECT_EQ(jobs.get(a, false)->status, "failed");  // its one attempt was spent
  EXPECT_EQ(jobs.get(a, false)->ended_at, 200.0);

  const auto b = jobs.enqueue("identify", "r", "{}", "api", 3, 1.0, 2.0);  // a 2 s time limit
  const auto b1 = jobs.claim(1000.0, 1e9);  // leased for ever: its worker renews
  ASSERT_EQ(b1->id, b);
  EXPECT_EQ(jobs.expire_leases(1000.0 + 2000.0 + kTimeLimitGrace - 1), 0);
  EXPECT_EQ(jobs.expire_leases(1000.0 + 2000.0 + kTimeLimitGrace + 1), 1);
  EXPECT_EQ(jobs.get(b, false)->status, "queued");
  EXPECT_EQ(jobs.get(b, false)->error, "timed out: its worker did not stop within the time limit");

  const auto b2 = jobs.claim(50000.0);
  ASSERT_EQ(b2->attempts, 2);
  EXPECT_TRUE(jobs.release(held(*b2)));
  EXPECT_FALSE(jobs.release(held(*b2)));
  const auto b3 = jobs.get(b, false);
  EXPECT_EQ(b3->status, "queued");
  EXPECT_EQ(b3->attempts, 1);  // the released attempt does not count
  EXPECT_FALSE(b3->lease_until.has_value());
}

// a batch's combination has one run however often its simulate job was tried: the run a killed
// attempt stored and never recorded is deleted with the job's end, and a late attempt taken back
// deletes the run it stored (nothing else is touched: other jobs' runs, a cancelled job's run)
TEST(JobStore, ASimulateJobTriedTwiceLeavesOneRun) {
  TempDb t;
  Storage st(t.path());
  JobStore jobs(t.path());
  const auto b = jobs.create_batch(std::string("twice"), R"({"scenarios":["x"]})", false,
                                   {R"({"index":0})", R"({"index":1})"}, 30.0, 1.0);
  StorageReader reader(t.path());
  const auto exists = [&](const std::string& id) { return reader.get_header(id).has_value(); };

  // attempt 1 of job 0 stores its run and its worker dies before recording it
  const auto j1 = jobs.claim(2.0, 10.0, "doomed");
  ASSERT_TRUE(j1.has_value());
  const std::string prefix = batch_run_prefix(b, 0, j1->id);
  EXPECT_EQ(batch_run_id(b, 0, j1->id, 1), prefix + "1");
  store_run(st, batch_run_id(b, 0, j1->id, 1), "model", "completed", b);
  // job 1 is stored and recorded by another worker (its run must survive job 0's clean-up)
  const auto k1 = jobs.claim(3.0, 1e9, "other");
  ASSERT_TRUE(k1.has_value());
  const std::string other = batch_run_id(b, 1, k1->id, 1);
  store_run(st, other, "model", "completed", b);
  EXPECT_TRUE(jobs.complete_simulation(held(*k1), other, "{}", std::nullopt, 4.0, std::nullopt,
                                       batch_run_prefix(b, 1, k1->id)));

  // the lease runs out; attempt 2 stores and records its run: attempt 1's is gone with the end
  EXPECT_EQ(jobs.expire_leases(100.0), 1);
  const auto j2 = jobs.claim(101.0, 1e9, "rescuer");
  ASSERT_TRUE(j2.has_value());
  ASSERT_EQ(j2->id, j1->id);
  ASSERT_EQ(j2->attempts, 2);
  const std::string second = batch_run_id(b, 0, j2->id, 2);
  store_run(st, second, "model", "completed", b);
  EXPECT_TRUE(exists(prefix + "1"));
  EXPECT_TRUE(jobs.complete_simulation(held(*j2), second, "{}", std::nullopt, 102.0, std::nullopt, prefix));
  EXPECT_FALSE(exists(prefix + "1"));
  EXPECT_TRUE(exists(second));
  EXPECT_TRUE(exists(other));
  EXPECT_EQ(jobs.get(j2->id, false)->run_id, second);

  // attempt 1 was not dead after all: it stores again (its id) and is refused; its run goes
  store_run(st, prefix + "1", "model", "completed", b);
  EXPECT_FALSE(jobs.complete_simulation(held(*j1), prefix + "1", "{}", std::nullopt, 103.0, std::nullopt, prefix));
  EXPECT_FALSE(exists(prefix + "1"));
  EXPECT_TRUE(exists(second));
  EXPECT_EQ(jobs.get(j2->id, false)->run_id, second);  // the job still names attempt 2's run
  RunFilter f;
  std::int64_t total = 0;
  reader.list_runs(f, total);
  EXPECT_EQ(total, 2);  // one per combination
}

TEST(JobStore, TheTimeLimitIsStoredPerJob) {
  TempDb t;
  Storage st(t.path());
  store_run(st, "r", "model", "completed");
  JobStore jobs(t.path());
  const auto a = jobs.enqueue("identify", "r", "{}", "api", 3, 1.0, 0.5);
  const auto b = jobs.enqueue("identify", "r", "{}", "api", 3, 1.0);
  EXPECT_EQ(jobs.get(a, false)->timeout_s, 0.5);
  EXPECT_FALSE(jobs.get(b, false)->timeout_s.has_value());  // the default (kDefaultTimeout)
  EXPECT_EQ(jobs.claim(2.0)->timeout_s, 0.5);
  // an identify job needs its run; a simulate job may wait for one
  EXPECT_THROW(jobs.enqueue("identify", "", "{}", "api", 3, 1.0), Error);
  EXPECT_THROW(jobs.enqueue("other", "r", "{}", "api", 3, 1.0), Error);
}

}  // namespace
}  // namespace rovlab::storage

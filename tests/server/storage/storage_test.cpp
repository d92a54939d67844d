// The storage layer: migrations (applied once, in order, each in a transaction; a newer database
// refused; every earlier version migrated forward), runs written by the writer thread and read back
// exactly, and runs left running recovered as interrupted.
#include "rovlab/storage/storage.hpp"

#include <gtest/gtest.h>
#include <sqlite3.h>

#include <cmath>
#include <filesystem>
#include <atomic>
#include <random>

#include "../temp_db.hpp"

namespace rovlab::storage {
namespace {

namespace fs = std::filesystem;
using namespace std::chrono_literals;

using test::TempDb;

int count(Db& db, const std::string& sql) {
  Stmt& s = db.statement(sql.c_str(), sql.c_str());
  Released r(s);
  return s.step() ? int(s.int64(0)) : -1;
}

Sample sample(std::int64_t i) {
  Sample s;
  s.t = 0.1 * double(i);
  for (int k = 0; k < 6; ++k) {
    s.eta[k] = std::sin(double(i + k)) * 1e3 / 7.0;
    s.nu[k] = 1.0 / double(i + k + 3);
    s.tau[k] = -double(k) * 0.3;
  }
  s.eta_hr = Vec3(1, 2, 3) * double(i);
  s.delta = Vec3(-0.5, 0.25, std::nextafter(1.0, 2.0));
  s.f[3] = 12.5;
  s.saturated = 0x5u;
  s.v_c = Vec3(0.05, -0.03, 0);
  s.marks_reached = int(i % 4);
  return s;
}

bool same(const Sample& a, const Sample& b) {
  return a.t == b.t && a.eta == b.eta && a.nu == b.nu && a.eta_r == b.eta_r && a.nu_r == b.nu_r &&
         a.eta_hr == b.eta_hr && a.delta == b.delta && a.command == b.command && a.tau == b.tau &&
         a.tau_applied == b.tau_applied && a.f == b.f && a.saturated == b.saturated && a.v_c == b.v_c &&
         a.tau_c == b.tau_c && a.marks_reached == b.marks_reached;
}

RunStart start(const std::string& id, const std::string& camera = "inboard") {
  RunStart r;
  r.id = id;
  r.scenario_name = "paper_marks_inboard";
  r.camera = camera;
  r.operator_kind = "human";
  r.participant = "p01";
  r.scenario_json = R"({"name":"paper_marks_inboard"})";
  r.created_at = 1000.0;
  return r;
}

RunAppend append(const std::string& id, std::int64_t chunk, std::int64_t first, std::int64_t n,
                 std::int64_t first_seq, std::int64_t n_inputs) {
  RunAppend a;
  a.id = id;
  a.chunk = chunk;
  a.first_tick = first;
  for (std::int64_t i = first; i < first + n; ++i) a.samples.push_back(sample(i));
  for (std::int64_t i = first_seq; i < first_seq + n_inputs; ++i)
    // every third input superseded before a tick (no tick), the others applied by tick i / 3
    a.inputs.push_back({i, 5000.0 + double(i), 6000.0 + double(i), 0.033 * double(i), {0.1, -0.2, 1.0},
                        i % 3 == 2 ? std::nullopt : std::optional<std::int64_t>(i / 3)});
  a.summary_json = R"({"ticks":)" + std::to_string(first + n) + "}";
  a.duration = 0.1 * double(first + n);
  return a;
}

// a run started and its first chunk (n ticks, n_inputs inputs) queued, not finished
void open_run(Storage& s, const std::string& id, std::int64_t n, std::int64_t n_inputs) {
  s.start_run(start(id));
  s.append_run(append(id, 0, 0, n, 0, n_inputs));
}

TEST(SampleCodec, RoundTripIsExactAndMalformedChunksAreRefused) {
  std::vector<Sample> in;
  for (int i = 0; i < 17; ++i) in.push_back(sample(i));
  const std::string blob = encode_samples(in);
  const auto out = decode_samples(blob);
  ASSERT_EQ(out.size(), in.size());
  for (std::size_t i = 0; i < in.size(); ++i) EXPECT_TRUE(same(in[i], out[i])) << i;
  EXPECT_THROW(decode_samples(blob.substr(0, blob.size() - 3)), Error);
  EXPECT_THROW(decode_samples(std::string(16, 'x')), Error);
  EXPECT_TRUE(decode_samples(encode_samples({})).empty());
}

// the migrations of the engine the test runs on (SQLite's, or their PostgreSQL twins)
std::span<const io::EmbeddedFile> migrations(const TempDb& t) { return migrations_for(t.path()); }

TEST(Migrations, NewDatabaseGetsEveryMigrationOnceAndTheVersionRecorded) {
  TempDb t;
  const int latest = int(migrations(t).size());
  ASSERT_GE(latest, 1);
  // both engines know the same versions (each migration has its twin)
  EXPECT_EQ(io::embedded_migrations().size(), io::embedded_pg_migrations().size());
  {
    Storage s(t.path());
    EXPECT_EQ(s.version(), latest);
  }
  auto dbp = open_db(t.path());
  Db& db = *dbp;
  EXPECT_EQ(schema_version(db), latest);
  EXPECT_EQ(count(db, "SELECT count(*) FROM schema_migrations"), latest);
  for (const char* table : {"runs", "run_samples", "run_inputs", "jobs", "batches", "experiments", "participants"})
    EXPECT_EQ(count(db, std::string("SELECT count(*) FROM ") + table), 0) << table;
  if (db.dialect() == Dialect::kSqlite) {
    Stmt& mode = db.statement("mode", "PRAGMA journal_mode");
    ASSERT_TRUE(mode.step());
    EXPECT_EQ(mode.text(0), "wal");
  }
  // opening again applies nothing
  EXPECT_EQ(migrate(db, migrations(t)), latest);
  EXPECT_EQ(count(db, "SELECT count(*) FROM schema_migrations"), latest);
}

TEST(Migrations, EveryEarlierVersionMigratesForward) {
  for (std::size_t k = 0; k < io::embedded_migrations().size(); ++k) {
    TempDb t;
    const auto all = migrations(t);
    {
      auto db = open_db(t.path());
      ASSERT_EQ(migrate(*db, all.subspan(0, k)), int(k));  // a database of version k
    }
    Storage s(t.path());
    EXPECT_EQ(s.version(), int(all.size())) << "from version " << k;
  }
}

TEST(Migrations, ADatabaseNewerThanTheCodeIsRefusedWithAClearMessage) {
  TempDb t;
  {
    Storage s(t.path());
  }
  {
    auto db = open_db(t.path());
    db->exec("INSERT INTO schema_migrations (version, name, applied_at) VALUES (99, '0099_future.sql', 0);", "test");
  }
  try {
    Storage s(t.path());
    FAIL() << "a newer database was opened";
  } catch (const MigrationError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("version 99"), std::string::npos) << m;
    EXPECT_NE(m.find("newer"), std::string::npos) << m;
  }
}

TEST(Migrations, AFailingMigrationRollsBackWholeAndGapsAreRefused) {
  TempDb t;
  const io::EmbeddedFile ok{"0001_a.sql", "CREATE TABLE a (x INTEGER);"};
  const io::EmbeddedFile bad{"0002_b.sql", "CREATE TABLE b (x INTEGER); INSERT INTO nowhere VALUES (1);"};
  const io::EmbeddedFile gap{"0003_c.sql", "CREATE TABLE c (x INTEGER);"};
  auto dbp = open_db(t.path());
  Db& db = *dbp;
  const io::EmbeddedFile two[] = {ok, bad};
  EXPECT_THROW(migrate(db, two), MigrationError);
  EXPECT_EQ(schema_version(db), 1);
  // rolled back: table b does not exist
  EXPECT_THROW(count(db, "SELECT count(*) FROM b"), Error);
  const io::EmbeddedFile gapped[] = {ok, gap};
  EXPECT_THROW(migrate(db, gapped), MigrationError);
  const io::EmbeddedFile misnamed[] = {{"init.sql", "SELECT 1;"}};
  EXPECT_THROW(migrate(db, misnamed), MigrationError);
}

TEST(Storage, ARunWrittenInChunksReadsBackExactly) {
  TempDb t;
  Storage s(t.path());
  open_run(s, "r1", 50, 150);
  s.append_run(append("r1", 1, 50, 50, 150, 150));
  std::atomic<bool> ok{false};
  RunEnd e{"completed", 2000.0, std::nullopt, R"({"frames_dropped":0})"};
  s.finish_run(append("r1", 2, 100, 7, 300, 5), e, [&](bool b) { ok = b; });
  ASSERT_TRUE(s.flush(10s));
  EXPECT_TRUE(ok.load());

  StorageReader r(t.path());
  const auto run = r.get_run("r1");
  ASSERT_TRUE(run.has_value());
  EXPECT_EQ(run->header.status, "completed");
  EXPECT_EQ(run->header.camera, "inboard");
  EXPECT_EQ(run->header.participant, std::optional<std::string>("p01"));
  EXPECT_EQ(run->header.ended_at, std::optional<double>(2000.0));
  EXPECT_DOUBLE_EQ(run->header.duration, 10.7);
  EXPECT_EQ(run->header.summary_json, std::optional<std::string>(R"({"ticks":107})"));
  ASSERT_EQ(run->samples.size(), 107u);
  for (std::size_t i = 0; i < run->samples.size(); ++i) EXPECT_TRUE(same(run->samples[i], sample(std::int64_t(i)))) << i;
  const auto inputs = r.inputs("r1");
  ASSERT_EQ(inputs.size(), 305u);
  for (std::size_t i = 0; i < inputs.size(); ++i) {
    EXPECT_EQ(inputs[i].seq, std::int64_t(i));
    EXPECT_EQ(inputs[i].t_server, 6000.0 + double(i));
    EXPECT_EQ(inputs[i].axes[2], 1.0);
    // the tick that applied it comes back, and none where there was none
    EXPECT_EQ(inputs[i].tick, i % 3 == 2 ? std::nullopt : std::optional<std::int64_t>(std::int64_t(i) / 3)) << i;
  }
  EXPECT_FALSE(r.get_run("nope").has_value());
}

TEST(Storage, ListsFilterAndPage) {
  TempDb t;
  Storage s(t.path());
  for (int i = 0; i < 5; ++i) {
    RunStart st = start("r" + std::to_string(i), i % 2 ? "external" : "inboard");
    st.created_at = 1000.0 + i;
    s.start_run(st);
    s.finish_run(append(st.id, 0, 0, 2, 0, 1), {i == 4 ? "aborted" : "completed", 2000.0, {}, "{}"});
  }
  ASSERT_TRUE(s.flush(10s));
  StorageReader r(t.path());
  std::int64_t total = 0;
  auto all = r.list_runs({}, total);
  EXPECT_EQ(total, 5);
  ASSERT_EQ(all.size(), 5u);
  EXPECT_EQ(all.front().id, "r4");  // newest first
  RunFilter f;
  f.camera = "inboard";
  f.status = "completed";
  EXPECT_EQ(r.list_runs(f, total).size(), 2u);  // r0, r2
  EXPECT_EQ(total, 2);
  RunFilter page;
  page.limit = 2;
  page.offset = 2;
  const auto p = r.list_runs(page, total);
  ASSERT_EQ(p.size(), 2u);
  EXPECT_EQ(p[0].id, "r2");
  EXPECT_EQ(total, 5);
}

TEST(Storage, RunsLeftRunningBecomeInterruptedWithTheirData) {
  TempDb t;
  {
    Storage s(t.path());
    open_run(s, "live", 30, 90);
    ASSERT_TRUE(s.flush(10s));
  }  // a crash: never finished
  Storage s(t.path());
  EXPECT_EQ(s.recover_interrupted(5000.0), 1);
  EXPECT_EQ(s.recover_interrupted(6000.0), 0);
  StorageReader r(t.path());
  const auto run = r.get_run("live");
  ASSERT_TRUE(run.has_value());
  EXPECT_EQ(run->header.status, "interrupted");
  EXPECT_EQ(run->header.ended_at, std::optional<double>(5000.0));
  EXPECT_EQ(run->samples.size(), 30u);
  EXPECT_EQ(r.inputs("live").size(), 90u);
}

// migration 0009: a live run records its server; on PostgreSQL (servers share it) a server's
// start and its beats interrupt only the runs of servers that stopped beating; on SQLite (one
// server a file) the start interrupts every run left running
TEST(Storage, OnlyTheRunsOfAServerThatStoppedBeatingAreInterrupted) {
  TempDb t;
  {
    Storage gone(t.path());
    gone.register_instance("gone", std::string("a"), std::nullopt, 1000.0);  // its last beat at 1000
    gone.start_run(start("of-gone"), RunLink{});
    ASSERT_TRUE(gone.flush(10s));
  }
  Storage alive(t.path());
  const double now = 1000.0 + kInstanceStale - 1;  // gone's beat is not stale yet
  alive.register_instance("alive", std::string("b"), std::nullopt, now);
  alive.start_run(start("of-alive"), RunLink{});
  ASSERT_TRUE(alive.flush(10s));
  StorageReader r(t.path());
  if (is_postgres(t.path())) {
    EXPECT_EQ(alive.recover_interrupted(now), 0);  // both servers count as live
    std::atomic<int> told{0};
    alive.heartbeat(1000.0 + kInstanceStale + 1, [&](int n) { told = n; });  // now gone's beat is stale
    ASSERT_TRUE(alive.flush(10s));
    EXPECT_EQ(told.load(), 1);
    EXPECT_EQ(r.get_header("of-gone")->status, "interrupted");
    EXPECT_EQ(r.get_header("of-alive")->status, "running");  // its own: never
    // a restart of a server of the same name takes its runs over at once, beat stale or not
    alive.start_run(start("of-alive-2"), RunLink{});
    ASSERT_TRUE(alive.flush(10s));
    Storage again(t.path());
    again.register_instance("alive-again", std::string("b"), std::nullopt, now + 1);
    EXPECT_EQ(again.recover_interrupted(now + 1), 2);  // of-alive and of-alive-2
  } else {
    EXPECT_EQ(alive.recover_interrupted(now), 2);  // one server a file: all at its start
    EXPECT_EQ(r.get_header("of-gone")->status, "interrupted");
  }
}

TEST(Storage, AReaderSeesWhatIsCommittedAfterItsLastRead) {
  TempDb t;
  Storage s(t.path());
  open_run(s, "r", 10, 3);
  ASSERT_TRUE(s.flush(10s));
  StorageReader r(t.path());  // one connection, reused as the server's pool does
  std::int64_t total = 0;
  ASSERT_EQ(r.get_header("r")->status, "running");
  ASSERT_EQ(r.list_runs({}, total).size(), 1u);
  ASSERT_EQ(r.inputs("r").size(), 3u);
  ASSERT_EQ(r.get_run("r")->samples.size(), 10u);
  s.finish_run(append("r", 1, 10, 5, 3, 4), {"completed", 2000.0, {}, "{}"});
  ASSERT_TRUE(s.flush(10s));
  EXPECT_EQ(r.get_header("r")->status, "completed");
  EXPECT_EQ(r.inputs("r").size(), 7u);
  EXPECT_EQ(r.get_run("r")->samples.size(), 15u);
  EXPECT_EQ(r.list_runs({}, total).front().status, "completed");
}

TEST(Storage, AFailedWriteIsReportedAndTheWriterGoesOn) {
  TempDb t;
  Storage s(t.path());
  s.start_run(start("dup"));
  std::atomic<int> result{-1};
  s.start_run(start("dup"), [&](bool ok) { result = ok ? 1 : 0; });  // primary key taken
  std::atomic<int> after{-1};
  s.start_run(start("other"), [&](bool ok) { after = ok ? 1 : 0; });
  ASSERT_TRUE(s.flush(10s));
  EXPECT_EQ(result.load(), 0);
  EXPECT_EQ(after.load(), 1);
}


// issue 11: a chunk that does not start where the previous one ended (a lost checkpoint) is a
// damaged run, said as such with the missing ticks, never a time series joined over the hole
TEST(Storage, ChunksThatDoNotJoinAreADamagedRunNotAHole) {
  TempDb t;
  Storage s(t.path());
  open_run(s, "hole", 50, 0);
  s.append_run(append("hole", 1, 80, 20, 0, 0));  // ticks 50..79 never stored
  open_run(s, "overlap", 50, 0);
  s.append_run(append("overlap", 1, 40, 20, 0, 0));
  s.start_run(start("late"));
  s.append_run(append("late", 0, 10, 5, 0, 0));  // the first chunk must start at tick 0
  open_run(s, "whole", 50, 0);
  s.append_run(append("whole", 1, 50, 20, 0, 0));
  ASSERT_TRUE(s.flush(10s));
  StorageReader r(t.path());
  try {
    r.get_run("hole");
    FAIL() << "a run with a hole was read";
  } catch (const DamagedRun& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("run hole is damaged"), std::string::npos) << m;
    EXPECT_NE(m.find("chunk 1 starts at tick 80"), std::string::npos) << m;
    EXPECT_NE(m.find("ticks 50 to 79 are missing"), std::string::npos) << m;
  }
  try {
    r.get_run("overlap");
    FAIL() << "overlapping chunks were read";
  } catch (const DamagedRun& e) {
    EXPECT_NE(std::string(e.what()).find("overlap"), std::string::npos) << e.what();
  }
  EXPECT_THROW(r.get_run("late"), DamagedRun);
  const auto whole = r.get_run("whole");
  ASSERT_TRUE(whole);
  EXPECT_EQ(whole->samples.size(), 70u);
  // the reader goes on after a damaged run
  EXPECT_THROW(r.get_run("hole"), DamagedRun);
  EXPECT_TRUE(r.get_run("whole"));
}

// issue 11: the failure kinds the HTTP layer maps; a database file that fails its check is refused
TEST(Storage, FailuresAreClassifiedAndADamagedFileIsRefusedAtOpen) {
  ROVLAB_SQLITE_ONLY();
  EXPECT_EQ(classify(SQLITE_FULL), Failure::kFull);
  EXPECT_EQ(classify(SQLITE_IOERR_WRITE), Failure::kIo);
  EXPECT_EQ(classify(SQLITE_CORRUPT), Failure::kCorrupt);
  EXPECT_EQ(classify(SQLITE_NOTADB), Failure::kCorrupt);
  EXPECT_EQ(classify(SQLITE_READONLY_DBMOVED), Failure::kReadOnly);
  EXPECT_EQ(classify(SQLITE_BUSY), Failure::kBusy);
  EXPECT_EQ(classify(SQLITE_CONSTRAINT_PRIMARYKEY), Failure::kOther);
  TempDb t;
  {
    Storage s(t.path());
    for (int i = 0; i < 40; ++i) open_run(s, "r" + std::to_string(i), 100, 0);
    ASSERT_TRUE(s.flush(10s));
    EXPECT_EQ(s.health().status, "ok");
    EXPECT_FALSE(s.probe_write(5s).has_value());
  }
  // the writer's close checkpointed the WAL into the file; now cut the file in half
  fs::remove(t.path() + "-wal");
  const auto size = fs::file_size(t.path());
  ASSERT_GT(size, 100000u);
  fs::resize_file(t.path(), size / 2);
  try {
    Storage s(t.path());
    FAIL() << "a truncated database was opened";
  } catch (const DamagedDatabase& e) {
    EXPECT_NE(std::string(e.what()).find(t.path()), std::string::npos) << e.what();
  }
  EXPECT_THROW(Storage(t.path(), io::embedded_migrations(), Check::kFull), DamagedDatabase);
}

// PostgreSQL's SQLSTATEs map to the same kinds of failure (PROTOCOL.md "Storage errors")
TEST(Storage, PostgresFailuresAreClassifiedLikeSqlitesAndPasswordsNeverPrinted) {
  EXPECT_EQ(classify_sqlstate("53100"), Failure::kFull);
  // a server that does not answer (or cannot now) is transient, retried like SQLite's busy
  EXPECT_EQ(classify_sqlstate(""), Failure::kBusy);  // no answer: the connection failed
  EXPECT_EQ(classify_sqlstate("08006"), Failure::kBusy);
  EXPECT_EQ(classify_sqlstate("57P01"), Failure::kBusy);  // admin_shutdown
  EXPECT_EQ(classify_sqlstate("53300"), Failure::kBusy);  // too_many_connections
  EXPECT_EQ(classify_sqlstate("58030"), Failure::kIo);
  EXPECT_EQ(classify_sqlstate("25006"), Failure::kReadOnly);
  EXPECT_EQ(classify_sqlstate("XX001"), Failure::kCorrupt);
  EXPECT_EQ(classify_sqlstate("40001"), Failure::kBusy);
  EXPECT_EQ(classify_sqlstate("40P01"), Failure::kBusy);
  EXPECT_EQ(classify_sqlstate("23505"), Failure::kOther);
  EXPECT_TRUE(Error("x", Failure::kOther, "23505").unique_violation());
  EXPECT_FALSE(Error("x", Failure::kOther, "23503").unique_violation());
  EXPECT_EQ(redacted("postgresql://lab:s3cret@db.example:5432/rovlab"), "postgresql://lab:***@db.example:5432/rovlab");
  EXPECT_EQ(redacted("postgres://db/rovlab?password=s3cret&sslmode=require"),
            "postgres://db/rovlab?password=***&sslmode=require");
  EXPECT_EQ(redacted("postgresql://lab@db/rovlab"), "postgresql://lab@db/rovlab");
  EXPECT_EQ(redacted("sqlite:/data/rovlab.db"), "sqlite:/data/rovlab.db");
  EXPECT_TRUE(is_postgres("postgresql://x") && is_postgres("postgres://x") && !is_postgres("sqlite:x"));
  EXPECT_EQ(sqlite_path("sqlite:/a/b.db"), "/a/b.db");
  EXPECT_EQ(sqlite_path("/a/b.db"), "/a/b.db");
  // an unreachable server is a transient failure, with the password left out of the message
  try {
    open_db("postgresql://lab:s3cret@127.0.0.1:1/none?connect_timeout=2");
    FAIL() << "connected to port 1";
  } catch (const Error& e) {
    EXPECT_EQ(e.failure(), Failure::kBusy);
    EXPECT_EQ(std::string(e.what()).find("s3cret"), std::string::npos) << e.what();
  }
}

// PostgreSQL: a connection the server dropped fails the statement that finds it (transient),
// and the next use connects again with its statements prepared anew; doubles come back exact
TEST(Storage, APostgresConnectionDroppedByTheServerIsMadeAgainOnTheNextUse) {
  TempDb t;
  if (!is_postgres(t.path())) GTEST_SKIP() << "about PostgreSQL's connections";
  Storage st(t.path());
  auto db = open_db(t.path());
  auto admin = open_db(t.path());
  const double third = 1.0 / 3.0, tiny = std::nextafter(0.0, 1.0), big = std::nextafter(1e300, 2e300);
  auto read_back = [&] {
    Stmt& s = db->statement("exact", "SELECT ?1 * 1.0, ?2 + 0.0, ?3 - 0.0, ?4");
    s.bind_all(third, tiny, big, std::string("ok"));
    Released r(s);
    EXPECT_TRUE(s.step());
    EXPECT_EQ(s.real(0), third);
    EXPECT_EQ(s.real(1), tiny);
    EXPECT_EQ(s.real(2), big);
    return s.text(3);
  };
  EXPECT_EQ(read_back(), "ok");
  Stmt& pid = db->statement("pid", "SELECT pg_backend_pid()");
  const std::int64_t backend = read_count(pid);
  ASSERT_GT(backend, 0);
  Stmt& kill = admin->statement("kill", "SELECT pg_terminate_backend(?1::integer)");
  kill.bind(1, backend);
  read_count(kill);
  try {
    read_back();
    FAIL() << "a statement on a terminated connection succeeded";
  } catch (const Error& e) {
    EXPECT_EQ(e.failure(), Failure::kBusy) << e.what();
  }
  EXPECT_EQ(read_back(), "ok");  // connected again, prepared again
  EXPECT_NE(read_count(db->statement("pid", "SELECT pg_backend_pid()")), backend);
}

// issue 11: a write that fails turns the health to failing, a later one that succeeds back to ok
TEST(Storage, HealthFollowsTheWritesOutcome) {
  TempDb t;
  Storage s(t.path());
  s.start_run(start("dup"));
  std::atomic<int> failed{0};
  s.start_run(start("dup"), [&](bool ok) { failed += ok ? 0 : 1; });  // the same id: refused
  ASSERT_TRUE(s.flush(10s));
  EXPECT_EQ(failed.load(), 1);
  WriteHealth h = s.health();
  EXPECT_EQ(h.status, "failing");
  EXPECT_EQ(h.failed_writes, 1);
  EXPECT_EQ(h.last_failure, std::optional<Failure>(Failure::kOther));
  EXPECT_FALSE(s.probe_write(5s).has_value());
  h = s.health();
  EXPECT_EQ(h.status, "ok");
  EXPECT_EQ(h.consecutive_failures, 0);
  EXPECT_EQ(h.failed_writes, 1);
  // fail_run marks a run failed with its reason
  s.fail_run("dup", "storage failed: test", 3000.0);
  ASSERT_TRUE(s.flush(10s));
  StorageReader r(t.path());
  const auto hd = r.get_header("dup");
  ASSERT_TRUE(hd);
  EXPECT_EQ(hd->status, "failed");
  EXPECT_EQ(hd->error, std::optional<std::string>("storage failed: test"));
}

}  // namespace
}  // namespace rovlab::storage

// Migrating forward: a saved database of every earlier schema version (tests/server/storage/data/
// schema_vN.sql, text dumps made by applying migrations 1..N and inserting rows) is migrated to
// the newest version, and its rows (runs, samples, inputs, jobs) are intact and usable: runs left
// live become interrupted with their data, jobs left running are taken back by the sweeper (they
// have no lease, 0008) and can be
// claimed and completed, new job ids follow the old ones, a newly completed human run gets the
// jobs its end carries (and no more: the identification trigger of 0002/0003 is gone, 0006), and
// batches work on the migrated database.
//
// A new schema version adds its fixture by adding a file schema_vN.sql; to make one from the
// generator below (which builds each version with the real migrations):
//   ROVLAB_FIXTURE_OUT=/tmp/fx build/tests/migrations_test --gtest_also_run_disabled_tests
//       --gtest_filter='*WriteFixtures*'     (one command line)
//   sqlite3 /tmp/fx/schema_vN.db .dump > tests/server/storage/data/schema_vN.sql
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <map>
#include <regex>
#include <sstream>

#include "rovlab/io/ident_json.hpp"
#include "rovlab/storage/jobs.hpp"
#include "../temp_db.hpp"

namespace rovlab::storage {
namespace {

namespace fs = std::filesystem;
using namespace std::chrono_literals;

// the samples of the fixtures' runs, recomputed: sample k of chunk c of a run
Sample fixture_sample(int chunk, int k) {
  Sample s;
  const int n = 3 * chunk + k;
  s.t = 0.1 * n;
  s.eta(0) = 0.5 * n;
  s.eta(5) = -0.01 * n;
  s.nu(1) = 0.25;
  s.eta_hr(2) = 0.125 * n;
  s.delta(2) = -double(n);
  s.f[0] = n + 0.25;
  s.saturated = unsigned(n % 2);
  s.marks_reached = n / 2;
  return s;
}
std::vector<Sample> fixture_chunk(int chunk) { return {fixture_sample(chunk, 0), fixture_sample(chunk, 1), fixture_sample(chunk, 2)}; }

std::int64_t count(Db& db, const std::string& sql) {
  Stmt& s = db.statement(sql.c_str(), sql.c_str());  // cached by its text
  Released r(s);
  return s.step() ? s.int64(0) : -1;
}

bool has_table(Db& db, const std::string& name) {
  return count(db, "SELECT count(*) FROM sqlite_master WHERE type = 'table' AND name = '" + name + "'") > 0;
}

// the rows that must survive a migration, as text
std::vector<std::string> rows(Db& db, const std::string& sql, int n) {
  Stmt& s = db.statement(sql.c_str(), sql.c_str());
  Released r(s);
  std::vector<std::string> out;
  while (s.step()) {
    std::string row;
    for (int i = 0; i < n; ++i) row += (i ? "|" : "") + (s.is_null(i) ? std::string("NULL") : s.text(i));
    out.push_back(row);
  }
  return out;
}

struct Fixture {
  int version = 0;
  fs::path path;
};

std::vector<Fixture> fixtures() {
  std::vector<Fixture> out;
  const fs::path dir = fs::path(ROVLAB_SOURCE_DIR) / "tests/server/storage/data";
  const std::regex name(R"(schema_v(\d+)\.sql)");
  for (const auto& e : fs::directory_iterator(dir)) {
    std::smatch m;
    const std::string f = e.path().filename().string();
    if (std::regex_match(f, m, name)) out.push_back({std::stoi(m[1]), e.path()});
  }
  std::sort(out.begin(), out.end(), [](const auto& a, const auto& b) { return a.version < b.version; });
  return out;
}

std::string read(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

TEST(MigrationsForward, ThereIsAFixtureForEveryEarlierVersion) {
  const int latest = int(io::embedded_migrations().size());
  std::vector<int> have;
  for (const auto& f : fixtures()) have.push_back(f.version);
  for (int v = 1; v < latest; ++v)
    EXPECT_NE(std::find(have.begin(), have.end(), v), have.end())
        << "no tests/server/storage/data/schema_v" << v << ".sql (see the comment at the top of this file)";
}

TEST(MigrationsForward, EverySavedVersionMigratesWithItsRowsIntactAndUsable) {
  const int latest = int(io::embedded_migrations().size());
  const auto all = fixtures();
  ASSERT_FALSE(all.empty());
  for (const auto& fx : all) {
    SCOPED_TRACE("fixture " + fx.path.filename().string());
    ASSERT_LE(fx.version, latest);
    test::TempDb t("rovlab-migrations-test-");
    std::vector<std::string> runs_before, jobs_before, inputs_before;
    std::int64_t chunks_before = 0, seq_before = 0;
    std::vector<std::int64_t> left_running;
    {
      SqliteDb db(t.path());
      db.exec(read(fx.path), "load fixture");
      ASSERT_EQ(schema_version(db), fx.version);  // the dump is of the version its name says
      runs_before = rows(db, "SELECT id, status, scenario_name, camera, operator, participant, scenario_json,"
                             " summary_json, live_json, error, created_at, ended_at, duration FROM runs ORDER BY id", 13);
      inputs_before = rows(db, "SELECT * FROM run_inputs ORDER BY run_id, seq", 8);
      chunks_before = count(db, "SELECT count(*) FROM run_samples");
      ASSERT_GT(runs_before.size(), 0u);
      ASSERT_GT(chunks_before, 0);
      if (has_table(db, "jobs")) {
        jobs_before = rows(db, "SELECT id, kind, run_id, origin, options_json, status, attempts, max_attempts,"
                               " progress, error, result_json, created_at, started_at, ended_at FROM jobs ORDER BY id", 14);
        seq_before = count(db, "SELECT coalesce(max(seq), 0) FROM sqlite_sequence WHERE name = 'jobs'");
        Stmt& s = db.statement("running", "SELECT id FROM jobs WHERE status = 'running' ORDER BY id");
        Released r(s);
        while (s.step()) left_running.push_back(s.int64(0));
      }
    }

    Storage st(t.path());
    EXPECT_EQ(st.version(), latest);
    {
      SqliteDb db(t.path());
      EXPECT_EQ(rows(db, "PRAGMA integrity_check", 1), std::vector<std::string>{"ok"});
      EXPECT_TRUE(rows(db, "PRAGMA foreign_key_check", 4).empty());
      // every row as it was
      EXPECT_EQ(rows(db, "SELECT id, status, scenario_name, camera, operator, participant, scenario_json,"
                         " summary_json, live_json, error, created_at, ended_at, duration FROM runs ORDER BY id", 13),
                runs_before);
      EXPECT_EQ(rows(db, "SELECT * FROM run_inputs ORDER BY run_id, seq", 8), inputs_before);
      EXPECT_EQ(count(db, "SELECT count(*) FROM run_samples"), chunks_before);
      if (!jobs_before.empty()) {
        EXPECT_EQ(rows(db, "SELECT id, kind, run_id, origin, options_json, status, attempts, max_attempts,"
                           " progress, error, result_json, created_at, started_at, ended_at FROM jobs ORDER BY id", 14),
                  jobs_before);
      }
      // every result finished before 0007 has the headline the worker would now write with it
      Stmt& h = db.statement("headlines", "SELECT id, kind, result_json, headline_json FROM jobs"
                                          " WHERE result_json IS NOT NULL ORDER BY id");
      Released released(h);
      int headlines = 0;
      while (h.step()) {
        SCOPED_TRACE("job " + std::to_string(h.int64(0)));
        const auto result = nlohmann::json::parse(h.text(2));
        const auto stored = h.text_or_null(3);
        const auto head = stored ? nlohmann::json::parse(*stored) : nlohmann::json(nullptr);
        if (h.text(1) == "identify") {
          ASSERT_TRUE(stored.has_value());
          EXPECT_EQ(head, io::identification_headline(result));
        } else {  // a simulation's: its run's summary (none in a result without one)
          EXPECT_EQ(head, result.is_object() ? result.value("summary", nlohmann::json(nullptr)) : nlohmann::json(nullptr));
        }
        ++headlines;
      }
      EXPECT_EQ(headlines > 0, fx.version >= 2) << "the fixture has finished jobs from version 2";
      // inputs stored before 0005 did not record the tick that applied them
      EXPECT_EQ(count(db, "SELECT count(*) FROM run_inputs WHERE tick IS NOT NULL"), 0);
      // runs from before batches belong to none
      EXPECT_EQ(count(db, "SELECT count(*) FROM runs WHERE batch_id IS NOT NULL AND batch_id NOT IN"
                          " (SELECT id FROM batches)"), 0);
    }
    // the samples decode exactly
    StorageReader reader(t.path());
    std::int64_t total = 0;
    RunFilter all_runs;
    all_runs.limit = 1000;
    for (const auto& h : reader.list_runs(all_runs, total)) {
      const auto run = reader.get_run(h.id);
      ASSERT_TRUE(run.has_value());
      ASSERT_EQ(run->samples.size(), 6u) << h.id;
      for (int i = 0; i < 6; ++i) {
        const Sample want = fixture_sample(i / 3, i % 3);
        EXPECT_EQ(run->samples[std::size_t(i)].t, want.t);
        EXPECT_EQ(run->samples[std::size_t(i)].eta, want.eta);
        EXPECT_EQ(run->samples[std::size_t(i)].delta, want.delta);
        EXPECT_EQ(run->samples[std::size_t(i)].f, want.f);
        EXPECT_EQ(run->samples[std::size_t(i)].saturated, want.saturated);
        EXPECT_EQ(run->samples[std::size_t(i)].marks_reached, want.marks_reached);
      }
    }

    // usable: what the server does at start-up, then new work
    const int live = int(std::count_if(runs_before.begin(), runs_before.end(),
                                       [](const std::string& r) { return r.find("|running|") != std::string::npos; }));
    EXPECT_EQ(st.recover_interrupted(1e12), live);
    JobStore jobs(t.path());
    // jobs left running by a version without leases have none: the sweeper takes them back at once
    EXPECT_EQ(jobs.expire_leases(1e12), int(left_running.size()));
    std::vector<std::int64_t> claimed;
    while (auto j = jobs.claim(2e12)) {
      claimed.push_back(j->id);
      EXPECT_TRUE(j->kind == "identify" ? jobs.complete(held(*j), R"({"ok":true})", 2e12)
                                        : jobs.complete_simulation(held(*j), "v-old-model", "{}", std::nullopt, 2e12));
    }
    for (const auto id : left_running)
      EXPECT_NE(std::find(claimed.begin(), claimed.end(), id), claimed.end()) << "job " << id << " was not run";
    // no trigger is left to queue jobs behind the code's back (0006)
    {
      SqliteDb db(t.path());
      EXPECT_EQ(count(db, "SELECT count(*) FROM sqlite_master WHERE type = 'trigger'"), 0);
    }
    // a new human run completed: its end queues the two identifications it carries, with new ids
    st.start_run({"new-human", "s", "external", "human", std::string("p9"), "{}", 3e12});
    RunAppend a;
    a.id = "new-human";
    a.samples = fixture_chunk(0);
    a.summary_json = "{}";
    a.duration = 0.3;
    InputRecord applied, superseded;
    applied.seq = 0;
    applied.tick = 2;
    superseded.seq = 1;  // never applied: no tick
    a.inputs = {applied, superseded};
    st.finish_run(std::move(a), {"completed", 3e12, std::nullopt, "{}",
                                 {{"identify", R"({"method":"time"})", "auto"},
                                  {"identify", R"({"method":"frequency"})", "auto"}}});
    ASSERT_TRUE(st.flush(10s));
    const auto new_inputs = reader.inputs("new-human");
    ASSERT_EQ(new_inputs.size(), 2u);
    EXPECT_EQ(new_inputs[0].tick, std::optional<std::int64_t>(2));
    EXPECT_FALSE(new_inputs[1].tick.has_value());
    for (const auto& h : reader.list_runs(all_runs, total)) {
      if (h.id == "new-human") continue;
      for (const auto& in : reader.inputs(h.id)) EXPECT_FALSE(in.tick.has_value()) << h.id;
    }
    const auto auto_jobs = jobs.for_run("new-human", false);
    ASSERT_EQ(auto_jobs.size(), 2u);
    EXPECT_EQ(auto_jobs[0].origin, "auto");
    EXPECT_GT(auto_jobs[0].id, seq_before);  // never an id handed out before (also a deleted one)
    // and a batch, with its run
    const auto b = jobs.create_batch(std::nullopt, "{}", false, {R"({"index":0})"}, std::nullopt, 4e12);
    st.start_run({"new-batch-run", "s", "inboard", "model", std::nullopt, "{}", 4e12, b});
    ASSERT_TRUE(st.flush(10s));
    std::optional<JobRecord> sim;
    while ((sim = jobs.claim(5e12)) && sim->kind != "simulate") jobs.complete(held(*sim), "{}", 5e12);
    ASSERT_TRUE(sim.has_value());
    EXPECT_EQ(sim->kind, "simulate");
    EXPECT_TRUE(jobs.complete_simulation(held(*sim), "new-batch-run", "{}", std::nullopt, 5e12));
    EXPECT_EQ(jobs.batch_rows(b).at(0).run_id, "new-batch-run");
  }
}

// ---- the fixtures' generator (disabled; see the top of the file) ------------------------------

void insert_run(Db& db, const std::string& id, const std::string& status, const std::string& op,
                const std::optional<std::string>& participant, bool with_batch_column,
                std::optional<std::int64_t> batch) {
  const char* sql = with_batch_column
                        ? "INSERT INTO runs (id, status, scenario_name, camera, operator, participant, scenario_json,"
                          " summary_json, live_json, created_at, ended_at, duration, batch_id)"
                          " VALUES (?1, ?2, 'paper_marks_inboard', 'inboard', ?3, ?4, '{\"name\":\"fixture\"}',"
                          " '{\"duration\":0.6}', '{}', 1.7e12, ?5, 0.6, ?6)"
                        : "INSERT INTO runs (id, status, scenario_name, camera, operator, participant, scenario_json,"
                          " summary_json, live_json, created_at, ended_at, duration)"
                          " VALUES (?1, ?2, 'paper_marks_inboard', 'inboard', ?3, ?4, '{\"name\":\"fixture\"}',"
                          " '{\"duration\":0.6}', '{}', 1.7e12, ?5, 0.6)";
  Stmt& s = db.statement(with_batch_column ? "fx_run_b" : "fx_run", sql);
  s.bind(1, id).bind(2, status).bind(3, op).bind(4, participant);
  if (status == "running") s.bind_null(5, SqlType::kReal);
  else s.bind(5, 1.7e12 + 600.0);
  if (with_batch_column) {
    if (batch) s.bind(6, *batch);
    else s.bind_null(6, SqlType::kInteger);
  }
  s.run();
  for (int c = 0; c < 2; ++c) {
    const std::string blob = encode_samples(fixture_chunk(c));
    db.statement("fx_chunk", "INSERT INTO run_samples (run_id, chunk, first_tick, count, data) VALUES (?1, ?2, ?3, 3, ?4)")
        .bind(1, id)
        .bind(2, std::int64_t(c))
        .bind(3, std::int64_t(3 * c))
        .bind_blob(4, blob.data(), blob.size())
        .run();
  }
  if (op == "human")
    for (int k = 0; k < 2; ++k)
      db.statement("fx_input", "INSERT INTO run_inputs (run_id, seq, t_client, t_server, t_sim, surge, sway, yaw)"
                   " VALUES (?1, ?2, 1.7e12, 1.7e12 + 5, ?3, 0.5, -0.25, 0.125)")
          .bind(1, id)
          .bind(2, std::int64_t(k))
          .bind(3, 0.1 * k)
          .run();
}

TEST(MigrationsForward, DISABLED_WriteFixtures) {
  const char* out = std::getenv("ROVLAB_FIXTURE_OUT");
  ASSERT_NE(out, nullptr) << "set ROVLAB_FIXTURE_OUT to a folder";
  fs::create_directories(out);
  const auto all = io::embedded_migrations();
  for (std::size_t v = 1; v <= all.size(); ++v) {
    const fs::path path = fs::path(out) / ("schema_v" + std::to_string(v) + ".db");
    fs::remove(path);
    SqliteDb db(path.string());
    ASSERT_EQ(migrate(db, all.subspan(0, v)), int(v));
    const bool batches = v >= 3;
    // runs: a completed human run (queued twice: by the trigger in v2-v5, by its end from v6), a
    // model run, one left live
    insert_run(db, "v-old-model", "completed", "model", std::nullopt, batches, std::nullopt);
    insert_run(db, "v-old-live", "running", "human", std::string("p02"), batches, std::nullopt);
    insert_run(db, "v-old-human", "running", "human", std::string("p01"), batches, std::nullopt);
    db.exec("UPDATE runs SET status = 'completed', ended_at = 1.7e12 + 700 WHERE id = 'v-old-human';", "end");
    if (v >= 6)  // from 0006 the server's code queues them with the end, as Storage::finish_run does
      db.exec("INSERT INTO jobs (kind, run_id, origin, options_json, created_at) VALUES"
              " ('identify', 'v-old-human', 'auto', '{\"method\":\"time\"}', 1.7e12 + 700),"
              " ('identify', 'v-old-human', 'auto', '{\"method\":\"frequency\"}', 1.7e12 + 700);",
              "auto jobs");
    if (v >= 2) {
      // the two automatic jobs: one done, one left running by a crash; an API job failed, one
      // cancelled, and one deleted (the counter stays past it)
      // (fixtures from v5 on carry a result with a model, so the headline of 0007 has fields to read)
      const std::string result =
          v < 5 ? R"({"models":[]})"
                : R"({"models":[{"label":"time","pid":{"K_P":{"x":1.5,"y":2.5,"psi":null},)"
                  R"("K_I":{"x":0,"y":0.1,"psi":null},"K_D":{"x":3,"y":4,"psi":null}},)"
                  R"("metrics":{"mse_identified":{"x":0.01,"y":0.02,"psi":null}}}]})";
      db.statement("fx_result", "UPDATE jobs SET result_json = ?1 WHERE id = 1").bind(1, result).run();
      db.exec("UPDATE jobs SET status = 'done', attempts = 1, progress = 1,"
              " started_at = 1.7e12 + 800, ended_at = 1.7e12 + 900 WHERE id = 1;"
              "UPDATE jobs SET status = 'running', attempts = 1, progress = 0.4, started_at = 1.7e12 + 800 WHERE id = 2;"
              "INSERT INTO jobs (kind, run_id, origin, options_json, status, attempts, error, created_at, ended_at)"
              " VALUES ('identify', 'v-old-model', 'api', '{\"method\":\"both\",\"window\":0.5}', 'failed', 3,"
              " 'identification: too few samples', 1.7e12 + 1000, 1.7e12 + 1100);"
              "INSERT INTO jobs (kind, run_id, origin, status, created_at, ended_at)"
              " VALUES ('identify', 'v-old-model', 'api', 'cancelled', 1.7e12 + 1200, 1.7e12 + 1300);"
              "INSERT INTO jobs (kind, run_id, origin, created_at) VALUES ('identify', 'v-old-model', 'api', 1.7e12);"
              "DELETE FROM jobs WHERE id = 5;",
              "jobs");
    }
    if (v >= 3) {
      // a batch: one simulation done (its run stored, its identification queued), one running
      db.exec("INSERT INTO batches (name, request_json, combinations, identify, created_at)"
              " VALUES ('fixture sweep', '{\"scenarios\":[\"paper_marks_inboard\"]}', 2, 1, 1.7e12 + 2000);",
              "batch");
      insert_run(db, "b1-0-6-1", "completed", "model", std::nullopt, true, 1);
      db.exec("INSERT INTO jobs (kind, run_id, batch_id, origin, options_json, status, attempts, timeout_s,"
              " progress, result_json, created_at, started_at, ended_at) VALUES ('simulate', 'b1-0-6-1', 1, 'batch',"
              " '{\"index\":0}', 'done', 1, 60, 1, '{\"run_id\":\"b1-0-6-1\"}', 1.7e12 + 2000, 1.7e12 + 2001,"
              " 1.7e12 + 2002);"
              "INSERT INTO jobs (kind, batch_id, origin, options_json, status, attempts, timeout_s, progress,"
              " created_at, started_at) VALUES ('simulate', 1, 'batch', '{\"index\":1}', 'running', 1, 60, 0.5,"
              " 1.7e12 + 2000, 1.7e12 + 2003);"
              "INSERT INTO jobs (kind, run_id, batch_id, origin, options_json, timeout_s, created_at)"
              " VALUES ('identify', 'b1-0-6-1', 1, 'batch', '{\"method\":\"time\"}', 60, 1.7e12 + 2002);",
              "batch jobs");
      if (v >= 5)  // a simulation's result with its run's summary (the headline 0007 reads)
        db.exec("UPDATE jobs SET result_json = '{\"run_id\":\"b1-0-6-1\",\"status\":\"completed\","
                "\"summary\":{\"duration\":0.3,\"marks_reached\":0}}' WHERE kind = 'simulate' AND status = 'done';",
                "simulate result");
    }
    if (v >= 7) {
      // from 0007 the worker writes each result's headline with it
      std::vector<std::pair<std::int64_t, std::string>> heads;
      {
        Stmt& h = db.statement("fx_results", "SELECT id, kind, result_json FROM jobs WHERE result_json IS NOT NULL");
        Released released(h);
        while (h.step()) {
          const auto result = nlohmann::json::parse(h.text(2));
          const auto head = h.text(1) == "identify" ? io::identification_headline(result)
                                                    : result.value("summary", nlohmann::json(nullptr));
          if (!head.is_null()) heads.emplace_back(h.int64(0), head.dump());
        }
      }
      for (const auto& [id, head] : heads)
        db.statement("fx_headline", "UPDATE jobs SET headline_json = ?2 WHERE id = ?1").bind(1, id).bind(2, head).run();
    }
  }
}

}  // namespace
}  // namespace rovlab::storage

// Runs in SQLite or PostgreSQL: the writer thread and its jobs, and the read connections. All SQL
// of rovlab's runs is here, as named, parameterised statements that run on both engines.
#include "rovlab/core/clock.hpp"
#include "rovlab/storage/storage.hpp"

#include <sqlite3.h>

#include <filesystem>
#include <iostream>

namespace rovlab::storage {

namespace sql {
constexpr const char* kInsertRun =
    "INSERT INTO runs (id, status, scenario_name, camera, operator, participant, scenario_json,"
    " created_at) VALUES (?1, 'running', ?2, ?3, ?4, ?5, ?6, ?7)";
// a batch's run (migration 0003)
constexpr const char* kInsertBatchRun =
    "INSERT INTO runs (id, status, scenario_name, camera, operator, participant, scenario_json,"
    " created_at, batch_id) VALUES (?1, 'running', ?2, ?3, ?4, ?5, ?6, ?7, ?8)";
// with the run's link (migration 0004): its experiment trial and its session's token
constexpr const char* kInsertLinkedRun =
    "INSERT INTO runs (id, status, scenario_name, camera, operator, participant, scenario_json,"
    " created_at, experiment_id, trial_index, session_token, batch_id)"
    " VALUES (?1, 'running', ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11)";
constexpr const char* kInsertChunk =
    "INSERT INTO run_samples (run_id, chunk, first_tick, count, data) VALUES (?1, ?2, ?3, ?4, ?5)";
constexpr const char* kUpdateProgress =
    "UPDATE runs SET summary_json = ?2, duration = ?3 WHERE id = ?1";
constexpr const char* kRunStatus = "SELECT status FROM runs WHERE id = ?1";
// the columns a job queued with a run's end sets (the rest keep migration 0002/0003's defaults)
constexpr const char* kInsertEndJob =
    "INSERT INTO jobs (kind, run_id, origin, options_json, max_attempts, created_at)"
    " VALUES (?1, ?2, ?3, ?4, ?5, ?6)";
constexpr const char* kUpdateEnd =
    "UPDATE runs SET status = ?2, ended_at = ?3, error = ?4, live_json = ?5 WHERE id = ?1";
// a run whose record could not be stored whole (its checkpoint or its final write failed)
constexpr const char* kFailRun =
    "UPDATE runs SET status = 'failed', ended_at = ?2, error = ?3 WHERE id = ?1";
constexpr const char* kRecoverInterrupted =
    "UPDATE runs SET status = 'interrupted', ended_at = coalesce(ended_at, ?1)"
    " WHERE status = 'running'";
// the runs of no server, of one whose last beat is before ?2, or of an earlier start of this
// server's name ?4 (a restart takes its own runs over at once); never this start's (?3)
constexpr const char* kRecoverOrphans =
    "UPDATE runs SET status = 'interrupted', ended_at = coalesce(ended_at, ?1)"
    " WHERE status = 'running' AND (instance IS NULL OR (instance <> ?3"
    " AND (instance NOT IN (SELECT id FROM instances WHERE heartbeat_at >= ?2)"
    " OR instance IN (SELECT id FROM instances WHERE name = ?4))))";
constexpr const char* kRegisterInstance =
    "INSERT INTO instances (id, name, public_url, started_at, heartbeat_at) VALUES (?1, ?2, ?3, ?4, ?4)";
constexpr const char* kBeat = "UPDATE instances SET heartbeat_at = ?2 WHERE id = ?1";
// a day after their last beat, the servers that are gone are forgotten (at each server's start)
constexpr const char* kForgetInstances = "DELETE FROM instances WHERE heartbeat_at < ?1";
constexpr const char* kRunInstance = "UPDATE runs SET instance = ?2 WHERE id = ?1";
constexpr const char* kLiveElsewhere =
    "SELECT r.id, r.scenario_name, r.camera, r.created_at, r.duration, r.scenario_json, i.name, i.public_url"
    " FROM runs r JOIN instances i ON i.id = r.instance"
    " WHERE r.status = 'running' AND r.instance <> ?1 AND i.heartbeat_at >= ?2 AND (?3 IS NULL OR r.id = ?3)"
    " ORDER BY r.created_at, r.id";
// optional filters: a NULL parameter matches everything
#define ROVLAB_RUN_COLUMNS                                                                        \
  "id, status, scenario_name, camera, operator, participant, created_at, ended_at, duration," \
  " summary_json, error, live_json, experiment_id, trial_index, session_token"
#define ROVLAB_RUN_FILTER                                                                  \
  " WHERE (?1 IS NULL OR status = ?1) AND (?2 IS NULL OR camera = ?2)"                   \
  " AND (?3 IS NULL OR scenario_name = ?3) AND (?6 IS NULL OR experiment_id = ?6)"       \
  " AND (?7 IS NULL OR participant = ?7)"
constexpr const char* kListRuns =
    "SELECT " ROVLAB_RUN_COLUMNS " FROM runs" ROVLAB_RUN_FILTER
    " ORDER BY created_at DESC, id LIMIT ?4 OFFSET ?5";
// the same numbering as the list (?4, ?5, its limit and offset, unused here)
constexpr const char* kCountRuns = "SELECT count(*) FROM runs" ROVLAB_RUN_FILTER;
constexpr const char* kGetRun =
    "SELECT " ROVLAB_RUN_COLUMNS ", scenario_json FROM runs WHERE id = ?1";
#undef ROVLAB_RUN_FILTER
#undef ROVLAB_RUN_COLUMNS
constexpr const char* kGetChunks =
    "SELECT first_tick, count, data FROM run_samples WHERE run_id = ?1 ORDER BY chunk";
constexpr const char* kGetInputs =
    "SELECT seq, t_client, t_server, t_sim, surge, sway, yaw, tick FROM run_inputs WHERE run_id = ?1"
    " ORDER BY seq";
}  // namespace sql

namespace {

// the INSERT of `rows` inputs of one run: ?1 the run, row r's columns ?(2 + 8 r) ... ?(9 + 8 r)
constexpr std::size_t kManyInputs = 32;
std::string insert_inputs_sql(std::size_t rows) {
  std::string out = "INSERT INTO run_inputs (run_id, seq, t_client, t_server, t_sim, surge, sway, yaw, tick) VALUES ";
  for (std::size_t r = 0; r < rows; ++r) {
    out += r ? ", (?1" : "(?1";
    for (std::size_t k = 0; k < 8; ++k) out += ", ?" + std::to_string(2 + 8 * r + k);
    out += ")";
  }
  return out;
}

void write_append(Db& db, const RunAppend& a) {
  if (!a.samples.empty()) {
    const std::string blob = encode_samples(a.samples);
    db.statement("insert_chunk", sql::kInsertChunk)
        .bind_all(a.id, a.chunk, a.first_tick, std::int64_t(a.samples.size()))
        .bind_blob(5, blob.data(), blob.size())
        .run();
  }
  // the inputs kManyInputs rows to a statement, the rest one by one: a statement per row cost a
  // step each (on PostgreSQL a round trip each), and a live checkpoint has about 150 rows.
  // StorageTest's chunks of 150, 150 and 5 inputs read back exactly through both statements.
  std::size_t i = 0;
  auto insert = [&](Stmt& s, std::size_t rows) {
    s.bind(1, a.id);
    for (std::size_t r = 0; r < rows; ++r, ++i) {
      const InputRecord& in = a.inputs[i];
      const int b = 2 + 8 * int(r);  // row r's ?(2 + 8 r) ... ?(9 + 8 r)
      s.bind(b, in.seq).bind(b + 1, in.t_client).bind(b + 2, in.t_server).bind(b + 3, in.t_sim);
      s.bind(b + 4, in.axes[0]).bind(b + 5, in.axes[1]).bind(b + 6, in.axes[2]).bind(b + 7, in.tick);
    }
    s.run();
  };
  static const std::string many = insert_inputs_sql(kManyInputs), one = insert_inputs_sql(1);
  while (a.inputs.size() - i >= kManyInputs) insert(db.statement("insert_inputs_many", many.c_str()), kManyInputs);
  while (i < a.inputs.size()) insert(db.statement("insert_input", one.c_str()), 1);
  db.statement("update_progress", sql::kUpdateProgress)
      .bind_all(a.id, a.summary_json, a.duration)
      .run();
}

RunHeader read_header(const Stmt& s) {
  RunHeader h;
  h.id = s.text(0);
  h.status = s.text(1);
  h.scenario_name = s.text(2);
  h.camera = s.text(3);
  h.operator_kind = s.text(4);
  h.participant = s.text_or_null(5);
  h.created_at = s.real(6);
  h.ended_at = s.real_or_null(7);
  h.duration = s.real(8);
  h.summary_json = s.text_or_null(9);
  h.error = s.text_or_null(10);
  h.live_json = s.text_or_null(11);
  h.experiment_id = s.text_or_null(12);
  h.trial_index = s.int64_or_null(13);
  h.session_token = s.text_or_null(14);
  return h;
}

}  // namespace

// ---- Storage (the writer) --------------------------------------------------------------------

std::vector<std::string> check_integrity(SqliteDb& db, Check check) {
  if (check == Check::kNone) return {};
  // at most 20 lines of findings; "ok" alone when the file passes
  const char* sql = check == Check::kFull ? "PRAGMA integrity_check(20)" : "PRAGMA quick_check(20)";
  sqlite3_stmt* st = nullptr;
  std::vector<std::string> lines;
  int rc = sqlite3_prepare_v2(db.handle(), sql, -1, &st, nullptr);
  while (rc == SQLITE_OK && (rc = sqlite3_step(st)) == SQLITE_ROW) {
    const auto* t = reinterpret_cast<const char*>(sqlite3_column_text(st, 0));
    lines.emplace_back(t ? t : "");
    rc = SQLITE_OK;
  }
  sqlite3_finalize(st);
  if (rc != SQLITE_DONE && rc != SQLITE_OK) {
    // a file too damaged for the check to walk it is a failed check, not an unknown error
    const Failure f = classify(rc);
    if (f != Failure::kCorrupt) db.check(rc, sql);
    lines.push_back(sqlite3_errmsg(db.handle()));
  }
  if (lines.size() == 1 && lines[0] == "ok") lines.clear();
  return lines;
}

Storage::Storage(const std::string& target, std::span<const io::EmbeddedFile> migrations, Check check)
    : path_(target) {
  if (is_postgres(target)) {
    db_ = open_db(target);
  } else {
    const std::string path = sqlite_path(target);
    const auto parent = std::filesystem::path(path).parent_path();
    if (!parent.empty()) {
      std::error_code ec;
      std::filesystem::create_directories(parent, ec);
      if (ec) throw Error("cannot create the data directory " + parent.string() + ": " + ec.message());
    }
    const char* which = check == Check::kFull ? "integrity_check" : "quick_check";
    try {
      auto db = std::make_unique<SqliteDb>(path);
      const std::vector<std::string> findings = check_integrity(*db, check);
      if (!findings.empty()) {
        std::string said;
        for (const auto& l : findings) said += (said.empty() ? "" : "; ") + l;
        throw DamagedDatabase(path + " fails PRAGMA " + which + ": " + said, SQLITE_CORRUPT);
      }
      db_ = std::move(db);
    } catch (const DamagedDatabase&) {
      throw;
    } catch (const Error& e) {
      // not a database at all (SQLITE_NOTADB), or pages the open itself cannot read
      if (e.failure() == Failure::kCorrupt)
        throw DamagedDatabase(path + " cannot be read as a database (" + which + " not passed): " + e.what(),
                              e.sqlite_code());
      throw;
    }
  }
  version_ = migrate(*db_, migrations.empty() ? migrations_for(target) : migrations);
  thread_ = std::thread([this] { loop(); });
}

Storage::~Storage() {
  {
    std::lock_guard lock(mutex_);
    stop_ = true;
  }
  wake_.notify_all();
  if (thread_.joinable()) thread_.join();
}

int Storage::recover_orphans(Db& db, double now_ms) const {
  db.statement("recover_orphans", sql::kRecoverOrphans)
      .bind_all(now_ms, now_ms - kInstanceStale, instance_, instance_name_)
      .run();
  return int(db.changes());
}

int Storage::recover_interrupted(double now_ms) {
  std::lock_guard lock(mutex_);  // no job may run meanwhile
  if (db_->dialect() == Dialect::kPostgres) return recover_orphans(*db_, now_ms);
  db_->statement("recover_interrupted", sql::kRecoverInterrupted).bind(1, now_ms).run();
  return int(db_->changes());
}

void Storage::register_instance(const std::string& key, const std::optional<std::string>& name,
                                const std::optional<std::string>& public_url, double now_ms) {
  std::lock_guard lock(mutex_);
  db_->statement("register_instance", sql::kRegisterInstance).bind_all(key, name, public_url, now_ms).run();
  db_->statement("forget_instances", sql::kForgetInstances).bind(1, now_ms - 86400000.0).run();
  instance_ = key;
  instance_name_ = name;
}

void Storage::heartbeat(double now_ms, std::function<void(int)> recovered) {
  submit(
      [this, now_ms, recovered = std::move(recovered)](Db& db) {
        if (instance_.empty()) return;
        db.statement("beat", sql::kBeat).bind_all(instance_, now_ms).run();
        if (db.dialect() != Dialect::kPostgres) return;  // SQLite: one server, recovered at its start
        const int n = recover_orphans(db, now_ms);
        if (n > 0 && recovered) recovered(n);
      },
      {});
}

void Storage::submit(std::function<void(Db&)> job, Done done) {
  {
    std::lock_guard lock(mutex_);
    queue_.emplace_back(std::move(job), std::move(done));
  }
  wake_.notify_one();
}

void Storage::loop() {
  std::unique_lock lock(mutex_);
  for (;;) {
    wake_.wait(lock, [&] { return stop_ || !queue_.empty(); });
    if (queue_.empty()) {
      if (stop_) return;  // drained: every job submitted before the stop has run
      continue;
    }
    auto [job, done] = std::move(queue_.front());
    queue_.pop_front();
    running_job_ = true;
    lock.unlock();
    bool ok = true;
    Failure kind = Failure::kOther;
    try {
      job(*db_);
    } catch (const Error& e) {
      // the log gets the database's text; callers only learn that it failed
      std::cerr << "rovlab: storage: write failed: " << e.what() << std::endl;
      ok = false;
      kind = e.failure();
    } catch (const std::exception& e) {
      std::cerr << "rovlab: storage: write failed: " << e.what() << std::endl;
      ok = false;
    }
    note_outcome(ok, kind);
    if (done) done(ok);
    lock.lock();
    running_job_ = false;
    if (queue_.empty()) idle_.notify_all();
  }
}

void Storage::note_outcome(bool ok, Failure kind) {
  std::lock_guard lock(mutex_);
  if (ok) {
    health_.consecutive_failures = 0;
    health_.status = "ok";
    return;
  }
  ++health_.failed_writes;
  ++health_.consecutive_failures;
  health_.last_failure = kind;
  health_.last_failure_at = wall_clock_ms();
  health_.status = kind == Failure::kReadOnly ? "read_only" : "failing";
}

WriteHealth Storage::health() const {
  std::lock_guard lock(mutex_);
  return health_;
}

std::optional<Failure> Storage::probe_write(std::chrono::milliseconds timeout) {
  struct Outcome {
    std::mutex m;
    std::condition_variable cv;
    bool done = false;
    std::optional<Failure> failure;
  };
  auto out = std::make_shared<Outcome>();
  submit(
      [out](Db& db) {
        // SQLite: rewriting the header page's user_version (unused by rovlab) is a real write: a
        // transaction whose commit needs a frame in the WAL, as a run's first row does.
        // PostgreSQL: an update of the first migration's row, a real write (WAL, a row lock)
        try {
          Db::Transaction tx(db);
          db.exec(db.dialect() == Dialect::kPostgres
                      ? "UPDATE schema_migrations SET applied_at = applied_at WHERE version = 1"
                      : "PRAGMA user_version = 1;",
                  "probe write");
          tx.commit();
        } catch (const Error& e) {
          std::lock_guard lock(out->m);
          out->failure = e.failure() == Failure::kOther ? Failure::kIo : e.failure();
          throw;
        }
      },
      [out](bool) {
        std::lock_guard lock(out->m);
        out->done = true;
        out->cv.notify_all();
      });
  std::unique_lock lock(out->m);
  if (!out->cv.wait_for(lock, timeout, [&] { return out->done; })) return Failure::kBusy;
  return out->failure;
}

void Storage::fail_run(std::string id, std::string reason, double ended_at, Done done) {
  submit(
      [id = std::move(id), reason = std::move(reason), ended_at](Db& db) {
        db.statement("fail_run", sql::kFailRun).bind(1, id).bind(2, ended_at).bind(3, reason).run();
      },
      std::move(done));
}

bool Storage::flush(std::chrono::milliseconds timeout) {
  std::unique_lock lock(mutex_);
  return idle_.wait_for(lock, timeout, [&] { return queue_.empty() && !running_job_; });
}

std::size_t Storage::queued() const {
  std::lock_guard lock(mutex_);
  return queue_.size() + (running_job_ ? 1 : 0);
}

namespace {
// the columns 1-7 every insert of a run starts with
Stmt& bind_start(Stmt& s, const RunStart& r) {
  return s.bind(1, r.id)
      .bind(2, r.scenario_name)
      .bind(3, r.camera)
      .bind(4, r.operator_kind)
      .bind(5, r.participant)
      .bind(6, r.scenario_json)
      .bind(7, r.created_at);
}
}  // namespace

void Storage::start_run(RunStart r, Done done) {
  // a run without a link writes only the columns every schema version has (tests write runs
  // into databases of earlier versions with it)
  submit(
      [r = std::move(r)](Db& db) {
        Stmt& s = bind_start(r.batch_id ? db.statement("insert_batch_run", sql::kInsertBatchRun)
                                        : db.statement("insert_run", sql::kInsertRun),
                             r);
        if (r.batch_id) s.bind(8, *r.batch_id);
        s.run();
      },
      std::move(done));
}

void Storage::start_run(RunStart r, RunLink link, Done done) {
  // a live session's run: it records the server that records it (migration 0009)
  submit(
      [this, r = std::move(r), link = std::move(link)](Db& db) {
        Db::Transaction tx(db);
        Stmt& s = bind_start(db.statement("insert_linked_run", sql::kInsertLinkedRun), r);
        s.bind(8, link.experiment_id)
            .bind(9, link.trial_index)
            .bind(10, link.session_token);
        (r.batch_id ? s.bind(11, *r.batch_id) : s.bind_null(11, SqlType::kInteger)).run();
        if (!instance_.empty()) db.statement("run_instance", sql::kRunInstance).bind_all(r.id, instance_).run();
        tx.commit();
      },
      std::move(done));
}

void Storage::append_run(RunAppend a, Done done) {
  submit(
      [a = std::move(a)](Db& db) {
        Db::Transaction tx(db);
        write_append(db, a);
        tx.commit();
      },
      std::move(done));
}

void Storage::finish_run(RunAppend a, RunEnd e, Done done) {
  submit(
      [a = std::move(a), e = std::move(e)](Db& db) {
        Db::Transaction tx(db);
        write_append(db, a);
        bool was_completed = false;
        if (!e.jobs.empty()) {
          Stmt& st = db.statement("run_status", sql::kRunStatus).bind(1, a.id);
          Released released(st);
          was_completed = st.step() && st.text(0) == "completed";
        }
        db.statement("update_end", sql::kUpdateEnd)
            .bind_all(a.id, e.status, e.ended_at, e.error, e.live_json)
            .run();
        if (!was_completed)
          for (const QueuedJob& j : e.jobs)
            db.statement("insert_end_job", sql::kInsertEndJob)
                .bind_all(j.kind, a.id, j.origin, j.options_json, std::int64_t(j.max_attempts), e.ended_at)
                .run();
        tx.commit();
      },
      std::move(done));
}

// ---- reads -----------------------------------------------------------------------------------

StorageReader::StorageReader(const std::string& target) : db_(open_db(target, /*read_only=*/true)) {}

std::vector<RunHeader> StorageReader::list_runs(const RunFilter& f, std::int64_t& total) {
  Stmt& c = db_->statement("count_runs", sql::kCountRuns);
  c.bind(1, f.status).bind(2, f.camera).bind(3, f.scenario).bind(6, f.experiment).bind(7, f.participant);
  total = read_count(c);
  Stmt& s = db_->statement("list_runs", sql::kListRuns);
  s.bind(1, f.status).bind(2, f.camera).bind(3, f.scenario)
      .bind(4, std::int64_t(f.limit)).bind(5, std::int64_t(f.offset)).bind(6, f.experiment)
      .bind(7, f.participant);
  return read_rows(s, read_header);
}

std::optional<RunHeader> StorageReader::get_header(const std::string& id) {
  Stmt& s = db_->statement("get_run", sql::kGetRun);
  Released rs(s);
  s.bind(1, id);
  if (!s.step()) return std::nullopt;
  return read_header(s);
}

std::optional<StoredRun> StorageReader::get_run(const std::string& id) {
  // one read transaction: the header and the chunks are of the same moment
  db_->begin_read();
  struct End {
    Db& db;
    ~End() {
      try {
        db.commit();
      } catch (const Error&) {
      }
    }
  } end{*db_};
  Stmt& s = db_->statement("get_run", sql::kGetRun);
  Released rs(s);
  s.bind(1, id);
  if (!s.step()) return std::nullopt;
  StoredRun run;
  run.header = read_header(s);
  run.scenario_json = s.text(15);
  Stmt& c = db_->statement("get_chunks", sql::kGetChunks);
  Released rc(c);
  c.bind(1, id);
  // the chunks must join: chunk k starts at the tick after chunk k-1's last (a lost checkpoint
  // would otherwise be a silent hole in the time series)
  std::int64_t chunk = 0;
  while (c.step()) {
    const std::int64_t first = c.int64(0), count = c.int64(1);
    const std::int64_t expected = std::int64_t(run.samples.size());
    if (first != expected)
      throw DamagedRun("run " + id + " is damaged: its chunk " + std::to_string(chunk) + " starts at tick " +
                       std::to_string(first) + ", but the samples before it end at tick " +
                       std::to_string(expected) +
                       (first > expected ? " (ticks " + std::to_string(expected) + " to " + std::to_string(first - 1) +
                                               " are missing)"
                                         : " (the chunks overlap)"));
    std::vector<Sample> samples;
    try {
      samples = decode_samples(c.blob(2));
    } catch (const Error& e) {
      throw DamagedRun("run " + id + " is damaged: its chunk " + std::to_string(chunk) + " cannot be decoded (" +
                       e.what() + ")");
    }
    if (std::int64_t(samples.size()) != count)
      throw DamagedRun("run " + id + " is damaged: its chunk " + std::to_string(chunk) + " holds " +
                       std::to_string(samples.size()) + " samples, not the " + std::to_string(count) +
                       " it records");
    run.samples.insert(run.samples.end(), samples.begin(), samples.end());
    ++chunk;
  }
  return run;
}

std::vector<InputRecord> StorageReader::inputs(const std::string& id) {
  Stmt& s = db_->statement("get_inputs", sql::kGetInputs);
  Released rs(s);
  s.bind(1, id);
  std::vector<InputRecord> out;
  while (s.step()) {
    InputRecord r;
    r.seq = s.int64(0);
    r.t_client = s.real(1);
    r.t_server = s.real(2);
    r.t_sim = s.real(3);
    r.axes = {s.real(4), s.real(5), s.real(6)};
    if (!s.is_null(7)) r.tick = s.int64(7);
    out.push_back(r);
  }
  return out;
}

std::vector<RemoteLiveRun> StorageReader::live_elsewhere(const std::string& own, double alive_since,
                                                         const std::optional<std::string>& id) {
  Stmt& s = db_->statement("live_elsewhere", sql::kLiveElsewhere);
  s.bind_all(own, alive_since, id);
  return read_rows(s, [](const Stmt& r) {
    return RemoteLiveRun{r.text(0), r.text(1), r.text(2), r.real(3), r.real(4), r.text(5), r.text_or_null(6),
                         r.text_or_null(7)};
  });
}

std::unique_ptr<StorageReader> StorageReaders::take() {
  {
    std::lock_guard lock(mutex_);
    if (!free_.empty()) {
      auto r = std::move(free_.back());
      free_.pop_back();
      return r;
    }
  }
  return std::make_unique<StorageReader>(path_);
}

void StorageReaders::give(std::unique_ptr<StorageReader> r) {
  if (!r) return;
  std::lock_guard lock(mutex_);
  free_.push_back(std::move(r));
}

}  // namespace rovlab::storage

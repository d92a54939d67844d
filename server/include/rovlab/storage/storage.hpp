// The storage layer: runs (with all their samples and inputs) in SQLite (a file, WAL mode) or
// PostgreSQL (a server several rovlab processes share; docs/SCALING.md). This is the only place
// SQL lives, written once for both engines behind Db/Stmt (SqliteDb here, PgDb in pg.cpp).
// Writes go through one writer thread with a queue (Storage::submit), so the I/O threads never
// wait on the database; reads use their own connections (StorageReader), called from the
// blocking pool, never from an I/O thread.
#pragma once

#include <array>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

#include "rovlab/core/simulation.hpp"
#include "rovlab/io/embedded.hpp"

struct sqlite3;
struct sqlite3_stmt;

namespace rovlab::storage {

// What kind of failure a database error is, from SQLite's primary result code or PostgreSQL's
// SQLSTATE: what the HTTP layer answers (PROTOCOL.md "Storage errors") and what /api/health
// reports.
enum class Failure {
  kOther,     // a logic error, a constraint, a malformed record
  kFull,      // SQLITE_FULL, 53100 disk_full: the disk (or the file-size limit) is full
  kIo,        // SQLITE_IOERR, SQLITE_CANTOPEN; 58030: the file system fails
  kCorrupt,   // SQLITE_CORRUPT, SQLITE_NOTADB; XX001, XX002: the file (or a page) is damaged
  kReadOnly,  // SQLITE_READONLY; 25006: the file or its folder (the server) cannot be written
  // SQLITE_BUSY, SQLITE_LOCKED past the busy timeout; 40001, 40P01, 55P03, 57014; and a
  // PostgreSQL server that does not answer or cannot now (08xxx, 57Pxx, 53xxx but 53100): all
  // transient, retried
  kBusy,
};
// the kind of an SQLite result code (extended codes are reduced to their primary code)
Failure classify(int sqlite_rc);
// the kind of a PostgreSQL SQLSTATE ("" when the connection itself failed: kBusy)
Failure classify_sqlstate(const std::string& sqlstate);
// "full" | "io" | "corrupt" | "read_only" | "busy" | "other"
const char* to_string(Failure f);

// A database failure. what() is for the log only; never put it in an HTTP response.
class Error : public std::runtime_error {
 public:
  explicit Error(const std::string& what, int sqlite_rc = 0);
  // a PostgreSQL failure: its SQLSTATE ("" when the connection failed)
  Error(const std::string& what, Failure failure, std::string sqlstate);
  int sqlite_code() const { return rc_; }  // the (extended) SQLite result code; 0 if none
  const std::string& sqlstate() const { return sqlstate_; }  // PostgreSQL's; "" if none
  Failure failure() const { return failure_; }
  // a UNIQUE (or primary key) constraint refused the row: SQLITE_CONSTRAINT_UNIQUE or 23505
  bool unique_violation() const;

 private:
  int rc_ = 0;
  Failure failure_ = Failure::kOther;
  std::string sqlstate_;
};

// A damaged run: its chunks do not join (a missing or overlapping checkpoint). The message
// says which tick was expected and which chunk came instead.
class DamagedRun : public Error {
 public:
  using Error::Error;
};

// The database cannot be used by this build: newer than the code, a migration gap, a failed
// migration. The message says what to do.
class MigrationError : public Error {
 public:
  using Error::Error;
};

// Which engine a connection speaks to. The stores' SQL is written once with ?N parameters and
// runs on both; the few statements that differ (the queue's claim, the catalogue) pick theirs.
enum class Dialect { kSqlite, kPostgres };

// the type of a parameter bound NULL: PostgreSQL must know every parameter's type when it
// prepares (`?1 IS NULL OR status = ?1` alone does not say); SQLite ignores it
enum class SqlType { kUnknown, kInteger, kReal, kText, kBlob };

// A prepared statement; binds are 1-based (?1, ?2, ...). Every engine result is checked.
class Stmt {
 public:
  virtual ~Stmt() = default;
  Stmt() = default;
  Stmt(const Stmt&) = delete;
  Stmt& operator=(const Stmt&) = delete;

  virtual Stmt& bind(int i, std::int64_t v) = 0;
  virtual Stmt& bind(int i, double v) = 0;
  virtual Stmt& bind(int i, const std::string& v) = 0;
  virtual Stmt& bind_blob(int i, const void* data, std::size_t size) = 0;
  virtual Stmt& bind_null(int i, SqlType type) = 0;
  Stmt& bind(int i, const std::optional<std::string>& v) { return v ? bind(i, *v) : bind_null(i, SqlType::kText); }
  Stmt& bind(int i, const std::optional<double>& v) { return v ? bind(i, *v) : bind_null(i, SqlType::kReal); }
  Stmt& bind(int i, const std::optional<std::int64_t>& v) {
    return v ? bind(i, *v) : bind_null(i, SqlType::kInteger);
  }
  // binds its arguments to ?1, ?2, ... in order
  template <class... V>
  Stmt& bind_all(const V&... v) {
    int i = 0;
    (bind(++i, v), ...);
    return *this;
  }
  // true while a row is available; false when done
  virtual bool step() = 0;
  // step() of a statement that returns no row (or runs to the end of its rows)
  void run() {
    while (step()) {
    }
  }
  // ready to bind and run again, with no bindings
  virtual void reset() = 0;
  // ends the statement's read: a SELECT left mid-way holds its read transaction (SQLite, in WAL
  // mode an old snapshot) or its result (PostgreSQL) until released
  virtual void release() = 0;

  virtual bool is_null(int col) const = 0;
  virtual std::int64_t int64(int col) const = 0;
  virtual double real(int col) const = 0;
  virtual std::string text(int col) const = 0;
  virtual std::string blob(int col) const = 0;
  std::optional<std::string> text_or_null(int col) const {
    if (is_null(col)) return std::nullopt;
    return text(col);
  }
  std::optional<double> real_or_null(int col) const {
    if (is_null(col)) return std::nullopt;
    return real(col);
  }
  std::optional<std::int64_t> int64_or_null(int col) const {
    if (is_null(col)) return std::nullopt;
    return int64(col);
  }
};

// releases a statement when the scope ends
class Released {
 public:
  explicit Released(Stmt& s) : s_(s) {}
  ~Released() { s_.release(); }
  Released(const Released&) = delete;
  Released& operator=(const Released&) = delete;

 private:
  Stmt& s_;
};

// every row of a bound statement, each read by read(s); the statement released after
template <class Read>
auto read_rows(Stmt& s, Read read) -> std::vector<decltype(read(s))> {
  Released r(s);
  std::vector<decltype(read(s))> out;
  while (s.step()) out.push_back(read(s));
  return out;
}

// the integer in the first column of a bound statement's first row (a count), 0 without a row;
// the statement released after
inline std::int64_t read_count(Stmt& s) {
  Released r(s);
  return s.step() ? s.int64(0) : 0;
}

// the id an INSERT ... RETURNING id gives; the statement run to its end (SQLite finishes the
// insert there) and released
inline std::int64_t returned_id(Stmt& s) {
  Released r(s);
  if (!s.step()) throw Error("an INSERT ... RETURNING returned no row");
  const std::int64_t id = s.int64(0);
  s.run();
  return id;
}

// One connection with named, cached statements: SQLite (SqliteDb) or PostgreSQL (PgDb, pg.cpp).
class Db {
 public:
  virtual ~Db() = default;
  Db() = default;
  Db(const Db&) = delete;
  Db& operator=(const Db&) = delete;

  virtual Dialect dialect() const = 0;
  // runs a script of statements (migrations, pragmas)
  virtual void exec(const std::string& sql, const char* what) = 0;
  // the cached statement of that name, reset and with its bindings cleared
  virtual Stmt& statement(const char* name, const char* sql) = 0;
  // the statement of that name in this connection's dialect
  Stmt& statement(const char* name, const char* sqlite_sql, const char* postgres_sql) {
    return statement(name, dialect() == Dialect::kPostgres ? postgres_sql : sqlite_sql);
  }
  // the rows the last INSERT, UPDATE or DELETE run on this connection changed
  virtual std::int64_t changes() const = 0;
  // a write transaction (SQLite: BEGIN IMMEDIATE, so its writes never deadlock on an upgrade)
  virtual void begin() = 0;
  // a read-only transaction of one snapshot (the header and the chunks of a run agree)
  virtual void begin_read() = 0;
  virtual void commit() = 0;
  // never throws: a failed rollback is left to the engine (SQLite rolls back on close, a lost
  // PostgreSQL connection has rolled back already)
  virtual void rollback() noexcept = 0;

  // a transaction; rolls back unless commit() was called
  class Transaction {
   public:
    explicit Transaction(Db& db) : db_(db) { db_.begin(); }
    ~Transaction() {
      if (!done_) db_.rollback();
    }
    void commit() {
      db_.commit();
      done_ = true;
    }
    Transaction(const Transaction&) = delete;
    Transaction& operator=(const Transaction&) = delete;

   private:
    Db& db_;
    bool done_ = false;
  };
};

class SqliteStmt;

// One SQLite connection (WAL, foreign keys on, busy timeout).
class SqliteDb final : public Db {
 public:
  explicit SqliteDb(const std::string& path, bool read_only = false);
  ~SqliteDb() override;

  sqlite3* handle() const { return db_; }
  Dialect dialect() const override { return Dialect::kSqlite; }
  void exec(const std::string& sql, const char* what) override;
  using Db::statement;
  Stmt& statement(const char* name, const char* sql) override;
  std::int64_t changes() const override;
  void begin() override;
  void begin_read() override;
  void commit() override;
  void rollback() noexcept override;
  // throws Error "<what>: <sqlite message>" when rc is not one of the expected codes
  void check(int rc, const char* what) const;

 private:
  sqlite3* db_ = nullptr;
  std::vector<std::pair<std::string, std::unique_ptr<SqliteStmt>>> stmts_;
};

// ---- where the data lives ------------------------------------------------------------------

// A database is named by a target string:
//   sqlite:PATH, or a bare PATH       an SQLite file (created with its folder when missing)
//   postgresql://... or postgres://...  a PostgreSQL server (libpq's connection URI)
bool is_postgres(std::string_view target);
// the file of an SQLite target ("sqlite:PATH" -> PATH; a bare path as it is)
std::string sqlite_path(std::string_view target);
// what is wrong with a --database value ("" when it names an SQLite file or a PostgreSQL server)
std::string target_problem(std::string_view target);
// the target with any password in it replaced by "***" (for logs and messages)
std::string redacted(std::string_view target);
// a connection to the target (read_only: SQLite opens the file read-only; PostgreSQL sessions
// are set default_transaction_read_only)
std::unique_ptr<Db> open_db(const std::string& target, bool read_only = false);
// Wake-ups of idle job workers across processes. On PostgreSQL a connection of its own LISTENs
// on the channel a trigger NOTIFYs whenever a job becomes queued (migration 0010: a job queued
// through any server, a batch's identification queued by a worker, an attempt taken back); on
// SQLite (one process a file) there is nothing to listen to and wait only sleeps. The workers
// still poll: a wake-up lost (the connection down) costs at most one poll interval.
class JobWakeups {
 public:
  explicit JobWakeups(std::string target);
  ~JobWakeups();
  JobWakeups(const JobWakeups&) = delete;
  JobWakeups& operator=(const JobWakeups&) = delete;
  // waits at most timeout for a notification; true when one came (or the connection was made
  // again, when one may have been missed). A lost connection is made again at the next call,
  // at most once a second; why it failed is in last_error()
  bool wait(std::chrono::milliseconds timeout);
  const std::string& last_error() const { return error_; }

 private:
  std::string target_;
  bool postgres_ = false;
  void* conn_ = nullptr;  // PGconn
  std::chrono::steady_clock::time_point next_try_{};
  std::string error_;
};

// the embedded migrations of a target's engine (migrations/ or migrations/pg/)
std::span<const io::EmbeddedFile> migrations_for(std::string_view target);

// the schema version recorded in the database (0 for a new database)
int schema_version(Db& db);
// the number of a migration file ("0001_init.sql" -> 1); throws MigrationError if malformed
int migration_number(const io::EmbeddedFile& f);
// Applies every migration newer than the database's version, each with its version bump in one
// transaction. Refuses (MigrationError) a database newer than the migrations, and migrations that
// are not numbered 1..N without gaps. Returns the version now recorded.
int migrate(Db& db, std::span<const io::EmbeddedFile> migrations);

// ---- records -------------------------------------------------------------------------------

// one joystick sample as received
struct InputRecord {
  std::int64_t seq = 0;
  double t_client = 0;  // client's clock [Unix ms]
  double t_server = 0;  // arrival at the server [Unix ms]
  double t_sim = 0;     // simulated time at arrival [s]
  std::array<double, 3> axes{};  // surge, sway, yaw in [-1, 1]
  // the control tick n that applied it (sampled at t = n h, stepped to (n + 1) h); none when a
  // later input superseded it before a tick, it came after the last tick, or it predates 0005
  std::optional<std::int64_t> tick;
};

// the fields a run starts with
struct RunStart {
  std::string id;
  std::string scenario_name;
  std::string camera;         // "inboard" | "external"
  std::string operator_kind;  // "human" | "model"
  std::optional<std::string> participant;
  std::string scenario_json;  // io::scenario_to_json of what runs
  double created_at = 0;      // [Unix ms]
  std::optional<std::int64_t> batch_id = std::nullopt;  // a batch's run (migration 0003)
};

// what links a run to whoever may read it besides the admin (migration 0004); given to
// start_run beside RunStart, so RunStart's brace-initialised callers stay as they are
struct RunLink {
  // a trial of an experiment: its id and the trial's index (RunStart::participant holds the
  // participant's code); none for free runs
  std::optional<std::string> experiment_id;
  std::optional<std::int64_t> trial_index;
  // the live session's token: it may read this run afterwards (none for model runs)
  std::optional<std::string> session_token;
  // a practice trial of an online study (issue 15): its run gets no automatic identification
  // jobs at its end. Not stored: the experiment's protocol says which trials are practice.
  bool practice = false;
};

// what a checkpoint or the end adds to a run: the samples and inputs since the previous one
struct RunAppend {
  std::string id;
  std::int64_t chunk = 0;         // chunk number of these samples (0, 1, 2, ... per run)
  std::int64_t first_tick = 0;    // tick of samples[0]
  std::vector<Sample> samples;
  std::vector<InputRecord> inputs;
  std::string summary_json;       // summary so far
  double duration = 0;            // simulated time so far [s]
};

// a job queued in the transaction of a run's end (the app layer's automatic identification of a
// person's completed run, app::automatic_identification): a crash never leaves the run stored
// without it. Storage only writes it; what to queue is the caller's rule.
struct QueuedJob {
  std::string kind;               // identify
  std::string options_json;       // what to do, as POST /api/jobs takes it
  std::string origin;             // auto | api
  int max_attempts = 3;
};

struct RunEnd {
  std::string status;             // completed | aborted | interrupted | failed
  double ended_at = 0;            // [Unix ms]
  std::optional<std::string> error;
  std::string live_json;          // live-session statistics (measured delay, frames dropped, ...)
  // queued with the end, each once: none when the run had already ended completed (a repeated
  // final write); their created_at is ended_at
  std::vector<QueuedJob> jobs = {};
};

struct RunHeader {
  std::string id, status, scenario_name, camera, operator_kind;
  std::optional<std::string> participant;
  double created_at = 0;
  std::optional<double> ended_at;
  double duration = 0;
  std::optional<std::string> summary_json;
  std::optional<std::string> error;
  std::optional<std::string> live_json;
  std::optional<std::string> experiment_id;
  std::optional<std::int64_t> trial_index;
  std::optional<std::string> session_token;  // a secret: never put it in a response
};

struct StoredRun {
  RunHeader header;
  std::string scenario_json;
  std::vector<Sample> samples;
};

// a live run of another server sharing the database (migration 0009)
struct RemoteLiveRun {
  std::string id, scenario_name, camera;
  double created_at = 0, duration = 0;  // duration: simulated time stored so far [s]
  std::string scenario_json;
  std::optional<std::string> server, public_url;  // its --instance name and --public-url
};

struct RunFilter {
  int limit = 50;
  int offset = 0;
  std::optional<std::string> status, camera, scenario;
  std::optional<std::string> experiment, participant;  // an experiment's id, a participant's code
};

// samples <-> the BLOB of a chunk (little-endian doubles, versioned); exact round trip
std::string encode_samples(std::span<const Sample> samples);
std::vector<Sample> decode_samples(const std::string& blob);  // throws Error if malformed

// ---- the writer ----------------------------------------------------------------------------

// The database file fails SQLite's own check (PRAGMA quick_check or integrity_check), or is not
// a database at all. The message names the file and what the check said.
class DamagedDatabase : public Error {
 public:
  using Error::Error;
};

// how thoroughly Storage checks the file before it migrates and serves
enum class Check {
  kNone,   // no check (tests of other layers)
  kQuick,  // PRAGMA quick_check: the structure of every page, O(N) (the default at start-up)
  kFull,   // PRAGMA integrity_check: also every index against its table (rovlab serve --check-db)
};

// The check's verdict: empty when the database passed; else its lines (at most 20). Throws Error
// when the check itself cannot run. SQLite's own check; a PostgreSQL server checks its pages
// itself (data checksums, amcheck), so Storage runs this on SQLite files only.
std::vector<std::string> check_integrity(SqliteDb& db, Check check);

// Whether the writer's writes succeed, as /api/health reports it.
struct WriteHealth {
  std::string status = "ok";            // ok | failing | read_only
  std::int64_t failed_writes = 0;       // writes that failed since the start
  std::int64_t consecutive_failures = 0;  // since the last write that succeeded
  std::optional<Failure> last_failure;  // the kind of the last failed write
  std::optional<double> last_failure_at;  // [Unix ms]
};

// a server's beat every kHeartbeat; one silent for kInstanceStale is taken as gone [ms]
constexpr double kHeartbeat = 5000.0;
constexpr double kInstanceStale = 3 * kHeartbeat;

// Owns the one writing connection and its thread. Jobs run in submission order.
class Storage {
 public:
  using Done = std::function<void(bool ok)>;

  // opens the target (an SQLite file is created with its folder, then checked: DamagedDatabase
  // when the check fails), migrates (with migrations_for(target) when none are given); throws
  // MigrationError/Error
  explicit Storage(const std::string& target, std::span<const io::EmbeddedFile> migrations = {},
                   Check check = Check::kQuick);
  ~Storage();  // drains the queue, then stops the thread
  Storage(const Storage&) = delete;
  Storage& operator=(const Storage&) = delete;

  // the database's target, as given (open_db opens more connections to it)
  const std::string& path() const { return path_; }
  // the registered server's key ("" before register_instance)
  const std::string& instance() const { return instance_; }
  int version() const { return version_; }

  // at start-up, before serving: runs left `running` become `interrupted` (data kept); returns
  // how many. Synchronous, on the writer connection, before the thread takes jobs. SQLite (one
  // server a file): every such run. PostgreSQL (servers share it): only the runs of no server,
  // of one whose beat is older than kInstanceStale, or of an earlier start of a server of this
  // one's name (a restart); the others are live (migration 0009).
  int recover_interrupted(double now_ms);

  // The server process this writer belongs to (migration 0009), registered synchronously:
  // every live run started from now on records its key, and heartbeat() keeps it alive.
  void register_instance(const std::string& key, const std::optional<std::string>& name,
                         const std::optional<std::string>& public_url, double now_ms);
  // a beat of the registered instance (through the queue); on PostgreSQL also the runs of
  // servers whose beat stopped become interrupted: recovered(n) is told how many (writer thread)
  void heartbeat(double now_ms, std::function<void(int)> recovered = {});

  // asynchronous writes; done (optional) is called on the writer thread with the outcome
  void start_run(RunStart r, Done done = {});
  void start_run(RunStart r, RunLink link, Done done = {});
  void append_run(RunAppend a, Done done = {});
  void finish_run(RunAppend a, RunEnd e, Done done = {});

  // marks a run failed with that reason (and its end time) when a checkpoint or its final write
  // could not be stored; a small write, so it may succeed where the samples did not
  void fail_run(std::string id, std::string reason, double ended_at, Done done = {});

  // A small real write (the header page, through the queue) and its outcome, waited for at most
  // timeout: what POST /api/sessions asks before it answers 201. nullopt: the write succeeded;
  // else the kind of failure (kBusy when it timed out).
  std::optional<Failure> probe_write(std::chrono::milliseconds timeout);
  // the writes' health so far (thread-safe)
  WriteHealth health() const;

  // blocks until every job submitted so far has run (tests, shutdown); false on timeout
  bool flush(std::chrono::milliseconds timeout);
  std::size_t queued() const;

 private:
  void submit(std::function<void(Db&)> job, Done done);
  void loop();
  // PostgreSQL: the runs of servers that stopped beating, or of an earlier start of this one's
  // name, made interrupted; how many
  int recover_orphans(Db& db, double now_ms) const;
  void note_outcome(bool ok, Failure kind);

  std::string path_;
  std::unique_ptr<Db> db_;
  int version_ = 0;
  std::string instance_;  // the registered server's key ("" : none); set before serving
  std::optional<std::string> instance_name_;  // and its name
  mutable std::mutex mutex_;
  std::condition_variable wake_, idle_;
  std::deque<std::pair<std::function<void(Db&)>, Done>> queue_;
  bool running_job_ = false;
  bool stop_ = false;
  WriteHealth health_;  // guarded by mutex_
  std::thread thread_;
};

// ---- reads ---------------------------------------------------------------------------------

// A read connection. Not thread-safe: one per thread (StorageReaders hands them out).
class StorageReader {
 public:
  explicit StorageReader(const std::string& target);
  // runs matching the filter, newest first; total is the count without limit/offset
  std::vector<RunHeader> list_runs(const RunFilter& f, std::int64_t& total);
  std::optional<StoredRun> get_run(const std::string& id);
  std::optional<RunHeader> get_header(const std::string& id);
  std::vector<InputRecord> inputs(const std::string& id);
  // the runs live on other servers than `own` (an instance key) whose beat is at or after
  // `alive_since` [Unix ms]: the sessions those servers hold (oldest first; one, if `id` is given)
  std::vector<RemoteLiveRun> live_elsewhere(const std::string& own, double alive_since,
                                            const std::optional<std::string>& id = std::nullopt);

 private:
  std::unique_ptr<Db> db_;
};

// a small pool of read connections, handed out one per caller
class StorageReaders {
 public:
  explicit StorageReaders(std::string path) : path_(std::move(path)) {}
  // calls f with a reader that no other thread uses meanwhile
  template <class F>
  auto with(F&& f) {
    std::unique_ptr<StorageReader> r = take();
    struct Back {
      StorageReaders* self;
      std::unique_ptr<StorageReader>& r;
      ~Back() { self->give(std::move(r)); }
    } back{this, r};
    return f(*r);
  }

 private:
  std::unique_ptr<StorageReader> take();
  void give(std::unique_ptr<StorageReader> r);
  std::string path_;
  std::mutex mutex_;
  std::vector<std::unique_ptr<StorageReader>> free_;
};

}  // namespace rovlab::storage

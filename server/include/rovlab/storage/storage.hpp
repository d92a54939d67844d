// The storage layer: runs (with all their samples and inputs) in SQLite, WAL mode. This is the
// only place SQL lives. Writes go through one writer thread with a queue (Storage::submit), so
// the I/O threads never wait on the database; reads use their own connections (StorageReader),
// called from the blocking pool, never from an I/O thread.
//
// Kept behind these narrow types on purpose: a deployment that outgrows one machine replaces
// Storage/StorageReader (PostgreSQL) without touching the session code.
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
#include <thread>
#include <vector>

#include "rovlab/core/simulation.hpp"
#include "rovlab/io/embedded.hpp"

struct sqlite3;
struct sqlite3_stmt;

namespace rovlab::storage {

// What kind of failure a database error is, from SQLite's primary result code: what the HTTP
// layer answers (PROTOCOL.md "Storage errors") and what /api/health reports.
enum class Failure {
  kOther,     // a logic error, a constraint, a malformed record
  kFull,      // SQLITE_FULL: the disk (or the file-size limit) is full
  kIo,        // SQLITE_IOERR, SQLITE_CANTOPEN: the file system fails
  kCorrupt,   // SQLITE_CORRUPT, SQLITE_NOTADB: the file is damaged
  kReadOnly,  // SQLITE_READONLY: the file or its folder cannot be written
  kBusy,      // SQLITE_BUSY, SQLITE_LOCKED past the busy timeout
};
// the kind of an SQLite result code (extended codes are reduced to their primary code)
Failure classify(int sqlite_rc);
// "full" | "io" | "corrupt" | "read_only" | "busy" | "other"
const char* to_string(Failure f);

// A database failure. what() is for the log only; never put it in an HTTP response.
class Error : public std::runtime_error {
 public:
  explicit Error(const std::string& what, int sqlite_rc = 0)
      : std::runtime_error(what), rc_(sqlite_rc) {}
  int sqlite_code() const { return rc_; }  // the (extended) SQLite result code; 0 if none
  Failure failure() const { return classify(rc_); }

 private:
  int rc_ = 0;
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

class Db;

// A prepared statement; binds are 1-based like SQLite's. Every sqlite3_* result is checked.
class Stmt {
 public:
  Stmt(Db& db, const char* name, const char* sql);
  ~Stmt();
  Stmt(const Stmt&) = delete;
  Stmt& operator=(const Stmt&) = delete;

  Stmt& bind(int i, std::int64_t v);
  Stmt& bind(int i, double v);
  Stmt& bind(int i, const std::string& v);
  Stmt& bind_blob(int i, const void* data, std::size_t size);
  Stmt& bind_null(int i);
  Stmt& bind(int i, const std::optional<std::string>& v) { return v ? bind(i, *v) : bind_null(i); }
  Stmt& bind(int i, const std::optional<double>& v) { return v ? bind(i, *v) : bind_null(i); }
  Stmt& bind(int i, const std::optional<std::int64_t>& v) { return v ? bind(i, *v) : bind_null(i); }
  // binds its arguments to ?1, ?2, ... in order
  template <class... V>
  Stmt& bind_all(const V&... v) {
    int i = 0;
    (bind(++i, v), ...);
    return *this;
  }
  // true while a row is available; false when done
  bool step();
  // step() of a statement that returns no row
  void run();
  void reset();
  // ends the statement's read (sqlite3_reset): a SELECT left mid-way holds its read transaction,
  // and in WAL mode an old snapshot, open
  void release();

  bool is_null(int col) const;
  std::int64_t int64(int col) const;
  double real(int col) const;
  std::string text(int col) const;
  std::optional<std::string> text_or_null(int col) const;
  std::optional<double> real_or_null(int col) const;
  std::optional<std::int64_t> int64_or_null(int col) const;
  std::string blob(int col) const;

 private:
  Db& db_;
  std::string name_;
  sqlite3_stmt* stmt_ = nullptr;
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

// One SQLite connection (WAL, foreign keys on, busy timeout) with named, cached statements.
class Db {
 public:
  explicit Db(const std::string& path, bool read_only = false);
  ~Db();
  Db(const Db&) = delete;
  Db& operator=(const Db&) = delete;

  sqlite3* handle() const { return db_; }
  // runs a script of statements (migrations, pragmas)
  void exec(const std::string& sql, const char* what);
  // the cached statement of that name, reset and with its bindings cleared
  Stmt& statement(const char* name, const char* sql);
  // throws Error "<what>: <sqlite message>" when rc is not one of the expected codes
  void check(int rc, const char* what) const;

  // a transaction; rolls back unless commit() was called
  class Transaction {
   public:
    explicit Transaction(Db& db);
    ~Transaction();
    void commit();

   private:
    Db& db_;
    bool done_ = false;
  };

 private:
  sqlite3* db_ = nullptr;
  std::vector<std::pair<std::string, std::unique_ptr<Stmt>>> stmts_;
};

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
// when the check itself cannot run.
std::vector<std::string> check_integrity(Db& db, Check check);

// Whether the writer's writes succeed, as /api/health reports it.
struct WriteHealth {
  std::string status = "ok";            // ok | failing | read_only
  std::int64_t failed_writes = 0;       // writes that failed since the start
  std::int64_t consecutive_failures = 0;  // since the last write that succeeded
  std::optional<Failure> last_failure;  // the kind of the last failed write
  std::optional<double> last_failure_at;  // [Unix ms]
};

// Owns the one writing connection and its thread. Jobs run in submission order.
class Storage {
 public:
  using Done = std::function<void(bool ok)>;

  // opens (creating the file and its folder's database), checks (DamagedDatabase when the check
  // fails), migrates; throws MigrationError/Error
  explicit Storage(const std::string& path,
                   std::span<const io::EmbeddedFile> migrations = io::embedded_migrations(),
                   Check check = Check::kQuick);
  ~Storage();  // drains the queue, then stops the thread
  Storage(const Storage&) = delete;
  Storage& operator=(const Storage&) = delete;

  const std::string& path() const { return path_; }
  int version() const { return version_; }

  // at start-up, before serving: runs left `running` become `interrupted` (data kept); returns
  // how many. Synchronous, on the writer connection, before the thread takes jobs.
  int recover_interrupted(double now_ms);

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
  void note_outcome(bool ok, Failure kind);

  std::string path_;
  std::unique_ptr<Db> db_;
  int version_ = 0;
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
  explicit StorageReader(const std::string& path);
  // runs matching the filter, newest first; total is the count without limit/offset
  std::vector<RunHeader> list_runs(const RunFilter& f, std::int64_t& total);
  std::optional<StoredRun> get_run(const std::string& id);
  std::optional<RunHeader> get_header(const std::string& id);
  std::vector<InputRecord> inputs(const std::string& id);

 private:
  Db db_;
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

// One SQLite connection and its prepared statements (every sqlite3_* result is checked); the
// failures of both engines; and the database targets (sqlite:PATH, postgresql://...).
#include <sqlite3.h>

#include <cstring>

#include "pg.hpp"
#include "rovlab/storage/storage.hpp"

namespace rovlab::storage {

// A prepared SQLite statement.
class SqliteStmt final : public Stmt {
 public:
  SqliteStmt(SqliteDb& db, const char* name, const char* sql);
  ~SqliteStmt() override;

  using Stmt::bind;
  Stmt& bind(int i, std::int64_t v) override;
  Stmt& bind(int i, double v) override;
  Stmt& bind(int i, const std::string& v) override;
  Stmt& bind_blob(int i, const void* data, std::size_t size) override;
  Stmt& bind_null(int i, SqlType type) override;
  bool step() override;
  void reset() override;
  void release() override;
  bool is_null(int col) const override;
  std::int64_t int64(int col) const override;
  double real(int col) const override;
  std::string text(int col) const override;
  std::string blob(int col) const override;

 private:
  SqliteDb& db_;
  std::string name_;
  sqlite3_stmt* stmt_ = nullptr;
};

// ---- failures -------------------------------------------------------------------------------

Failure classify(int rc) {
  switch (rc & 0xff) {
    case SQLITE_FULL: return Failure::kFull;
    case SQLITE_IOERR:
    case SQLITE_CANTOPEN:
    case SQLITE_PROTOCOL: return Failure::kIo;
    case SQLITE_CORRUPT:
    case SQLITE_NOTADB: return Failure::kCorrupt;
    case SQLITE_READONLY: return Failure::kReadOnly;
    case SQLITE_BUSY:
    case SQLITE_LOCKED: return Failure::kBusy;
    default: return Failure::kOther;
  }
}

Failure classify_sqlstate(const std::string& st) {
  // a server that does not answer, or answers that it cannot now (shutting down, out of
  // connections or memory), is transient like SQLite's busy: the next use connects again, so
  // workers retry and routes answer 503 storage_unavailable
  if (st.empty()) return Failure::kBusy;                  // no answer: the connection failed
  if (st == "53100") return Failure::kFull;               // disk_full
  if (st == "58030") return Failure::kIo;                 // io_error: the server's disk fails
  if (st == "25006") return Failure::kReadOnly;           // read_only_sql_transaction (a standby)
  if (st == "XX001" || st == "XX002") return Failure::kCorrupt;  // data_corrupted, index_corrupted
  if (st == "40001" || st == "40P01" || st == "55P03" || st == "57014") return Failure::kBusy;
  const std::string cls = st.substr(0, 2);
  if (cls == "08" || st.starts_with("57P") || cls == "53") return Failure::kBusy;
  return Failure::kOther;
}

Error::Error(const std::string& what, int sqlite_rc)
    : std::runtime_error(what), rc_(sqlite_rc), failure_(classify(sqlite_rc)) {}

Error::Error(const std::string& what, Failure failure, std::string sqlstate)
    : std::runtime_error(what), failure_(failure), sqlstate_(std::move(sqlstate)) {}

bool Error::unique_violation() const { return rc_ == SQLITE_CONSTRAINT_UNIQUE || sqlstate_ == "23505"; }

const char* to_string(Failure f) {
  switch (f) {
    case Failure::kFull: return "full";
    case Failure::kIo: return "io";
    case Failure::kCorrupt: return "corrupt";
    case Failure::kReadOnly: return "read_only";
    case Failure::kBusy: return "busy";
    case Failure::kOther: break;
  }
  return "other";
}

// ---- targets ---------------------------------------------------------------------------------

bool is_postgres(std::string_view t) { return t.starts_with("postgresql://") || t.starts_with("postgres://"); }

std::string sqlite_path(std::string_view t) {
  if (t.starts_with("sqlite:")) t.remove_prefix(7);
  return std::string(t);
}

std::string target_problem(std::string_view t) {
  if (t == "sqlite:") return "sqlite: needs a path (sqlite:PATH)";
  if (is_postgres(t) || t.starts_with("sqlite:")) return "";
  return "is sqlite:PATH or postgresql://..., not '" + redacted(t) + "'";
}

std::string redacted(std::string_view t) {
  if (!is_postgres(t)) return std::string(t);
  // scheme://user:password@host...: the password, up to the '@' that ends the user part
  const std::size_t scheme = t.find("://") + 3;
  const std::size_t at = t.find('@', scheme);
  std::string out(t);
  if (at != std::string_view::npos) {
    const std::size_t colon = t.find(':', scheme);
    if (colon != std::string_view::npos && colon < at) out = std::string(t.substr(0, colon + 1)) + "***" + std::string(t.substr(at));
  }
  // and a password=... parameter
  const std::size_t pw = out.find("password=");
  if (pw != std::string::npos) {
    const std::size_t end = out.find('&', pw);
    out = out.substr(0, pw + 9) + "***" + (end == std::string::npos ? "" : out.substr(end));
  }
  return out;
}

std::unique_ptr<Db> open_db(const std::string& target, bool read_only) {
  if (is_postgres(target)) return open_postgres(target, read_only);
  return std::make_unique<SqliteDb>(sqlite_path(target), read_only);
}

std::span<const io::EmbeddedFile> migrations_for(std::string_view target) {
  return is_postgres(target) ? io::embedded_pg_migrations() : io::embedded_migrations();
}

// ---- SqliteDb --------------------------------------------------------------------------------

SqliteDb::SqliteDb(const std::string& path, bool read_only) {
  const int flags = (read_only ? SQLITE_OPEN_READONLY : (SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE)) |
                    SQLITE_OPEN_NOMUTEX;
  const int rc = sqlite3_open_v2(path.c_str(), &db_, flags, nullptr);
  if (rc != SQLITE_OK) {
    std::string msg = db_ ? sqlite3_errmsg(db_) : sqlite3_errstr(rc);
    sqlite3_close(db_);
    db_ = nullptr;
    throw Error("cannot open database " + path + ": " + msg, rc);
  }
  try {
    check(sqlite3_extended_result_codes(db_, 1), "extended result codes");
    // a concurrent writer (checkpointing) makes readers wait briefly instead of failing
    check(sqlite3_busy_timeout(db_, 5000), "busy timeout");
    if (!read_only) {
      // WAL: readers never block the one writer and the writer never blocks readers
      exec("PRAGMA journal_mode = WAL;", "journal mode");
      exec("PRAGMA synchronous = NORMAL;", "synchronous");
    }
    exec("PRAGMA foreign_keys = ON;", "foreign keys");
  } catch (...) {
    // a damaged file fails here, after the open: the destructor will not run, so close now
    stmts_.clear();
    sqlite3_close(db_);
    db_ = nullptr;
    throw;
  }
}

SqliteDb::~SqliteDb() {
  stmts_.clear();  // statements first: sqlite3_close fails while any is unfinalized
  if (db_) sqlite3_close(db_);
}

void SqliteDb::check(int rc, const char* what) const {
  if (rc == SQLITE_OK || rc == SQLITE_ROW || rc == SQLITE_DONE) return;
  // the extended code of the connection when rc is its primary code (which constraint failed)
  if (db_ && rc == (rc & 0xff) && (sqlite3_extended_errcode(db_) & 0xff) == rc) rc = sqlite3_extended_errcode(db_);
  throw Error(std::string(what) + ": " + (db_ ? sqlite3_errmsg(db_) : sqlite3_errstr(rc)) + " (" +
                  sqlite3_errstr(rc) + ")",
              rc);
}

void SqliteDb::exec(const std::string& sql, const char* what) {
  char* err = nullptr;
  const int rc = sqlite3_exec(db_, sql.c_str(), nullptr, nullptr, &err);
  if (rc != SQLITE_OK) {
    std::string msg = err ? err : sqlite3_errstr(rc);
    sqlite3_free(err);
    throw Error(std::string(what) + ": " + msg, rc);
  }
}

Stmt& SqliteDb::statement(const char* name, const char* sql) {
  for (auto& [n, s] : stmts_) {
    if (n == name) {
      s->reset();
      return *s;
    }
  }
  stmts_.emplace_back(name, std::make_unique<SqliteStmt>(*this, name, sql));
  return *stmts_.back().second;
}

std::int64_t SqliteDb::changes() const { return sqlite3_changes64(db_); }

void SqliteDb::begin() { exec("BEGIN IMMEDIATE;", "begin"); }
// a deferred transaction: its first read fixes the snapshot (WAL) for the rest
void SqliteDb::begin_read() { exec("BEGIN;", "begin read"); }
void SqliteDb::commit() { exec("COMMIT;", "commit"); }
void SqliteDb::rollback() noexcept {
  // rollback cannot meaningfully fail here; a failure would leave SQLite to roll back on close
  sqlite3_exec(db_, "ROLLBACK;", nullptr, nullptr, nullptr);
}

// ---- SqliteStmt ------------------------------------------------------------------------------

SqliteStmt::SqliteStmt(SqliteDb& db, const char* name, const char* sql) : db_(db), name_(name) {
  db_.check(sqlite3_prepare_v3(db_.handle(), sql, -1, SQLITE_PREPARE_PERSISTENT, &stmt_, nullptr),
            name_.c_str());
}

SqliteStmt::~SqliteStmt() { sqlite3_finalize(stmt_); }

Stmt& SqliteStmt::bind(int i, std::int64_t v) {
  db_.check(sqlite3_bind_int64(stmt_, i, v), name_.c_str());
  return *this;
}
Stmt& SqliteStmt::bind(int i, double v) {
  db_.check(sqlite3_bind_double(stmt_, i, v), name_.c_str());
  return *this;
}
Stmt& SqliteStmt::bind(int i, const std::string& v) {
  db_.check(sqlite3_bind_text(stmt_, i, v.data(), int(v.size()), SQLITE_TRANSIENT), name_.c_str());
  return *this;
}
Stmt& SqliteStmt::bind_blob(int i, const void* data, std::size_t size) {
  db_.check(sqlite3_bind_blob64(stmt_, i, data, sqlite3_uint64(size), SQLITE_TRANSIENT), name_.c_str());
  return *this;
}
Stmt& SqliteStmt::bind_null(int i, SqlType) {
  db_.check(sqlite3_bind_null(stmt_, i), name_.c_str());
  return *this;
}

bool SqliteStmt::step() {
  const int rc = sqlite3_step(stmt_);
  if (rc == SQLITE_ROW) return true;
  if (rc == SQLITE_DONE) return false;
  db_.check(rc, name_.c_str());
  return false;
}

void SqliteStmt::reset() {
  // sqlite3_reset returns the error of the last step, already reported by step()
  sqlite3_reset(stmt_);
  db_.check(sqlite3_clear_bindings(stmt_), name_.c_str());
}

void SqliteStmt::release() {
  // the result of the last step was reported by step(); this only ends the read
  sqlite3_reset(stmt_);
}

bool SqliteStmt::is_null(int col) const { return sqlite3_column_type(stmt_, col) == SQLITE_NULL; }
std::int64_t SqliteStmt::int64(int col) const { return sqlite3_column_int64(stmt_, col); }
double SqliteStmt::real(int col) const { return sqlite3_column_double(stmt_, col); }
std::string SqliteStmt::text(int col) const {
  const auto* p = reinterpret_cast<const char*>(sqlite3_column_text(stmt_, col));
  const int n = sqlite3_column_bytes(stmt_, col);
  return p ? std::string(p, std::size_t(n)) : std::string();
}
std::string SqliteStmt::blob(int col) const {
  const void* p = sqlite3_column_blob(stmt_, col);
  const int n = sqlite3_column_bytes(stmt_, col);
  return p ? std::string(static_cast<const char*>(p), std::size_t(n)) : std::string();
}

}  // namespace rovlab::storage

// One SQLite connection and its prepared statements; every sqlite3_* result is checked.
#include <sqlite3.h>

#include <cstring>

#include "rovlab/storage/storage.hpp"

namespace rovlab::storage {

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

// ---- Db --------------------------------------------------------------------------------------

Db::Db(const std::string& path, bool read_only) {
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

Db::~Db() {
  stmts_.clear();  // statements first: sqlite3_close fails while any is unfinalized
  if (db_) sqlite3_close(db_);
}

void Db::check(int rc, const char* what) const {
  if (rc == SQLITE_OK || rc == SQLITE_ROW || rc == SQLITE_DONE) return;
  throw Error(std::string(what) + ": " + (db_ ? sqlite3_errmsg(db_) : sqlite3_errstr(rc)) + " (" +
                  sqlite3_errstr(rc) + ")",
              rc);
}

void Db::exec(const std::string& sql, const char* what) {
  char* err = nullptr;
  const int rc = sqlite3_exec(db_, sql.c_str(), nullptr, nullptr, &err);
  if (rc != SQLITE_OK) {
    std::string msg = err ? err : sqlite3_errstr(rc);
    sqlite3_free(err);
    throw Error(std::string(what) + ": " + msg, rc);
  }
}

Stmt& Db::statement(const char* name, const char* sql) {
  for (auto& [n, s] : stmts_) {
    if (n == name) {
      s->reset();
      return *s;
    }
  }
  stmts_.emplace_back(name, std::make_unique<Stmt>(*this, name, sql));
  return *stmts_.back().second;
}

Db::Transaction::Transaction(Db& db) : db_(db) { db_.exec("BEGIN IMMEDIATE;", "begin"); }

Db::Transaction::~Transaction() {
  if (!done_) {
    // rollback cannot meaningfully fail here; a failure would leave SQLite to roll back on close
    sqlite3_exec(db_.handle(), "ROLLBACK;", nullptr, nullptr, nullptr);
  }
}

void Db::Transaction::commit() {
  db_.exec("COMMIT;", "commit");
  done_ = true;
}

// ---- Stmt ------------------------------------------------------------------------------------

Stmt::Stmt(Db& db, const char* name, const char* sql) : db_(db), name_(name) {
  db_.check(sqlite3_prepare_v3(db_.handle(), sql, -1, SQLITE_PREPARE_PERSISTENT, &stmt_, nullptr),
            name_.c_str());
}

Stmt::~Stmt() { sqlite3_finalize(stmt_); }

Stmt& Stmt::bind(int i, std::int64_t v) {
  db_.check(sqlite3_bind_int64(stmt_, i, v), name_.c_str());
  return *this;
}
Stmt& Stmt::bind(int i, double v) {
  db_.check(sqlite3_bind_double(stmt_, i, v), name_.c_str());
  return *this;
}
Stmt& Stmt::bind(int i, const std::string& v) {
  db_.check(sqlite3_bind_text(stmt_, i, v.data(), int(v.size()), SQLITE_TRANSIENT), name_.c_str());
  return *this;
}
Stmt& Stmt::bind_blob(int i, const void* data, std::size_t size) {
  db_.check(sqlite3_bind_blob64(stmt_, i, data, sqlite3_uint64(size), SQLITE_TRANSIENT), name_.c_str());
  return *this;
}
Stmt& Stmt::bind_null(int i) {
  db_.check(sqlite3_bind_null(stmt_, i), name_.c_str());
  return *this;
}

bool Stmt::step() {
  const int rc = sqlite3_step(stmt_);
  if (rc == SQLITE_ROW) return true;
  if (rc == SQLITE_DONE) return false;
  db_.check(rc, name_.c_str());
  return false;
}

void Stmt::run() {
  while (step()) {
  }
}

void Stmt::reset() {
  // sqlite3_reset returns the error of the last step, already reported by step()
  sqlite3_reset(stmt_);
  db_.check(sqlite3_clear_bindings(stmt_), name_.c_str());
}

void Stmt::release() {
  // the result of the last step was reported by step(); this only ends the read
  sqlite3_reset(stmt_);
}

bool Stmt::is_null(int col) const { return sqlite3_column_type(stmt_, col) == SQLITE_NULL; }
std::int64_t Stmt::int64(int col) const { return sqlite3_column_int64(stmt_, col); }
double Stmt::real(int col) const { return sqlite3_column_double(stmt_, col); }
std::string Stmt::text(int col) const {
  const auto* p = reinterpret_cast<const char*>(sqlite3_column_text(stmt_, col));
  const int n = sqlite3_column_bytes(stmt_, col);
  return p ? std::string(p, std::size_t(n)) : std::string();
}
std::optional<std::string> Stmt::text_or_null(int col) const {
  if (is_null(col)) return std::nullopt;
  return text(col);
}
std::optional<double> Stmt::real_or_null(int col) const {
  if (is_null(col)) return std::nullopt;
  return real(col);
}
std::optional<std::int64_t> Stmt::int64_or_null(int col) const {
  if (is_null(col)) return std::nullopt;
  return int64(col);
}
std::string Stmt::blob(int col) const {
  const void* p = sqlite3_column_blob(stmt_, col);
  const int n = sqlite3_column_bytes(stmt_, col);
  return p ? std::string(static_cast<const char*>(p), std::size_t(n)) : std::string();
}

}  // namespace rovlab::storage

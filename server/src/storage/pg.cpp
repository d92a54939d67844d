// PostgreSQL behind storage::Db, with libpq (Debian's libpq-dev): the stores' SQL, written with
// SQLite's ?N parameters, runs here as named prepared statements with $N. Values travel as text
// (doubles in shortest round-trip form, so they come back exact) and blobs as binary bytea; the
// parameter types are those of the C++ values bound, so PostgreSQL never guesses one.
//
// A connection that breaks (the server restarted, the network dropped) fails the statement that
// found it (Failure::kBusy: transient) and is re-established on the next use, its statements prepared again:
// callers see one failed write or read, then normal service.
//
// JobWakeups (storage.hpp) LISTENs on a connection of its own for the queue's NOTIFY.
#include "pg.hpp"

#include <libpq-fe.h>

#include <poll.h>

#include <cerrno>
#include <charconv>
#include <chrono>
#include <thread>
#include <cstdlib>
#include <cstring>

namespace rovlab::storage {

namespace {

// libpq's type OIDs (server/catalog/pg_type_d.h, which libpq-dev does not ship)
constexpr Oid kInt8 = 20, kText = 25, kFloat8 = 701, kBytea = 17;

// "?12" -> "$12" outside quoted strings and identifiers
std::string dollar_params(const char* sql) {
  std::string out;
  char quote = 0;
  for (const char* p = sql; *p; ++p) {
    const char c = *p;
    if (quote) {
      if (c == quote) quote = 0;
      out += c;
    } else if (c == '\'' || c == '"') {
      quote = c;
      out += c;
    } else if (c == '?' && p[1] >= '0' && p[1] <= '9') {
      out += '$';
    } else {
      out += c;
    }
  }
  return out;
}

// whether the SQL names $i (not merely a longer $i...)
bool names_param(const std::string& sql, std::size_t i) {
  const std::string tag = "$" + std::to_string(i);
  for (std::size_t at = sql.find(tag); at != std::string::npos; at = sql.find(tag, at + 1)) {
    const std::size_t end = at + tag.size();
    if (end >= sql.size() || sql[end] < '0' || sql[end] > '9') return true;
  }
  return false;
}

int hex_value(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

class PgDb;

class PgStmt final : public Stmt {
 public:
  // name: the cache's (for messages); prepared as "rovlab_<n>", the connection's n-th statement
  // (PostgreSQL truncates names past 63 bytes, so the cache's names are not used there)
  PgStmt(PgDb& db, std::string name, std::size_t n, const char* sql)
      : db_(db), name_(std::move(name)), prepared_name_("rovlab_" + std::to_string(n)), sql_(dollar_params(sql)) {}
  ~PgStmt() override { clear_result(); }

  using Stmt::bind;
  Stmt& bind(int i, std::int64_t v) override { return set(i, std::to_string(v), kInt8, 0); }
  Stmt& bind(int i, double v) override {
    char buf[32];
    const auto r = std::to_chars(buf, buf + sizeof buf, v);  // shortest exact round trip
    return set(i, std::string(buf, r.ptr), kFloat8, 0);
  }
  Stmt& bind(int i, const std::string& v) override { return set(i, v, kText, 0); }
  Stmt& bind_blob(int i, const void* data, std::size_t size) override {
    return set(i, std::string(static_cast<const char*>(data), size), kBytea, 1);
  }
  Stmt& bind_null(int i, SqlType type) override {
    Param& p = param(i);
    p.value.reset();
    p.type = type == SqlType::kInteger ? kInt8
             : type == SqlType::kReal  ? kFloat8
             : type == SqlType::kText  ? kText
             : type == SqlType::kBlob  ? kBytea
                                       : 0;
    p.format = 0;
    return *this;
  }
  bool step() override;
  void reset() override {
    clear_result();
    params_.clear();
  }
  void release() override { clear_result(); }

  bool is_null(int col) const override { return PQgetisnull(res_, row_, col) != 0; }
  std::int64_t int64(int col) const override {
    return is_null(col) ? 0 : std::strtoll(PQgetvalue(res_, row_, col), nullptr, 10);
  }
  double real(int col) const override { return is_null(col) ? 0.0 : std::strtod(PQgetvalue(res_, row_, col), nullptr); }
  std::string text(int col) const override {
    if (is_null(col)) return {};
    return std::string(PQgetvalue(res_, row_, col), std::size_t(PQgetlength(res_, row_, col)));
  }
  // bytea in text form: \x and two hex digits a byte
  std::string blob(int col) const override {
    if (is_null(col)) return {};
    const char* v = PQgetvalue(res_, row_, col);
    const std::size_t n = std::size_t(PQgetlength(res_, row_, col));
    if (n < 2 || v[0] != '\\' || v[1] != 'x') throw Error("statement " + name_ + ": a bytea column not in hex form");
    std::string out;
    out.reserve((n - 2) / 2);
    for (std::size_t i = 2; i + 1 < n; i += 2) {
      const int hi = hex_value(v[i]), lo = hex_value(v[i + 1]);
      if (hi < 0 || lo < 0) throw Error("statement " + name_ + ": a bytea column with a non-hex digit");
      out += char(hi * 16 + lo);
    }
    return out;
  }

  // prepared on this connection generation (0: never)
  std::uint64_t prepared_in = 0;

 private:
  struct Param {
    std::optional<std::string> value;
    Oid type = 0;  // 0 until bound with a value: the server infers it
    int format = 0;
  };
  Param& param(int i) {
    if (i < 1) throw Error("statement " + name_ + ": parameter index " + std::to_string(i));
    if (params_.size() < std::size_t(i)) params_.resize(std::size_t(i));
    return params_[std::size_t(i - 1)];
  }
  Stmt& set(int i, std::string v, Oid type, int format) {
    Param& p = param(i);
    p.value = std::move(v);
    p.type = type;
    p.format = format;
    return *this;
  }
  void clear_result() {
    if (res_) PQclear(res_);
    res_ = nullptr;
    row_ = -1;
    rows_ = 0;
  }

  PgDb& db_;
  std::string name_;
  std::string prepared_name_;
  std::string sql_;
  std::vector<Param> params_;
  PGresult* res_ = nullptr;
  int row_ = -1, rows_ = 0;
  // the parameter types it was prepared with on the connection (fixed at its first run there)
  std::vector<Oid> prepared_types_;

  friend class PgDb;
};

class PgDb final : public Db {
 public:
  PgDb(std::string uri, bool read_only) : uri_(std::move(uri)), read_only_(read_only) { connect(); }
  ~PgDb() override {
    stmts_.clear();
    if (conn_) PQfinish(conn_);
  }

  Dialect dialect() const override { return Dialect::kPostgres; }

  void exec(const std::string& sql, const char* what) override {
    ensure_connected();
    PGresult* r = PQexec(conn_, sql.c_str());
    check(r, what);
    changes_ = parse_changes(r);
    PQclear(r);
  }

  using Db::statement;
  Stmt& statement(const char* name, const char* sql) override {
    for (auto& [n, s] : stmts_) {
      if (n == name) {
        s->reset();
        return *s;
      }
    }
    stmts_.emplace_back(name, std::make_unique<PgStmt>(*this, name, stmts_.size() + 1, sql));
    return *stmts_.back().second;
  }

  std::int64_t changes() const override { return changes_; }
  void begin() override { exec("BEGIN", "begin"); }
  void begin_read() override { exec("BEGIN ISOLATION LEVEL REPEATABLE READ READ ONLY", "begin read"); }
  void commit() override { exec("COMMIT", "commit"); }
  void rollback() noexcept override {
    if (!conn_ || PQstatus(conn_) != CONNECTION_OK) return;  // a lost connection rolled back already
    PGresult* r = PQexec(conn_, "ROLLBACK");
    PQclear(r);
  }

  // runs a bound statement (prepared on this connection first when it is not); the result is
  // the statement's until its next reset or release
  void run(PgStmt& s) {
    ensure_connected();
    // parameters past the last one bound are NULLs of the prepared types
    if (s.params_.size() < s.prepared_types_.size() && s.prepared_in == generation_) s.params_.resize(s.prepared_types_.size());
    const std::size_t n = s.params_.size();
    if (s.prepared_in != generation_) {
      // each parameter typed as the C++ value (or the SqlType of a NULL) bound to it; one bound
      // NULL untyped is left to the server to infer (0), one the SQL never names (the count of a
      // list that shares the list's numbering) typed text
      std::vector<Oid> types(n);
      for (std::size_t i = 0; i < n; ++i)
        types[i] = s.params_[i].type ? s.params_[i].type : names_param(s.sql_, i + 1) ? 0 : kText;
      PGresult* r = PQprepare(conn_, s.prepared_name_.c_str(), s.sql_.c_str(), int(n), types.data());
      check(r, s.name_.c_str());
      PQclear(r);
      s.prepared_in = generation_;
      s.prepared_types_ = std::move(types);
    }
    std::vector<const char*> values(n);
    std::vector<int> lengths(n), formats(n);
    for (std::size_t i = 0; i < n; ++i) {
      const auto& p = s.params_[i];
      values[i] = p.value ? p.value->data() : nullptr;
      lengths[i] = p.value ? int(p.value->size()) : 0;
      formats[i] = p.format;
    }
    PGresult* r = PQexecPrepared(conn_, s.prepared_name_.c_str(), int(n), values.data(), lengths.data(), formats.data(), 0);
    check(r, s.name_.c_str());
    changes_ = parse_changes(r);
    s.res_ = r;
    s.rows_ = PQntuples(r);
    s.row_ = -1;
  }

 private:
  static std::int64_t parse_changes(PGresult* r) {
    const char* t = PQcmdTuples(r);
    return (t && *t) ? std::strtoll(t, nullptr, 10) : 0;
  }

  void connect() {
    conn_ = PQconnectdb(uri_.c_str());
    if (!conn_ || PQstatus(conn_) != CONNECTION_OK) {
      const std::string msg = conn_ ? PQerrorMessage(conn_) : "out of memory";
      if (conn_) PQfinish(conn_);
      conn_ = nullptr;
      throw Error("cannot connect to PostgreSQL at " + redacted(uri_) + ": " + trim(msg), Failure::kBusy, "");
    }
    configure();
  }

  // a new session (a first connection, or one made again): its prepared statements are none yet
  void configure() {
    ++generation_;
    // server notices not printed on stderr; doubles printed exactly (the default since
    // PostgreSQL 12; said here so that an older server's setting cannot round them)
    PQsetNoticeProcessor(conn_, [](void*, const char*) {}, nullptr);
    exec("SET extra_float_digits = 3", "extra_float_digits");
    exec("SET client_min_messages = warning", "client_min_messages");
    if (read_only_) exec("SET default_transaction_read_only = on", "read only");
  }

  // a broken connection is made again (its prepared statements are gone with it)
  void ensure_connected() {
    if (conn_ && PQstatus(conn_) == CONNECTION_OK) return;
    if (conn_) {
      PQreset(conn_);
      if (PQstatus(conn_) == CONNECTION_OK) return configure();
      PQfinish(conn_);
      conn_ = nullptr;
    }
    connect();
  }

  static std::string trim(std::string s) {
    while (!s.empty() && (s.back() == '\n' || s.back() == ' ')) s.pop_back();
    return s;
  }

  void check(PGresult* r, const char* what) {
    const ExecStatusType st = r ? PQresultStatus(r) : PGRES_FATAL_ERROR;
    if (st == PGRES_COMMAND_OK || st == PGRES_TUPLES_OK) return;
    std::string sqlstate;
    std::string msg;
    if (r) {
      const char* code = PQresultErrorField(r, PG_DIAG_SQLSTATE);
      if (code) sqlstate = code;
      msg = PQresultErrorMessage(r);
      PQclear(r);
    }
    if (msg.empty() && conn_) msg = PQerrorMessage(conn_);
    const bool lost = !conn_ || PQstatus(conn_) != CONNECTION_OK;
    const Failure f = lost ? Failure::kBusy : classify_sqlstate(sqlstate);
    throw Error(std::string(what) + ": " + trim(msg) + (sqlstate.empty() ? "" : " (SQLSTATE " + sqlstate + ")"), f,
                sqlstate);
  }

  std::string uri_;
  bool read_only_ = false;
  PGconn* conn_ = nullptr;
  std::uint64_t generation_ = 0;
  std::int64_t changes_ = 0;
  std::vector<std::pair<std::string, std::unique_ptr<PgStmt>>> stmts_;
};

bool PgStmt::step() {
  if (!res_) db_.run(*this);
  if (row_ + 1 < rows_) {
    ++row_;
    return true;
  }
  return false;
}

}  // namespace

std::unique_ptr<Db> open_postgres(const std::string& uri, bool read_only) {
  return std::make_unique<PgDb>(uri, read_only);
}

// ---- JobWakeups ----------------------------------------------------------------------------

namespace {
constexpr const char* kJobsChannel = "rovlab_jobs";  // migrations/pg/0010_job_wakeups.sql
}  // namespace

JobWakeups::JobWakeups(std::string target) : target_(std::move(target)), postgres_(is_postgres(target_)) {}

JobWakeups::~JobWakeups() {
  if (conn_) PQfinish(static_cast<PGconn*>(conn_));
}

bool JobWakeups::wait(std::chrono::milliseconds timeout) {
  if (!postgres_) {
    std::this_thread::sleep_for(timeout);
    return false;
  }
  const auto until = std::chrono::steady_clock::now() + timeout;
  auto drop = [&](const std::string& why) {
    error_ = why;
    if (conn_) PQfinish(static_cast<PGconn*>(conn_));
    conn_ = nullptr;
    next_try_ = std::chrono::steady_clock::now() + std::chrono::seconds(1);
  };
  if (!conn_) {
    if (std::chrono::steady_clock::now() < next_try_) {
      std::this_thread::sleep_for(std::min(timeout, std::chrono::duration_cast<std::chrono::milliseconds>(
                                                         next_try_ - std::chrono::steady_clock::now())));
      return false;
    }
    PGconn* c = PQconnectdb(target_.c_str());
    conn_ = c;
    if (!c || PQstatus(c) != CONNECTION_OK) {
      drop("cannot connect to PostgreSQL at " + redacted(target_) + (c ? ": " + std::string(PQerrorMessage(c)) : ""));
      return false;
    }
    PQsetNoticeProcessor(c, [](void*, const char*) {}, nullptr);
    PGresult* r = PQexec(c, (std::string("LISTEN ") + kJobsChannel).c_str());
    const bool ok = r && PQresultStatus(r) == PGRES_COMMAND_OK;
    const std::string why = ok ? "" : PQerrorMessage(c);
    PQclear(r);
    if (!ok) {
      drop("LISTEN " + std::string(kJobsChannel) + ": " + why);
      return false;
    }
    error_.clear();
    return true;  // listening from now: what was queued before is the poll's
  }
  PGconn* c = static_cast<PGconn*>(conn_);
  for (;;) {
    if (PQconsumeInput(c) == 0 || PQstatus(c) != CONNECTION_OK) {
      drop(std::string("the wake-up connection was lost: ") + PQerrorMessage(c));
      return true;  // a wake-up may have been lost with it
    }
    bool woken = false;
    while (PGnotify* n = PQnotifies(c)) {
      woken = true;
      PQfreemem(n);
    }
    if (woken) return true;
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(until - std::chrono::steady_clock::now());
    if (left.count() <= 0) return false;
    pollfd p{PQsocket(c), POLLIN, 0};
    if (p.fd < 0) {
      drop("the wake-up connection has no socket");
      return true;
    }
    const int got = ::poll(&p, 1, int(left.count()));
    if (got < 0 && errno != EINTR) {
      drop(std::string("poll: ") + std::strerror(errno));
      return true;
    }
  }
}

}  // namespace rovlab::storage

// The migration runner (after oatpp's migration engine and Chromium's sql/meta_table.h): numbered
// scripts embedded in the binary, each applied once together with its version row in one
// transaction; versions without gaps; a database newer than the code is refused.
#include <algorithm>
#include <chrono>
#include <string>

#include "rovlab/core/clock.hpp"
#include "rovlab/storage/storage.hpp"

namespace rovlab::storage {

namespace sql {
constexpr const char* kCreateVersionTable =
    "CREATE TABLE IF NOT EXISTS schema_migrations ("
    " version INTEGER PRIMARY KEY, name TEXT NOT NULL, applied_at REAL NOT NULL);";
constexpr const char* kCreateVersionTablePostgres =
    "CREATE TABLE IF NOT EXISTS schema_migrations ("
    " version bigint PRIMARY KEY, name text NOT NULL, applied_at double precision NOT NULL);";
constexpr const char* kHasVersionTable =
    "SELECT count(*) FROM sqlite_master WHERE type = 'table' AND name = 'schema_migrations'";
constexpr const char* kHasVersionTablePostgres =
    "SELECT count(*) FROM information_schema.tables WHERE table_schema = current_schema()"
    " AND table_name = 'schema_migrations'";
// servers starting at once on one PostgreSQL migrate one after the other (a session lock, any
// key of rovlab's own: "rovlab" in ASCII)
constexpr const char* kLockPostgres = "SELECT pg_advisory_lock(491328430700)";
constexpr const char* kUnlockPostgres = "SELECT pg_advisory_unlock(491328430700)";
constexpr const char* kMaxVersion = "SELECT coalesce(max(version), 0) FROM schema_migrations";
constexpr const char* kInsertVersion =
    "INSERT INTO schema_migrations (version, name, applied_at) VALUES (?1, ?2, ?3)";
}  // namespace sql

int migration_number(const io::EmbeddedFile& f) {
  const std::string_view n = f.name;
  std::size_t digits = 0;
  while (digits < n.size() && n[digits] >= '0' && n[digits] <= '9') ++digits;
  if (digits == 0 || digits > 6 || digits >= n.size() || n[digits] != '_' || !n.ends_with(".sql"))
    throw MigrationError("migration file name '" + std::string(n) +
                         "' is not NNNN_name.sql");
  return std::stoi(std::string(n.substr(0, digits)));
}

int schema_version(Db& db) {
  Stmt& has = db.statement("has_version_table", sql::kHasVersionTable, sql::kHasVersionTablePostgres);
  Released r1(has);
  if (!has.step() || has.int64(0) == 0) return 0;
  Stmt& max = db.statement("max_version", sql::kMaxVersion);
  Released r2(max);
  return max.step() ? int(max.int64(0)) : 0;
}

namespace {
// holds PostgreSQL's migration lock while it lives (nothing on SQLite, whose BEGIN IMMEDIATE
// already serialises the migrating writers)
struct MigrationLock {
  Db& db;
  explicit MigrationLock(Db& d) : db(d) {
    if (db.dialect() == Dialect::kPostgres) db.exec(sql::kLockPostgres, "migration lock");
  }
  ~MigrationLock() {
    if (db.dialect() != Dialect::kPostgres) return;
    try {
      db.exec(sql::kUnlockPostgres, "migration unlock");
    } catch (const Error&) {
      // a lost connection has released its locks with it
    }
  }
  MigrationLock(const MigrationLock&) = delete;
  MigrationLock& operator=(const MigrationLock&) = delete;
};
}  // namespace

int migrate(Db& db, std::span<const io::EmbeddedFile> migrations) {
  // the scripts must be numbered 1..N in order, no gaps, no repeats
  std::vector<const io::EmbeddedFile*> files;
  for (const auto& f : migrations) files.push_back(&f);
  std::sort(files.begin(), files.end(),
            [](auto* a, auto* b) { return migration_number(*a) < migration_number(*b); });
  for (std::size_t i = 0; i < files.size(); ++i) {
    if (migration_number(*files[i]) != int(i) + 1)
      throw MigrationError("migrations must be numbered 1..N without gaps: expected " +
                           std::to_string(i + 1) + ", found '" + std::string(files[i]->name) + "'");
  }
  const int latest = int(files.size());

  MigrationLock lock(db);
  db.exec(db.dialect() == Dialect::kPostgres ? sql::kCreateVersionTablePostgres : sql::kCreateVersionTable,
          "create schema_migrations");
  const int current = schema_version(db);
  if (current > latest)
    throw MigrationError("the database is at schema version " + std::to_string(current) +
                         ", newer than this rovlab (which knows versions up to " +
                         std::to_string(latest) +
                         "); use a newer rovlab or another --data-dir");

  for (int v = current + 1; v <= latest; ++v) {
    const io::EmbeddedFile& f = *files[std::size_t(v - 1)];
    Db::Transaction tx(db);
    try {
      db.exec(std::string(f.contents), "migration");
    } catch (const Error& e) {
      throw MigrationError("migration " + std::string(f.name) + " failed (rolled back): " +
                           e.what());
    }
    const double now = wall_clock_ms();
    db.statement("insert_version", sql::kInsertVersion)
        .bind_all(std::int64_t(v), std::string(f.name), now)
        .run();
    tx.commit();
  }
  return schema_version(db);
}

}  // namespace rovlab::storage

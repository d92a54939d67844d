// A temporary folder holding one database file, removed with everything in it at scope end:
// the fixture the storage-layer tests share. In postgres mode (test_db.hpp) path() is instead a
// new PostgreSQL database's URI, dropped at scope end.
#pragma once

#include <filesystem>
#include <random>
#include <string>
#include <system_error>

#include "test_db.hpp"

namespace rovlab::test {

struct TempDb {
  std::filesystem::path dir;
  explicit TempDb(const std::string& prefix = "rovlab-test-") {
    std::random_device rd;
    dir = std::filesystem::temp_directory_path() / (prefix + std::to_string(rd()));
    std::filesystem::create_directories(dir);
    if (postgres_mode()) pg_name = create_postgres_database_named(random_database_name("rovlab_t"));
  }
  ~TempDb() {
    if (!pg_name.empty()) drop_postgres_database(pg_name);
    std::error_code ec;
    std::filesystem::remove_all(dir, ec);
  }
  TempDb(const TempDb&) = delete;
  TempDb& operator=(const TempDb&) = delete;
  // the database's target: the SQLite file, or (postgres mode) the PostgreSQL database's URI
  std::string path() const { return pg_name.empty() ? (dir / "rovlab.db").string() : postgres_uri(pg_name); }
  std::string pg_name;  // postgres mode: the database's name

 private:
  static std::string create_postgres_database_named(const std::string& name) {
    create_postgres_database(name);
    return name;
  }
};

}  // namespace rovlab::test

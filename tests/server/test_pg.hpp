// The tests' throw-away PostgreSQL databases (no GoogleTest here: the test client, the soak and
// the benchmarks use it too). What the postgres mode is: test_db.hpp.
#pragma once

#include <cstdlib>
#include <random>
#include <string>

#include "rovlab/storage/storage.hpp"

namespace rovlab::test {

inline bool postgres_mode() {
  const char* b = std::getenv("ROVLAB_TEST_BACKEND");
  return b && std::string(b) == "postgres";
}

// the server's base URI; "" when none is configured
inline std::string postgres_base() {
  const char* u = std::getenv("ROVLAB_TEST_POSTGRES");
  std::string s = u ? u : "";
  while (!s.empty() && s.back() == '/') s.pop_back();
  return s;
}

inline bool postgres_required() {
  const char* r = std::getenv("ROVLAB_TEST_REQUIRE_POSTGRES");
  return r && std::string(r) == "1";
}

// a database's URI on the test server
inline std::string postgres_uri(const std::string& db) { return postgres_base() + "/" + db; }

// creates the database (nothing if it exists); returns its URI
inline std::string create_postgres_database(const std::string& name) {
  auto admin = storage::open_db(postgres_uri("postgres"));
  try {
    admin->exec("CREATE DATABASE " + name, "create test database");
  } catch (const storage::Error& e) {
    if (e.sqlstate() != "42P04") throw;  // duplicate_database: made by an earlier server start
  }
  return postgres_uri(name);
}

inline void drop_postgres_database(const std::string& name) {
  try {
    auto admin = storage::open_db(postgres_uri("postgres"));
    admin->exec("DROP DATABASE IF EXISTS " + name + " WITH (FORCE)", "drop test database");
  } catch (const storage::Error&) {
    // the server is gone (stopped after a failure): the cluster's folder goes with it
  }
}

// a database name of [a-z0-9_], unique enough for one test server's life
inline std::string random_database_name(const std::string& prefix) {
  std::random_device rd;
  return prefix + std::to_string(rd()) + "_" + std::to_string(rd());
}

}  // namespace rovlab::test

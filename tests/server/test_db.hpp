// Which database engine the storage and integration tests run on, and their throw-away
// PostgreSQL databases.
//
// Every test binary of the storage and server layers is registered twice with ctest: as it is
// (SQLite files in temporary folders) and with the suffix ".postgres" and the label `postgres`,
// under ROVLAB_TEST_BACKEND=postgres. Then each test's database is a new database on the server
// ROVLAB_TEST_POSTGRES names (a base URI, postgresql://USER@HOST:PORT; scripts/test starts one
// with tests/pg/cluster.sh), dropped at the test's end. Without ROVLAB_TEST_POSTGRES those tests
// are skipped, saying why, unless ROVLAB_TEST_REQUIRE_POSTGRES=1 (scripts/test), which makes
// them fail instead: CI never passes by skipping them.
#pragma once

#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>

#include "test_pg.hpp"

namespace rovlab::test {

// postgres mode with no server configured: every test is skipped (or, in scripts/test, fails)
class PostgresEnvironment : public ::testing::Environment {
 public:
  void SetUp() override {
    if (!postgres_mode() || !postgres_base().empty()) return;
    if (postgres_required()) {
      // not a failure inside the test run: gtest would still print the tests as skipped, and
      // ctest counts what it prints as skipped as not failed
      std::fprintf(stderr, "ROVLAB_TEST_BACKEND=postgres but ROVLAB_TEST_POSTGRES is not set\n");
      std::exit(1);
    }
    GTEST_SKIP() << "ROVLAB_TEST_POSTGRES is not set (start a server: tests/pg/cluster.sh start DIR)";
  }
};
inline const bool kPostgresEnvironment = (::testing::AddGlobalTestEnvironment(new PostgresEnvironment), true);

}  // namespace rovlab::test

// At the top of a test about SQLite's own file (its pages, its WAL, its pragmas): it has no
// PostgreSQL twin, so it is skipped in postgres mode.
#define ROVLAB_SQLITE_ONLY()                                                                      \
  do {                                                                                            \
    if (::rovlab::test::postgres_mode()) GTEST_SKIP() << "about SQLite's own file";               \
  } while (0)

// Linked into every test executable that has a postgres variant (rovlab_postgres_variant in
// tests/CMakeLists.txt): registers test_db.hpp's environment, which skips (or, under
// ROVLAB_TEST_REQUIRE_POSTGRES=1, fails) every test of the postgres variant when no server is
// configured.
#include "test_db.hpp"

// Tests of server/src/cli/serve.cpp's options: a bad value is refused with exit 2 and a message
// naming the flag (or its environment variable) before anything starts.
#include <gtest/gtest.h>

#include <cstdlib>
#include <string>

#include "cli_test_util.hpp"

namespace rovlab::cli {
namespace {

using test::Result;
using test::run;

TEST(CliServe, HelpNamesTheTimerGridThePhaseSlotTheIoThreadsAndThePacking) {
  const Result r = run(cmd_serve, {"--help"});
  EXPECT_EQ(r.code, 0);
  for (const char* o : {"--timer-grid", "ROVLAB_TIMER_GRID", "--phase-slot", "ROVLAB_PHASE_SLOT", "--io-threads",
                        "--pack-sessions", "ROVLAB_PACK_SESSIONS"})
    EXPECT_NE(r.out.find(o), std::string::npos) << o;
}

TEST(CliServe, ATimerGridOutsideZeroToTenMillisecondsIsRefusedNamingTheFlag) {
  for (const char* v : {"0.02", "-0.001", "1", "abc", ""}) {
    const Result r = run(cmd_serve, {"--timer-grid", v, "--port", "0"});
    EXPECT_EQ(r.code, 2) << v;
    // (not "unknown option": the flag exists and its range is [0, 0.01])
    EXPECT_NE(r.err.find("--timer-grid must be a number in [0"), std::string::npos) << v << ": " << r.err;
  }
  ::setenv("ROVLAB_TIMER_GRID", "0.5", 1);
  const Result r = run(cmd_serve, {"--port", "0"});
  ::unsetenv("ROVLAB_TIMER_GRID");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("ROVLAB_TIMER_GRID: --timer-grid must be a number"), std::string::npos) << r.err;
}

TEST(CliServe, APhaseSlotOutsideZeroToATenthOfASecondIsRefusedNamingTheFlag) {
  for (const char* v : {"0.2", "-0.001", "abc", ""}) {
    const Result r = run(cmd_serve, {"--phase-slot", v, "--port", "0"});
    EXPECT_EQ(r.code, 2) << v;
    EXPECT_NE(r.err.find("--phase-slot must be a number in [0"), std::string::npos) << v << ": " << r.err;
  }
  ::setenv("ROVLAB_PHASE_SLOT", "1", 1);
  const Result r = run(cmd_serve, {"--port", "0"});
  ::unsetenv("ROVLAB_PHASE_SLOT");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("ROVLAB_PHASE_SLOT: --phase-slot must be a number"), std::string::npos) << r.err;
}

TEST(CliServe, APackThatIsNotACountIsRefusedNamingTheFlag) {
  for (const char* v : {"-1", "1.5", "abc", ""}) {
    const Result r = run(cmd_serve, {"--pack-sessions", v, "--port", "0"});
    EXPECT_EQ(r.code, 2) << v;
    EXPECT_NE(r.err.find("--pack-sessions"), std::string::npos) << v << ": " << r.err;
    EXPECT_EQ(r.err.find("unknown option"), std::string::npos) << v << ": " << r.err;
  }
}

}  // namespace
}  // namespace rovlab::cli

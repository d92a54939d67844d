// Tests of server/src/cli/serve.cpp's options: a bad value is refused with exit 2 and a message
// naming the flag (or its environment variable) before anything starts.
#include <gtest/gtest.h>

#include <cstdlib>
#include <initializer_list>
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

// each of `bad` given to `flag`, and `bad_env` in its variable `env`: exit 2 and "FLAG must be a
// number in [0..." (not "unknown option": the flag exists and says its range), the variable named
void expect_refused_with_its_range(const char* flag, const char* env, std::initializer_list<const char*> bad,
                                   const char* bad_env) {
  for (const char* v : bad) {
    const Result r = run(cmd_serve, {flag, v, "--port", "0"});
    EXPECT_EQ(r.code, 2) << flag << " " << v;
    EXPECT_NE(r.err.find(std::string(flag) + " must be a number in [0"), std::string::npos) << v << ": " << r.err;
  }
  ::setenv(env, bad_env, 1);
  const Result r = run(cmd_serve, {"--port", "0"});
  ::unsetenv(env);
  EXPECT_EQ(r.code, 2) << env;
  EXPECT_NE(r.err.find(std::string(env) + ": " + flag + " must be a number"), std::string::npos) << r.err;
}

TEST(CliServe, ATimerGridOutsideZeroToTenMillisecondsIsRefusedNamingTheFlag) {
  expect_refused_with_its_range("--timer-grid", "ROVLAB_TIMER_GRID", {"0.02", "-0.001", "1", "abc", ""}, "0.5");
}

TEST(CliServe, APhaseSlotOutsideZeroToATenthOfASecondIsRefusedNamingTheFlag) {
  expect_refused_with_its_range("--phase-slot", "ROVLAB_PHASE_SLOT", {"0.2", "-0.001", "abc", ""}, "1");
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

// What the tests of the `rovlab` subcommands share (cli_simulate_test.cpp, cli_identify_test.cpp):
// a command run in process with its exit code and what it printed, a file in a temporary folder of
// this test process, and a file's text.
#pragma once

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "rovlab/cli/commands.hpp"

namespace rovlab::cli::test {

struct Result {
  int code;
  std::string out, err;
};

// cmd(args, out, err): cmd_simulate, cmd_identify, ...
template <class F>
Result run(F cmd, const Args& args) {
  std::ostringstream out, err;
  const int code = cmd(args, out, err);
  return {code, out.str(), err.str()};
}

// `name` in a folder of this process under the system temp folder (made if need be)
inline std::filesystem::path temp_path(const std::string& name) {
  auto dir = std::filesystem::temp_directory_path() / ("rovlab_cli_test_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  return dir / name;
}

inline std::string slurp(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

}  // namespace rovlab::cli::test

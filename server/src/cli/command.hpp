// What the commands simulate, identify and reproduce share: a number on their command line, and
// how an error of their input becomes a message and an exit code (internal to rovlab_cli).
#pragma once

#include <ostream>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <vector>

namespace rovlab::cli {

// a bad command-line value: exit 2, the message names the flag
struct BadArgument : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// the value after the flag args[i] (i then points at it), or BadArgument "FLAG needs a value"
const std::string& next_value(const std::vector<std::string>& args, std::size_t& i);

// Walks a command's arguments in order: on(arg, value) for each, where value() takes the
// argument after it (BadArgument "FLAG needs a value" when there is none). --help or -h prints
// help to out and ends the walk; so does an on() that returns false (an argument that ends the
// command, as simulate --list does). Returns false when the walk was ended so: exit 0.
template <class On>
bool walk_options(const std::vector<std::string>& args, std::ostream& out, const char* help, On&& on) {
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    if (a == "--help" || a == "-h") {
      out << help;
      return false;
    }
    auto value = [&]() -> const std::string& { return next_value(args, i); };
    if constexpr (std::is_same_v<decltype(on(a, value)), bool>) {
      if (!on(a, value)) return false;
    } else {
      on(a, value);
    }
  }
  return true;
}

// v as a finite number, or BadArgument "FLAG: 'v' is not a number"
double parse_number(const std::string& flag, const std::string& v);

// the whole file at path, or BadArgument "cannot read 'path'"
std::string read_file(const std::string& path);

// Called from within a command's `catch (...)`: the error of its input printed to err as
// "rovlab NAME: message" and the exit code returned: 2 for bad input (BadArgument, IdentError,
// DocumentError, ModelError), 1 for a model that could not be simulated (SimulationError). Any
// other exception is rethrown (main() reports it, exit 1).
int command_error(const char* name, std::ostream& err);

}  // namespace rovlab::cli

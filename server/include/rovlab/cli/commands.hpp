// The subcommands of the rovlab executable. Each returns the process exit code: 0 success,
// 1 failure while running, 2 bad usage or bad input (a message on stderr names what is wrong).
#pragma once

#include <iosfwd>
#include <string>
#include <vector>

namespace rovlab::cli {

using Args = std::vector<std::string>;  // the arguments after the subcommand name

int cmd_simulate(const Args& args, std::ostream& out, std::ostream& err);
int cmd_identify(const Args& args, std::ostream& out, std::ostream& err);
int cmd_reproduce(const Args& args, std::ostream& out, std::ostream& err);
int cmd_serve(const Args& args, std::ostream& out, std::ostream& err);
int cmd_worker(const Args& args, std::ostream& out, std::ostream& err);

}  // namespace rovlab::cli

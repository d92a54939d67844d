// rovlab: the command-line entry point. Dispatches to the subcommands of commands.hpp.
#include <cstring>
#if defined(__GLIBC__)
#include <malloc.h>
#endif
#include <iostream>

#include "rovlab/cli/commands.hpp"

namespace {

constexpr const char* kUsage =
    "usage: rovlab <command> [options]\n"
    "\n"
    "commands:\n"
    "  simulate [SCENARIO.json|PRESET] [--out run.csv|run.json]   run a scenario with the model operator\n"
    "  identify RUN.(csv|json) [options]                          identify the operator's PID from a run\n"
    "  reproduce [--out DIR]                                      the paper's case study end to end\n"
    "  serve [options]                                            the HTTP/WebSocket server\n"
    "  worker --database TARGET [options]                         a job worker process (no HTTP)\n"
    "\n"
    "`rovlab <command> --help` explains every option of a command.\n";

// glibc's allocator returns the top of a heap to the kernel as soon as it is free and grows it
// again page by page: a batch run's record and its sample blob (hundreds of KB, allocated and
// freed once a run) then cost a trim, fresh zeroed pages and their faults every run. Padding each
// heap growth by 16 MB (kept when trimming) stops that churn: a one-worker batch of 100 s runs
// needed about half the CPU (docs/PERFORMANCE.md, "batch runs"), the peak RSS the same
void tune_allocator() {
#if defined(__GLIBC__)
  mallopt(M_TOP_PAD, 16 << 20);
#endif
}

}  // namespace

int main(int argc, char** argv) {
  tune_allocator();
  if (argc < 2 || !std::strcmp(argv[1], "--help") || !std::strcmp(argv[1], "-h") ||
      !std::strcmp(argv[1], "help")) {
    std::cout << kUsage;
    return argc < 2 ? 2 : 0;
  }
  const std::string command = argv[1];
  const rovlab::cli::Args args(argv + 2, argv + argc);
  try {
    if (command == "simulate") return rovlab::cli::cmd_simulate(args, std::cout, std::cerr);
    if (command == "identify") return rovlab::cli::cmd_identify(args, std::cout, std::cerr);
    if (command == "reproduce") return rovlab::cli::cmd_reproduce(args, std::cout, std::cerr);
    if (command == "serve") return rovlab::cli::cmd_serve(args, std::cout, std::cerr);
    if (command == "worker") return rovlab::cli::cmd_worker(args, std::cout, std::cerr);
  } catch (const std::exception& e) {
    std::cerr << "rovlab " << command << ": " << e.what() << "\n";
    return 1;
  }
  std::cerr << "rovlab: unknown command '" << command << "'\n\n" << kUsage;
  return 2;
}

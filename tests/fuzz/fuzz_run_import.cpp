// libFuzzer target: the run importer of `rovlab identify` (server/src/io/run_io.cpp), CSV and JSON.
#include <cstddef>
#include <cstdint>
#include <string>

#include "rovlab/io/run_io.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const rovlab::io::RunData run = rovlab::io::run_from_text(text);
    // an accepted run writes back to both forms
    (void)rovlab::io::run_to_csv(run);
    (void)rovlab::io::run_to_json(run);
  } catch (const rovlab::io::DocumentError&) {
  }
  return 0;
}

// libFuzzer target: HTTP request-target parsing (path and query-string decoding) of the router.
// Any input must parse or raise HttpError (a 400 for the client); nothing else.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "rovlab/net/errors.hpp"
#include "rovlab/net/router.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view target(reinterpret_cast<const char*>(data), size);
  try {
    const rovlab::net::Target t = rovlab::net::parse_target(target);
    // decoding never lengthens: every decoded part fits in the input
    if (t.path.size() > size) __builtin_trap();
    for (const auto& [k, v] : t.query)
      if (k.size() + v.size() > size) __builtin_trap();
  } catch (const rovlab::net::HttpError&) {
  }
  return 0;
}

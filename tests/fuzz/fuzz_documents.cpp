// libFuzzer target: scenario and vehicle document validation (server/src/io/documents.cpp).
// Any input must end in a Scenario or an io::DocumentError; anything else (a crash, another exception,
// a sanitizer report, a hang) is a finding.
#include <cstddef>
#include <cstdint>
#include <string>

#include "rovlab/io/documents.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const nlohmann::json doc = rovlab::io::parse_json_text(text);
    try {
      const rovlab::Scenario s = rovlab::io::parse_scenario(doc);
      // a valid scenario must also serialise and parse again
      (void)rovlab::io::parse_scenario(rovlab::io::scenario_to_json(s));
    } catch (const rovlab::io::DocumentError&) {
    }
    try {
      const rovlab::VehicleParams p = rovlab::io::parse_vehicle(doc);
      (void)rovlab::io::vehicle_to_json(p);
    } catch (const rovlab::io::DocumentError&) {
    }
  } catch (const rovlab::io::DocumentError&) {
  }
  return 0;
}

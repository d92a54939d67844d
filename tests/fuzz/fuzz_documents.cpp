// libFuzzer target: scenario and vehicle document validation (server/src/io/documents.cpp).
// Any input must end in a Scenario or a DocumentError; anything else (a crash, another exception,
// a sanitizer report, a hang) is a finding.
#include <cstddef>
#include <cstdint>
#include <string>

#include "rovlab/io/documents.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const nlohmann::json doc = rovlab::parse_json_text(text);
    try {
      const rovlab::Scenario s = rovlab::parse_scenario(doc);
      // a valid scenario must also serialise and parse again
      (void)rovlab::parse_scenario(rovlab::scenario_to_json(s));
    } catch (const rovlab::DocumentError&) {
    }
    try {
      const rovlab::VehicleParams p = rovlab::parse_vehicle(doc);
      (void)rovlab::vehicle_to_json(p);
    } catch (const rovlab::DocumentError&) {
    }
  } catch (const rovlab::DocumentError&) {
  }
  return 0;
}

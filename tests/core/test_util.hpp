// Helpers shared by the core tests: the default vehicle and scenarios from the built-in presets.
#pragma once

#include <memory>

#include "rovlab/core/simulation.hpp"
#include "rovlab/server/documents.hpp"

namespace rovlab::test {

inline std::shared_ptr<const VehicleModel> default_vehicle() { return Catalog::builtin().vehicle("bluerov2_heavy"); }

inline VehicleParams default_params() { return default_vehicle()->params(); }

inline Scenario preset(const std::string& name) {
  return parse_scenario(Catalog::builtin().scenario_document(name));
}

// a preset document with fields replaced (JSON merge patch)
inline Scenario preset_patched(const std::string& name, const nlohmann::json& patch) {
  nlohmann::json doc = Catalog::builtin().scenario_document(name);
  doc.merge_patch(patch);
  return parse_scenario(doc);
}

// kinetic energy 1/2 nu^T M nu [J]
inline double kinetic_energy(const VehicleModel& m, const Vec6& nu) { return 0.5 * nu.dot(m.M() * nu); }

}  // namespace rovlab::test

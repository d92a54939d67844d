// Helpers shared by the core tests: the default vehicle and scenarios from the built-in presets.
#pragma once

#include <memory>

#include "rovlab/core/simulation.hpp"
#include "rovlab/io/documents.hpp"

namespace rovlab::test {

inline std::shared_ptr<const VehicleModel> default_vehicle() { return io::Catalog::builtin().vehicle("bluerov2_heavy"); }

inline VehicleParams default_params() { return default_vehicle()->params(); }

inline Scenario preset(const std::string& name) {
  return io::parse_scenario(io::Catalog::builtin().scenario_document(name));
}

// a preset document with fields replaced (JSON merge patch)
inline Scenario preset_patched(const std::string& name, const nlohmann::json& patch) {
  nlohmann::json doc = io::Catalog::builtin().scenario_document(name);
  doc.merge_patch(patch);
  return io::parse_scenario(doc);
}

// one classical RK4 step of the plant (1)-(2) alone, tau and the current held over dt
inline void rk4_step(const VehicleModel& m, Vec6& eta, Vec6& nu, const Vec6& tau, const Vec3& v_c, double dt) {
  Vec6 a1, b1, a2, b2, a3, b3, a4, b4;
  m.derivative(eta, nu, tau, v_c, a1, b1);
  m.derivative(eta + 0.5 * dt * a1, nu + 0.5 * dt * b1, tau, v_c, a2, b2);
  m.derivative(eta + 0.5 * dt * a2, nu + 0.5 * dt * b2, tau, v_c, a3, b3);
  m.derivative(eta + dt * a3, nu + dt * b3, tau, v_c, a4, b4);
  eta += dt / 6 * (a1 + 2 * a2 + 2 * a3 + a4);
  nu += dt / 6 * (b1 + 2 * b2 + 2 * b3 + b4);
}

// kinetic energy 1/2 nu^T M nu [J]
inline double kinetic_energy(const VehicleModel& m, const Vec6& nu) { return 0.5 * nu.dot(m.M() * nu); }

}  // namespace rovlab::test

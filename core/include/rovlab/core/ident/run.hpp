// A recorded run as identification reads it (§3): uniformly sampled ticks of a Simulation (or of a
// person's session), what is known about how it was made (camera, T_d, Gamma, the inner loop's
// K_p), and the intended path eta_h,r the operator was judged against. prepare_run() checks the
// record and says exactly what is wrong with it.
#pragma once

#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "rovlab/core/mission.hpp"
#include "rovlab/core/operator.hpp"
#include "rovlab/core/simulation.hpp"

namespace rovlab::ident {

// Bad input to identification: what kind of problem and a message that names it.
class IdentError : public std::runtime_error {
 public:
  enum class Kind {
    kTooShort,        // fewer samples than the window or the method needs
    kMissingMode,     // a requested mode has no signal (not teleoperated, constant)
    kGap,             // samples missing: a time step of two or more periods
    kNotFinite,       // NaN or infinity in a recorded value
    kNonUniformTime,  // time steps that are not the control period (or go backwards)
    kWindow,          // the identification window lies (partly) outside the run
    kBand,            // the frequency band lies outside what the data resolve
    kNoScenario,      // the nonlinear plant needs the scenario that ran
    kBadOption,       // an option out of its range
  };
  IdentError(Kind kind, const std::string& message) : std::runtime_error(message), kind_(kind) {}
  Kind kind() const { return kind_; }

 private:
  Kind kind_;
};

// how the run was made, as far as identification needs it
struct RunSetup {
  Camera camera = Camera::kInboard;
  double video_delay = 0.5;                   // T_d [s]
  Vec3 gamma = Vec3(0.033, 0.033, 0.75);      // joystick gain [(m/s)/deg, (m/s)/deg, (deg/s)/deg]
  double delta_max = 30.0;                    // joystick travel [deg]
  Vec3 K_p = Vec3::Ones();                    // inner-loop K_p on x, y, psi (Table 1) [1/s]
  double max_lead = 1.0;                      // the references' anti-windup (ControllerParams) [m]
  double max_lead_psi = 30 * kDeg;            // [rad]
  std::shared_ptr<const IntendedPath> path;   // eta_h,r; null: rebuilt from the recorded eta_hr
  std::shared_ptr<const Scenario> scenario;   // the scenario that ran (the nonlinear plant needs it)
};

// the setup of a run of scenario s (camera, T_d, Gamma, delta_max, K_p, path, the scenario itself)
RunSetup setup_from_scenario(std::shared_ptr<const Scenario> s);

struct PreparedRun {
  RunSetup setup;
  double h = 0.1;                              // control period: the sample spacing [s]
  std::vector<Sample> samples;                 // sample n at t0 + n h; psi unwrapped (continuous)
  std::shared_ptr<const IntendedPath> path;    // eta_h,r (from the setup, or rebuilt)
  bool path_rebuilt = false;                   // path came from the recorded eta_hr samples

  int size() const { return int(samples.size()); }
  double t0() const { return samples.front().t; }
  double duration() const { return h * double(samples.size() - 1); }  // [s]
  // x, y [m], psi [rad] of sample n
  Vec3 pose(int n) const;
};

// Checks the record (at least two samples; finite t, eta, nu, eta_hr, delta, command; time steps
// equal to h with no gaps and never backwards; psi continuous up to wraps, which it unwraps) and
// the setup (finite, positive gains and delays). Throws IdentError naming the sample, its time and
// the field. When setup.path is null the intended path is rebuilt from eta_hr.
PreparedRun prepare_run(std::vector<Sample> samples, RunSetup setup);

// The intended path rebuilt from the recorded eta_hr: poses at the sample times (held before the
// first), rates by central differences, psi unwrapped.
IntendedPath path_from_samples(const std::vector<Sample>& samples, double h);

// Gamma from the record: the least-squares ratio command/delta per mode (psi command in rad/s,
// Gamma in (deg/s)/deg); a mode whose deflection is always zero keeps `fallback`.
Vec3 gamma_from_samples(const std::vector<Sample>& samples, const Vec3& fallback);

}  // namespace rovlab::ident

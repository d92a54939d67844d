// The closed loop that identification fits (§2.5, Fig. 2): the PID-like model operator driving a
// plant along the run's intended path. Two plants:
//  - LinearLoop: the controlled-ROV model (15)-(18) in its teleoperated modes, eta~ contracting as
//    (1 - h K_p) per tick (ControlledRovModel::path_step), references integrated from Gamma delta as
//    Simulation does; about a microsecond per tick. Optionally with the low-pass filter after the
//    references and the compensating time lead of §3.1.
//  - NonlinearLoop: the full nested loop, a Simulation of the run's scenario with a ModelOperator
//    and the run's recorded current and cable tug replayed, so it differs from the run only by the
//    operator.
// Both perceive exactly as ModelOperator does (perceived_error, feedforward_deflection) with
// fractional delays interpolated in a StateHistory, so a 0.1 s sample period does not quantise
// the delay. LinearLoop is a constant model with a mutable LoopData (one per concurrent caller);
// NonlinearLoop keeps one Simulation that it resets for every call, so it serves one caller.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <vector>

#include "rovlab/core/error_model.hpp"
#include "rovlab/core/ident/run.hpp"
#include "rovlab/core/operator.hpp"

namespace rovlab::ident {

// the PID-like operator being identified (diagonal on x, y, psi)
struct PidParams {
  Vec3 K_P = Vec3::Zero();  // [deg/m, deg/m, deg/deg]
  Vec3 K_I = Vec3::Zero();  // [deg/(m s), deg/(m s), deg/(deg s)]
  Vec3 K_D = Vec3::Zero();  // [deg s/m, deg s/m, deg s/deg]
  double T_dh = 0.2;        // reaction delay: the pose is seen T = T_d + T_dh late [s]
  double T_hat = 0.7;       // the operator's prediction T^ = T^_d + T^_dh [s]
  bool feedforward = true;  // the intended-rate deflection delta_ff is added
  double feedforward_gain = 1.0;  // its share g (ModelOperatorParams::feedforward_gain), known, not fitted
  // the neuromuscular lag between the PID output and the stick (issue 12; the paper has none):
  // 0: none (the paper's PID), 1: first order 1/(T_n s + 1), 2: second order
  // omega_nm^2 / (s^2 + 2 zeta_nm omega_nm s + omega_nm^2); one lag shared by the three axes
  int lag = 0;
  double T_n = 0.1;         // first-order time constant [s]
  double omega_nm = 10.0;   // second-order natural frequency [rad/s]
  double zeta_nm = 0.7;     // second-order damping ratio [1]
};

// The neuromuscular lag of p applied to the PID output u, one control period h per call, exact
// for the first order (zero-order hold: y += (1 - e^(-h/T_n)) (u - y)) and by ten semi-implicit
// Euler substeps for the second (omega_nm h / 10 <= 0.4 at the bound 40 rad/s). The state starts
// at rest on the first input (no transient at t = 0).
class NeuromuscularLag {
 public:
  NeuromuscularLag(const PidParams& p, double h);
  Vec3 step(const Vec3& u);  // the stick deflection [deg] for the PID output u [deg]

 private:
  int order_;
  double h_, a1_, omega_, zeta_;
  // second order: the tick's ten semi-implicit Euler substeps at a constant u composed into one
  // linear map, [v; y] <- F [v; y] + G u (the same recurrence, one product instead of ten)
  double F_[2][2] = {{1, 0}, {0, 1}}, G_[2] = {0, 0};
  bool started_ = false;
  Vec3 y_ = Vec3::Zero(), v_ = Vec3::Zero();
};

// the operator of a scenario as PidParams
PidParams pid_from_operator(const ModelOperatorParams& op, double video_delay);
// PidParams into a ModelOperatorParams (the rest kept; remnant off; T^ split as T^_d = T_d)
ModelOperatorParams operator_from_pid(const PidParams& p, ModelOperatorParams base, double video_delay);

// the low-pass filter after the references (§3.1) and its compensating time lead
struct ReferenceFilter {
  double cutoff_hz = 0.0;  // first-order cut-off [Hz]; 0: no filter
  double time_lead = -1.0; // lead of the references' feed-forward part (the intended rate) [s];
                           // < 0: 1/(2 pi f_c), the filter's low-frequency group delay
  double lead() const;     // the lead in use [s]
};

// what a closed-loop simulation produces, and its scratch (reused: no allocation once sized)
struct LoopData {
  std::vector<Vec3> pose;   // x, y [m], psi [rad] per tick, sample-aligned with the run
  std::vector<Vec3> delta;  // joystick deflection [deg] per tick
  StateHistory history{0.1, 2};
  std::size_t history_capacity = 0;  // capacity history was built with
  // LinearLoop: per tick, the intended point eta_h,r(t_n - T^) and delta_ff(t_n - T^ + lead),
  // which depend on the prediction T^ being tried, not on the gains; kept for the loop (whose
  // run and lead are its own) and T^ they were computed with, so a fit whose delays are fixed
  // reads the path once
  std::vector<PathPoint> intended;
  std::vector<Vec3> feedforward;
  std::uint64_t path_for = 0;  // LinearLoop's id; 0: none
  double path_T_hat = 0;
};

// the bit of mode i (0: x, 1: y, 2: psi) in a mode mask
inline constexpr unsigned mode_bit(int i) { return 1u << i; }
inline constexpr unsigned kAllModes = 0b111;

class LinearLoop {
 public:
  LinearLoop(const PreparedRun& run, ReferenceFilter filter = {});
  // Simulates the run's first `ticks` samples (all: < 0); d holds the run's length, the rest
  // untouched. Modes in `simulated` are the model's; the others follow the recording (their pose,
  // rate, command and reference), which decouples a per-mode fit.
  void simulate(const PidParams& p, LoopData& d, unsigned simulated = kAllModes, int ticks = -1) const;
  const PreparedRun& run() const { return run_; }

 private:
  const PreparedRun& run_;
  ReferenceFilter filter_;
  ControlledRovModel plant_;
  std::vector<Vec6> rec_eta_dot_;  // recorded earth-frame rates J(eta) nu
  std::uint64_t id_;               // this loop, for LoopData's per-tick path (never reused)
};

class NonlinearLoop {
 public:
  // throws IdentError(kNoScenario) when the run carries no scenario
  explicit NonlinearLoop(const PreparedRun& run);
  // the Simulation of the run's first `ticks` samples (all: < 0) with the model operator p; the
  // pose past them holds the last one. Throws SimulationError if the simulation diverges.
  // One Simulation, built on the first call and reset (Simulation::reset) on the next ones, serves
  // every call: no allocation per evaluation, and one caller at a time.
  void simulate(const PidParams& p, LoopData& d, int ticks = -1);

 private:
  const PreparedRun& run_;
  Scenario scenario_;
  std::vector<DisturbanceSample> disturbances_;
  std::optional<ModelOperator> op_;
  std::unique_ptr<Simulation> sim_;
};

}  // namespace rovlab::ident

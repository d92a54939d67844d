// The nested-loop simulation (Figs. 1-2): operator -> joystick -> references -> inner digital
// controller (10) -> allocation (3) -> truth plant (1)-(2), integrated with RK4 at sub-steps of h.
// One Simulation per session; the VehicleModel and IntendedPath it reads are shared and const.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "rovlab/core/controller.hpp"
#include "rovlab/core/disturbance.hpp"
#include "rovlab/core/mission.hpp"
#include "rovlab/core/operator.hpp"
#include "rovlab/core/vehicle.hpp"

namespace rovlab {

enum class MissionKind { kMarks, kRandom, kOpenLoop, kMultisine };

struct Scenario {
  std::string name;
  std::string description;
  std::shared_ptr<const VehicleModel> vehicle;  // shared, immutable
  ControllerParams controller;                  // K_p, K_v, h (Table 1)
  int substeps = 4;                             // RK4 sub-steps per control period
  Camera camera = Camera::kInboard;
  double video_delay = 0.5;                     // T_d [s]
  MissionKind mission = MissionKind::kMarks;
  std::shared_ptr<const IntendedPath> path;     // eta_h,r (marks, random and multisine missions)
  MarksMissionParams marks_mission;             // what the marks path was built from
  RandomPathParams random_mission;              // what the random path was built from
  MultisineParams multisine_mission;            // what the multisine forcing was designed from
  // the multisine mission's forcing (design_multisine(multisine_mission)): its target is `path`,
  // its disturbance is added to the tick's tau_c
  std::shared_ptr<const MultisineForcing> multisine;
  std::vector<Mark> marks;                      // the marks shown and counted (marks mission)
  double reach_radius = 0.5;                    // [m]
  std::vector<OpenLoopStep> open_loop;          // schedule (open-loop mission)
  bool open_loop_through_thrusters = false;     // allocate and saturate the open-loop tau
  DisturbanceParams disturbances;
  ModelOperatorParams model_operator;           // used when the run is driven by the model
  double duration = 300.0;                      // [s]
  std::optional<Vec6> eta0;                     // initial pose (default: start of the path, depth)
  Vec6 nu0 = Vec6::Zero();                      // initial body velocity
};

// the longest run, in control periods: bounds the memory a run's record takes (about 60 MB)
inline constexpr double kMaxTicks = 100000;

// throws ModelError naming the field (controller gains, delays, duration, substeps, ...)
void validate_scenario(const Scenario& s);

// one recorded control tick
struct Sample {
  double t = 0;                   // [s]
  Vec6 eta = Vec6::Zero();        // pose, NED [m, rad]
  Vec6 nu = Vec6::Zero();         // body velocity [m/s, rad/s]
  Vec6 eta_r = Vec6::Zero();      // inner-loop position reference [m, rad]
  Vec6 nu_r = Vec6::Zero();       // inner-loop velocity reference, body [m/s, rad/s]
  Vec3 eta_hr = Vec3::Zero();     // intended path x, y, psi [m, m, rad]
  Vec3 delta = Vec3::Zero();      // joystick deflection [deg]
  Vec3 command = Vec3::Zero();    // commanded rates Gamma delta [m/s, m/s, rad/s]
  Vec6 tau = Vec6::Zero();        // generalized force asked [N, N m]
  Vec6 tau_applied = Vec6::Zero();  // force the thrusters gave [N, N m]
  std::array<double, Allocation::kMaxThrusters> f{};  // thruster forces [N]
  unsigned saturated = 0;         // bit i: thruster i saturated
  Vec3 v_c = Vec3::Zero();        // sea current, NED [m/s]
  Vec6 tau_c = Vec6::Zero();      // cable tug plus a multisine mission's disturbance forcing, body [N, N m]
  int marks_reached = 0;          // marks reached so far
};

// a plant sub-step state, for frames at display rate
struct SubState {
  double t = 0;
  Vec6 eta = Vec6::Zero();
};

struct Summary {
  double duration = 0;            // simulated time [s]
  std::int64_t ticks = 0;
  int marks_total = 0;
  int marks_reached = 0;
  Vec3 mse = Vec3::Zero();        // tracking MSE against eta_h,r: x [m^2], y [m^2], psi [deg^2]
  double saturation_time = 0;     // time with at least one thruster saturated [s]
  std::vector<double> thruster_saturation_time;  // per thruster [s]
  std::int64_t clamped_sqrt = 0;  // ticks where the printed correction's sqrt was clamped
  bool failed = false;
  std::string error;              // the numerical failure, if any
};

class Simulation {
 public:
  // op may be null for an open-loop mission; the scenario is validated; pre-allocates the record
  Simulation(const Scenario& s, Operator* op);
  // replay recorded disturbances instead of generating them (identification). The recorded
  // tau_c already carries a multisine mission's disturbance forcing, so a replaying simulation
  // does not add it again.
  void replay_disturbances(std::vector<DisturbanceSample> recorded);
  // back to t = 0 as the constructor left it, driven by op from now on (null: open loop): the
  // initial state, the inner controller's observer, an empty record (its capacity kept) and the
  // summary's sums; replayed disturbances stay replayed, generated ones restart from the
  // scenario's seed. A reset simulation steps exactly as a new one of the same scenario would,
  // without its allocations (identification on the nested loop simulates one run many times).
  void reset(Operator* op);

  // advances one control period h; false once the scenario is over (or failed). Throws
  // SimulationError on a numerical failure (the record up to that tick stays readable).
  bool step();
  // runs to the end; returns the summary (a failure is reported in it, not thrown)
  Summary run();

  double time() const { return double(tick_) * s_.controller.h; }
  std::int64_t tick() const { return tick_; }
  std::int64_t total_ticks() const { return total_ticks_; }
  bool finished() const { return tick_ >= total_ticks_ || failed_; }
  const Scenario& scenario() const { return s_; }
  // the samples still held: record()[i] is tick record_offset() + i. A batch run holds them all
  // (offset 0); a live session lets the stored ones go (forget_record_before)
  const std::vector<Sample>& record() const { return record_; }
  // every tick records one sample, so the ticks forgotten are those not held
  std::int64_t record_offset() const { return tick_ - std::int64_t(record_.size()); }
  // drops the samples of the ticks before `tick` (already stored elsewhere) from the record, so
  // that a long live run holds only what it has not stored yet; its capacity is kept, and the
  // summary still covers the whole run
  void forget_record_before(std::int64_t tick);
  // the record's capacity becomes `samples` (at least the samples it holds; it still grows past
  // them if it must): a simulation that forgets what it stored needs room for a checkpoint or
  // two, not the whole run the constructor reserves
  void set_record_capacity(std::size_t samples);
  const std::vector<SubState>& last_substeps() const { return substeps_; }
  const Vec6& eta() const { return eta_; }
  const Vec6& nu() const { return nu_; }
  int marks_reached() const { return next_mark_; }
  // the run so far; O(number of thrusters): the sums are kept as the record grows
  Summary summary() const;
  // records a failure that happened outside step() (a session that ends with an error)
  void fail(const std::string& reason);

 private:
  // the stages of step(), in order (MuJoCo's mj_step shape: a short driver of named stages)
  void check_state(double t);                       // throws SimulationError on a singular or NaN state
  void open_loop_forces(Sample& smp) const;         // open loop: the schedule's forces
  Vec6 operate(Sample& smp);                        // operator -> joystick -> references; eta_r_dot
  void control(const Vec6& eta_r_dot, Sample& smp);  // inner controller (10) -> allocation (3)
  void judge(Sample& smp);                          // the intended path at t, the marks reached
  void integrate(const Vec6& tau_total, const Vec3& v_c, double t);  // truth plant, RK4 sub-steps
  void advance_reference(const Vec6& eta_r_dot);    // the reference generator, with anti-windup
  void plant_rk4(const Vec6& tau_total, const Vec3& v_c, double dt);
  Vec6 forcing_body(double t) const;                // the multisine disturbance in the body frame

  Scenario s_;
  Operator* op_;
  InnerController controller_;
  Disturbances disturbances_;
  bool replaying_ = false;  // disturbances replayed: the multisine forcing is in them already
  StateHistory history_;
  std::int64_t tick_ = 0, total_ticks_ = 0;
  Vec6 eta_, nu_;
  Vec6 eta_r_, eta_r_hold_;  // inner-loop reference; the held modes (z, phi, theta)
  int next_mark_ = 0;
  bool failed_ = false;
  std::string error_;
  std::vector<Sample> record_;
  std::vector<SubState> substeps_;
  // the summary's sums over record_, kept as each sample is recorded, so summary() is O(1) in
  // the run's length (a live session asks for it at every checkpoint)
  Vec3 sum_sq_error_ = Vec3::Zero();    // sum of (x - x_hr)^2, (y - y_hr)^2, (psi - psi_hr)^2 [m^2, m^2, deg^2]
  double saturated_time_ = 0;           // [s]
  std::vector<double> thruster_saturated_time_;  // per thruster [s]
};

}  // namespace rovlab

// A scripted synthetic person for validating the identification (issue 12, item 7): an
// independent implementation of a PID-like human that sees only what `frame` messages carry (the
// delayed pose and the target or the marks), with a pure reaction delay, a neuromuscular lag of
// first or second order, a coloured remnant and a feed-forward share of the intended rate, and
// drives the real server through a WebSocket as a browser does (input at >= 30 Hz, frame_ack for
// every frame).
//
// The person's law at a control instant t (its own reading of Fig. 2, written from the paper, not
// from core/src/operator.cpp):
//   t_s    = t - tau - T_d                      the simulated time of the frame displayed tau ago
//   e      = r(t_s) - eta(t_s)                   in the camera frame: body axes of the seen heading
//                                                (inboard) or earth axes (external); x, y [m], psi [deg]
//   u      = g ff(t_s) + K_P e + K_I int e dt + K_D de/dt        [deg]
//   delta  = NM(u) + remnant, clamped to +/- delta_max          [deg], axes = delta / delta_max
// with ff = r_dot / Gamma the deflection of the seen target's rate, NM the neuromuscular lag
// (1 / (tau_nm s + 1), or omega_nm^2 / (s^2 + 2 zeta omega_nm s + omega_nm^2)), and the remnant a
// second-order coloured noise (two cascaded first-order filters of time constant T_r) whose
// standard deviation is a share rho of the running RMS of u.
//
// In the identification's units (core/IDENTIFICATION.md) this person is K_P, K_I, K_D per mode,
// T_dh = tau, T^ = T_d + tau (the target and the pose arrive in one frame, so the person compares
// them at one instant: its prediction is its delay), and g. The lag adds an effective delay of
// tau_nm (first order) or 2 zeta / omega_nm (second order) at low frequency, which a fit without a
// neuromuscular structure absorbs into T_dh.
#pragma once

#include <array>
#include <cstdint>
#include <deque>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace rovlab::synth {

enum class Heading { kTracked, kHeld };

struct PersonSpec {
  std::string name;
  std::string camera = "external";   // inboard | external
  std::string mission = "random";    // random | marks
  double duration = 120.0;           // run length [s]
  std::array<double, 3> K_P{1.3, 1.3, 1.0};   // [deg/m, deg/m, deg/deg]
  std::array<double, 3> K_I{0.01, 0.01, 0.01};  // [deg/(m s), deg/(m s), deg/(deg s)]
  std::array<double, 3> K_D{0.3, 0.3, -0.1};    // [deg s/m, deg s/m, deg s/deg]
  double tau = 0.25;                 // reaction delay [s]
  int nm_order = 1;                  // 0 none, 1 first order, 2 second order
  double tau_nm = 0.1;               // first-order lag time constant [s]
  double omega_nm = 10.0;            // second-order natural frequency [rad/s]
  double zeta_nm = 0.7;              // second-order damping [-]
  double remnant_share = 0.1;        // remnant std / RMS of the noise-free deflection [-]
  double remnant_tc = 0.8;           // time constant of each remnant filter [s]
  double g = 0.9;                    // feed-forward share of the seen target's rate [-]
  Heading heading = Heading::kTracked;
  std::uint64_t seed = 1;            // remnant seed
  std::uint64_t path_seed = 3;       // random path seed
  // deliberately unidentifiable variants
  bool sway_unused = false;          // never deflects the sway axis (and the path has no y motion)
  double gain_scale = 1.0;           // multiplies the PID (e.g. 25: clamped almost all the time)
  std::string expect = "identifiable";  // identifiable | unexcited | clamped | too_short

  // the identification's total delay T = T_d + T_dh for this person (pure, and with the lag's
  // low-frequency equivalent) [s]
  double total_delay(double T_d) const { return T_d + tau; }
  double effective_delay(double T_d) const {
    return T_d + tau + (nm_order == 1 ? tau_nm : nm_order == 2 ? 2 * zeta_nm / omega_nm : 0.0);
  }
};

// what one displayed frame shows, as the person reads it
struct Seen {
  double t_sim = 0;                // simulated time of the frame [s]
  double x = 0, y = 0, psi = 0;    // pose [m, m, deg] (psi unwrapped by the person)
  bool has_ref = false;            // a reference is visible
  double rx = 0, ry = 0, rpsi = 0; // reference point and heading [m, m, deg]
  bool has_ref_psi = false;        // the reference carries a heading
  bool has_rate = false;           // the frame carries the reference's rate (`target`)
  double rvx = 0, rvy = 0, rr = 0; // its rate [m/s, m/s, deg/s]
};

// The person's mind: fed every frame as it is displayed, asked for the deflection at control
// instants in increasing order.
class PersonModel {
 public:
  PersonModel(const PersonSpec& spec, double video_delay, std::array<double, 3> gamma, double delta_max,
              double h, double psi0_deg);
  // a frame displayed now; returns false if the message is not a frame the person can read
  void see(const nlohmann::json& frame);
  // the deflection [deg] at simulated time t (t increasing); advances the person's state to t
  std::array<double, 3> deflection(double t);
  bool ready(double t) const;  // a frame from t - tau - T_d or later has been seen

  // what the person did, for the report
  double remnant_rms_share() const;    // achieved RMS(remnant) / RMS(u)
  double clamped_share() const;        // share of control instants at the joystick's limit
  bool used_target_field() const { return used_target_; }
  bool reference_visible() const { return ref_visible_; }
  bool heading_visible() const { return heading_visible_; }

 private:
  Seen at(double t_s) const;  // the displayed frames interpolated at simulated time t_s
  Seen reference_of(const nlohmann::json& frame, Seen s);

  PersonSpec p_;
  double T_d_, delta_max_, h_;
  std::array<double, 3> gamma_;
  double psi0_;
  std::deque<Seen> frames_;
  double last_t_ = -1;
  std::array<double, 3> integral_{}, nm_y_{}, nm_v_{}, rem1_{}, rem2_{};
  double u_ms_ = 1.0;  // running mean square of u [deg^2]
  double sum_u2_ = 0, sum_r2_ = 0;
  long steps_ = 0, clamped_ = 0;
  std::mt19937_64 rng_;
  std::normal_distribution<double> normal_{0.0, 1.0};
  bool used_target_ = false, ref_visible_ = false, heading_visible_ = false;
  double last_psi_ = 0;
  bool have_psi_ = false;
};

// one person's run against the server at `port`: the session, its run id and what the person did
struct RunOutcome {
  std::string run_id;
  std::string end_status;
  std::string error;        // set when the run could not be driven
  double wall_s = 0;        // wall time from start to end [s]
  double t_sim = 0;         // simulated time reached [s]
  long inputs_sent = 0, frames_seen = 0;
  double remnant_share = 0, clamped_share = 0;
  bool used_target = false, reference_visible = false, heading_visible = false;
  double video_delay = 0.5;
};

// builds the person's scenario from the presets (GET /api/scenarios/paper_<mission>_<camera>)
nlohmann::json person_scenario(unsigned short port, const PersonSpec& p);

// drives one person through a live session (POST /api/sessions with "time_scale" and the admin key)
RunOutcome run_person(unsigned short port, const std::string& admin_key, const PersonSpec& p, double time_scale);

// the family: n identifiable people drawn from seed, then the deliberately unidentifiable ones
std::vector<PersonSpec> person_family(int n, std::uint64_t seed, double duration, bool unidentifiable);

}  // namespace rovlab::synth

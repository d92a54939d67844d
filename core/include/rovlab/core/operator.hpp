// The outer loop: the operator (Fig. 2, §2.5). A person (ExternalOperator, fed joystick samples by
// the server) and the PID-like model operator are interchangeable behind Operator.
//
// Reading of Fig. 3 used here: with T = T_d + T_dh (video and reaction delay) and
// T^ = T^_d + T^_dh (the operator's estimates), the operator compares the intended mark delayed by
// T^ with the pose seen on the delayed video,
//   e(t) = eta_h,r(t - T^) - eta(t - T)      (in the camera's frame: body axes of the seen pose for
//                                             the inboard camera, earth axes for the external one)
// and deflects the joystick by
//   delta = delta_ff + K_P e + K_I int(e) + K_D e_dot     [deg], clamped to +/- delta_max,
// where delta_ff = eta_h,r_dot(t - T^) / Gamma is the deflection that produces the intended cruise
// rate (the "h,r" velocity reference of §2) of the mark as the operator places it, delayed by T^:
// Table 1's K_P Gamma is only about 0.044 1/s for x, far too slow to follow a cruise by feedback
// alone. On a straight run the feed-forward holds the cruise and e stays null; when the intended
// rate changes (a turn, the random path) the vehicle lags by T^ and the PID corrects: that is
// what excites the loop and makes K_P, K_I, K_D identifiable. x and y errors are in metres, psi errors in degrees.
// The joystick commands the rate Gamma delta: body rates nu_r for the inboard camera, earth-frame
// rates eta_r_dot for the external one (see Simulation).
#pragma once

#include <cstdint>
#include <vector>

#include "rovlab/core/disturbance.hpp"
#include "rovlab/core/mission.hpp"
#include "rovlab/core/types.hpp"

namespace rovlab {

enum class Camera { kInboard, kExternal };

// Equally spaced history of the vehicle's pose and earth-frame rate, with linear interpolation
// between samples (fractional delays); a ring of fixed capacity, so pushing never allocates.
class StateHistory {
 public:
  StateHistory(double dt, std::size_t capacity);
  // sample n is at time n dt; pushes must come in order from n = 0
  void push(const Vec6& eta, const Vec6& eta_dot);
  // interpolated at time t; before 0 the first sample, after the last the last sample
  void at(double t, Vec6& eta, Vec6& eta_dot) const;
  std::int64_t size() const { return count_; }
  double dt() const { return dt_; }
  void clear() { count_ = 0; }

 private:
  double dt_;
  std::vector<Vec6> eta_, eta_dot_;
  std::int64_t count_ = 0;
};

// what the operator perceives at time t
struct PerceivedError {
  Vec3 e = Vec3::Zero();      // x, y [m], psi [deg] in the camera frame
  Vec3 e_dot = Vec3::Zero();  // its time derivative [m/s, m/s, deg/s]
};

// e(t) = eta_h,r(t - t_hat) - eta(t - t_seen), and its derivative, in the camera's frame
PerceivedError perceived_error(Camera camera, const IntendedPath& path, const StateHistory& history,
                               double t, double t_seen, double t_hat);

// the same with the intended point eta_h,r(t - t_hat) given, and the pose seen at t_seen_at =
// t - t_seen (a closed loop whose prediction is fixed reads the intended points once)
PerceivedError perceived_error(Camera camera, const PathPoint& intended, const StateHistory& history,
                               double t_seen_at);

// deflection [deg] that makes Gamma delta equal the intended rate at t in the camera frame
Vec3 feedforward_deflection(Camera camera, const IntendedPath& path, double t, const Vec3& gamma);
// the same for the intended point p = path.at(t)
Vec3 feedforward_deflection(Camera camera, const PathPoint& p, const Vec3& gamma);

// Gamma delta, with psi converted to rad/s: [m/s, m/s, rad/s]
Vec3 commanded_rates(const Vec3& delta_deg, const Vec3& gamma);

struct OperatorContext {
  double t = 0;                           // present time [s]
  std::int64_t tick = 0;                  // present control tick n
  Camera camera = Camera::kInboard;       // which view the operator sees
  double video_delay = 0.5;               // T_d of the session [s]
  const IntendedPath* path = nullptr;     // the intended path
  const StateHistory* history = nullptr;  // true pose history (the operator applies the delays)
};

class Operator {
 public:
  virtual ~Operator() = default;
  // joystick deflection [deg] on the surge, sway and yaw axes at the present tick
  virtual Vec3 deflection(const OperatorContext& ctx) = 0;
  virtual void reset() {}
};

struct ModelOperatorParams {
  Vec3 K_P = Vec3(1.3301, 1.3301, 1.0859);    // Table 1, external camera [deg/m, deg/m, deg/deg]
  Vec3 K_I = Vec3(0.0117, 0.0117, 0.0117);    // [deg/(m s), ..., deg/(deg s)]
  Vec3 K_D = Vec3(0.3535, 0.4512, -0.1836);   // [deg s/m, ..., deg s/deg]
  double T_dh = 0.2;      // reaction delay [s]
  double T_hat_d = 0.5;   // the operator's estimate of the video delay [s]
  double T_hat_dh = 0.2;  // the operator's estimate of the reaction delay [s]
  Vec3 gamma = Vec3(0.033, 0.033, 0.75);      // joystick gain [(m/s)/deg, (m/s)/deg, (deg/s)/deg]
  double delta_max = 30.0;  // joystick deflection limit [deg]
  bool feedforward = true;  // add the intended-rate deflection delta_ff
  // the share of the intended cruise the operator puts in by feed-forward; the rest is left to
  // the PID, which then carries a steady along-track lag of (1 - g) U / (Gamma K_P) [-]
  double feedforward_gain = 1.0;
  // remnant: a first-order Gauss-Markov noise added to the deflection (0: none)
  double remnant_std = 0.0;            // [deg]
  double remnant_time_constant = 0.5;  // [s]
  std::uint64_t remnant_seed = 7;
};

// the largest |K_P|, |K_I|, |K_D| of a model operator [deg per unit error (per s, times s)]
inline constexpr double kMaxOperatorGain = 100.0;
// throws ModelError naming a non-finite or negative delay, a delta_max <= 0, a negative K_P, a
// gain past kMaxOperatorGain, ...
void validate_operator(const ModelOperatorParams& p);

// The PID-like law of Fig. 2 for one tick, without remnant and before the joystick's clamp:
//   delta = K_P e + K_I integral + K_D e_dot + g delta_ff(t - T^ + ff_lead)
// The model operator and identification's closed loops all call this one function.
Vec3 operator_law(const ModelOperatorParams& p, Camera camera, const IntendedPath& path, double t,
                  const PerceivedError& pe, const Vec3& integral, double ff_lead = 0.0);
// the same with delta_ff(t - T^ + ff_lead) given (read only when p.feedforward)
Vec3 operator_law(const ModelOperatorParams& p, const PerceivedError& pe, const Vec3& integral,
                  const Vec3& feedforward);

class ModelOperator final : public Operator {
 public:
  ModelOperator(const ModelOperatorParams& p, double h);  // h: control period [s]
  Vec3 deflection(const OperatorContext& ctx) override;
  void reset() override;
  const ModelOperatorParams& params() const { return p_; }

 private:
  ModelOperatorParams p_;
  double h_;
  Vec3 integral_ = Vec3::Zero();
  Vec3 remnant_ = Vec3::Zero();
  Rng rng_;
};

// A person behind a joystick: the latest axes sample (each in [-1, 1]) is held between ticks and
// scaled by delta_max. Samples come from outside (the server); it is not thread-safe by itself.
class ExternalOperator final : public Operator {
 public:
  explicit ExternalOperator(double delta_max = 30.0) : delta_max_(delta_max) {}
  void set_axes(const Vec3& axes);  // surge, sway, yaw in [-1, 1]; clamped
  const Vec3& axes() const { return axes_; }
  Vec3 deflection(const OperatorContext& ctx) override;
  void reset() override { axes_.setZero(); }

 private:
  double delta_max_;
  Vec3 axes_ = Vec3::Zero();
};

}  // namespace rovlab

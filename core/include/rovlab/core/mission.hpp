// Missions: the intended path eta_h,r(t) the operator is asked to follow (§3), as a path of marks
// or as a smooth seeded random path band-limited below 0.3 Hz (§3.1); a periodic multisine
// forcing function (target and/or disturbance) for frequency-domain identification; and the
// open-loop schedule.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "rovlab/core/types.hpp"

namespace rovlab {

// intended pose and rate in the plane of the teleoperated modes
struct PathPoint {
  Vec3 pose = Vec3::Zero();  // x [m], y [m], psi [rad] (psi unwrapped: continuous)
  Vec3 rate = Vec3::Zero();  // x_dot [m/s], y_dot [m/s], psi_dot [rad/s] (earth frame)
};

// A time-parameterised intended path, sampled at dt and interpolated linearly between samples.
// Before t = 0 it holds the first sample; past its end, the last pose with zero rate.
class IntendedPath {
 public:
  IntendedPath() = default;
  IntendedPath(double dt, std::vector<PathPoint> samples, double depth);
  PathPoint at(double t) const;
  double duration() const;  // time of the last sample [s]
  double dt() const { return dt_; }
  double depth() const { return depth_; }  // z held by the autopilot [m]
  const std::vector<PathPoint>& samples() const { return samples_; }

 private:
  double dt_ = 0.01;
  double depth_ = 0.0;
  std::vector<PathPoint> samples_;
};

struct Mark {
  double x = 0, y = 0;  // NED position of the mark on the plane [m]
};

struct MarksMissionParams {
  std::vector<Mark> marks;     // visited in order; the vehicle starts at marks[0]
  double cruise_speed = 0.3;   // advance speed along the path [m/s]
  double turn_rate = 10 * kDeg;  // yaw rate while turning at a mark [rad/s]
  double reach_radius = 0.5;   // a mark counts as reached within this distance [m]
  double depth = 5.0;          // z held during the mission [m]
  double dt = 0.05;            // sampling of the intended path [s]
};

inline constexpr double kMaxCoordinate = 10000.0;  // |x|, |y| of a mark [m]
inline constexpr double kMaxPathTime = 86400.0;    // longest intended path [s]

// straight runs between marks; at a mark, advance and turn together until the heading points at
// the next mark, then a straight run again (§3). Throws ModelError when a mark cannot be reached
// (it lies inside the turning circle) or marks repeat.
IntendedPath build_marks_path(const MarksMissionParams& p);

struct RandomPathParams {
  double duration = 300.0;       // [s]
  double band_hz = 0.3;          // highest frequency in the path [Hz] (excludes it)
  double low_hz = 0.0;           // lowest frequency (0: the first grid step grid_hz) [Hz]
  double grid_hz = 1.0 / 400.0;  // step of the frequency grid k * grid_hz (fixed, not 1/duration) [Hz]
  int components = 12;           // sinusoids per mode, on the grid k * grid_hz (at most 64)
  Vec3 amplitude = Vec3(2.0, 2.0, 20 * kDeg);  // rms of each mode's excursion [m, m, rad]
  Vec3 drift = Vec3(0.1, 0.0, 0.0);            // constant rate added (a slow cruise) [m/s, m/s, rad/s]
  double depth = 5.0;            // [m]
  double dt = 0.05;              // [s]
  std::uint64_t seed = 1;
};

// at most 7200 s; a sum of sinusoids per mode with seeded random phases, amplitudes falling as 1/f
// so that every component moves the target at the same speed; every frequency is below band_hz
// and on the fixed grid k * grid_hz. The spectrum (frequencies and amplitudes) does not depend on
// the duration: the rms excursion is `amplitude` and the rms speed of mode m is
// amplitude_m * 2 pi sqrt(n) / sqrt(sum_k 1/f_k^2) (n components), whatever the duration
// (0.101 m/s, 1.01 deg/s for the paper presets: 2 m, 20 deg, 16 components below 0.3 Hz).
IntendedPath build_random_path(const RandomPathParams& p);

// the rms rate of each mode of a random path from its spectrum alone, drift excluded
// [m/s, m/s, rad/s]: the speed the target moves at, the same for every duration
Vec3 random_path_rms_rate(const RandomPathParams& p);

// ---- multisine forcing (manual-control research: a tracking loop excited by sums of sines) ----
//
// Every sine is at an integer multiple k of the base frequency 1/T_m, T_m one period of the
// measurement window, so each forcing signal is periodic in T_m and a DFT over whole periods sees
// every component in one bin without leakage. Each (mode, channel) with a non-zero rms gets its
// own set of k: no k is shared by two channels (over the three modes x, y, psi and the two
// channels target, disturbance), so every excited bin belongs to one input of one mode.
//
// Time: a sine is a sin(2 pi k (t - run_in) / T_m + phase), t the simulation time [s]: the phases
// are those at the start of the measurement window, t = run_in. The whole forcing is multiplied
// by a raised-cosine fade-in over the first min(run_in, 10 s) of the run (none when run_in = 0),
// so the target starts at rest at the origin and the vehicle is not kicked at t = 0; from then on,
// and so over the whole measurement window, it is exactly periodic.
struct MultisineParams {
  double measurement_time = 60.0;  // T_m: one period [s]; a whole number of dt (and of the control period)
  int periods = 4;                 // measured periods after the run-in (>= 2)
  double run_in = 20.0;            // before the measurement window [s]; a whole number of dt
  double band_hz = 0.5;            // highest forcing frequency [Hz] (included), below dt's Nyquist
  int components = 10;             // sines per channel per mode (1 to 30)
  std::string profile = "lowpass";  // "flat" or "lowpass" (amplitude of a second-order low-pass)
  // "lowpass": amplitude |H(j w)| = (1 + (w T2)^2) / (1 + (w T1)^2), T1 = 1 / (2 pi corner_hz),
  // T2 = T1 sqrt(floor): 1 at low frequency, `floor` of it well above the corner (the forcing
  // functions of the manual-control literature, e.g. Zaal et al. 2009)
  double corner_hz = 0.1;          // [Hz]
  double floor = 0.1;              // high-frequency amplitude per low-frequency amplitude, (0, 1]
  Vec3 target = Vec3(1.0, 1.0, 10 * kDeg);  // rms of the target's excursion per mode [m, m, rad]; 0: none
  Vec3 disturbance = Vec3::Zero();          // rms of the disturbance per mode: earth-frame force x, y [N],
                                            // yaw moment [N m]; 0: none
  double depth = 5.0;              // z held by the autopilot [m]
  double dt = 0.05;                // sampling of the intended path (and of the phase design) [s]
  std::uint64_t seed = 1;          // of the phase search
};

// a sin(2 pi k (t - run_in) / T_m + phase)
struct SineComponent {
  int k = 1;               // multiple of the base frequency 1/T_m
  double amplitude = 0;    // [unit of the channel]
  double phase = 0;        // at the start of the measurement window [rad]
};

inline constexpr int kMultisineMaxComponents = 30;
inline constexpr double kMultisineMaxFade = 10.0;  // the fade-in lasts min(run_in, this) [s]

struct MultisineForcing {
  MultisineParams p;
  double start() const { return p.run_in; }  // start of the measurement window [s]
  double duration() const { return p.run_in + double(p.periods) * p.measurement_time; }  // [s]
  double base_hz() const { return 1.0 / p.measurement_time; }
  // per mode x, y, psi; empty where the rms is zero
  std::vector<SineComponent> target[3], disturbance[3];
  // the fade-in weight at t: 0 at t = 0, 1 from min(run_in, 10 s) on
  double fade(double t) const;
};

// the frequencies, amplitudes and low-crest-factor phases (deterministic: the seed drives the
// phase search). Throws ModelError naming the field (/mission/...) on an impossible design.
MultisineForcing design_multisine(const MultisineParams& p);
// the target per mode (pose and its analytic rate), sampled at dt over [0, duration()]; modes
// without target forcing stay 0
IntendedPath build_multisine_path(const MultisineForcing& f);
// the target itself at any t (what build_multisine_path samples): between the path's samples
// at dt the path is their chord, which at 1.2 Hz and dt = 0.1 s is 4.6 % smaller on average
// (sinc^2(w dt / 2)); the frames show this one. Held at the end past duration(), the rate 0.
PathPoint multisine_target(const MultisineForcing& f, double t);
// the disturbance at t: earth-frame force x, y [N] and yaw moment [N m] (faded in like the target;
// periodic past the end)
Vec3 multisine_disturbance(const MultisineForcing& f, double t);
// one channel's sum of sines (without the fade-in) at t and its time derivative
double multisine_value(const std::vector<SineComponent>& c, const MultisineForcing& f, double t);
double multisine_rate(const std::vector<SineComponent>& c, const MultisineForcing& f, double t);
// max |x| / rms(x) of the sum of sines over one period T_m [s], on a grid of dt [s]
double crest_factor(const std::vector<SineComponent>& c, double T_m, double dt = 0.05);

// open-loop schedule: tau(t) piecewise constant in the body frame, controller and operator off
struct OpenLoopStep {
  double t = 0;              // from this time on [s]
  Vec6 tau = Vec6::Zero();   // generalized force [N, N m]
};

// the tau in force at t (zero before the first step); steps sorted by t
Vec6 open_loop_tau(const std::vector<OpenLoopStep>& schedule, double t);

}  // namespace rovlab

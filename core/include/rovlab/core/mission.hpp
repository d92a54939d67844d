// Missions: the intended path eta_h,r(t) the operator is asked to follow (§3), as a path of marks
// or as a smooth seeded random path band-limited below 0.3 Hz (§3.1); and the open-loop schedule.
#pragma once

#include <cstdint>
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

// open-loop schedule: tau(t) piecewise constant in the body frame, controller and operator off
struct OpenLoopStep {
  double t = 0;              // from this time on [s]
  Vec6 tau = Vec6::Zero();   // generalized force [N, N m]
};

// the tau in force at t (zero before the first step); steps sorted by t
Vec6 open_loop_tau(const std::vector<OpenLoopStep>& schedule, double t);

}  // namespace rovlab

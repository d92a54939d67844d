// Fixed-size linear-algebra types and the error types shared by the whole core.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <stdexcept>
#include <string>

namespace rovlab {

using Vec3 = Eigen::Matrix<double, 3, 1>;
using Vec6 = Eigen::Matrix<double, 6, 1>;
using Mat3 = Eigen::Matrix<double, 3, 3>;
using Mat6 = Eigen::Matrix<double, 6, 6>;

// indices of the six degrees of freedom in eta = [x y z phi theta psi] and nu = [u v w p q r]
enum Dof : int { kX = 0, kY = 1, kZ = 2, kRoll = 3, kPitch = 4, kYaw = 5 };

// the teleoperated modes, in this order everywhere: surge/x, sway/y, yaw/psi
inline constexpr int kTeleopDof[3] = {kX, kY, kYaw};

inline constexpr double kPi = 3.14159265358979323846;
inline constexpr double kDeg = kPi / 180.0;  // one degree in radians

// A model or scenario that cannot be built: names the field (a JSON-pointer-like path) and why.
class ModelError : public std::runtime_error {
 public:
  ModelError(std::string field, const std::string& reason)
      : std::runtime_error(field + ": " + reason), field_(std::move(field)) {}
  const std::string& field() const { return field_; }

 private:
  std::string field_;
};

// A simulation that cannot go on (singular kinematics, non-finite state): says at what time and why.
class SimulationError : public std::runtime_error {
 public:
  SimulationError(double t, const std::string& reason)
      : std::runtime_error("t = " + std::to_string(t) + " s: " + reason), t_(t) {}
  double time() const { return t_; }

 private:
  double t_;
};

// wrap an angle to (-pi, pi]
inline double wrap_angle(double a) {
  while (a > kPi) a -= 2.0 * kPi;
  while (a <= -kPi) a += 2.0 * kPi;
  return a;
}

}  // namespace rovlab

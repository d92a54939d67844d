// Perturbations of (1)-(2): the sea current v_c (earth-fixed) and the cable tug tau_c (body).
// Each is a constant plus a seeded first-order Gauss-Markov part, updated once per control tick,
// or replayed from a recorded run (for identification).
#pragma once

#include <cstdint>
#include <vector>

#include "rovlab/core/types.hpp"

namespace rovlab {

// Small deterministic generator (xoshiro256**, seeded by splitmix64) with a Box-Muller normal.
// Same seed, same sequence, on every platform and standard library.
class Rng {
 public:
  explicit Rng(std::uint64_t seed = 1);
  std::uint64_t next_u64();
  double uniform();  // [0, 1)
  double normal();   // N(0, 1)

 private:
  std::uint64_t s_[4];
  double spare_ = 0.0;
  bool has_spare_ = false;
};

// first-order Gauss-Markov process x_dot = -x/T + w, with stationary standard deviation sigma
struct GaussMarkovParams {
  double sigma = 0.0;           // stationary standard deviation [unit of the signal]
  double time_constant = 60.0;  // correlation time T [s]
};

// sea current: v_c = constant + Gauss-Markov part, NED [m/s]
struct CurrentParams {
  Vec3 constant_ned = Vec3::Zero();  // [m/s]
  GaussMarkovParams random;          // per axis (vertical axis scaled by vertical_ratio)
  double vertical_ratio = 0.0;       // share of sigma on the down axis [-]
};

// cable tug: tau_c = constant + Gauss-Markov part, body frame [N, N m]
struct CableParams {
  Vec6 constant_body = Vec6::Zero();  // [N, N m]
  GaussMarkovParams random;           // forces (sigma in N); moments use moment_ratio * sigma
  double moment_ratio = 0.0;          // [m]: moment sigma per force sigma
};

struct DisturbanceParams {
  CurrentParams current;
  CableParams cable;
  std::uint64_t seed = 1;
};

// the disturbance values in force during one control tick
struct DisturbanceSample {
  Vec3 v_c_ned = Vec3::Zero();  // sea current [m/s]
  Vec6 tau_c = Vec6::Zero();    // cable tug [N, N m]
};

class Disturbances {
 public:
  // generated, seeded; h is the control period [s]
  Disturbances(const DisturbanceParams& p, double h);
  // replayed: sample n is recorded[n] (the last one is held past the end)
  explicit Disturbances(std::vector<DisturbanceSample> recorded);

  // the sample for tick n; ticks must be asked in order 0, 1, 2, ... (generated mode)
  const DisturbanceSample& at_tick(std::int64_t n);
  // from tick 0 again: generated ones from the seed (the same sequence), replayed ones as they are
  void restart();

 private:
  void advance();
  DisturbanceParams p_{};
  double h_ = 0.1;
  Rng rng_{1};
  Vec3 gm_current_ = Vec3::Zero();
  Vec6 gm_cable_ = Vec6::Zero();
  std::int64_t tick_ = -1;
  DisturbanceSample current_sample_;
  std::vector<DisturbanceSample> replay_;
  bool replaying_ = false;
};

}  // namespace rovlab

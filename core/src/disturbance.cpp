// Seeded perturbations: sea current and cable tug (constant + first-order Gauss-Markov).
#include "rovlab/core/disturbance.hpp"

#include <algorithm>
#include <cmath>

namespace rovlab {
namespace {

std::uint64_t splitmix64(std::uint64_t& x) {
  std::uint64_t z = (x += 0x9e3779b97f4a7c15ULL);
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

inline std::uint64_t rotl(std::uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }

}  // namespace

Rng::Rng(std::uint64_t seed) {
  std::uint64_t x = seed;
  for (auto& s : s_) s = splitmix64(x);
}

std::uint64_t Rng::next_u64() {
  // xoshiro256** (Blackman and Vigna)
  const std::uint64_t result = rotl(s_[1] * 5, 7) * 9;
  const std::uint64_t t = s_[1] << 17;
  s_[2] ^= s_[0];
  s_[3] ^= s_[1];
  s_[1] ^= s_[2];
  s_[0] ^= s_[3];
  s_[2] ^= t;
  s_[3] = rotl(s_[3], 45);
  return result;
}

double Rng::uniform() { return double(next_u64() >> 11) * 0x1.0p-53; }

double Rng::normal() {
  // Box-Muller, keeping the second value for the next call
  if (has_spare_) {
    has_spare_ = false;
    return spare_;
  }
  double u1 = uniform();
  while (u1 <= 0.0) u1 = uniform();
  const double u2 = uniform();
  const double r = std::sqrt(-2.0 * std::log(u1));
  spare_ = r * std::sin(2.0 * 3.14159265358979323846 * u2);
  has_spare_ = true;
  return r * std::cos(2.0 * 3.14159265358979323846 * u2);
}

Disturbances::Disturbances(const DisturbanceParams& p, double h) : p_(p), h_(h), rng_(p.seed) {}

Disturbances::Disturbances(std::vector<DisturbanceSample> recorded) : replay_(std::move(recorded)), replaying_(true) {}

void Disturbances::restart() {
  if (replaying_) return;
  rng_ = Rng(p_.seed);
  gm_current_.setZero();
  gm_cable_.setZero();
  current_sample_ = {};
  tick_ = -1;
}

void Disturbances::advance() {
  // exact discretisation of x_dot = -x/T + w over h: x+ = a x + sigma sqrt(1 - a^2) n
  auto gm = [&](double x, const GaussMarkovParams& gp, double scale) {
    if (gp.sigma <= 0.0 || scale <= 0.0) return 0.0;
    const double a = std::exp(-h_ / gp.time_constant);
    return a * x + gp.sigma * scale * std::sqrt(1.0 - a * a) * rng_.normal();
  };
  const double vertical = p_.current.vertical_ratio;
  gm_current_(0) = gm(gm_current_(0), p_.current.random, 1.0);
  gm_current_(1) = gm(gm_current_(1), p_.current.random, 1.0);
  gm_current_(2) = gm(gm_current_(2), p_.current.random, vertical);
  for (int i = 0; i < 6; ++i) gm_cable_(i) = gm(gm_cable_(i), p_.cable.random, i < 3 ? 1.0 : p_.cable.moment_ratio);
  current_sample_.v_c_ned = p_.current.constant_ned + gm_current_;
  current_sample_.tau_c = p_.cable.constant_body + gm_cable_;
}

const DisturbanceSample& Disturbances::at_tick(std::int64_t n) {
  if (replaying_) {
    if (replay_.empty()) return current_sample_;
    const auto i = static_cast<std::size_t>(std::min<std::int64_t>(std::max<std::int64_t>(n, 0),
                                                                    std::int64_t(replay_.size()) - 1));
    return replay_[i];
  }
  if (tick_ < 0) {
    // the random parts start from their stationary distribution
    auto start = [&](const GaussMarkovParams& gp, double scale) { return gp.sigma * scale * rng_.normal(); };
    for (int i = 0; i < 3; ++i) gm_current_(i) = start(p_.current.random, i < 2 ? 1.0 : p_.current.vertical_ratio);
    for (int i = 0; i < 6; ++i) gm_cable_(i) = start(p_.cable.random, i < 3 ? 1.0 : p_.cable.moment_ratio);
    current_sample_.v_c_ned = p_.current.constant_ned + gm_current_;
    current_sample_.tau_c = p_.cable.constant_body + gm_cable_;
    tick_ = 0;
  }
  while (tick_ < n) {
    advance();
    ++tick_;
  }
  return current_sample_;
}

}  // namespace rovlab

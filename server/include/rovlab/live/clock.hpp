// The offset between the server's and a client's wall clocks, so that a frame_ack's t_client (the
// client's display time, on its own clock) can be read on the server's: display = t_client + theta,
// theta = server - client [ms]. This is what the measured delay (hud.delay_ms, the stored
// effective_delay_ms) needs: assuming the display midway through the send -> ack round trip reads
// low by the client's render wait (up to 0.6 s for a slow client).
//
// Two kinds of evidence, both from messages the protocol already has (api/PROTOCOL.md):
// - NTP exchanges (RFC 5905 §8, one server timestamp since the server answers at once): a ping
//   sent at t1 (client), answered at t2 (server), the pong received at t4 (client; the next ping's
//   `t_pong`). theta = t2 - (t1 + t4) / 2 within +/- rtt/2, rtt = t4 - t1; of the last kWindow
//   exchanges the one with the smallest rtt is used (the least queueing, Mills' minimum filter).
// - bounds that hold whatever the network: a ping from t1 arrives at t2, so theta <= t2 - t1; a
//   frame sent at s is displayed at t_c and its ack arrives at a, so s - t_c <= theta <= a - t_c.
//   The tightest bounds are kept (the upper one is theta plus the smallest uplink latency).
// The estimate is the NTP one clamped to the bounds; without an exchange (a client that does not
// send t_pong) the upper bound, i.e. the display read at most one minimal uplink latency late.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <limits>
#include <optional>

namespace rovlab::live {

class ClockOffset {
 public:
  static constexpr std::size_t kWindow = 16;  // NTP exchanges kept (the last ones)

  // one exchange: ping sent at t1 (client), answered at t2 (server), pong received at t4
  // (client) [Unix ms]; ignored unless finite and t4 >= t1
  void add_exchange(double t1, double t2, double t4) {
    if (!std::isfinite(t1) || !std::isfinite(t2) || !std::isfinite(t4) || t4 < t1) return;
    ring_[next_ % kWindow] = {t4 - t1, t2 - 0.5 * (t1 + t4)};
    ++next_;
    add_upper_bound(t2 - t1);
  }
  // theta <= v [ms] (a message sent at client time t arrived at server time t + v)
  void add_upper_bound(double v) {
    if (std::isfinite(v)) hi_ = std::min(hi_, v);
  }
  // theta >= v [ms] (something the server sent at s was displayed at client time s - v or later)
  void add_lower_bound(double v) {
    if (std::isfinite(v)) lo_ = std::max(lo_, v);
  }

  // theta = server - client [ms], or none before any evidence
  std::optional<double> offset() const {
    const bool have_hi = hi_ < kInf, have_lo = lo_ > -kInf;
    std::optional<double> est;
    if (const Exchange* e = best()) est = e->theta;
    else if (have_hi) est = hi_;
    else return std::nullopt;
    // clamp to the bounds (when they are consistent: a client clock stepped mid-run may not be)
    if (have_hi && have_lo && lo_ <= hi_) est = std::clamp(*est, lo_, hi_);
    else if (have_hi) est = std::min(*est, hi_);
    return est;
  }
  // the round trip of the exchange in use [ms], none without one
  std::optional<double> rtt() const {
    if (const Exchange* e = best()) return e->rtt;
    return std::nullopt;
  }
  // "ntp" when an exchange is in use, "bound" when only the bounds are, none before any
  const char* method() const { return best() ? "ntp" : hi_ < kInf ? "bound" : nullptr; }

 private:
  static constexpr double kInf = std::numeric_limits<double>::infinity();
  struct Exchange {
    double rtt = 0, theta = 0;  // [ms]
  };
  const Exchange* best() const {
    const std::size_t n = std::min(next_, kWindow);
    const Exchange* b = nullptr;
    for (std::size_t i = 0; i < n; ++i)
      if (!b || ring_[i].rtt < b->rtt) b = &ring_[i];
    return b;
  }
  std::array<Exchange, kWindow> ring_{};
  std::size_t next_ = 0;
  double hi_ = kInf, lo_ = -kInf;
};

}  // namespace rovlab::live

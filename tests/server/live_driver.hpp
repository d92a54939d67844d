// A live-session client for the integration tests: creates nothing, drives one WebSocket at the
// pace the test sets (inputs, frame acks) and keeps what it received.
#pragma once

#include <gtest/gtest.h>

#include <array>
#include <cmath>

#include "test_client.hpp"

namespace rovlab::test {

struct LiveDriver {
  WsClient ws;
  json hello;
  double t_start = 0;                 // [Unix ms] from status
  int t_start_changes = 0;            // re-syncs seen
  std::vector<json> frames;
  std::vector<double> frame_t_start;  // the t_start in effect when each frame arrived
  std::vector<json> errors;
  std::optional<json> end;
  bool ended = false;                 // status "ended" seen: stop sending inputs
  std::int64_t seq = 0;
  std::vector<std::array<double, 3>> sent;  // axes by seq
  bool ack = true;

  LiveDriver(unsigned short port, const json& created) : ws(port, created["ws_url"].get<std::string>()) {}

  // hello, then start
  void begin() {
    ASSERT_EQ(ws.upgrade_status(), 101) << ws.refusal_body();
    auto h = ws.next_of_type("hello");
    ASSERT_TRUE(h.has_value());
    hello = *h;
    ws.send({{"type", "start"}});
  }
  void send_input() {
    const double a = 0.8 * std::sin(0.07 * double(seq)), b = 0.3, c = -0.5 * std::cos(0.05 * double(seq));
    ws.send({{"type", "input"}, {"seq", seq}, {"t_client", now_ms()}, {"axes", {a, b, c}}});
    sent.push_back({a, b, c});
    ++seq;
  }
  void handle(const json& m) {
    const std::string type = m.value("type", "");
    if (type == "frame") {
      frames.push_back(m);
      frame_t_start.push_back(t_start);
      if (ack && ws.is_open()) ws.send({{"type", "frame_ack"}, {"k", m["k"]}, {"t_client", now_ms()}});
    } else if (type == "status") {
      if (m.value("state", "") == "ended") ended = true;
      if (m.contains("t_start")) {
        if (t_start != 0 && m["t_start"].get<double>() != t_start) ++t_start_changes;
        t_start = m["t_start"].get<double>();
      }
    } else if (type == "end") {
      end = m;
    } else if (type == "error") {
      errors.push_back(m);
    }
  }
  // a ping answered: everything sent before it has been handled by the session
  void sync() {
    ws.send({{"type", "ping"}, {"t_client", now_ms()}});
    const auto deadline = std::chrono::steady_clock::now() + 5s;
    while (std::chrono::steady_clock::now() < deadline) {
      auto m = ws.next(100ms);
      if (!m) continue;
      if (m->value("type", "") == "pong") return;
      handle(*m);
    }
    ADD_FAILURE() << "no pong";
  }
  void drain() {
    for (const auto& m : ws.poll()) handle(m);
  }
  // waits for the end message (and handles everything before it)
  bool wait_end(std::chrono::milliseconds timeout) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    while (!end && std::chrono::steady_clock::now() < deadline) {
      auto m = ws.next(100ms);
      if (m) handle(*m);
      else if (!ws.is_open()) break;
    }
    return end.has_value();
  }
};

// drives the sessions together at 30 Hz for `seconds` of wall time (or until all ended)
inline void stream_together(std::vector<LiveDriver*> drivers, double seconds) {
  const auto t0 = std::chrono::steady_clock::now();
  const auto period = std::chrono::microseconds(33333);
  for (int i = 0;; ++i) {
    const auto tick = t0 + i * period;
    if (tick - t0 > std::chrono::duration<double>(seconds)) break;
    std::this_thread::sleep_until(tick);
    bool all_ended = true;
    for (LiveDriver* d : drivers) {
      d->drain();
      if (!d->end && !d->ended && d->ws.is_open()) {
        d->send_input();
        all_ended = false;
      }
    }
    if (all_ended) break;
  }
}

}  // namespace rovlab::test

// The synthetic person and its WebSocket driver (see synthetic_person.hpp).
#include "synthetic_person.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <stdexcept>
#include <thread>

#include "../server/test_client.hpp"

namespace rovlab::synth {

using nlohmann::json;
using test::http;
using test::now_ms;

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kSubstep = 0.01;     // the person's own integration step [s]
constexpr double kDiff = 0.05;        // half-width of the person's central difference [s]
constexpr double kKeep = 4.0;         // frames kept [s of simulated time]
constexpr double kSendRate = 60.0;    // inputs per simulated second (>= 30 Hz, as a browser)
// Inputs go at (j + 1/2) / kSendRate on the session clock, each the deflection at (j + 1) /
// kSendRate. A tick at n h (h a whole number of send periods: 6 at h = 0.1 s) then holds the
// value for its own instant, sent half a period (0.83 ms of wall time at time scale 10) before
// it. Sends at sim_now evaluated at sim_now + half a period, with the schedule re-started at
// sim_now after a late wake, put the held value anywhere within +/- 1/120 s of the tick
// (measured: 0.002 s late on average at time scale 10).
constexpr double kSendPeriod = 1.0 / kSendRate;
constexpr double kRmsWindow = 10.0;   // time constant of the running RMS of u [s]

double wrap_deg(double a) {
  a = std::fmod(a + 180.0, 360.0);
  if (a < 0) a += 360.0;
  return a - 180.0;
}

// b unwrapped to lie within 180 deg of a
double unwrap_near(double a, double b) { return a + wrap_deg(b - a); }

}  // namespace

PersonModel::PersonModel(const PersonSpec& spec, double video_delay, std::array<double, 3> gamma,
                         double delta_max, double h, double psi0_deg)
    : p_(spec), T_d_(video_delay), delta_max_(delta_max), h_(h), gamma_(gamma), psi0_(psi0_deg), rng_(spec.seed) {}

Seen PersonModel::reference_of(const json& f, Seen s) {
  if (f.contains("target") && f["target"].is_object()) {
    // the intended point eta_h,r and its rate as of the frame's t_sim (issue 12, item 1)
    const json& t = f["target"];
    s.has_ref = true;
    s.rx = t.value("x", 0.0);
    s.ry = t.value("y", 0.0);
    if (t.contains("psi_deg")) {
      s.has_ref_psi = true;
      s.rpsi = unwrap_near(s.psi, t.value("psi_deg", 0.0));
    }
    if (t.contains("vx")) {
      s.has_rate = true;
      s.rvx = t.value("vx", 0.0);
      s.rvy = t.value("vy", 0.0);
      s.rr = t.value("r_dps", 0.0);
    }
    used_target_ = true;
    return s;
  }
  // what frames carried before `target`: a random mission's one mark is the moving target (x, y
  // only); on a path of marks the person steers at the next mark not yet reached
  const json& marks = f.value("marks", json::array());
  if (p_.mission == "random") {
    if (!marks.empty()) {
      s.has_ref = true;
      s.rx = marks[0].value("x", 0.0);
      s.ry = marks[0].value("y", 0.0);
    }
    return s;
  }
  for (const json& m : marks) {
    if (m.value("reached", false)) continue;
    s.has_ref = true;
    s.rx = m.value("x", 0.0);
    s.ry = m.value("y", 0.0);
    s.has_ref_psi = true;
    s.rpsi = unwrap_near(s.psi, s.psi + m.value("bearing_deg", 0.0));
    break;
  }
  return s;
}

void PersonModel::see(const json& f) {
  if (f.value("type", "") != "frame" || !f.contains("pose")) return;
  Seen s;
  s.t_sim = f.value("t_sim", 0.0);
  const json& pose = f["pose"];
  s.x = pose.value("x", 0.0);
  s.y = pose.value("y", 0.0);
  const double psi = pose.value("psi_deg", 0.0);
  s.psi = have_psi_ ? unwrap_near(last_psi_, psi) : psi;
  last_psi_ = s.psi;
  have_psi_ = true;
  s = reference_of(f, s);
  ref_visible_ = ref_visible_ || s.has_ref;
  heading_visible_ = heading_visible_ || s.has_ref_psi;
  if (!frames_.empty() && s.t_sim <= frames_.back().t_sim) return;  // out of order: ignore
  frames_.push_back(s);
  while (frames_.size() > 2 && frames_.front().t_sim < s.t_sim - kKeep) frames_.pop_front();
}

bool PersonModel::ready(double t) const {
  return !frames_.empty() && frames_.front().t_sim <= t - p_.tau - T_d_;
}

Seen PersonModel::at(double t_s) const {
  if (frames_.empty()) return {};
  if (t_s <= frames_.front().t_sim) return frames_.front();
  if (t_s >= frames_.back().t_sim) return frames_.back();
  const auto hi = std::lower_bound(frames_.begin(), frames_.end(), t_s,
                                   [](const Seen& a, double t) { return a.t_sim < t; });
  const Seen& b = *hi;
  const Seen& a = *(hi - 1);
  const double w = (t_s - a.t_sim) / (b.t_sim - a.t_sim);
  auto mix = [w](double u, double v) { return u + w * (v - u); };
  Seen s = a;
  s.t_sim = t_s;
  s.x = mix(a.x, b.x);
  s.y = mix(a.y, b.y);
  s.psi = mix(a.psi, b.psi);
  // a reference that jumps (the next mark) is not blended
  const bool same_ref = std::hypot(b.rx - a.rx, b.ry - a.ry) < 1.0;
  if (same_ref) {
    s.rx = mix(a.rx, b.rx);
    s.ry = mix(a.ry, b.ry);
    s.rpsi = mix(a.rpsi, unwrap_near(a.rpsi, b.rpsi));
    s.rvx = mix(a.rvx, b.rvx);
    s.rvy = mix(a.rvy, b.rvy);
    s.rr = mix(a.rr, b.rr);
  }
  return s;
}

std::array<double, 3> PersonModel::deflection(double t) {
  if (last_t_ < 0) last_t_ = t - kSubstep;
  std::array<double, 3> out{};
  // the person's error in its camera's frame, seen at simulated time t_s
  auto error = [this](const Seen& s) {
    std::array<double, 3> e{};
    const double dx = s.rx - s.x, dy = s.ry - s.y;
    if (p_.camera == "inboard") {
      const double c = std::cos(s.psi * kPi / 180), sn = std::sin(s.psi * kPi / 180);
      e[0] = c * dx + sn * dy;
      e[1] = -sn * dx + c * dy;
    } else {
      e[0] = dx;
      e[1] = dy;
    }
    const bool track = p_.heading == Heading::kTracked && s.has_ref_psi;
    e[2] = wrap_deg((track ? s.rpsi : psi0_) - s.psi);
    if (!s.has_ref) e[0] = e[1] = 0;
    return e;
  };
  std::array<double, 3> delta{};
  while (last_t_ < t - 1e-9) {
    const double dt = std::min(kSubstep, t - last_t_);
    last_t_ += dt;
    // the law at the substep's midpoint, held over it: no delay to second order in dt (at its
    // end it led by dt / 2, a lead the truth in mc_validation.cpp read as half a substep of lag)
    const double t_s = last_t_ - 0.5 * dt - p_.tau - T_d_;
    const Seen s = at(t_s);
    const auto e = error(s);
    const auto ep = error(at(t_s + kDiff)), em = error(at(t_s - kDiff));
    // the seen target's rate: carried by `target`, else differenced from what frames show
    double vx = s.rvx, vy = s.rvy, r = s.rr;
    if (!s.has_rate) {
      vx = vy = r = 0;
      if (p_.mission == "random" && s.has_ref) {
        const Seen a = at(t_s - 2 * kDiff), b = at(t_s + 2 * kDiff);
        vx = (b.rx - a.rx) / (4 * kDiff);
        vy = (b.ry - a.ry) / (4 * kDiff);
      }
    }
    std::array<double, 3> ff{};
    if (p_.camera == "inboard") {
      const double c = std::cos(s.psi * kPi / 180), sn = std::sin(s.psi * kPi / 180);
      ff = {c * vx + sn * vy, -sn * vx + c * vy, r};
    } else {
      ff = {vx, vy, r};
    }
    if (!(p_.heading == Heading::kTracked && s.has_ref_psi)) ff[2] = 0;  // a held heading has no rate
    const double a_nm = p_.nm_order == 1 ? std::exp(-dt / p_.tau_nm) : 0.0;
    const double a_r = std::exp(-dt / p_.remnant_tc);
    double u2 = 0;
    std::array<double, 3> u{};
    for (int m = 0; m < 3; ++m) {
      const double de = m == 2 ? wrap_deg(ep[2] - em[2]) / (2 * kDiff) : (ep[m] - em[m]) / (2 * kDiff);
      integral_[m] += e[m] * dt;
      const double pid = p_.K_P[m] * e[m] + p_.K_I[m] * integral_[m] + p_.K_D[m] * de;
      u[m] = p_.g * (gamma_[m] != 0 ? ff[m] / gamma_[m] : 0.0) + p_.gain_scale * pid;
      u2 += u[m] * u[m];
      // neuromuscular lag
      if (p_.nm_order == 1) {
        nm_y_[m] = a_nm * nm_y_[m] + (1 - a_nm) * u[m];
      } else if (p_.nm_order == 2) {
        // exact for u held over the substep: x = [y - u, v] obeys x' = A x with
        // A = [[0, 1], [-w^2, -2 zeta w]], so x(dt) = e^(A dt) x(0), the exponential by its Taylor
        // series (|A| dt <= 2 zeta w dt + w^2 dt ~ 0.3 at the family's bounds: 12 terms reach
        // 1e-15). Semi-implicit Euler steps of 2.5 ms had turned the lag's phase by +0.5 deg at
        // 7.5 rad/s, more than the FRF's circles at a small remnant
        const double w = p_.omega_nm, z = p_.zeta_nm;
        const double a[2][2] = {{0.0, dt}, {-w * w * dt, -2 * z * w * dt}};
        double ea[2][2] = {{1, 0}, {0, 1}}, term[2][2] = {{1, 0}, {0, 1}};
        for (int k = 1; k <= 12; ++k) {
          double next[2][2];
          for (int i = 0; i < 2; ++i)
            for (int j = 0; j < 2; ++j) next[i][j] = (term[i][0] * a[0][j] + term[i][1] * a[1][j]) / k;
          for (int i = 0; i < 2; ++i)
            for (int j = 0; j < 2; ++j) term[i][j] = next[i][j], ea[i][j] += next[i][j];
        }
        const double x0 = nm_y_[m] - u[m], x1 = nm_v_[m];
        nm_y_[m] = u[m] + ea[0][0] * x0 + ea[0][1] * x1;
        nm_v_[m] = ea[1][0] * x0 + ea[1][1] * x1;
      } else {
        nm_y_[m] = u[m];
      }
      // remnant: white noise through two first-order filters, unit variance
      rem1_[m] = a_r * rem1_[m] + std::sqrt(1 - a_r * a_r) * normal_(rng_);
      rem2_[m] = a_r * rem2_[m] + (1 - a_r) * rem1_[m];
    }
    u_ms_ += (u2 / 3 - u_ms_) * std::min(1.0, dt / kRmsWindow);
    const double sigma = p_.remnant_share * std::sqrt(std::max(u_ms_, 0.25));
    const double norm = (1 + a_r) / std::sqrt(1 + a_r * a_r);
    for (int m = 0; m < 3; ++m) {
      const double rem = sigma * norm * rem2_[m];
      delta[m] = std::clamp(nm_y_[m] + rem, -delta_max_, delta_max_);
      sum_r2_ += rem * rem;
      sum_u2_ += u[m] * u[m];
    }
    if (p_.sway_unused) delta[1] = 0;
  }
  out = delta;
  ++steps_;
  if (std::any_of(out.begin(), out.end(), [this](double d) { return std::abs(d) >= delta_max_ - 1e-9; })) ++clamped_;
  return out;
}

double PersonModel::remnant_rms_share() const { return sum_u2_ > 0 ? std::sqrt(sum_r2_ / sum_u2_) : 0.0; }
double PersonModel::clamped_share() const { return steps_ > 0 ? double(clamped_) / double(steps_) : 0.0; }

// ---- the scenario and the session ---------------------------------------------------------------

json person_scenario(unsigned short port, const PersonSpec& p) {
  // a multisine run is the target-tracking task of the manual-control analysis (issue 14): its
  // length is the preset's (run-in plus whole periods of the forcing), its forcing seeded
  const bool multisine = p.mission == "multisine";
  const std::string preset = multisine ? "multisine_target_" + p.camera : "paper_" + p.mission + "_" + p.camera;
  const auto r = http(port, "GET", "/api/scenarios/" + preset);
  if (r.status != 200) throw std::runtime_error("GET /api/scenarios/" + preset + ": " + std::to_string(r.status));
  json doc = r.body_json();
  doc["name"] = "synthetic_" + p.name;
  if (multisine) {
    doc["mission"]["seed"] = p.path_seed;
    return doc;
  }
  doc["duration"] = p.duration;
  if (p.mission == "random") {
    doc["mission"]["seed"] = p.path_seed;
    // the preset's excursion (2 m rms) is meant for 400 s: on the k / duration grid a short run
    // would move several times faster and saturate the thrusters, so the excursion shrinks with
    // the run below 240 s (until the random path has a spectrum of its own, issue 12 item 6)
    const double shrink = std::min(1.0, p.duration / 240.0);
    doc["mission"]["amplitude"] = json::array({2.0 * shrink, p.sway_unused ? 0.0 : 2.0 * shrink});
    // a held heading: the intended heading is constant, and the person holds it
    if (p.heading == Heading::kHeld) doc["mission"]["amplitude_psi_deg"] = 0.0;
  }
  return doc;
}

RunOutcome run_person(unsigned short port, const std::string& admin_key, const PersonSpec& p, double time_scale) {
  RunOutcome o;
  try {
    const json scenario = person_scenario(port, p);
    const json op = scenario.value("operator", json::object());
    std::array<double, 3> gamma{0.033, 0.033, 0.75};
    if (op.contains("gamma")) gamma = {op["gamma"][0].get<double>(), op["gamma"][1].get<double>(), op["gamma"][2].get<double>()};
    const double delta_max = op.value("delta_max", 30.0);
    const auto created = http(port, "POST", "/api/sessions",
                              json({{"scenario", scenario}, {"time_scale", time_scale}}).dump(),
                              {{"Authorization", "Bearer " + admin_key}});
    if (created.status != 201) throw std::runtime_error("POST /api/sessions: " + std::to_string(created.status) + " " + created.body);
    const json session = created.body_json();
    // TCP_NODELAY as a browser's WebSocket: a scripted person without it saw its inputs reach the
    // server 0.0175 s (simulated, median, time scale 10) after it sent them: about half a frame
    // interval, since the ACK rides on the next frame
    test::WsClient::Options wo;
    wo.no_delay = true;
    test::WsClient ws(port, session["ws_url"].get<std::string>(), wo);
    if (ws.upgrade_status() != 101) throw std::runtime_error("upgrade refused: " + std::to_string(ws.upgrade_status()));
    const auto hello = ws.next_of_type("hello", std::chrono::seconds(10));
    if (!hello) throw std::runtime_error("no hello");
    const json& view = (*hello)["scenario"];
    o.video_delay = view.value("video_delay", 0.5);
    const double h = view.value("h", 0.1);
    PersonModel person(p, o.video_delay, gamma, delta_max, h, 0.0);
    ws.send(json({{"type", "start"}}));
    double t_start = -1;
    const double t0_wall = now_ms();
    double next_send = 0.5 * kSendPeriod;
    std::int64_t seq = 0;
    bool ended = false, running = true;
    const double wall_limit_ms = 1000.0 * (p.duration / time_scale + 60.0);
    while (!ended) {
      if (now_ms() - t0_wall > wall_limit_ms) throw std::runtime_error("the run did not end in time");
      const bool open = ws.is_open();
      for (const json& m : ws.poll()) {
        const std::string type = m.value("type", "");
        if (type == "frame") {
          person.see(m);
          ++o.frames_seen;
          o.t_sim = std::max(o.t_sim, m.value("t_sim", 0.0));
          // the server closes right after `end`: the last frames' acks may find it closed
          if (ws.is_open() && !ended) ws.send(json({{"type", "frame_ack"}, {"k", m["k"]}, {"t_client", now_ms()}}));
        } else if (type == "status") {
          if (m.contains("t_start")) t_start = m["t_start"].get<double>();
          if (m.value("state", "") == "ended") running = false;
        } else if (type == "end") {
          o.end_status = m.value("status", "");
          if (m["run_id"].is_string()) o.run_id = m["run_id"].get<std::string>();
          ended = true;
        } else if (type == "error") {
          o.error = m.dump();
        }
      }
      if (ended) break;
      if (!open) throw std::runtime_error("the connection closed before the end");
      if (t_start > 0 && running && ws.is_open()) {
        // the session clock: t_sim = (wall - t_start) k
        const double sim_now = (now_ms() - t_start) * time_scale / 1000.0;
        if (sim_now >= next_send) {
          // a send late by a whole period or more skips the missed ones: the grid is kept
          while (next_send + kSendPeriod <= sim_now) next_send += kSendPeriod;
          // the value for the instant half a period past its scheduled send, which is a tick's
          // instant n h: the tick there holds it (see kSendPeriod)
          const double t_eval = next_send + 0.5 * kSendPeriod;
          std::array<double, 3> d{};
          if (person.ready(t_eval)) d = person.deflection(t_eval);
          ws.send(json({{"type", "input"},
                        {"seq", ++seq},
                        {"t_client", now_ms()},
                        {"axes", {d[0] / delta_max, d[1] / delta_max, d[2] / delta_max}}}));
          ++o.inputs_sent;
          next_send += kSendPeriod;
        }
      }
      std::this_thread::sleep_for(std::chrono::microseconds(300));
    }
    ws.wait_closed(std::chrono::seconds(5));
    o.wall_s = (now_ms() - t0_wall) / 1000.0;
    o.remnant_share = person.remnant_rms_share();
    o.clamped_share = person.clamped_share();
    o.used_target = person.used_target_field();
    o.reference_visible = person.reference_visible();
    o.heading_visible = person.heading_visible();
  } catch (const std::exception& e) {
    o.error = e.what();
  }
  return o;
}

// ---- the family --------------------------------------------------------------------------------

std::vector<PersonSpec> person_family(int n, std::uint64_t seed, double duration, bool unidentifiable) {
  std::mt19937_64 rng(seed);
  auto U = [&rng](double a, double b) { return std::uniform_real_distribution<double>(a, b)(rng); };
  std::vector<PersonSpec> out;
  for (int i = 0; i < n; ++i) {
    PersonSpec p;
    p.name = "P" + std::string(i < 9 ? "0" : "") + std::to_string(i + 1);
    // every combination of camera, mission and heading comes round within 16 people: the
    // cameras alternate, two in eight run the path of marks, the heading alternates in pairs
    // and shifts every eight
    p.camera = i % 2 == 0 ? "external" : "inboard";
    p.mission = i % 8 >= 6 ? "marks" : "random";
    p.heading = (i / 2 + i / 8) % 2 == 0 ? Heading::kTracked : Heading::kHeld;
    p.duration = duration;
    p.tau = U(0.15, 0.45);
    p.nm_order = 1 + i % 2;
    p.tau_nm = U(0.05, 0.2);
    p.omega_nm = U(6.0, 14.0);
    p.zeta_nm = U(0.4, 0.9);
    p.remnant_share = U(0.05, 0.25);
    p.remnant_tc = U(0.4, 1.5);
    p.g = U(0.0, 1.0);
    // a person who feeds little forward needs a stiffer loop to follow at all
    const double kp_xy_lo = p.g < 0.5 ? 2.0 : 0.9, kp_xy_hi = p.g < 0.5 ? 3.5 : 2.2;
    p.K_P = {U(kp_xy_lo, kp_xy_hi), U(kp_xy_lo, kp_xy_hi), U(0.5, p.tau > 0.35 ? 0.9 : 1.1)};
    p.K_I = {U(0.0, 0.03), U(0.0, 0.03), U(0.0, 0.03)};
    p.K_D = {U(0.1, 0.6), U(0.1, 0.6), U(-0.2, 0.1)};
    p.seed = seed * 1000 + std::uint64_t(i);
    p.path_seed = 3 + std::uint64_t(i);
    out.push_back(p);
  }
  if (unidentifiable) {
    PersonSpec base;
    base.duration = duration;
    base.tau = 0.3;
    base.seed = seed * 1000 + 900;
    PersonSpec a = base;
    a.name = "U1-unexcited";
    a.sway_unused = true;
    a.expect = "unexcited";
    PersonSpec b = base;
    b.name = "U2-clamped";
    b.gain_scale = 25.0;
    b.expect = "clamped";
    PersonSpec c = base;
    c.name = "U3-short";
    c.duration = 20.0;
    c.expect = "too_short";
    out.push_back(a);
    out.push_back(b);
    out.push_back(c);
  }
  return out;
}

}  // namespace rovlab::synth

// Pieces of the live layer and the network layer that need no socket: tokens, the rate limiter,
// frames from sub-steps, the frame message, static-file resolution and request targets.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <fstream>
#include <random>
#include <set>

#include "rovlab/core/kinematics.hpp"
#include "rovlab/core/operator.hpp"
#include "rovlab/core/simulation.hpp"
#include "rovlab/io/documents.hpp"
#include "rovlab/live/live.hpp"
#include "rovlab/net/errors.hpp"
#include "rovlab/net/router.hpp"
#include "rovlab/net/static_files.hpp"

namespace rovlab {
namespace {

namespace fs = std::filesystem;
using live::Clock;

TEST(Token, IsLongHexFromTheKernelAndNeverRepeats) {
  std::set<std::string> seen;
  for (int i = 0; i < 200; ++i) {
    const std::string t = live::make_token();
    ASSERT_EQ(t.size(), 64u);
    EXPECT_EQ(t.find_first_not_of("0123456789abcdef"), std::string::npos);
    EXPECT_TRUE(seen.insert(t).second);
  }
  EXPECT_EQ(live::make_id().size(), 16u);
}

TEST(Token, ComparesWholeContents) {
  const std::string t = live::make_token();
  std::string other = t;
  EXPECT_TRUE(live::token_equal(t, other));
  other.back() = other.back() == '0' ? '1' : '0';
  EXPECT_FALSE(live::token_equal(t, other));
  other = t;
  other.front() = other.front() == '0' ? '1' : '0';
  EXPECT_FALSE(live::token_equal(t, other));
  EXPECT_FALSE(live::token_equal(t, t.substr(0, 63)));
  EXPECT_FALSE(live::token_equal(t, ""));
}

TEST(RateLimiter, AllowsTheBurstThenTheRate) {
  live::RateLimiter r(10.0, 5.0);
  const auto t0 = Clock::now();
  for (int i = 0; i < 5; ++i) EXPECT_TRUE(r.allow(t0)) << i;
  EXPECT_FALSE(r.allow(t0));
  EXPECT_FALSE(r.allow(t0 + std::chrono::milliseconds(50)));  // half a token
  EXPECT_TRUE(r.allow(t0 + std::chrono::milliseconds(110)));
  EXPECT_FALSE(r.allow(t0 + std::chrono::milliseconds(120)));
  // never more than the burst after a long pause
  const auto later = t0 + std::chrono::seconds(100);
  int n = 0;
  while (r.allow(later)) ++n;
  EXPECT_EQ(n, 5);
}

// the clock offset server - client from NTP exchanges (the minimum round trip) and the bounds the
// arrivals give (live_clock.hpp): a client clock 10 s behind, asymmetric and jittery links
TEST(ClockOffset, MinimumRoundTripExchangeClampedToTheBounds) {
  const double theta = 10000.0;  // server - client [ms]
  live::ClockOffset c;
  EXPECT_FALSE(c.offset().has_value());
  EXPECT_EQ(c.method(), nullptr);
  // pings with up/down latencies; the quickest exchange is symmetric (4 ms each way)
  const double up[] = {30, 4, 12, 60, 9}, down[] = {25, 4, 40, 5, 9};
  double t1 = 1.7e12;
  for (int i = 0; i < 5; ++i) {
    const double t2 = t1 + theta + up[i];   // server clock
    const double t4 = t2 - theta + down[i];  // client clock
    c.add_exchange(t1, t2, t4);
    t1 += 2000;
  }
  ASSERT_TRUE(c.offset().has_value());
  EXPECT_NEAR(*c.offset(), theta, 1e-9);  // the 8 ms exchange: exact when it is symmetric
  EXPECT_NEAR(*c.rtt(), 8.0, 1e-9);
  EXPECT_STREQ(c.method(), "ntp");
  // an asymmetric minimum (1 ms up, 7 ms down) is off by half the asymmetry, then the bounds of
  // the frame acks clamp it: a frame sent at s shown 30 ms later (client clock)
  live::ClockOffset d;
  d.add_exchange(0, theta + 1, 8);  // theta_ntp = theta + 1 - 4 = theta - 3
  EXPECT_NEAR(*d.offset(), theta - 3, 1e-9);
  const double s = 5000;              // server clock
  d.add_lower_bound(s - (s - theta + 30.0) + 0.0);  // s - t_c <= theta: t_c = s - theta + 30
  EXPECT_NEAR(*d.offset(), theta - 3, 1e-9);        // the bound theta - 30 does not bind
  d.add_lower_bound(theta - 1);                     // a tighter one does
  EXPECT_NEAR(*d.offset(), theta - 1, 1e-9);
  // without exchanges (a client that sends no t_pong): the upper bound from the arrivals
  live::ClockOffset b;
  b.add_upper_bound(theta + 20);
  b.add_upper_bound(theta + 3);  // the quickest uplink
  b.add_upper_bound(theta + 50);
  EXPECT_NEAR(*b.offset(), theta + 3, 1e-9);
  EXPECT_STREQ(b.method(), "bound");
  EXPECT_FALSE(b.rtt().has_value());
  // nonsense is ignored: a pong before its ping, NaN
  b.add_exchange(100, 50, 90);
  b.add_exchange(std::nan(""), 1, 2);
  EXPECT_STREQ(b.method(), "bound");
  // only the last kWindow exchanges count: an old quick one ages out
  live::ClockOffset w;
  w.add_exchange(0, theta + 1, 2);  // rtt 2, theta_ntp = theta
  for (std::size_t i = 0; i < live::ClockOffset::kWindow; ++i) w.add_exchange(10, theta + 30, 50);  // rtt 40
  EXPECT_NEAR(*w.rtt(), 40.0, 1e-9);
}

TEST(FrameSampler, FramesAtTheDisplayRateInterpolatedBetweenSubsteps) {
  // sub-steps every 0.025 s of a pose moving linearly: x = 2 t, psi from 170 deg at 40 deg/s
  Vec6 eta0 = Vec6::Zero();
  eta0[kYaw] = 170 * kDeg;
  live::FrameSampler sampler(30.0, eta0);
  std::vector<live::FramePose> frames;
  for (int i = 1; i <= 40; ++i) {
    SubState s;
    s.t = 0.025 * i;
    s.eta = Vec6::Zero();
    s.eta[kX] = 2.0 * s.t;
    s.eta[kYaw] = wrap_angle((170 + 40 * s.t) * kDeg);
    sampler.add(s, frames);
  }
  ASSERT_EQ(frames.size(), 31u);  // k = 0 .. 30 in [0, 1] s
  for (std::size_t k = 0; k < frames.size(); ++k) {
    EXPECT_EQ(frames[k].k, std::int64_t(k));
    EXPECT_NEAR(frames[k].t, double(k) / 30.0, 1e-12);
    EXPECT_NEAR(frames[k].eta[kX], 2.0 * frames[k].t, 1e-9);
    // across +-180 deg the interpolation goes the short way
    EXPECT_NEAR(wrap_angle(frames[k].eta[kYaw] - (170 + 40 * frames[k].t) * kDeg), 0.0, 1e-9) << k;
  }
  // a repeated state adds nothing
  SubState same;
  same.t = 1.0;
  sampler.add(same, frames);
  EXPECT_EQ(frames.size(), 31u);
}

TEST(FrameMessage, MarksInTheBodyFrameAndValidJson) {
  const Scenario s = io::parse_scenario(io::Catalog::builtin().scenario_document("paper_marks_inboard"));
  ASSERT_GE(s.marks.size(), 2u);
  live::FramePose f;
  f.k = 7;
  f.t = 7.0 / 30.0;
  f.eta = Vec6::Zero();
  f.eta[kX] = s.marks[0].x;
  f.eta[kY] = s.marks[0].y;
  f.eta[kZ] = s.path->depth();
  f.eta[kYaw] = 90 * kDeg;  // heading east
  live::FrameExtras x;
  x.marks_reached = 1;
  x.t_server = 1.7e12 + 0.125;
  const nlohmann::json j = nlohmann::json::parse(live::frame_message(s, f, x));
  EXPECT_EQ(j["type"], "frame");
  EXPECT_EQ(j["k"], 7);
  EXPECT_NEAR(j["t_server"].get<double>(), 1.7e12 + 0.125, 1e-3);
  EXPECT_NEAR(j["pose"]["psi_deg"].get<double>(), 90.0, 1e-9);
  ASSERT_EQ(j["marks"].size(), s.marks.size());
  EXPECT_EQ(j["marks"][0]["reached"], true);
  EXPECT_EQ(j["marks"][1]["reached"], false);
  // the body frame of a vehicle heading east: NED east is body x (ahead), NED north is body -y
  const Vec3 d(s.marks[1].x - s.marks[0].x, s.marks[1].y - s.marks[0].y, 0.0);
  EXPECT_NEAR(j["marks"][1]["rel_x"].get<double>(), d[1], 1e-3);
  EXPECT_NEAR(j["marks"][1]["rel_y"].get<double>(), -d[0], 1e-3);
  EXPECT_NEAR(j["marks"][1]["range"].get<double>(), d.norm(), 1e-3);
  EXPECT_TRUE(j["hud"]["delay_ms"].is_null());
  EXPECT_EQ(j["hud"]["marks_total"], int(s.marks.size()));
  // a non-finite pose is sent as null, never as NaN
  f.eta[kX] = std::nan("");
  const auto with_nan = nlohmann::json::parse(live::frame_message(s, f, x), nullptr, false);
  EXPECT_FALSE(with_nan.is_discarded());
  EXPECT_TRUE(with_nan["pose"]["x"].is_null());
}

// `target` is the intended point eta_h,r(t_sim) the identification assumes the person tracks: on
// the path of marks the pacer at the cruise speed, on the random path the moving target
TEST(FrameMessage, CarriesTheTrackedReferenceAtItsTSim) {
  for (const char* name : {"paper_marks_external", "paper_random_inboard"}) {
    const Scenario s = io::parse_scenario(io::Catalog::builtin().scenario_document(name));
    live::FrameExtras x;
    for (const std::int64_t k : {0, 1, 451, 3000, 6001}) {
      live::FramePose f;
      f.k = k;
      f.t = double(k) / 30.0;
      f.eta = Vec6::Zero();
      const nlohmann::json t = nlohmann::json::parse(live::frame_message(s, f, x))["target"];
      const PathPoint p = s.path->at(f.t);
      EXPECT_NEAR(t["x"].get<double>(), p.pose[0], 1e-4) << name << " k " << k;
      EXPECT_NEAR(t["y"].get<double>(), p.pose[1], 1e-4) << name << " k " << k;
      EXPECT_NEAR(wrap_angle(t["psi_deg"].get<double>() * kDeg - p.pose[2]), 0.0, 1e-4) << name << " k " << k;
      EXPECT_LE(std::abs(t["psi_deg"].get<double>()), 180.0);
      EXPECT_NEAR(t["vx"].get<double>(), p.rate[0], 1e-4) << name << " k " << k;
      EXPECT_NEAR(t["vy"].get<double>(), p.rate[1], 1e-4) << name << " k " << k;
      EXPECT_NEAR(t["r_dps"].get<double>(), p.rate[2] / kDeg, 1e-3) << name << " k " << k;
    }
  }
  // the pacer of the path of marks moves at the cruise speed, with the heading of its run
  const Scenario m = io::parse_scenario(io::Catalog::builtin().scenario_document("paper_marks_external"));
  live::FramePose f;
  f.k = 30;
  f.t = 1.0;
  const nlohmann::json t = nlohmann::json::parse(live::frame_message(m, f, {}))["target"];
  EXPECT_NEAR(std::hypot(t["vx"].get<double>(), t["vy"].get<double>()), m.marks_mission.cruise_speed, 1e-4);
  EXPECT_NEAR(t["psi_deg"].get<double>() * kDeg,
              std::atan2(m.marks[1].y - m.marks[0].y, m.marks[1].x - m.marks[0].x), 1e-4);
  EXPECT_NEAR(t["r_dps"].get<double>(), 0.0, 1e-9);
}

// a multisine's target between the ticks is the sum of sines itself: the path is sampled at h
// and its chord there shows the person a target 4.6 % smaller at 1.2 Hz (and 0.4 % at 0.5 Hz)
TEST(FrameMessage, AMultisineTargetBetweenTheTicksIsTheSumOfSines) {
  const Scenario s = io::parse_scenario(io::Catalog::builtin().scenario_document("multisine_target_external"));
  ASSERT_NE(s.multisine, nullptr);
  const MultisineForcing& fm = *s.multisine;
  double worst_chord = 0;
  for (std::int64_t k = 0; k <= std::int64_t(std::llround(s.duration * 30)); k += 7) {
    live::FramePose f;
    f.k = k;
    f.t = double(k) / 30.0;
    const nlohmann::json t = nlohmann::json::parse(live::frame_message(s, f, {}))["target"];
    const double w = fm.fade(f.t), tf = std::min(fm.p.run_in, kMultisineMaxFade);
    const double w_dot = f.t > 0 && f.t < tf ? 0.5 * kPi / tf * std::sin(kPi * f.t / tf) : 0.0;
    const double x = w * multisine_value(fm.target[0], fm, f.t);
    const double vx = w_dot * multisine_value(fm.target[0], fm, f.t) + w * multisine_rate(fm.target[0], fm, f.t);
    EXPECT_NEAR(t["x"].get<double>(), x, 0.6e-4) << "k " << k;
    EXPECT_NEAR(t["vx"].get<double>(), vx, 0.6e-4) << "k " << k;
    EXPECT_NEAR(t["psi_deg"].get<double>() * kDeg, w * multisine_value(fm.target[2], fm, f.t), 1e-4) << "k " << k;
    worst_chord = std::max(worst_chord, std::abs(s.path->at(f.t).pose[0] - x));
    // at the ticks the frames and the record (the path's samples) agree
    if (k % 3 == 0) {
      EXPECT_NEAR(t["x"].get<double>(), s.path->at(f.t).pose[0], 0.6e-4) << "k " << k;
    }
  }
  EXPECT_GT(worst_chord, 1e-3);  // the chord is far from the target: the test can tell them apart
}

TEST(ScenarioView, HasWhatHelloPromises) {
  const Scenario s = io::parse_scenario(io::Catalog::builtin().scenario_document("paper_marks_external"));
  const nlohmann::json v = live::scenario_view(s, 30.0);
  for (const char* k : {"name", "camera", "mission", "duration", "h", "video_delay", "frame_rate", "depth", "marks",
                        "reach_radius", "path"})
    EXPECT_TRUE(v.contains(k)) << k;
  EXPECT_EQ(v["camera"], "external");
  EXPECT_LE(v["path"].size(), 1001u);
  EXPECT_GT(v["path"].size(), 10u);
  // each point [x, y, psi_deg]: the intended heading with the position
  const PathPoint p0 = s.path->samples().front();
  ASSERT_EQ(v["path"][0].size(), 3u);
  EXPECT_NEAR(v["path"][0][0].get<double>(), p0.pose[0], 1e-9);
  EXPECT_NEAR(v["path"][0][2].get<double>() * kDeg, wrap_angle(p0.pose[2]), 1e-9);
}

struct WebRoot {
  fs::path base, root;
  WebRoot() {
    std::random_device rd;
    base = fs::temp_directory_path() / ("rovlab-static-" + std::to_string(rd()));
    root = base / "web";
    fs::create_directories(root / "js");
    std::ofstream(root / "index.html") << "<html></html>";
    std::ofstream(root / "js" / "app.js") << "1;";
    std::ofstream(base / "secret.txt") << "secret";
    fs::create_symlink(base / "secret.txt", root / "link.txt");
  }
  ~WebRoot() {
    std::error_code ec;
    fs::remove_all(base, ec);
  }
};

TEST(StaticFiles, ServeFilesUnderTheRootOnly) {
  WebRoot w;
  EXPECT_EQ(net::resolve_static(w.root, "/"), fs::canonical(w.root / "index.html"));
  EXPECT_EQ(net::resolve_static(w.root, "/js/app.js?v=3"), fs::canonical(w.root / "js/app.js"));
  EXPECT_EQ(net::resolve_static(w.root, "/js/"), std::nullopt);  // a folder without index.html
  EXPECT_EQ(net::resolve_static(w.root, "/%6as/app.js"), fs::canonical(w.root / "js/app.js"));
  for (const char* bad : {"/../secret.txt", "/js/../../secret.txt", "/%2e%2e/secret.txt", "/..%2fsecret.txt",
                          "/js%2f..%2f..%2fsecret.txt", "/link.txt", "/a%00b", "/%zz", "/..\\secret.txt", "",
                          "secret.txt", "/missing.html"})
    EXPECT_EQ(net::resolve_static(w.root, bad), std::nullopt) << bad;
  EXPECT_EQ(net::resolve_static("", "/"), std::nullopt);
  EXPECT_EQ(net::mime_type("a/b.js"), "text/javascript; charset=utf-8");
}

TEST(Targets, PathAndQueryAreDecoded) {
  const auto t = net::parse_target("/api/runs?limit=5&scenario=paper%20marks&status=completed&x");
  EXPECT_EQ(t.path, "/api/runs");
  ASSERT_EQ(t.query.size(), 4u);
  EXPECT_EQ(t.query[1].second, "paper marks");
  EXPECT_EQ(t.query[3].first, "x");
  EXPECT_EQ(net::parse_target("/a?b=c+d").query[0].second, "c d");
  EXPECT_THROW(net::parse_target("/api/%zz"), net::HttpError);
  EXPECT_THROW(net::parse_target("/api?x=%4"), net::HttpError);
}


// issue 11: the summary a live checkpoint stores is kept incrementally by Simulation; at every
// checkpoint of a run it equals the summary recomputed from the whole record (the O(N) scan it
// replaced), to the last bit: the same sums in the same order
TEST(IncrementalSummary, EqualsAScanOfTheRecordAtEveryCheckpoint) {
  Scenario sc = io::parse_scenario(io::Catalog::builtin().scenario_document("paper_marks_inboard"));
  sc.duration = 60;
  ModelOperator op(sc.model_operator, sc.controller.h);
  Simulation sim(sc, &op);
  auto scan = [&](const std::vector<Sample>& rec) {
    Vec3 mse = Vec3::Zero();
    double sat = 0;
    std::vector<double> per(std::size_t(sc.vehicle->thruster_count()), 0.0);
    for (const Sample& smp : rec) {
      const double ex = smp.eta(kX) - smp.eta_hr(0), ey = smp.eta(kY) - smp.eta_hr(1);
      const double epsi = wrap_angle(smp.eta(kYaw) - smp.eta_hr(2)) / kDeg;
      mse += Vec3(ex * ex, ey * ey, epsi * epsi);
      if (smp.saturated) sat += sc.controller.h;
      for (std::size_t i = 0; i < per.size(); ++i)
        if (smp.saturated & (1u << i)) per[i] += sc.controller.h;
    }
    if (!rec.empty()) mse /= double(rec.size());
    return std::make_tuple(mse, sat, per);
  };
  int checkpoints = 0;
  bool saturated_somewhere = false;
  while (sim.step()) {
    if (sim.tick() % 50 != 0) continue;  // a checkpoint every 5 s at h = 0.1 s
    const Summary got = sim.summary();
    const auto [mse, sat, per] = scan(sim.record());
    EXPECT_EQ(got.ticks, std::int64_t(sim.record().size()));
    EXPECT_EQ(got.mse, mse) << sim.tick();
    EXPECT_EQ(got.saturation_time, sat) << sim.tick();
    EXPECT_EQ(got.thruster_saturation_time, per) << sim.tick();
    saturated_somewhere = saturated_somewhere || sat > 0;
    ++checkpoints;
  }
  EXPECT_GE(checkpoints, 10);
  EXPECT_GT(sim.summary().mse.sum(), 0.0);
  (void)saturated_somewhere;
}

}  // namespace
}  // namespace rovlab

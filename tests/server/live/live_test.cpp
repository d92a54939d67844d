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
  const Scenario s = parse_scenario(Catalog::builtin().scenario_document("paper_marks_inboard"));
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

TEST(ScenarioView, HasWhatHelloPromises) {
  const Scenario s = parse_scenario(Catalog::builtin().scenario_document("paper_marks_external"));
  const nlohmann::json v = live::scenario_view(s, 30.0);
  for (const char* k : {"name", "camera", "mission", "duration", "h", "video_delay", "frame_rate", "depth", "marks",
                        "reach_radius", "path"})
    EXPECT_TRUE(v.contains(k)) << k;
  EXPECT_EQ(v["camera"], "external");
  EXPECT_LE(v["path"].size(), 1001u);
  EXPECT_GT(v["path"].size(), 10u);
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
  Scenario sc = parse_scenario(Catalog::builtin().scenario_document("paper_marks_inboard"));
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

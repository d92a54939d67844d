// Tests of core/src/ident/run.cpp: what identification accepts of a record, and what it refuses.
#include <gtest/gtest.h>

#include <cmath>

#include "ident_test_util.hpp"

namespace rovlab::ident {
namespace {

using test::synthetic;

std::vector<Sample> record(double duration = 60) {
  return synthetic("paper_marks_external", {{"duration", duration}}).run.samples;
}

IdentError::Kind kind_of(std::vector<Sample> s, std::string* message = nullptr) {
  return test::error_kind([&] { prepare_run(std::move(s), RunSetup{}); }, message, "prepare_run accepted the record");
}

TEST(IdentRun, AcceptsASimulatedRunAndRebuildsItsPath) {
  const auto syn = synthetic("paper_marks_external", {{"duration", 60.0}});
  RunSetup setup = setup_from_scenario(syn.scenario);
  setup.path = nullptr;  // as a CSV run: no scenario path
  const PreparedRun run = prepare_run(syn.run.samples, setup);
  EXPECT_TRUE(run.path_rebuilt);
  EXPECT_NEAR(run.h, 0.1, 1e-12);
  // the rebuilt path passes through the recorded intended poses and has the cruise rate
  for (int n = 10; n < run.size() - 10; n += 37) {
    const PathPoint p = run.path->at(run.samples[std::size_t(n)].t);
    const PathPoint q = syn.scenario->path->at(run.samples[std::size_t(n)].t);
    EXPECT_NEAR((p.pose - q.pose).norm(), 0.0, 1e-9);
    EXPECT_NEAR((p.rate - q.rate).norm(), 0.0, 0.02);
  }
}

TEST(IdentRun, UnwrapsHeadings) {
  std::vector<Sample> s = record(30);
  // a heading through +/-pi, recorded wrapped
  for (std::size_t n = 0; n < s.size(); ++n) {
    s[n].eta(kYaw) = wrap_angle(kPi - 0.5 + 0.01 * double(n));
    s[n].eta_hr(2) = s[n].eta(kYaw);
  }
  const PreparedRun run = prepare_run(s, RunSetup{});
  for (int n = 1; n < run.size(); ++n) EXPECT_NEAR(run.pose(n)(2) - run.pose(n - 1)(2), 0.01, 1e-9);
}

TEST(IdentRun, NamesNaNWithItsSampleAndField) {
  std::vector<Sample> s = record();
  s[42].eta(kY) = std::nan("");
  std::string msg;
  EXPECT_EQ(kind_of(s, &msg), IdentError::Kind::kNotFinite);
  EXPECT_NE(msg.find("sample 42"), std::string::npos) << msg;
  EXPECT_NE(msg.find("eta[1]"), std::string::npos) << msg;
  EXPECT_NE(msg.find("NaN"), std::string::npos) << msg;
}

TEST(IdentRun, NamesGapsAndNonUniformTime) {
  std::vector<Sample> gap = record();
  gap.erase(gap.begin() + 100, gap.begin() + 103);
  std::string msg;
  EXPECT_EQ(kind_of(gap, &msg), IdentError::Kind::kGap);
  EXPECT_NE(msg.find("3 sample(s) missing"), std::string::npos) << msg;

  std::vector<Sample> jitter = record();
  jitter[200].t += 0.03;
  EXPECT_EQ(kind_of(jitter, &msg), IdentError::Kind::kNonUniformTime);
  EXPECT_NE(msg.find("non-uniform time"), std::string::npos) << msg;

  std::vector<Sample> back = record();
  std::swap(back[0].t, back[1].t);
  EXPECT_EQ(kind_of(back), IdentError::Kind::kNonUniformTime);
}

TEST(IdentRun, RefusesARunOfOneSample) {
  std::vector<Sample> s = record();
  s.resize(1);
  EXPECT_EQ(kind_of(s), IdentError::Kind::kTooShort);
}

TEST(IdentRun, RecoversTheJoystickGainFromTheRecord) {
  const auto syn = synthetic("paper_marks_external", {{"duration", 60.0}});
  const Vec3 g = gamma_from_samples(syn.run.samples, Vec3::Ones());
  EXPECT_NEAR(g(0), 0.033, 1e-9);
  EXPECT_NEAR(g(1), 0.033, 1e-9);
  EXPECT_NEAR(g(2), 0.75, 1e-9);
}

}  // namespace
}  // namespace rovlab::ident

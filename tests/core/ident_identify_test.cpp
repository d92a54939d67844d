// Tests of core/src/ident/identify.cpp: the request checked against the run, metrics, end to end.
#include <gtest/gtest.h>

#include "ident_test_util.hpp"

namespace rovlab::ident {
namespace {

using test::feedback_only;
using test::synthetic;

IdentError::Kind kind_of(const PreparedRun& run, const IdentifyOptions& o, std::string* msg = nullptr) {
  return test::error_kind([&] { identify(run, o); }, msg, "identify accepted the request");
}

TEST(IdentIdentify, NoOverfittingIdentifiedAndNonIdentifiedMseAreClose) {
  // a model operator with remnant: the PID model explains the identified 250 s as well as the
  // 150 s it never saw
  const auto syn = synthetic("paper_random_external", feedback_only(), 0.41);
  IdentifyOptions o;
  o.base = syn.truth;
  const IdentificationResult r = identify(syn.run, o);
  ASSERT_EQ(r.models.size(), 1u);
  const FitMetrics& m = r.models[0].metrics;
  ASSERT_TRUE(m.has_validation);
  for (int i = 0; i < 3; ++i) {
    const double ratio = m.mse_validation(i) / m.mse_identified(i);
    EXPECT_GT(ratio, 0.33) << i;
    EXPECT_LT(ratio, 3.0) << i;
    EXPECT_GT(m.vaf_tracking(i), 80.0) << i;
  }
  EXPECT_EQ(r.t.size(), r.models[0].pose.size());
}

TEST(IdentIdentify, BothMethodsGiveThreeModels) {
  const auto syn = synthetic("paper_random_inboard", {{"duration", 300.0}});
  IdentifyOptions o;
  o.base = syn.truth;
  o.method = Method::kBoth;
  const IdentificationResult r = identify(syn.run, o);
  ASSERT_TRUE(r.time && r.frequency_complex && r.frequency_magnitude);
  ASSERT_EQ(r.models.size(), 3u);
  EXPECT_EQ(r.models[2].label, "frequency_magnitude");
}

// the interrupt (a job's time limit or cancel) is asked all through both domains' fits, and its
// exception ends identify() where it is thrown
TEST(IdentIdentify, TheInterruptIsAskedAllThroughAndItsExceptionEndsTheFit) {
  struct Stop {};
  const auto syn = synthetic("paper_random_external", feedback_only(), 0.41);
  for (const Method m : {Method::kTime, Method::kFrequency}) {
    IdentifyOptions o;
    o.base = syn.truth;
    o.method = m;
    o.window = 100;
    int asked = 0;
    o.interrupt = [&] { ++asked; };
    const IdentificationResult r = identify(syn.run, o);
    const int evaluations = m == Method::kTime ? r.time->evaluations
                                               : r.frequency_complex->evaluations + r.frequency_magnitude->evaluations;
    // every search's evaluation (those of the intervals' finite differences after them are not)
    EXPECT_GE(asked, 0.8 * evaluations) << int(m);
    EXPECT_LE(asked, evaluations + 10) << int(m);  // and between the stages
    ASSERT_GT(asked, 10) << int(m);
    const int stop_at = asked / 2;
    asked = 0;
    o.interrupt = [&] {
      if (++asked == stop_at) throw Stop{};
    };
    EXPECT_THROW(identify(syn.run, o), Stop) << int(m);
    EXPECT_EQ(asked, stop_at) << int(m);
  }
}

TEST(IdentIdentify, NamesARunTooShortForTheWindow) {
  const auto syn = synthetic("paper_marks_external", {{"duration", 100.0}});
  IdentifyOptions o;  // 250 s window
  std::string msg;
  EXPECT_EQ(kind_of(syn.run, o, &msg), IdentError::Kind::kTooShort);
  EXPECT_NE(msg.find("too short for the identification window"), std::string::npos) << msg;
}

TEST(IdentIdentify, NamesAWindowOutsideTheData) {
  const auto syn = synthetic("paper_marks_external", {{"duration", 100.0}});
  IdentifyOptions o;
  o.window = 50;
  o.window_start = 150;
  EXPECT_EQ(kind_of(syn.run, o), IdentError::Kind::kWindow);
  o.window_start = -1;
  EXPECT_EQ(kind_of(syn.run, o), IdentError::Kind::kWindow);
  o.window_start = 0;
  o.window = -5;
  EXPECT_EQ(kind_of(syn.run, o), IdentError::Kind::kWindow);
}

TEST(IdentIdentify, NamesAMissingMode) {
  auto syn = synthetic("paper_marks_external", {{"duration", 100.0}});
  for (Sample& s : syn.run.samples) s.delta(1) = 0.0, s.eta(kY) = 0.0;  // y never teleoperated
  IdentifyOptions o;
  o.window = 80;
  std::string msg;
  EXPECT_EQ(kind_of(syn.run, o, &msg), IdentError::Kind::kMissingMode);
  EXPECT_NE(msg.find("mode y is missing"), std::string::npos) << msg;
  o.modes = parse_modes("x,psi");  // leaving it out is fine
  EXPECT_NO_THROW(identify(syn.run, o));
}

TEST(IdentIdentify, NamesABandOutsideTheData) {
  const auto syn = synthetic("paper_random_external", {{"duration", 100.0}});
  IdentifyOptions o;
  o.window = 80;
  o.method = Method::kFrequency;
  o.band_hz = 20;
  EXPECT_EQ(kind_of(syn.run, o), IdentError::Kind::kBand);
}

TEST(IdentIdentify, NonlinearPlantNeedsTheScenario) {
  auto syn = synthetic("paper_marks_external", {{"duration", 100.0}});
  syn.run.setup.scenario = nullptr;
  IdentifyOptions o;
  o.window = 80;
  o.plant = Plant::kNonlinear;
  EXPECT_EQ(kind_of(syn.run, o), IdentError::Kind::kNoScenario);
}

TEST(IdentIdentify, ParsesModes) {
  EXPECT_EQ(parse_modes("x,y,psi"), kAllModes);
  EXPECT_EQ(parse_modes("psi"), mode_bit(2));
  EXPECT_EQ(modes_text(mode_bit(0) | mode_bit(2)), "x,psi");
  EXPECT_THROW(parse_modes("x,z"), IdentError);
  EXPECT_THROW(parse_modes(""), IdentError);
}

}  // namespace
}  // namespace rovlab::ident

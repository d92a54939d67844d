// The flags of a person's run (issue 12): every flag fires on the in-process person built to
// trigger it (a keyboard, a mode left alone, no input, a mode never excited, a heading held while
// the path turns, a delay bound below the truth, a delay borrowed) and not on a clean one.
#include <gtest/gtest.h>

#include <cmath>
#include <set>

#include "ident_person_util.hpp"

namespace rovlab::ident {
namespace {

using namespace person;

TEST(IdentPerson, BorrowingTheModelOperatorsDelayIsFlagged) {
  PersonSpec spec;
  const PersonRun pr = person_run("paper_random_external", spec, 12, kFeedbackOnly);
  IdentifyOptions o = person_options(pr);
  o.estimate_delays = false;
  const IdentificationResult r = identify(pr.run, o);
  EXPECT_EQ(codes(r).count("delays_assumed"), 1u) << flags_text(r);
}

TEST(IdentPerson, AKeyboardRunIsFlaggedNotFailed) {
  // full stick or nothing, as a held key: the equation error has (almost) no unclamped tick; the
  // job ends with a result whose modes are flagged input_clamped and withheld
  const PersonRun pr = person_run("paper_random_external", {.remnant = 0.3, .keyboard = true}, 5, {{"duration", 60.0}});
  IdentificationResult r;
  ASSERT_NO_THROW(r = identify(pr.run, person_options(pr, {.method = Method::kBoth, .window = 60.0})));
  const auto c = codes(r);
  EXPECT_TRUE(c.count("input_clamped")) << flags_text(r);
  EXPECT_TRUE(c.count("window_too_short") == 0) << flags_text(r);
  EXPECT_NE(r.withheld_modes, 0u);
}

TEST(IdentPerson, AModeLeftAloneIsFlaggedNoInputAndAShortWindowToo) {
  const PersonRun pr = person_run("paper_random_external", {.idle_modes = mode_bit(2)}, 6, {{"duration", 45.0}});
  const IdentificationResult r = identify(pr.run, person_options(pr, {.window = 45.0}));
  expect_psi_flagged(r, "no_input");
  EXPECT_FALSE(r.withheld_modes & mode_bit(0));
  EXPECT_TRUE(codes(r).count("window_too_short")) << flags_text(r);
}

TEST(IdentPerson, NoInputAtAllIsNotACleanResult) {
  // nobody at the stick: the current still moves the vehicle. Every mode is flagged no_input and
  // withheld; nothing reads as a result with zero standard errors
  const PersonRun pr = person_run("paper_random_external", {.idle_modes = kAllModes}, 6, {{"duration", 120.0}});
  IdentificationResult r;
  try {
    r = identify(pr.run, person_options(pr, {.window = 100.0}));
  } catch (const IdentError& e) {
    SUCCEED() << "refused with a reason: " << e.what();
    return;
  }
  EXPECT_EQ(r.withheld_modes, kAllModes) << flags_text(r);
  for (int i = 0; i < 3; ++i) EXPECT_TRUE(codes(r, kModes[i]).count("no_input")) << flags_text(r);
}

TEST(IdentPerson, AModeTheRunNeverExcitedIsFlagged) {
  // a random path whose heading never moves (no yaw excursion), and a steady person holding the
  // heading barely touches the yaw stick
  const PersonRun pr = person_run("paper_random_external", {.remnant = 0.05}, 8,
                                  {{"duration", 120.0}, {"mission", {{"amplitude_psi_deg", 0.001}}}});
  const IdentificationResult r = identify(pr.run, person_options(pr, {.window = 100.0}));
  expect_psi_flagged(r, "mode_not_excited");
  // the withheld mode is no unknown of the fit: no psi parameter, so no zero-width interval, no
  // singular information matrix and no stalled search from directions the data do not determine;
  // its metrics are not a model's (NaN, null in the JSON)
  ASSERT_NO_FATAL_FAILURE(expect_psi_left_out(r));
  EXPECT_TRUE(r.time->converged);
  for (const char* c : {"zero_width_interval", "singular_information", "not_converged"})
    EXPECT_FALSE(codes(r).count(c)) << c << ": " << flags_text(r);
  ASSERT_FALSE(r.models.empty());
  EXPECT_TRUE(std::isnan(r.models[0].metrics.mse_identified(2)));
  EXPECT_TRUE(std::isfinite(r.models[0].metrics.mse_identified(0)));
}

TEST(IdentPerson, AHeadingHeldWhileThePathTurnsIsFlaggedNotFollowed) {
  // the path of marks turns the intended heading at each mark; a person who holds the heading
  // steers yaw (against the disturbances) by a rule the PID on the path does not describe: psi is
  // flagged reference_not_followed and left out of the fit, x and y stay; the person who tracks
  // the heading is not flagged
  PersonSpec held;
  held.hold_heading = true;
  const nlohmann::json patch = {{"duration", 150.0}};
  const PersonRun pr = person_run("paper_marks_external", held, 5, patch);
  const IdentificationResult r = identify(pr.run, person_options(pr, {.window = 140.0}));
  expect_psi_flagged(r, "reference_not_followed");
  EXPECT_FALSE(codes(r, "psi").count("mode_not_excited")) << flags_text(r);
  EXPECT_FALSE(codes(r, "y").count("reference_not_followed")) << flags_text(r);
  ASSERT_NO_FATAL_FAILURE(expect_psi_left_out(r));

  const PersonRun tracked = person_run("paper_marks_external", PersonSpec{}, 5, patch);
  const IdentificationResult rt = identify(tracked.run, person_options(tracked, {.window = 140.0}));
  EXPECT_FALSE(codes(rt).count("reference_not_followed")) << flags_text(rt);
  EXPECT_EQ(rt.fitted_modes, kAllModes);
}

TEST(IdentPerson, ADelayOnItsBoundIsFlagged) {
  // the search bound below the person's delay: T_dh ends on it and says so
  PersonSpec spec;
  const PersonRun pr = person_run("paper_random_external", spec, 9, kFeedbackOnly);
  IdentifyOptions o = person_options(pr);
  o.bounds.T_dh_hi = 0.1;
  const IdentificationResult r = identify(pr.run, o);
  bool found = false;
  for (const auto& f : r.flags) found = found || (f.code == "delay_at_bound" && f.param == "T_dh" && f.withheld);
  EXPECT_TRUE(found) << flags_text(r);
}


// A derivative gain on its search bound is the remnant's, not the person's: through the vehicle's
// rate in e_dot a slow remnant pulls K_D (negative here) and drags K_P with it. The bounds are
// narrowed so that the remnant reaches them on this short in-process run (the synthetic people of
// scripts/person-validation reach +/-5 by themselves: core/IDENTIFICATION.md, "A person's run")

}  // namespace
}  // namespace rovlab::ident

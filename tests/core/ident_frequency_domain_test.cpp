// Tests of core/src/ident/frequency_domain.cpp: spectrum fits over the human band (§3.1).
#include <gtest/gtest.h>

#include "ident_test_util.hpp"

namespace rovlab::ident {
namespace {

using test::rel;
using test::synthetic;

TEST(IdentFrequencyDomain, ComplexSpectrumFitAgreesWithTheTimeDomainFit) {
  const auto syn = synthetic("paper_random_external", {{"duration", 300.0}});
  FrequencyOptions fo;
  fo.base = syn.truth;
  fo.optim.starts = 1;
  const FrequencyResult f = identify_frequency_domain(syn.run, fo);
  TimeDomainOptions to;
  to.base = syn.truth;
  const TimeDomainResult t = identify_time_domain(syn.run, to);
  for (int i = 0; i < 3; ++i) EXPECT_LT(rel(f.pid.K_P(i), t.pid.K_P(i)), 0.02) << i;
  EXPECT_LT(rel(f.pid.K_D(2), t.pid.K_D(2)), 0.05);
  EXPECT_EQ(f.spectra.band_bins, 74);  // 0 < k / 250 s < 0.3 Hz
  EXPECT_FALSE(f.phase_mismatch);
}

TEST(IdentFrequencyDomain, MagnitudeFitFromAPoorStartIsEscapedByMultiStart) {
  const auto syn = synthetic("paper_random_external", {{"duration", 300.0}});
  PidParams poor = syn.truth;
  poor.K_P = Vec3(8, 8, 8);
  poor.K_D = Vec3(-4, -4, 4);
  FrequencyOptions fo;
  fo.base = syn.truth;
  fo.fit = SpectrumFit::kMagnitude;
  fo.start = poor;
  fo.optim.starts = 1;
  const FrequencyResult stuck = identify_frequency_domain(syn.run, fo);
  fo.optim.starts = 8;
  const FrequencyResult r = identify_frequency_domain(syn.run, fo);
  // the start's own basin is a wrong minimum; the multi-start takes another and says so
  EXPECT_GT(stuck.cost, 10 * r.cost);
  EXPECT_TRUE(r.start_basin_worse);
  EXPECT_NE(r.chosen, 0);
  EXPECT_FALSE(r.warnings.empty());
  for (int i = 0; i < 3; ++i) EXPECT_LT(rel(r.pid.K_P(i), syn.truth.K_P(i)), 0.05) << i;
}

TEST(IdentFrequencyDomain, ConvergesInAFewSimulationsAndReportsABudgetThatRunsOut) {
  const auto syn = synthetic("paper_random_external", {{"duration", 300.0}}, 0.2);
  FrequencyOptions fo;
  fo.base = syn.truth;
  fo.optim.starts = 1;
  const FrequencyResult r = identify_frequency_domain(syn.run, fo);
  EXPECT_TRUE(r.converged) << r.status;
  EXPECT_LT(r.evaluations, 150);
  // a budget of one Jacobian: not converged, said so, with its best point
  fo.optim.local_evals = 11;
  const FrequencyResult cut = identify_frequency_domain(syn.run, fo);
  EXPECT_FALSE(cut.converged);
  EXPECT_NE(cut.status.find("did not converge"), std::string::npos) << cut.status;
  bool warned = false;
  for (const auto& w : cut.warnings) warned = warned || w.find("not a converged estimate") != std::string::npos;
  EXPECT_TRUE(warned);
  EXPECT_GE(cut.cost, r.cost);
}

TEST(IdentFrequencyDomain, RefusesABandOutsideTheData) {
  const auto syn = synthetic("paper_random_external", {{"duration", 60.0}});
  FrequencyOptions fo;
  fo.window_end = 50.0;
  fo.band_hz = 8.0;  // past Nyquist (5 Hz)
  try {
    identify_frequency_domain(syn.run, fo);
    FAIL();
  } catch (const IdentError& e) {
    EXPECT_EQ(e.kind(), IdentError::Kind::kBand);
    EXPECT_NE(std::string(e.what()).find("Nyquist"), std::string::npos);
  }
  fo.band_hz = 0.05;  // 2 bins of a 50 s window
  try {
    identify_frequency_domain(syn.run, fo);
    FAIL();
  } catch (const IdentError& e) {
    EXPECT_EQ(e.kind(), IdentError::Kind::kBand);
  }
}

}  // namespace
}  // namespace rovlab::ident

// Tests of server/src/io/run_io.cpp: runs to JSON and CSV and back, and the importer's errors.
#include "rovlab/io/run_io.hpp"

#include <gtest/gtest.h>

namespace rovlab {
namespace {

io::RunData short_run() {
  nlohmann::json doc = io::Catalog::builtin().scenario_document("paper_marks_external");
  doc["duration"] = 20.0;
  const Scenario s = io::parse_scenario(doc);
  ModelOperator op(s.model_operator, s.controller.h);
  Simulation sim(s, &op);
  const Summary sum = sim.run();
  return io::RunData{io::scenario_to_json(s), "model", sim.record(), sum, {}, 8};
}

void expect_same_samples(const io::RunData& a, const io::RunData& b, double tol) {
  ASSERT_EQ(a.samples.size(), b.samples.size());
  for (std::size_t i = 0; i < a.samples.size(); ++i) {
    const Sample &x = a.samples[i], &y = b.samples[i];
    ASSERT_NEAR(x.t, y.t, tol);
    ASSERT_TRUE(x.eta.isApprox(y.eta, tol) || (x.eta - y.eta).norm() < tol) << i;
    ASSERT_TRUE((x.delta - y.delta).norm() < tol) << i;
    ASSERT_TRUE((x.tau_applied - y.tau_applied).norm() < tol) << i;
    ASSERT_EQ(x.saturated, y.saturated);
    ASSERT_NEAR(x.f[3], y.f[3], tol);
    ASSERT_TRUE((x.eta_hr - y.eta_hr).norm() < tol) << i;
  }
}

TEST(RunIo, JsonRoundTripKeepsEverySample) {
  const io::RunData run = short_run();
  const io::RunData back = io::run_from_json(io::run_to_json(run));
  expect_same_samples(run, back, 1e-12);
  EXPECT_EQ(back.operator_kind, "model");
  EXPECT_EQ(back.summary.ticks, run.summary.ticks);
  EXPECT_EQ(back.scenario, run.scenario);
}

TEST(RunIo, CsvRoundTripKeepsEverySample) {
  const io::RunData run = short_run();
  const std::string csv = io::run_to_csv(run);
  EXPECT_EQ(csv.substr(0, 8), "t,x,y,z,");
  const io::RunData back = io::run_from_text(csv);
  expect_same_samples(run, back, 1e-12);
  EXPECT_EQ(back.thrusters, 8);
}

TEST(RunIo, RefusesNonUniformTimeGapsNaNAndMissingColumns) {
  const io::RunData run = short_run();
  auto refused = [](const std::string& text) {
    try {
      io::run_from_text(text);
    } catch (const io::DocumentError& e) {
      return e.field() + " " + e.reason();
    }
    return std::string("(accepted)");
  };
  std::string csv = io::run_to_csv(run);
  // a gap: drop the 11th data row
  {
    std::string gap = csv;
    std::size_t pos = 0;
    for (int i = 0; i < 11; ++i) pos = gap.find('\n', pos) + 1;
    const std::size_t end = gap.find('\n', pos) + 1;
    gap.erase(pos, end - pos);
    const std::string why = refused(gap);
    EXPECT_NE(why.find("/samples/t/"), std::string::npos) << why;
    EXPECT_NE(why.find("gap"), std::string::npos) << why;
  }
  // NaN
  {
    std::string bad = csv;
    const std::size_t row2 = bad.find('\n', bad.find('\n') + 1) + 1;
    const std::size_t comma = bad.find(',', row2);
    bad.replace(comma + 1, bad.find(',', comma + 1) - comma - 1, "nan");
    EXPECT_NE(refused(bad).find("/samples/x/1"), std::string::npos) << refused(bad);
  }
  // a missing required column
  {
    nlohmann::json doc = io::run_to_json(run);
    doc["samples"].erase("psi_deg");
    EXPECT_NE(refused(doc.dump()).find("/samples/psi_deg"), std::string::npos);
  }
  EXPECT_NE(refused("").find("empty"), std::string::npos);
  EXPECT_NE(refused("{not json").find("not valid JSON"), std::string::npos);
  EXPECT_NE(refused("{\"samples\": " + std::string(100000, '[') + std::string(100000, ']') + "}")
                .find("deeper than 64 levels"),
            std::string::npos);
}

}  // namespace
}  // namespace rovlab

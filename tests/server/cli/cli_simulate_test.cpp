// Tests of server/src/cli/simulate.cpp: `rovlab simulate` output, files and exit codes.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <unistd.h>

#include "cli_test_util.hpp"
#include "rovlab/io/run_io.hpp"

namespace rovlab::cli {
namespace {

using test::Result;
using test::temp_path;

Result run(const Args& args) { return test::run(cmd_simulate, args); }

TEST(CliSimulate, DefaultPresetPrintsTheSummary) {
  const Result r = run({"--duration", "60"});
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("paper_marks_inboard"), std::string::npos);
  EXPECT_NE(r.out.find("marks reached"), std::string::npos);
  EXPECT_NE(r.out.find("tracking MSE"), std::string::npos);
  EXPECT_NE(r.out.find("saturation"), std::string::npos);
}

TEST(CliSimulate, HelpExplainsEveryOption) {
  const Result r = run({"--help"});
  EXPECT_EQ(r.code, 0);
  for (const char* opt : {"--out", "--camera", "--duration", "--seed", "--json", "--list"})
    EXPECT_NE(r.out.find(opt), std::string::npos) << opt;
}

TEST(CliSimulate, WritesCsvAndJsonRuns) {
  const auto csv = temp_path("run.csv"), json = temp_path("run.json");
  ASSERT_EQ(run({"paper_random_external", "--duration", "30", "--out", csv.string()}).code, 0);
  ASSERT_EQ(run({"paper_random_external", "--duration", "30", "--out", json.string()}).code, 0);
  std::ifstream a(csv), b(json);
  std::stringstream sa, sb;
  sa << a.rdbuf();
  sb << b.rdbuf();
  const io::RunData from_csv = io::run_from_text(sa.str());
  const io::RunData from_json = io::run_from_text(sb.str());
  EXPECT_EQ(from_csv.samples.size(), 300u);
  EXPECT_EQ(from_json.samples.size(), 300u);
  EXPECT_EQ(from_json.scenario["camera"], "external");
}

TEST(CliSimulate, BadInputExitsTwoAndNamesTheField) {
  const auto bad = temp_path("bad.json");
  {
    nlohmann::json doc = io::Catalog::builtin().scenario_document("paper_marks_inboard");
    doc["controller"]["K_v"] = 30;
    std::ofstream(bad) << doc.dump();
  }
  Result r = run({bad.string()});
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("/controller/K_v/0"), std::string::npos) << r.err;
  r = run({"--frobnicate"});
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("--frobnicate"), std::string::npos);
  r = run({"no_such_preset"});
  EXPECT_EQ(r.code, 2);
  r = run({"--duration", "ten"});
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(r.err, "rovlab simulate: --duration: 'ten' is not a number\n");
  r = run({"--duration", "inf"});
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(r.err, "rovlab simulate: --duration: 'inf' is not a number\n");
  r = run({"--out"});
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(r.err, "rovlab simulate: --out needs a value\n");
  r = run({"/nonexistent/scenario.json"});
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(r.err, "rovlab simulate: cannot read '/nonexistent/scenario.json'\n");
  const auto broken = temp_path("broken.json");
  std::ofstream(broken) << "{\"name\": ";
  r = run({broken.string()});
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("not valid JSON"), std::string::npos) << r.err;
  // nesting past the JSON depth limit (a stack overflow once): exit 2 naming the limit
  const auto deep = temp_path("deep.json");
  std::ofstream(deep) << "{\"name\": " << std::string(100000, '[') << std::string(100000, ']') << "}";
  r = run({deep.string()});
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("deeper than 64 levels"), std::string::npos) << r.err;
}

TEST(CliSimulate, NumericalFailureExitsOne) {
  const auto f = temp_path("flip.json");
  {
    nlohmann::json doc = io::Catalog::builtin().scenario_document("open_loop_surge");
    doc["mission"]["schedule"] = {{{"t", 0}, {"tau", {0, 0, 0, 0, 8, 0}}}};
    std::ofstream(f) << doc.dump();
  }
  const Result r = run({f.string()});
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find("FAILED"), std::string::npos);
}

}  // namespace
}  // namespace rovlab::cli

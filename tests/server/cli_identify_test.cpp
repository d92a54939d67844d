// Tests of server/src/cli_identify.cpp, cli_reproduce.cpp and ident_json.cpp: `rovlab identify` and
// `rovlab reproduce`, their output, files and exit codes.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <unistd.h>

#include "rovlab/server/commands.hpp"
#include "rovlab/server/documents.hpp"

namespace rovlab {
namespace {

struct Result {
  int code;
  std::string out, err;
};

template <class F>
Result run(F cmd, const Args& args) {
  std::ostringstream out, err;
  const int code = cmd(args, out, err);
  return {code, out.str(), err.str()};
}

std::filesystem::path temp_path(const std::string& name) {
  auto dir = std::filesystem::temp_directory_path() / ("rovlab_cli_identify_test_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  return dir / name;
}

std::string slurp(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// a 300 s run of the marks preset with the model operator, as JSON and CSV (made once)
const std::filesystem::path& run_file(const std::string& ext) {
  static std::map<std::string, std::filesystem::path> made;
  if (!made.count(ext)) {
    const auto p = temp_path("marks." + ext);
    const Result r = run(cmd_simulate, {"paper_marks_external", "--duration", "300", "--out", p.string()});
    EXPECT_EQ(r.code, 0) << r.err;
    made[ext] = p;
  }
  return made[ext];
}

TEST(CliIdentify, HelpNamesEveryOption) {
  const Result r = run(cmd_identify, {"--help"});
  EXPECT_EQ(r.code, 0);
  for (const char* o : {"--method", "--window", "--modes", "--estimate-delays", "--plant", "--out"})
    EXPECT_NE(r.out.find(o), std::string::npos) << o;
  EXPECT_EQ(run(cmd_reproduce, {"--help"}).code, 0);
}

TEST(CliIdentify, JsonRunPrintsTheTableAndWritesTheResult) {
  const auto out = temp_path("result.json");
  const Result r = run(cmd_identify, {run_file("json").string(), "--out", out.string()});
  EXPECT_EQ(r.code, 0) << r.err << r.out;
  EXPECT_NE(r.out.find("K_P_x"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("95% interval"), std::string::npos);
  EXPECT_NE(r.out.find("non-identified"), std::string::npos);
  const nlohmann::json doc = nlohmann::json::parse(slurp(out));
  EXPECT_TRUE(doc["converged"].get<bool>());
  const auto& params = doc["time_domain"]["parameters"];
  ASSERT_EQ(params.size(), 9u);
  EXPECT_EQ(params[0]["name"], "K_P_x");
  // the noise-free model operator: Table 1 back
  EXPECT_NEAR(params[0]["value"].get<double>(), 1.3301, 0.01);
  EXPECT_EQ(doc["series"]["t"].size(), 3000u);
  EXPECT_EQ(doc["models"][0]["pose"]["psi"].size(), 3000u);
  EXPECT_EQ(doc["request"]["plant"], "linear");
}

TEST(CliIdentify, CsvRunWithTheCameraGiven) {
  const Result r = run(cmd_identify, {run_file("csv").string(), "--camera", "external", "--modes", "x,psi",
                                      "--method", "frequency", "--window", "200"});
  EXPECT_EQ(r.code == 0 || r.code == 1, true) << r.err;  // 1 only if a fit did not converge, said so
  EXPECT_NE(r.out.find("magnitude only"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("rebuilt"), std::string::npos) << r.out;
}

TEST(CliIdentify, BadInputExitsTwoNamingTheProblem) {
  EXPECT_EQ(run(cmd_identify, {}).code, 2);
  EXPECT_EQ(run(cmd_identify, {"--frobnicate"}).code, 2);
  EXPECT_EQ(run(cmd_identify, {"/nonexistent/run.csv"}).code, 2);
  Result r = run(cmd_identify, {run_file("json").string(), "--window", "400"});
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("too short for the identification window"), std::string::npos) << r.err;
  r = run(cmd_identify, {run_file("json").string(), "--modes", "x,z"});
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("unknown mode 'z'"), std::string::npos) << r.err;
  r = run(cmd_identify, {run_file("csv").string(), "--plant", "nonlinear"});
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("needs the scenario"), std::string::npos) << r.err;
  // a CSV with a NaN in it
  std::string csv = slurp(run_file("csv"));
  const auto line = csv.find('\n', csv.find('\n') + 1);  // end of the first data row
  const auto comma = csv.find(',', line + 1);
  const auto next = csv.find(',', comma + 1);
  csv.replace(comma + 1, next - comma - 1, "nan");
  const auto bad = temp_path("nan.csv");
  std::ofstream(bad) << csv;
  r = run(cmd_identify, {bad.string()});
  EXPECT_EQ(r.code, 2);
  EXPECT_FALSE(r.err.empty());
}

TEST(CliReproduce, PrintsTheTablesWithVerdictsAndWritesTheFigures) {
  const auto dir = temp_path("reproduce");
  const Result r = run(cmd_reproduce, {"--out", dir.string()});
  EXPECT_TRUE(r.code == 0 || r.code == 1) << r.err;
  for (const char* s : {"Table 1", "Table 2", "Table 3", "Verdicts", "time domain than in the frequency domain",
                        "inboard and the external camera", "non-identified interval"})
    EXPECT_NE(r.out.find(s), std::string::npos) << s;
  for (const char* f : {"fig5_6_external_time.csv", "fig5_6_inboard_spectra.csv", "fig7_8_9_external.csv",
                        "fig7_8_9_inboard.csv", "fig10_paths.csv", "reproduce.json"})
    EXPECT_TRUE(std::filesystem::exists(dir / f)) << f;
  const nlohmann::json doc = nlohmann::json::parse(slurp(dir / "reproduce.json"));
  EXPECT_EQ(doc["verdicts"].size(), 4u);
  EXPECT_EQ(doc["table1"].size(), 18u);
}

}  // namespace
}  // namespace rovlab

// Tests of server/src/cli/identify.cpp, reproduce.cpp and io/ident_json.cpp: `rovlab identify` and
// `rovlab reproduce`, their output, files and exit codes.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <sstream>
#include <unistd.h>

#include <nlohmann/json.hpp>

#include "cli_test_util.hpp"
#include "rovlab/io/documents.hpp"

namespace rovlab::cli {
namespace {

using test::Result;
using test::run;
using test::slurp;
using test::temp_path;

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

TEST(CliIdentify, AMultisineRunGetsTheManualControlAnalysisAndFrfAloneNeedsForcing) {
  // issue 14: the preset's gain-only model operator (K_P 10 deg/m on x, Gamma 0.033 (m/s)/deg)
  // crosses over at K_P Gamma = 0.33 rad/s, with the delay T_d + T_dh = 0.7 s
  const auto in = temp_path("multisine.json"), out = temp_path("multisine_frf.json");
  ASSERT_EQ(run(cmd_simulate, {"multisine_target_external", "--out", in.string()}).code, 0);
  Result r = run(cmd_identify, {in.string(), "--method", "frf", "--out", out.string()});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("manual control (forcing functions: T_m = 60.00 s, 4 periods from 20.00 s"), std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("crossover model (frequency domain): omega_c"), std::string::npos) << r.out;
  EXPECT_EQ(r.out.find("time domain (output error"), std::string::npos) << r.out;  // frf alone
  auto j = nlohmann::json::parse(slurp(out));
  EXPECT_EQ(j["request"]["method"], "frf");
  const auto& x = j["manual_control"]["modes"]["x"];
  EXPECT_EQ(x["points"].size(), 10u);
  EXPECT_NEAR(x["crossover"]["omega_c"].get<double>(), 10 * 0.033, 0.03);
  for (const auto& m : x["models"])
    if (m["model"] == "precision" && m["domain"] == "frequency") {
      EXPECT_NEAR(m["params"]["K_p"]["value"].get<double>(), 10.0, 0.2);
      EXPECT_NEAR(m["params"]["tau"]["value"].get<double>(), 0.7, 0.07);
    }
  // every method of a multisine run carries the analysis beside the PID
  r = run(cmd_identify, {in.string(), "--method", "time", "--out", out.string()});
  ASSERT_LE(r.code, 1) << r.err;
  j = nlohmann::json::parse(slurp(out));
  EXPECT_TRUE(j.contains("time_domain"));
  EXPECT_EQ(j["manual_control"]["modes"]["psi"]["points"].size(), 10u);
  // the cross-check: the time-domain PID's describing function against the FRF (a gain of 10
  // with the 0.7 s delay: the FRF's own shape)
  int pid_models = 0;
  for (const auto& m : j["manual_control"]["modes"]["x"]["models"])
    if (m["model"] == "pid") {
      ++pid_models;
      EXPECT_EQ(m["domain"], "time");
      EXPECT_NEAR(m["params"]["K_P"]["value"].get<double>(), 10.0, 0.2);
      EXPECT_GT(m["vaf_percent"].get<double>(), 99.0);
      EXPECT_EQ(m["curve"]["of"], "H_p");
    }
  EXPECT_EQ(pid_models, 1);
  // a forced run stopped before its window ends: the PID is fitted, the analysis said not made
  // (as the job does); --method frf answers with the error
  {
    auto cut = nlohmann::json::parse(slurp(in));
    const auto cut_in = temp_path("multisine_cut.json");
    std::ofstream(cut_in) << [&] {
      // the run's samples as the CSV-like arrays of the document: keep the first 150 s
      nlohmann::json d = cut;
      for (auto& [k, v] : d["samples"].items())
        if (v.is_array() && v.size() > 1500) v.erase(v.begin() + 1500, v.end());
      return d.dump();
    }();
    r = run(cmd_identify, {cut_in.string(), "--method", "time", "--window", "140", "--out", out.string()});
    ASSERT_LE(r.code, 1) << r.err;
    EXPECT_NE(r.out.find("warning: manual-control analysis not made"), std::string::npos) << r.out;
    j = nlohmann::json::parse(slurp(out));
    EXPECT_TRUE(j["manual_control"].is_null());
    EXPECT_EQ(run(cmd_identify, {cut_in.string(), "--method", "frf"}).code, 2);
  }
  // a run without forcing functions: frf refused with a message; other methods carry no block
  r = run(cmd_identify, {run_file("json").string(), "--method", "frf"});
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("--method frf needs a run with forcing functions"), std::string::npos) << r.err;
  r = run(cmd_identify, {run_file("json").string(), "--method", "time", "--out", out.string()});
  ASSERT_LE(r.code, 1) << r.err;
  EXPECT_FALSE(nlohmann::json::parse(slurp(out)).contains("manual_control"));
}

TEST(CliIdentify, APersonsRunHasItsDelayFittedInBothDomainsAndOnlyItsModesShown) {
  // the marks run relabelled as a person's: the delays are fitted (not the model operator's),
  // the structures compared, psi (not requested) shown nowhere as fitted, the flags listed
  auto doc = nlohmann::json::parse(slurp(run_file("json")));
  doc["operator"] = "human";
  const auto in = temp_path("person.json"), out = temp_path("person_result.json");
  std::ofstream(in) << doc.dump();
  const Result r = run(cmd_identify, {in.string(), "--modes", "x,y", "--method", "both", "--out", out.string()});
  ASSERT_LE(r.code, 1) << r.err;
  EXPECT_NE(r.out.find("T_dh fitted in every domain"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("structures (time domain"), std::string::npos) << r.out;
  EXPECT_TRUE(r.out.find("FLAG ") != std::string::npos || r.out.find("flags: none") != std::string::npos) << r.out;
  const auto j = nlohmann::json::parse(slurp(out));
  EXPECT_EQ(j["delays"]["T_dh"]["status"], "fitted");
  EXPECT_EQ(j["request"]["structure"], "auto");
  EXPECT_EQ(j["structures"].size(), 3u);
  EXPECT_EQ(j["mode_status"]["psi"], "not_fitted");
  EXPECT_TRUE(j["time_domain"]["pid"]["K_P"]["psi"].is_null());
  for (const auto& m : j["models"]) {
    EXPECT_TRUE(m["pid"]["K_P"]["psi"].is_null()) << m["label"];
    EXPECT_TRUE(m["pid"]["K_P"]["x"].is_number()) << m["label"];
  }
  bool freq_delay = false;
  for (const auto& p : j["frequency_complex"]["parameters"]) freq_delay = freq_delay || p["name"] == "T_dh";
  EXPECT_TRUE(freq_delay) << j["frequency_complex"]["parameters"].dump();
  // with the delays fixed, a person's run says so
  const Result f = run(cmd_identify, {in.string(), "--modes", "x,y", "--fixed-delays"});
  EXPECT_NE(f.out.find("FLAG delays_assumed"), std::string::npos) << f.out;
  EXPECT_NE(f.out.find("FIXED"), std::string::npos) << f.out;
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
  // the CSV carries no scenario: the feed-forward share g (0.9 in the preset) is estimated too
  const Result r = run(cmd_identify, {run_file("csv").string(), "--camera", "external", "--modes", "x,psi",
                                      "--method", "frequency", "--window", "200"});
  EXPECT_EQ(r.code, 0) << r.err;  // every fit converged
  EXPECT_NE(r.out.find("magnitude only"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("rebuilt"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("feed-forward share g 0.90"), std::string::npos) << r.out;
}

TEST(CliIdentify, ACsvRunHasItsFeedForwardShareEstimated) {
  // a CSV says nothing of who made the run: g is fitted (0.9 in the preset); --feedforward-gain
  // fixes it instead, and must lie in [0, 1]
  const auto out = temp_path("csv_result.json");
  Result r = run(cmd_identify, {run_file("csv").string(), "--camera", "external", "--out", out.string()});
  EXPECT_EQ(r.code, 0) << r.err;
  const nlohmann::json doc = nlohmann::json::parse(slurp(out));
  EXPECT_TRUE(doc["request"]["estimate_feedforward_gain"].get<bool>());
  const auto& params = doc["time_domain"]["parameters"];
  ASSERT_EQ(params.size(), 10u);
  EXPECT_EQ(params[9]["name"], "g");
  EXPECT_NEAR(params[9]["value"].get<double>(), 0.9, 0.01);
  EXPECT_NEAR(params[0]["value"].get<double>(), 1.3301, 0.03);  // K_P_x
  r = run(cmd_identify, {run_file("json").string(), "--feedforward-gain", "0.9", "--out", out.string()});
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_FALSE(nlohmann::json::parse(slurp(out))["request"]["estimate_feedforward_gain"].get<bool>());
  r = run(cmd_identify, {run_file("json").string(), "--feedforward-gain", "1.5"});
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("--feedforward-gain must lie in [0, 1]"), std::string::npos) << r.err;
}

TEST(CliIdentify, BadInputExitsTwoNamingTheProblem) {
  EXPECT_EQ(run(cmd_identify, {}).code, 2);
  EXPECT_EQ(run(cmd_identify, {"--frobnicate"}).code, 2);
  Result r = run(cmd_identify, {"/nonexistent/run.csv"});
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(r.err, "rovlab identify: cannot read '/nonexistent/run.csv'\n");
  r = run(cmd_identify, {run_file("json").string(), "--window", "long"});
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(r.err, "rovlab identify: --window: 'long' is not a number\n");
  // reproduce's options alike
  r = run(cmd_reproduce, {"--remnant", "1e999"});
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(r.err, "rovlab reproduce: --remnant: '1e999' is not a number\n");
  r = run(cmd_identify, {run_file("json").string(), "--window", "400"});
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

// the CSV run with data row k (0-based) removed, or its time replaced
std::filesystem::path edited_csv(const std::string& name, int row, const std::string* new_time) {
  std::istringstream in(slurp(run_file("csv")));
  std::ostringstream o;
  std::string line;
  for (int n = -1; std::getline(in, line); ++n) {
    if (n == row) {
      if (!new_time) continue;
      line = *new_time + line.substr(line.find(','));
    }
    o << line << "\n";
  }
  const auto p = temp_path(name);
  std::ofstream(p) << o.str();
  return p;
}

TEST(CliIdentify, GapsAndNonUniformTimeExitTwoNamingTheSample) {
  // a sample missing at t = 10 s: a gap, named with its place
  Result r = run(cmd_identify, {edited_csv("gap.csv", 100, nullptr).string(), "--camera", "external"});
  EXPECT_EQ(r.code, 2);
  // (the CSV reader checks the time column itself and names the sample by its JSON pointer)
  EXPECT_NE(r.err.find("/samples/t/100"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("0.2 s after t = 9.9 s"), std::string::npos) << r.err;
  // a sample 0.03 s late: non-uniform time
  const std::string late = "10.03";
  r = run(cmd_identify, {edited_csv("jitter.csv", 100, &late).string(), "--camera", "external"});
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("/samples/t/100"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("not uniform"), std::string::npos) << r.err;
  // a band past the Nyquist frequency, and a window that starts past the run's end
  r = run(cmd_identify, {run_file("json").string(), "--method", "frequency", "--band", "9"});
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("Nyquist"), std::string::npos) << r.err;
  r = run(cmd_identify, {run_file("json").string(), "--window-start", "320", "--window", "10"});
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("window"), std::string::npos) << r.err;
}

TEST(CliReproduce, PrintsTheTablesWithVerdictsAndWritesTheFigures) {
  const auto dir = temp_path("reproduce");
  const Result r = run(cmd_reproduce, {"--out", dir.string()});
  EXPECT_EQ(r.code, 0) << r.err;  // the study ran and every fit converged; verdicts are not exit codes
  for (const char* s : {"Table 1", "Table 2", "Table 3", "Verdicts", "time domain than in the frequency domain",
                        "inboard and the external camera", "non-identified interval"})
    EXPECT_NE(r.out.find(s), std::string::npos) << s;
  for (const char* f : {"fig5_6_external_time.csv", "fig5_6_inboard_spectra.csv", "fig7_8_9_external.csv",
                        "fig7_8_9_inboard.csv", "fig10_paths.csv", "reproduce.json"})
    EXPECT_TRUE(std::filesystem::exists(dir / f)) << f;
  const nlohmann::json doc = nlohmann::json::parse(slurp(dir / "reproduce.json"));
  EXPECT_EQ(doc["verdicts"].size(), 6u);
  // issue 14: the manual-control check on the multisine presets holds (a gain-only operator's
  // crossover w_c = K_P Gamma, its gain and delay from the precision model)
  bool manual_claim = false;
  for (const auto& v : doc["verdicts"])
    if (v["claim"].get<std::string>().find("known structure (issue 14)") != std::string::npos) {
      manual_claim = true;
      EXPECT_EQ(v["holds"], true) << v.dump();
    }
  EXPECT_TRUE(manual_claim);
  EXPECT_EQ(doc["manual_control"]["external"]["modes"]["psi"]["points"].size(), 10u);
  EXPECT_NE(r.out.find("Manual control (issue 14)"), std::string::npos);
  // the new models re-checked: the structure comparison is evaluated on the lag-free model
  // operator (it does not hold on the linear plant: a fitted first-order lag soaks up the vehicle
  // dynamics the linear plant leaves out; core/IDENTIFICATION.md)
  bool structure_claim = false;
  for (const auto& v : doc["verdicts"])
    if (v["claim"].get<std::string>().find("structure comparison") != std::string::npos) {
      structure_claim = true;
      EXPECT_TRUE(v["holds"].is_boolean()) << v.dump();
      EXPECT_NE(v["evidence"].get<std::string>().find("pid+lag2 BIC"), std::string::npos) << v.dump();
    }
  EXPECT_TRUE(structure_claim);
  EXPECT_NE(r.out.find("flags of the fits"), std::string::npos);
  if (std::getenv("ROVLAB_DEBUG")) std::cout << r.out;
  EXPECT_TRUE(doc["converged"].get<bool>());
  // every claim evaluated from the fits, with its criterion and evidence
  EXPECT_TRUE(doc["verdicts_evaluable"].get<bool>());
  for (const auto& v : doc["verdicts"]) {
    EXPECT_TRUE(v["holds"].is_boolean()) << v.dump();
    EXPECT_FALSE(v["criterion"].get<std::string>().empty());
    EXPECT_NE(v["evidence"].get<std::string>().find_first_of("0123456789"), std::string::npos) << v.dump();
  }
  EXPECT_EQ(doc["table1"].size(), 18u);
  // the series behind the figures: one row per sample of the 400 s runs, the fitted models beside
  std::istringstream fig7(slurp(dir / "fig7_8_9_external.csv"));
  std::string header;
  std::getline(fig7, header);
  EXPECT_NE(header.find("x_time_m"), std::string::npos) << header;
  int rows = 0;
  for (std::string line; std::getline(fig7, line);) ++rows;
  EXPECT_EQ(rows, 4000);
}

}  // namespace
}  // namespace rovlab::cli

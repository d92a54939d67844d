// The experiment report (server/src/app/report.cpp) on hand-made identification results
// whose means, standard deviations and intervals can be checked by hand.
#include <gtest/gtest.h>

#include <cmath>

#include "rovlab/app/report.hpp"

namespace rovlab::app {
namespace {

using nlohmann::json;

// an ident_json-shaped result with one model: K_P = {kp_x, 2 kp_x, 3 kp_x}, K_I 0.01, K_D 0.4,
// MSE identified {mse, 2 mse, 3 mse}, non-identified null, whole run {run, 2 run, 3 run}; with_ci:
// the time-domain fit's interval of K_P_x is [0.8, 1.2], of K_I_x open below
json result(const std::string& label, double kp_x, double mse, double run, bool with_ci = false) {
  json r = {{"models",
             {{{"label", label},
               {"pid",
                {{"K_P", {{"x", kp_x}, {"y", 2 * kp_x}, {"psi", 3 * kp_x}}},
                 {"K_I", {{"x", 0.01}, {"y", 0.01}, {"psi", nullptr}}},
                 {"K_D", {{"x", 0.4}, {"y", 0.4}, {"psi", -0.2}}}}},
               {"metrics",
                {{"mse_identified", {{"x", mse}, {"y", 2 * mse}, {"psi", 3 * mse}}},
                 {"mse_non_identified", nullptr},
                 {"mse_run", {{"x", run}, {"y", 2 * run}, {"psi", 3 * run}}}}}}}}};
  if (with_ci)
    r["time_domain"] = {{"parameters",
                         {{{"name", "K_P_x"}, {"ci95", {0.8, 1.2}}},
                          {{"name", "K_I_x"}, {"ci95", {nullptr, 0.5}}}}}};
  return r;
}

ReportJob done(std::int64_t id, const std::string& domain, json r) { return {domain, "done", id, std::move(r)}; }
ReportJob job(std::int64_t id, const std::string& domain, const std::string& status) {
  return {domain, status, id, nullptr};
}

const json& row(const json& table, const std::string& camera, const std::string& domain, const std::string& mode) {
  for (const auto& r : table)
    if (r["camera"] == camera && r["mode"] == mode && (domain.empty() || r["domain"] == domain)) return r;
  static const json none;
  ADD_FAILURE() << "no row " << camera << "/" << domain << "/" << mode;
  return none;
}

std::vector<ReportRun> runs() {
  std::vector<ReportRun> out;
  // P1, external: an older done time job (superseded) and a newer one; a frequency fit
  out.push_back({"P1", "external", 0, "r1", "completed",
                 {done(1, "time", result("time", 9.0, 9.0, 9.0)), done(5, "time", result("time", 1.0, 0.1, 0.2, true)),
                  done(6, "frequency", result("frequency_complex", 1.5, 0.3, 0.6))}});
  // P1, inboard: the time job failed, the frequency job still queued
  out.push_back({"P1", "inboard", 1, "r2", "completed", {job(7, "time", "failed"), job(8, "frequency", "queued")}});
  // P2, external twice: K_P_x 2 and 4, MSE(run) x 0.3 and 0.5
  out.push_back({"P2", "external", 0, "r3", "completed", {done(10, "time", result("time", 2.0, 0.2, 0.3))}});
  out.push_back({"P2", "external", 2, "r4", "completed", {done(11, "time", result("time", 4.0, 0.4, 0.5))}});
  // P2, an aborted run: never in the tables, even with a result
  out.push_back({"P2", "external", 1, "r5", "aborted", {done(12, "time", result("time", 100.0, 100.0, 100.0))}});
  return out;
}

TEST(ExperimentReport, PerParticipantMeansAndIntervals) {
  const json rep = report({"external", "inboard"}, {"P1", "P2"}, runs());
  ASSERT_EQ(rep["participants"].size(), 2u);
  const json& p1 = rep["participants"][0];
  const json& p2 = rep["participants"][1];
  EXPECT_EQ(p1["code"], "P1");
  // 2 cameras x 2 domains x 3 modes; Table 3: 2 cameras x 3 modes
  EXPECT_EQ(p1["table1"].size(), 12u);
  EXPECT_EQ(p1["table2"].size(), 12u);
  EXPECT_EQ(p1["table3"].size(), 6u);

  // P1 external time: the newest done job (id 5), its fit's own interval for one run
  const json& t1 = row(p1["table1"], "external", "time", "x");
  EXPECT_DOUBLE_EQ(t1["K_P"].get<double>(), 1.0);
  EXPECT_DOUBLE_EQ(t1["K_P_ci95"][0].get<double>(), 0.8);
  EXPECT_DOUBLE_EQ(t1["K_P_ci95"][1].get<double>(), 1.2);
  EXPECT_TRUE(t1["K_I_ci95"].is_null());  // an open end is no interval
  EXPECT_TRUE(t1["K_D_ci95"].is_null());  // not in the fit's parameters
  EXPECT_EQ(t1["runs"], 1);
  EXPECT_EQ(t1["units"]["K_P"], "deg/m");
  EXPECT_DOUBLE_EQ(row(p1["table1"], "external", "time", "psi")["K_P"].get<double>(), 3.0);
  EXPECT_EQ(row(p1["table1"], "external", "time", "psi")["units"]["K_D"], "deg s/deg");
  EXPECT_TRUE(row(p1["table1"], "external", "time", "psi")["K_I"].is_null());
  // frequency: the complex-spectrum model, no interval
  const json& f1 = row(p1["table1"], "external", "frequency", "y");
  EXPECT_DOUBLE_EQ(f1["K_P"].get<double>(), 3.0);
  EXPECT_TRUE(f1["K_P_ci95"].is_null());
  // inboard: nothing identified, rows kept with runs 0 and nulls
  const json& in = row(p1["table1"], "inboard", "time", "x");
  EXPECT_EQ(in["runs"], 0);
  EXPECT_TRUE(in["K_P"].is_null());
  // Table 2 and 3 of P1
  const json& m1 = row(p1["table2"], "external", "time", "y");
  EXPECT_DOUBLE_EQ(m1["mse_identified"].get<double>(), 0.2);
  EXPECT_TRUE(m1["mse_non_identified"].is_null());
  EXPECT_EQ(m1["unit"], "m^2");
  const json& r1 = row(p1["table3"], "external", "", "psi");
  EXPECT_NEAR(r1["mse"].get<double>(), 0.6, 1e-12);
  EXPECT_EQ(r1["unit"], "deg^2");
  EXPECT_EQ(r1["runs"], 1);
  // the jobs are counted, not hidden
  EXPECT_EQ(p1["jobs"]["done"], 3);
  EXPECT_EQ(p1["jobs"]["failed"], 1);
  EXPECT_EQ(p1["jobs"]["queued"], 1);
  EXPECT_EQ(p1["runs_completed"], 2);

  // P2 external time over two runs: mean 3, sd sqrt(2), t(0.975, 1) sqrt(2) / sqrt(2) = 12.7062
  const json& t2 = row(p2["table1"], "external", "time", "x");
  EXPECT_DOUBLE_EQ(t2["K_P"].get<double>(), 3.0);
  EXPECT_NEAR(t2["K_P_ci95"][0].get<double>(), 3.0 - 12.7062, 1e-9);
  EXPECT_NEAR(t2["K_P_ci95"][1].get<double>(), 3.0 + 12.7062, 1e-9);
  EXPECT_EQ(t2["runs"], 2);  // the aborted run is left out
  EXPECT_NEAR(row(p2["table3"], "external", "", "x")["mse"].get<double>(), 0.4, 1e-12);
  EXPECT_EQ(p2["runs_completed"], 2);

  EXPECT_EQ(rep["pending_jobs"], 1);
  EXPECT_EQ(rep["failed_jobs"], 1);
}

TEST(ExperimentReport, OverallIsOverParticipants) {
  const json rep = report({"external", "inboard"}, {"P1", "P2"}, runs());
  const json& o = rep["overall"];
  // K_P x: P1 1.0, P2 3.0 (its own mean) -> mean 2, sd sqrt(2), interval 2 -/+ 12.7062
  const json& t = row(o["table1"], "external", "time", "x");
  EXPECT_DOUBLE_EQ(t["K_P"].get<double>(), 2.0);
  EXPECT_NEAR(t["K_P_sd"].get<double>(), std::sqrt(2.0), 1e-12);
  EXPECT_NEAR(t["K_P_ci95"][0].get<double>(), 2.0 - 12.7062, 1e-9);
  EXPECT_NEAR(t["K_P_ci95"][1].get<double>(), 2.0 + 12.7062, 1e-9);
  EXPECT_EQ(t["runs"], 3);
  EXPECT_EQ(t["participants"], 2);
  // K_D is 0.4 everywhere: sd 0, interval of zero width
  EXPECT_DOUBLE_EQ(t["K_D_sd"].get<double>(), 0.0);
  EXPECT_DOUBLE_EQ(t["K_D_ci95"][0].get<double>(), 0.4);
  // one participant only (frequency): a mean, no spread
  const json& f = row(o["table1"], "external", "frequency", "x");
  EXPECT_DOUBLE_EQ(f["K_P"].get<double>(), 1.5);
  EXPECT_TRUE(f["K_P_sd"].is_null());
  EXPECT_TRUE(f["K_P_ci95"].is_null());
  EXPECT_EQ(f["participants"], 1);
  // Table 2: MSE identified x: P1 0.1, P2 (0.2 + 0.4) / 2 = 0.3 -> 0.2
  const json& m = row(o["table2"], "external", "time", "x");
  EXPECT_NEAR(m["mse_identified"].get<double>(), 0.2, 1e-12);
  EXPECT_TRUE(m["mse_non_identified"].is_null());
  // Table 3: MSE whole run x: P1 0.2, P2 0.4 -> 0.3, sd sqrt(0.02)
  const json& r = row(o["table3"], "external", "", "x");
  EXPECT_NEAR(r["mse"].get<double>(), 0.3, 1e-12);
  EXPECT_NEAR(r["mse_sd"].get<double>(), std::sqrt(0.02), 1e-12);
  // inboard: nobody identified yet
  EXPECT_TRUE(row(o["table3"], "inboard", "", "x")["mse"].is_null());
  EXPECT_EQ(row(o["table3"], "inboard", "", "x")["participants"], 0);
}

TEST(ExperimentReport, OnlyTheCamerasAsked) {
  const json rep = report({"inboard"}, {"P1"}, runs());
  for (const auto& r : rep["participants"][0]["table1"]) EXPECT_EQ(r["camera"], "inboard");
  EXPECT_EQ(rep["overall"]["table3"].size(), 3u);
  // a participant without runs has rows of nulls
  const json empty = report({"external"}, {"P9"}, runs());
  EXPECT_EQ(empty["participants"][0]["runs_completed"], 0);
  EXPECT_TRUE(empty["participants"][0]["table1"][0]["K_P"].is_null());
}

TEST(ExperimentReport, Csv) {
  const json rep = report({"external", "inboard"}, {"P1", "P2"}, runs());
  const std::string csv = report_csv(rep);
  EXPECT_EQ(csv.substr(0, csv.find('\n')),
            "table,participant,camera,domain,mode,quantity,value,sd,ci95_lo,ci95_hi,unit,runs,participants");
  // numbers as their shortest exact form; empty fields for nulls
  EXPECT_NE(csv.find("\ntable1,P1,external,time,x,K_P,1.0,,0.8,1.2,deg/m,1,1\n"), std::string::npos)
      << csv.substr(0, 2000);
  EXPECT_NE(csv.find("\ntable1,overall,external,time,x,K_P,2.0,1.4142135623730951,"), std::string::npos);
  EXPECT_NE(csv.find("\ntable2,P1,external,time,x,mse_non_identified,,,,,m^2,1,1\n"), std::string::npos);
  EXPECT_NE(csv.find("\ntable3,P2,external,time,x,mse,0.4"), std::string::npos);
  // per participant: 12 x 3 gains + 12 x 2 MSEs + 6; the same overall; and the header
  std::size_t lines = 0;
  for (char c : csv) lines += c == '\n';
  EXPECT_EQ(lines, 1u + 3u * (36u + 24u + 6u));
}

TEST(ExperimentReport, StudentT) {
  EXPECT_NEAR(t975(1), 12.7062, 1e-4);
  EXPECT_NEAR(t975(10), 2.2281, 1e-4);
  EXPECT_NEAR(t975(30), 2.0423, 1e-4);
  EXPECT_NEAR(t975(40), 2.0211, 1e-3);
  EXPECT_NEAR(t975(120), 1.9799, 1e-3);
  EXPECT_TRUE(std::isnan(t975(0)));
}

}  // namespace
}  // namespace rovlab::app

namespace rovlab::app {
namespace {

TEST(ExperimentReport, FlaggedGainsAreWithheldFromTheMeansAndNamed) {
  // P1's two external runs: one clean (K_P_x 2), one whose x was clamped (a keyboard run: a data
  // flag withholding the whole mode) and whose K_D_y sits on a bound (a parameter flag of the
  // time fit). The mean of K_P_x is the clean run's alone; the row counts and names the flags.
  json flagged = result("time", 8.0, 0.2, 0.3);
  flagged["flags"] = {{{"code", "input_clamped"}, {"fit", nullptr}, {"mode", "x"}, {"param", nullptr},
                       {"withheld", true}, {"message", "mode x: the stick sat at its limit"}},
                      {{"code", "param_at_bound"}, {"fit", "time"}, {"mode", "y"}, {"param", "K_D_y"},
                       {"withheld", true}, {"message", "K_D_y on its bound"}},
                      {{"code", "poorly_determined"}, {"fit", "time"}, {"mode", "y"}, {"param", "K_I_y"},
                       {"withheld", false}, {"message", "K_I_y poorly determined"}}};
  std::vector<ReportRun> rs;
  rs.push_back({"P1", "external", 0, "r1", "completed", {{"time", "done", 1, result("time", 2.0, 0.2, 0.3)}}});
  rs.push_back({"P1", "external", 1, "r2", "completed", {{"time", "done", 2, flagged}}});
  const json rep = report({"external"}, {"P1"}, rs);
  const json& p1 = rep["participants"][0];
  const json& x = row(p1["table1"], "external", "time", "x");
  EXPECT_DOUBLE_EQ(x["K_P"].get<double>(), 2.0);
  EXPECT_EQ(x["withheld"]["K_P"], 1);
  EXPECT_EQ(x["withheld_reasons"], json::array({"input_clamped"}));
  const json& y = row(p1["table1"], "external", "time", "y");
  EXPECT_DOUBLE_EQ(y["K_P"].get<double>(), (4.0 + 16.0) / 2);  // not withheld: both runs
  EXPECT_EQ(y["withheld"]["K_D"], 1);
  EXPECT_EQ(y["withheld"]["K_I"], 0);  // poorly determined is marked on the run page, not withheld
  EXPECT_EQ(y["withheld_reasons"], json::array({"param_at_bound"}));
  // the overall row carries the counts too
  const json& ox = row(rep["overall"]["table1"], "external", "time", "x");
  EXPECT_EQ(ox["withheld"]["K_P"], 1);
  EXPECT_EQ(ox["withheld_reasons"], json::array({"input_clamped"}));
  // a row whose every run is withheld keeps its run count (the page says why, not "no runs")
  std::vector<ReportRun> only;
  only.push_back({"P1", "external", 0, "r2", "completed", {{"time", "done", 2, flagged}}});
  const json rep2 = report({"external"}, {"P1"}, only);
  const json& ax = row(rep2["participants"][0]["table1"], "external", "time", "x");
  EXPECT_TRUE(ax["K_P"].is_null());
  EXPECT_EQ(ax["runs"], 1);
  EXPECT_EQ(ax["withheld"]["K_P"], 1);
}

}  // namespace
}  // namespace rovlab::app

namespace rovlab::app {
namespace {

// a parameter of a manual-control model fit, as the analysis stores it
json mc_param(double value, const std::string& unit, bool at_bound = false) {
  return {{"value", value}, {"se", 0.05 * value}, {"ci", {0.9 * value, 1.1 * value}}, {"at_bound", at_bound}, {"unit", unit}};
}

// a manual_control block of the sample's shape (/work/mc-sample/manual_control.sample.json:
// forcing, confidence, modes {points, remnant, linear_share, crossover, models, warnings, units},
// warnings, elapsed_s, method): every mode with crossover omega_c / phase_margin, the crossover
// model's tau_e, the frequency-domain precision model's K_p (x; 2 K_p for y, 3 K_p for psi) and a
// time-domain precision fit whose values (all 99) must never enter the report
json mc_block(double omega_c, double pm, double tau_e, double kp, bool kp_at_bound = false) {
  json modes = json::object();
  for (const char* m : {"x", "y", "psi"}) {
    const std::string mode = m;
    const double k = mode == "x" ? kp : mode == "y" ? 2 * kp : 3 * kp;
    const std::string ku = mode == "psi" ? "deg/deg" : "deg/m";
    const json precision = {{"K_p", mc_param(k, ku, kp_at_bound)},
                            {"T_L", mc_param(0.5, "s")},
                            {"tau", mc_param(0.75, "s")},
                            {"omega_nm", mc_param(8.0, "rad/s")},
                            {"zeta_nm", mc_param(0.4, "1")}};
    json slow = precision;
    for (auto& [name, p] : slow.items()) p["value"] = 99.0;
    const json hp = {{"re", 1.4}, {"im", 0.05}, {"magnitude", 1.4}, {"phase_deg", -2.0}, {"radius", 0.1}};
    modes[mode] = {
        {"points",
         {{{"k", 1}, {"f_hz", 1.0 / 60}, {"omega", 2 * M_PI / 60}, {"channel", "target"}, {"H_p", hp},
           {"coherence", 0.9}, {"H_ol", hp}},
          {{"k", 16}, {"f_hz", 16.0 / 60}, {"omega", 32 * M_PI / 60}, {"channel", "disturbance"}, {"H_p", hp},
           {"coherence", 0.8}, {"H_ol", nullptr}}}},
        {"remnant", {{{"f_hz", 2.0 / 60}, {"power", 0.48}}}},
        {"linear_share", 0.8},
        {"crossover",
         {{"found", true}, {"omega_c", omega_c}, {"omega_c_se", 0.02}, {"phase_margin_deg", pm}, {"phase_margin_se", 3.0}}},
        {"models",
         {{{"model", "precision"}, {"domain", "frequency"}, {"ok", true}, {"message", ""}, {"params", precision},
           {"vaf_percent", 97.1}, {"cost", 12.0}, {"bic", 30.0}, {"curve", nullptr}},
          {{"model", "precision"}, {"domain", "time"}, {"ok", true}, {"message", ""}, {"params", slow},
           {"vaf_percent", 88.0}, {"cost", 1200.0}, {"bic", -300.0}, {"curve", nullptr}},
          {{"model", "crossover"}, {"domain", "frequency"}, {"ok", true}, {"message", ""},
           {"params", {{"omega_c", mc_param(omega_c, "rad/s")}, {"tau_e", mc_param(tau_e, "s")}}},
           {"vaf_percent", 91.0}, {"cost", 20.0}, {"bic", 40.0}, {"curve", nullptr}}}},
        {"warnings", json::array()},
        {"units", {{"H_p", ku}, {"H_ol", "1"}, {"remnant", "deg^2"}, {"omega", "rad/s"}}}};
  }
  return {{"forcing",
           {{"measurement_time", 60.0}, {"base_hz", 1.0 / 60}, {"start", 20}, {"periods", 4},
            {"target", {{"x", {1, 4}}, {"y", {2, 5}}, {"psi", {3, 6}}}},
            {"disturbance", {{"x", {16}}, {"y", {17}}, {"psi", {18}}}}}},
          {"confidence", 0.95},
          {"modes", modes},
          {"warnings", json::array()},
          {"elapsed_s", 0.05},
          {"method", "multisine FRF"}};
}

// a frequency job's result (Table 1 rows too) that carries a manual_control block (or null)
json with_mc(json mc) {
  json r = result("frequency_complex", 1.0, 0.1, 0.2);
  r["manual_control"] = std::move(mc);
  return r;
}

const json& mc_row(const json& rows, const std::string& camera, const std::string& mode) {
  for (const auto& r : rows)
    if (r["camera"] == camera && r["mode"] == mode) return r;
  static const json none;
  ADD_FAILURE() << "no manual_control row " << camera << "/" << mode;
  return none;
}

TEST(ExperimentReport, NoForcingNoManualControlRows) {
  const json rep = report({"external", "inboard"}, {"P1", "P2"}, runs());
  for (const auto& p : rep["participants"]) EXPECT_EQ(p["manual_control"], json::array());
  EXPECT_EQ(rep["overall"]["manual_control"], json::array());
  EXPECT_EQ(report_csv(rep).find("manual_control"), std::string::npos);
}

TEST(ExperimentReport, ManualControlMeansPerParticipantAndOverall) {
  std::vector<ReportRun> rs;
  // P1 external: two runs with forcing (the second's K_p on a search bound), an older job of the
  // first run superseded by its newer one, a run whose analysis failed (null), an aborted run
  json old_mc = mc_block(9.0, 9.0, 9.0, 9.0);
  json second = mc_block(0.40, 41.0, 1.1, 1.6, true);
  second["modes"]["y"]["crossover"]["found"] = false;  // y: |H_ol| never crossed 1
  second["modes"]["psi"]["models"][2]["ok"] = false;   // psi: the crossover fit failed
  rs.push_back({"P1", "external", 0, "r1", "completed",
                 {done(1, "time", result("time", 1.0, 0.1, 0.2)), done(2, "frequency", with_mc(old_mc)),
                  done(3, "frequency", with_mc(mc_block(0.36, 45.0, 0.9, 1.4)))}});
  rs.push_back({"P1", "external", 1, "r2", "completed", {done(4, "frequency", with_mc(second))}});
  rs.push_back({"P1", "external", 2, "r3", "completed", {done(5, "frequency", with_mc(nullptr))}});
  rs.push_back({"P1", "external", 3, "r4", "aborted", {done(6, "frequency", with_mc(mc_block(50, 50, 50, 50)))}});
  // P1 inboard: a run without forcing; P2 external: one run
  rs.push_back({"P1", "inboard", 4, "r5", "completed", {done(7, "frequency", result("frequency_complex", 1.0, 0.1, 0.2))}});
  rs.push_back({"P2", "external", 0, "r6", "completed", {done(8, "frequency", with_mc(mc_block(0.30, 50.0, 0.7, 1.0)))}});
  const json rep = report({"external", "inboard"}, {"P1", "P2"}, rs);

  const json& p1 = rep["participants"][0]["manual_control"];
  ASSERT_EQ(p1.size(), 3u);  // external x, y, psi; no inboard rows (no forcing there)
  const json& x = mc_row(p1, "external", "x");
  EXPECT_EQ(x["runs"], 2);  // r3's analysis failed, r4 aborted
  EXPECT_EQ(x["domain"], "frequency");
  EXPECT_NEAR(x["omega_c"].get<double>(), 0.38, 1e-12);
  // two runs: the t interval of their mean, 0.38 -/+ 12.7062 * 0.02 * sqrt(2) / sqrt(2)
  EXPECT_NEAR(x["omega_c_ci95"][0].get<double>(), 0.38 - 12.7062 * 0.02, 1e-9);
  EXPECT_NEAR(x["phase_margin_deg"].get<double>(), 43.0, 1e-12);
  EXPECT_NEAR(x["tau_e"].get<double>(), 1.0, 1e-12);
  // K_p: the run on a bound is left out; one value of two runs has no interval (as in Table 1)
  EXPECT_DOUBLE_EQ(x["K_p"].get<double>(), 1.4);
  EXPECT_TRUE(x["K_p_ci95"].is_null());
  EXPECT_EQ(x["excluded"]["K_p"], 1);
  EXPECT_EQ(x["excluded"]["omega_c"], 0);
  EXPECT_EQ(x["excluded_reasons"], json::array({"at_bound"}));
  // the frequency-domain precision model, not the time-domain one (99)
  EXPECT_DOUBLE_EQ(x["T_L"].get<double>(), 0.5);
  EXPECT_DOUBLE_EQ(x["tau"].get<double>(), 0.75);
  EXPECT_DOUBLE_EQ(x["omega_nm"].get<double>(), 8.0);
  EXPECT_EQ(x["units"]["omega_c"], "rad/s");
  EXPECT_EQ(x["units"]["phase_margin_deg"], "deg");
  EXPECT_EQ(x["units"]["K_p"], "deg/m");
  EXPECT_EQ(x["units"]["tau_e"], "s");
  // y: no crossover in the second run -> omega_c and phase margin of the first alone
  const json& y = mc_row(p1, "external", "y");
  EXPECT_DOUBLE_EQ(y["omega_c"].get<double>(), 0.36);
  EXPECT_TRUE(y["omega_c_ci95"].is_null());  // one value of two runs: no interval
  EXPECT_EQ(y["excluded"]["omega_c"], 1);
  EXPECT_EQ(y["excluded"]["phase_margin_deg"], 1);
  EXPECT_NEAR(y["tau_e"].get<double>(), 1.0, 1e-12);
  EXPECT_DOUBLE_EQ(y["K_p"].get<double>(), 2.8);
  EXPECT_EQ(y["excluded_reasons"], json::array({"at_bound", "no_crossover"}));
  // psi: the crossover fit failed in the second run
  const json& psi = mc_row(p1, "external", "psi");
  EXPECT_DOUBLE_EQ(psi["tau_e"].get<double>(), 0.9);
  EXPECT_EQ(psi["excluded"]["tau_e"], 1);
  EXPECT_EQ(psi["units"]["K_p"], "deg/deg");

  // P2's one run: each model parameter with its fit's own interval; the crossover has an se only
  const json& p2x = mc_row(rep["participants"][1]["manual_control"], "external", "x");
  EXPECT_EQ(p2x["runs"], 1);
  EXPECT_NEAR(p2x["K_p_ci95"][0].get<double>(), 0.9, 1e-12);
  EXPECT_NEAR(p2x["K_p_ci95"][1].get<double>(), 1.1, 1e-12);
  EXPECT_NEAR(p2x["tau_e_ci95"][1].get<double>(), 0.77, 1e-12);
  EXPECT_TRUE(p2x["omega_c_ci95"].is_null());
  EXPECT_EQ(p2x["excluded_reasons"], json::array());

  // over participants: P1 0.38, P2 0.30 -> 0.34, sd sqrt(0.0032)
  const json& o = rep["overall"]["manual_control"];
  ASSERT_EQ(o.size(), 3u);
  const json& ox = mc_row(o, "external", "x");
  EXPECT_NEAR(ox["omega_c"].get<double>(), 0.34, 1e-12);
  EXPECT_NEAR(ox["omega_c_sd"].get<double>(), std::sqrt(0.0032), 1e-12);
  EXPECT_NEAR(ox["K_p"].get<double>(), 1.2, 1e-12);
  EXPECT_EQ(ox["participants"], 2);
  EXPECT_EQ(ox["runs"], 3);
  EXPECT_EQ(ox["excluded"]["K_p"], 1);

  // the CSV carries the rows (7 quantities each) beside Tables 1-3
  const std::string csv = report_csv(rep);
  EXPECT_NE(csv.find("\nmanual_control,P1,external,frequency,x,K_p,1.4,,,,deg/m,2,1\n"), std::string::npos)
      << csv;
  const std::string overall_line = "\nmanual_control,overall,external,frequency,x,omega_c,";
  const std::size_t overall_at = csv.find(overall_line);
  ASSERT_NE(overall_at, std::string::npos);
  EXPECT_NEAR(std::stod(csv.substr(overall_at + overall_line.size())), 0.34, 1e-12);  // its shortest exact form
  std::size_t mc_lines = 0;
  for (std::size_t at = csv.find("\nmanual_control,"); at != std::string::npos; at = csv.find("\nmanual_control,", at + 1))
    ++mc_lines;
  EXPECT_EQ(mc_lines, 7u * (3u + 3u + 3u));  // P1, P2, overall: 3 modes each
}

}  // namespace
}  // namespace rovlab::app

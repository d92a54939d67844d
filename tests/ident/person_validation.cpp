// person_validation: the synthetic-person validation of the identification (issue 12, item 7).
//
//   person_validation [--people N] [--time-scale K] [--seed S] [--duration D] [--parallel P]
//                     [--no-unidentifiable] [--json OUT]
//                     [--check] [--max-kp-error R] [--max-delay-error S] [--min-coverage C]
//                     [--require-flags] [--remnant-scale S] [--no-lag] [--noise-seed N]
//
// Starts the real `rovlab serve` (127.0.0.1, port 0, a temporary data folder, one job worker,
// an admin key), drives a family of scripted people through it over WebSockets on a session
// clock at K x real time, waits for the automatic identification jobs of every run, fetches
// their results over the API and prints, per person and job and overall, the true and
// identified gains and delays, relative errors, 95 % interval coverage and the flags and
// warnings raised, with pass/fail against the bars (K_P within 15 %, total delay within
// 0.05 s, coverage >= 85 %, every unidentifiable run flagged). With --check the exit status is 1
// when a bar (at the thresholds given) fails; without it 0 (a benchmark, not a test); 2 when the
// server or a run could not be driven.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <functional>
#include <future>
#include <iostream>
#include <map>
#include <mutex>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "../server/test_client.hpp"
#include "synthetic_person.hpp"
#include "validation_util.hpp"

namespace {

using nlohmann::json;
using rovlab::synth::Heading;
using rovlab::synth::PersonSpec;
using rovlab::synth::RunOutcome;
using rovlab::synth::fmt;
using rovlab::synth::pct;

constexpr const char* kAdminKey = "person-validation-admin-key-0123456789";
const char* const kModes[3] = {"x", "y", "psi"};

struct Options {
  int people = 20;
  double time_scale = 10.0;
  std::uint64_t seed = 1;
  double duration = 120.0;
  int parallel = 2;
  bool unidentifiable = true;
  std::string json_out;
  bool check = false;
  double max_kp_error = 0.15;
  double max_delay_error = 0.05;
  double min_coverage = 0.85;
  double min_share = 1.0;  // share of the K_P and delay checks that must hold (the bar: all)
  bool require_flags = false;
  std::string subset;  // "external-held": only the external camera on a random path, heading held
  std::string keep_db;  // --keep-db FILE: a copy of the server's database at the end (the runs, to re-fit)
  // diagnostics: what the identification's misses come from (core/IDENTIFICATION.md, "Known gaps")
  double remnant_scale = 1.0;  // --remnant-scale S: every person's remnant share times S (0: none)
  bool no_lag = false;         // --no-lag: people without a neuromuscular lag
  // --noise-seed N: the same people with another remnant realisation (0: the family's own), to
  // tell a bias from the spread of one realisation
  std::uint64_t noise_seed = 0;
};

[[noreturn]] void usage(const std::string& why) {
  std::cerr << "person_validation: " << why << "\n"
            << "usage: person_validation [--people N] [--time-scale K] [--seed S] [--duration D] [--parallel P]\n"
            << "                         [--no-unidentifiable] [--json OUT] [--check] [--max-kp-error R]\n"
            << "                         [--max-delay-error S] [--min-coverage C] [--require-flags]\n"
            << "                         [--min-share F] [--subset external-held] [--keep-db FILE]\n"
            << "                         [--remnant-scale S] [--no-lag] [--noise-seed N]\n";
  std::exit(2);
}

Options parse(int argc, char** argv) {
  Options o;
  // each option's field, by the field's type; a switch sets its field true
  const std::map<std::string, int*> whole = {{"--people", &o.people}, {"--parallel", &o.parallel}};
  const std::map<std::string, double*> real = {
      {"--time-scale", &o.time_scale}, {"--duration", &o.duration}, {"--max-kp-error", &o.max_kp_error},
      {"--max-delay-error", &o.max_delay_error}, {"--min-coverage", &o.min_coverage},
      {"--min-share", &o.min_share}, {"--remnant-scale", &o.remnant_scale}};
  const std::map<std::string, std::string*> text = {
      {"--json", &o.json_out}, {"--subset", &o.subset}, {"--keep-db", &o.keep_db}};
  const std::map<std::string, bool*> flag = {
      {"--check", &o.check}, {"--require-flags", &o.require_flags}, {"--no-lag", &o.no_lag}};
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto val = [&]() -> std::string {
      if (i + 1 >= argc) usage(a + " needs a value");
      return argv[++i];
    };
    try {
      if (whole.count(a)) *whole.at(a) = std::stoi(val());
      else if (real.count(a)) *real.at(a) = std::stod(val());
      else if (text.count(a)) *text.at(a) = val();
      else if (flag.count(a)) *flag.at(a) = true;
      else if (a == "--seed") o.seed = std::stoull(val());
      else if (a == "--noise-seed") o.noise_seed = std::stoull(val());
      else if (a == "--no-unidentifiable") o.unidentifiable = false;
      else if (a == "--help" || a == "-h") usage("the synthetic-person validation of the identification");
      else usage("unknown option " + a);
    } catch (const std::invalid_argument&) {
      usage(a + ": not a number");
    } catch (const std::out_of_range&) {
      usage(a + ": out of range");
    }
  }
  if (o.people < 0 || o.people > 200) usage("--people is 0..200");
  if (!(o.time_scale >= 1 && o.time_scale <= 20)) usage("--time-scale is 1..20");
  if (!(o.duration >= 10 && o.duration <= 600)) usage("--duration is 10..600 s");
  if (o.parallel < 1 || o.parallel > 8) usage("--parallel is 1..8");
  if (!o.subset.empty() && o.subset != "external-held") usage("--subset is external-held");
  if (!(o.remnant_scale >= 0 && o.remnant_scale <= 4)) usage("--remnant-scale is 0..4");
  return o;
}

json api(unsigned short port, const std::string& method, const std::string& target) {
  return rovlab::synth::admin_call(port, kAdminKey, method, target);
}

// every string under a key that names flags or warnings, anywhere in the document, with its path
void collect(const json& j, const std::string& path, std::vector<std::string>& flags, std::vector<std::string>& warnings) {
  if (j.is_object()) {
    for (const auto& [k, v] : j.items()) {
      const bool is_flag = k.find("flag") != std::string::npos;
      const bool is_warning = k.find("warning") != std::string::npos;
      if ((is_flag || is_warning) && (v.is_array() || v.is_object() || v.is_string())) {
        std::vector<std::string> items;
        if (v.is_array()) {
          for (const auto& x : v) items.push_back(x.is_string() ? x.get<std::string>() : x.dump());
        } else if (v.is_object()) {
          for (const auto& [fk, fv] : v.items())
            if (!(fv.is_boolean() && !fv.get<bool>()) && !fv.is_null()) items.push_back(fk + (fv.is_boolean() ? "" : "=" + fv.dump()));
        } else {
          items.push_back(v.get<std::string>());
        }
        for (auto& s : items) (is_flag ? flags : warnings).push_back(s);
        continue;
      }
      if (k == "series" || k == "spectra" || k == "pose" || k == "delta_deg") continue;
      collect(v, path + "/" + k, flags, warnings);
    }
  } else if (j.is_array()) {
    for (std::size_t i = 0; i < j.size() && i < 64; ++i) collect(j[i], path + "/" + std::to_string(i), flags, warnings);
  }
}

struct Estimate {
  bool have = false;
  double value = NAN, lo = NAN, hi = NAN;
  bool at_bound = false, poorly = false;
};

// one identification job of one person
struct JobView {
  std::string domain;  // time | frequency
  std::string status, error;
  bool converged = true;
  std::array<Estimate, 3> K_P, K_I, K_D;
  Estimate T_dh, T_hat, g;
  double T_d = 0.5;
  bool delay_fitted = false, nm_fitted = false;
  std::vector<std::string> flags, warnings;
  // the result's flags as the document gives them ({code, fit, mode, param, withheld}), those of
  // the fit this view reads ("time" or "frequency_complex") or of no fit (the data's)
  std::vector<json> own_flags;
  std::string fit_name;
  // the whole result is flagged: failed, not converged, any flag, the delay at its bound
  bool flagged_run() const { return status != "done" || !converged || !flags.empty() || T_dh.at_bound; }
  bool flagged() const { return flagged_run() || K_P[0].at_bound || K_P[1].at_bound || K_P[2].at_bound; }
  // is this value not a result as reported: the job failed or did not converge, the value sits on a
  // bound, or a flag of its fit names it (param), withholds its mode, or withholds the whole fit.
  // Flags on other parameters (a poorly determined K_I, say) or on another mode leave it standing.
  bool questioned(const std::string& param, const std::string& mode, bool at_bound) const {
    if (status != "done" || !converged || at_bound) return true;
    for (const json& f : own_flags) {
      const std::string fp = f["param"].is_string() ? f["param"].get<std::string>() : "";
      const std::string fm = f["mode"].is_string() ? f["mode"].get<std::string>() : "";
      const bool withheld = f.value("withheld", false);
      if (fp == param) return true;
      if (withheld && fp.empty() && (fm.empty() || fm == mode)) return true;
      if (f.value("code", "") == "not_converged") return true;
    }
    return false;
  }
  bool kp_questioned(int m) const { return questioned(std::string("K_P_") + kModes[m], kModes[m], K_P[std::size_t(m)].at_bound); }
  bool delay_questioned() const { return questioned("T_dh", "", T_dh.at_bound) || questioned("T_hat", "", false); }
  std::string reasons() const {
    std::string r;
    auto add = [&r](const std::string& s) { r += (r.empty() ? "" : ", ") + s; };
    if (status != "done") add("job " + status);
    if (!converged) add("not converged");
    if (!flags.empty()) add(std::to_string(flags.size()) + " flag(s)");
    if (T_dh.at_bound) add("T_dh at bound");
    for (int m = 0; m < 3; ++m)
      if (K_P[std::size_t(m)].at_bound) add(std::string("K_P_") + kModes[m] + " at bound");
    return r;
  }
};

Estimate from_param(const json& p) {
  Estimate e;
  e.have = p.contains("value") && p["value"].is_number();
  if (e.have) e.value = p["value"].get<double>();
  if (p.contains("ci95") && p["ci95"].is_array() && p["ci95"].size() == 2 && p["ci95"][0].is_number() && p["ci95"][1].is_number()) {
    e.lo = p["ci95"][0].get<double>();
    e.hi = p["ci95"][1].get<double>();
  }
  e.at_bound = p.value("at_bound", false);
  e.poorly = p.value("poorly_determined", false);
  return e;
}

JobView view_job(const json& job) {
  JobView v;
  v.status = job.value("status", "");
  v.error = job["error"].is_string() ? job["error"].get<std::string>() : "";
  const json opts = job.value("options", json::object());
  v.domain = opts.value("method", "both");
  if (v.status != "done" || !job.contains("result") || !job["result"].is_object()) return v;
  const json& r = job["result"];
  if (r.contains("request")) v.T_d = r["request"].value("video_delay", 0.5);
  v.converged = r.value("converged", true);
  // the fit of this job's domain: the time-domain one, or the complex spectrum fit
  const json* fit = nullptr;
  if (v.domain == "frequency") {
    if (r.contains("frequency_complex") && r["frequency_complex"].is_object()) fit = &r["frequency_complex"];
  } else if (r.contains("time_domain") && r["time_domain"].is_object()) {
    fit = &r["time_domain"];
  }
  if (!fit && r.contains("models") && !r["models"].empty()) fit = &r["models"][0];
  if (fit && fit->contains("pid")) {
    const json& pid = (*fit)["pid"];
    for (int m = 0; m < 3; ++m) {
      // one value per mode: {"x","y","psi"} (identification.schema.json modes3), or [x, y, psi]
      auto put = [&](const char* k, std::array<Estimate, 3>& a) {
        if (!pid.contains(k)) return;
        const json& g = pid[k];
        const json* val = g.is_object() && g.contains(kModes[m]) ? &g[kModes[m]]
                          : g.is_array() && g.size() == 3    ? &g[std::size_t(m)]
                                                             : nullptr;
        if (val && val->is_number()) {
          a[m].have = true;
          a[m].value = val->get<double>();
        }
      };
      put("K_P", v.K_P);
      put("K_I", v.K_I);
      put("K_D", v.K_D);
    }
    if (pid.contains("T_dh") && pid["T_dh"].is_number()) v.T_dh = {true, pid["T_dh"].get<double>()};
    if (pid.contains("T_hat") && pid["T_hat"].is_number()) v.T_hat = {true, pid["T_hat"].get<double>()};
    if (pid.contains("feedforward_gain") && pid["feedforward_gain"].is_number()) v.g = {true, pid["feedforward_gain"].get<double>()};
  }
  // parameters with intervals, where the fit gives them (any parameter list of the fit)
  if (fit && fit->contains("parameters") && (*fit)["parameters"].is_array()) {
    for (const json& p : (*fit)["parameters"]) {
      const std::string name = p.value("name", "");
      const Estimate e = from_param(p);
      for (int m = 0; m < 3; ++m) {
        if (name == std::string("K_P_") + kModes[m]) v.K_P[m] = e;
        if (name == std::string("K_I_") + kModes[m]) v.K_I[m] = e;
        if (name == std::string("K_D_") + kModes[m]) v.K_D[m] = e;
      }
      if (name == "T_dh") {
        v.T_dh = e;
        v.delay_fitted = true;
      }
      if (name == "T_hat") v.T_hat = e;
      if (name == "g") v.g = e;
      if (name.find("nm") != std::string::npos || name.find("omega") != std::string::npos) v.nm_fitted = true;
    }
  }
  collect(r, "", v.flags, v.warnings);
  v.fit_name = v.domain == "frequency" ? "frequency_complex" : "time";
  if (r.contains("flags") && r["flags"].is_array())
    for (const json& f : r["flags"])
      if (f.is_object() && (!f["fit"].is_string() || f["fit"] == v.fit_name)) v.own_flags.push_back(f);
  // warnings repeat between the document and the fit: keep each once
  std::set<std::string> seen;
  std::vector<std::string> w;
  for (auto& s : v.warnings)
    if (seen.insert(s).second) w.push_back(s);
  v.warnings = std::move(w);
  return v;
}

struct PersonResult {
  PersonSpec spec;
  RunOutcome run;
  std::vector<JobView> jobs;
};

// which modes of this person the K_P bar applies to: tracked against a reference the frames
// show (x, y on a random path; psi only when its intended heading is visible and moves)
std::array<bool, 3> excited(const PersonResult& r) {
  const bool comparable = r.spec.expect == "identifiable" && r.run.reference_visible &&
                          (r.spec.mission == "random" || r.run.used_target);
  std::array<bool, 3> e{comparable, comparable && !r.spec.sway_unused,
                        comparable && r.spec.heading == Heading::kTracked && r.run.heading_visible &&
                            (r.spec.mission == "random" ? r.run.used_target : true)};
  return e;
}

struct Tally {
  int kp_n = 0, kp_ok = 0, delay_n = 0, delay_ok = 0, cov_n = 0, cov_ok = 0;
  int unid_n = 0, unid_flagged = 0, clean_n = 0, clean_flagged = 0, invisible_n = 0, invisible_flagged = 0;
  // what the intervals say the data allow: the count within the bar that an unbiased estimator
  // with each result's own standard error (its 95 % half-width / 1.96) would reach on average,
  // P(|N(0, se^2)| <= bar) summed; and the results whose interval fixes them to within the bar
  // (half-width <= bar), with how many of those are within it
  double kp_expected = 0, delay_expected = 0;
  int kp_precise = 0, kp_precise_ok = 0, delay_precise = 0, delay_precise_ok = 0;
  // each counted result's standard error and bar, to project what a longer window would allow
  std::vector<std::pair<double, double>> kp_se_bar, delay_se_bar;
};

// P(|N(0, se^2)| <= bar) for an estimate with 95 % interval [lo, hi]; 0 without one
double within_probability(double lo, double hi, double bar) {
  const double se = (hi - lo) / (2 * 1.96);
  if (!std::isfinite(se)) return 0.0;
  if (se <= 0) return 1.0;
  return std::erf(bar / (se * std::sqrt(2.0)));
}

// What a longer identification window would allow, projected from the results' own standard
// errors (each times sqrt(W0 / W): the same path statistics, more of them) -- the expected counts
// within the bars, and the probability that every counted K_P and delay is within (the issue's
// bar), for windows of 400 s (the paper's whole run), 1000 s and 2000 s
std::string projection(const Tally& t, double w0) {
  std::ostringstream o;
  o << "    the same with a longer window (each standard error x sqrt(" << fmt(w0, 0)
    << " s / W)): expected K_P, delay within; P(all of them within)\n     ";
  std::vector<double> windows{w0};
  for (const double w : {400.0, 1000.0, 2000.0})
    if (w > w0) windows.push_back(w);
  for (const double w : windows) {
    const double f = std::sqrt(w0 / w);
    double kp = 0, dl = 0, all = 1;
    for (const auto& [se, bar] : t.kp_se_bar) {
      const double p = se > 0 ? std::erf(bar / (se * f * std::sqrt(2.0))) : 1.0;
      kp += p;
      all *= p;
    }
    for (const auto& [se, bar] : t.delay_se_bar) {
      const double p = se > 0 ? std::erf(bar / (se * f * std::sqrt(2.0))) : 1.0;
      dl += p;
      all *= p;
    }
    o << " " << fmt(w, 0) << " s: " << fmt(kp, 1) << ", " << fmt(dl, 1) << "; " << fmt(all, 4) << ";";
  }
  o << "\n";
  return o.str();
}

}  // namespace

int main(int argc, char** argv) {
  const Options opt = parse(argc, argv);
  const auto t_begin = std::chrono::steady_clock::now();
  std::vector<PersonSpec> family = rovlab::synth::person_family(opt.people, opt.seed, opt.duration, opt.unidentifiable);
  if (opt.subset == "external-held") {
    // the people today's identification can follow (the reference it assumes is what frames show):
    // drawn until --people of them are found, the unidentifiable ones kept
    std::vector<PersonSpec> all = rovlab::synth::person_family(8 * opt.people, opt.seed, opt.duration, opt.unidentifiable);
    family.clear();
    for (const PersonSpec& p : all)
      if ((p.expect != "identifiable" ||
           (p.camera == "external" && p.mission == "random" && p.heading == Heading::kHeld)) &&
          (p.expect != "identifiable" ? true : int(family.size()) < opt.people))
        family.push_back(p);
  }
  for (PersonSpec& p : family) {
    p.remnant_share *= opt.remnant_scale;
    if (opt.no_lag) p.nm_order = 0;
    if (opt.noise_seed) p.seed = p.seed * 1000003 + opt.noise_seed;
  }
  rovlab::test::TempDir dir;
  std::unique_ptr<rovlab::test::ServerProcess> server;
  try {
    server = std::make_unique<rovlab::test::ServerProcess>(
        dir.path(), std::vector<std::string>{"--workers", "1", "--admin-key", kAdminKey, "--input-rate", "4000",
                                             "--max-message", "16384"});
  } catch (const std::exception& e) {
    std::cerr << "person_validation: " << e.what() << "\n";
    return 2;
  }
  const unsigned short port = server->port();
  std::cout << "person_validation: " << family.size() << " people, time scale " << opt.time_scale << ", seed "
            << opt.seed << ", " << opt.duration << " s runs, server " << server->url() << "\n";

  // the runs, a few at a time
  std::vector<PersonResult> results(family.size());
  std::mutex io;
  std::size_t next = 0;
  auto worker = [&] {
    for (;;) {
      std::size_t i;
      {
        std::lock_guard<std::mutex> l(io);
        if (next >= family.size()) return;
        i = next++;
      }
      results[i].spec = family[i];
      results[i].run = rovlab::synth::run_person(port, kAdminKey, family[i], opt.time_scale);
      std::lock_guard<std::mutex> l(io);
      const RunOutcome& o = results[i].run;
      std::cout << "  ran " << family[i].name << ": " << (o.error.empty() ? o.end_status : "ERROR " + o.error) << ", "
                << fmt(o.t_sim, 1) << " s simulated in " << fmt(o.wall_s, 1) << " s wall, " << o.inputs_sent
                << " inputs, " << o.frames_seen << " frames\n"
                << std::flush;
    }
  };
  std::vector<std::thread> threads;
  for (int k = 0; k < opt.parallel; ++k) threads.emplace_back(worker);
  for (auto& t : threads) t.join();
  bool infra_error = false;
  for (const auto& r : results)
    if (r.run.run_id.empty() || r.run.end_status != "completed") {
      infra_error = true;
      std::cerr << "person_validation: " << r.spec.name << " did not complete: " << r.run.error << "\n";
    }

  // the automatic jobs: wait until every run's jobs have ended
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::minutes(20);
  for (auto& r : results) {
    if (r.run.run_id.empty()) continue;
    for (;;) {
      const json list = api(port, "GET", "/api/jobs?run_id=" + r.run.run_id + "&limit=50");
      bool all_ended = !list["jobs"].empty();
      for (const json& j : list["jobs"]) {
        const std::string s = j.value("status", "");
        all_ended = all_ended && (s == "done" || s == "failed" || s == "cancelled");
      }
      if (all_ended) {
        std::vector<json> jobs(list["jobs"].begin(), list["jobs"].end());
        std::sort(jobs.begin(), jobs.end(), [](const json& a, const json& b) { return a["id"] < b["id"]; });
        for (const json& j : jobs)
          r.jobs.push_back(view_job(api(port, "GET", "/api/jobs/" + std::to_string(j["id"].get<long>()))));
        break;
      }
      if (std::chrono::steady_clock::now() > deadline) {
        std::cerr << "person_validation: the jobs of " << r.spec.name << " did not end in 20 minutes\n";
        infra_error = true;
        break;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(250));
    }
  }

  // the table
  Tally tally[2];  // time, frequency
  json out = json::array();
  std::cout << "\nper person (truth | identified per job: K_P x, y, psi with relative error and whether the 95% "
               "interval covers the truth; total delay T = T_d + T_dh)\n";
  for (const auto& r : results) {
    const PersonSpec& s = r.spec;
    const double T_pure = s.total_delay(r.run.video_delay), T_eff = s.effective_delay(r.run.video_delay);
    const auto ex = excited(r);
    std::cout << "\n" << s.name << "  " << s.camera << " " << s.mission << " heading "
              << (s.heading == Heading::kTracked ? "tracked" : "held") << ", " << s.duration << " s, tau "
              << fmt(s.tau, 2) << " s, nm "
              << (s.nm_order == 1   ? "1st " + fmt(s.tau_nm, 2) + " s"
                  : s.nm_order == 2 ? "2nd w " + fmt(s.omega_nm, 1) + " z " + fmt(s.zeta_nm, 2)
                                    : std::string("none"))
              << ", remnant " << fmt(100 * s.remnant_share, 0) << "% (achieved " << fmt(100 * r.run.remnant_share, 0)
              << "%), g " << fmt(s.g, 2) << ", clamped " << fmt(100 * r.run.clamped_share, 0) << "% ["
              << s.expect << (r.run.used_target ? ", target field" : ", no target field")
              << (ex[0] ? "" : ", reference not what the fit assumes") << "]\n";
    std::cout << "  truth      K_P " << fmt(s.K_P[0]) << " " << fmt(s.K_P[1]) << " " << fmt(s.K_P[2]) << "  K_I "
              << fmt(s.K_I[0], 4) << " " << fmt(s.K_I[1], 4) << " " << fmt(s.K_I[2], 4) << "  K_D " << fmt(s.K_D[0])
              << " " << fmt(s.K_D[1]) << " " << fmt(s.K_D[2]) << "  T " << fmt(T_pure) << " s (with the lag "
              << fmt(T_eff) << " s)\n";
    json pj = {{"name", s.name}, {"camera", s.camera}, {"mission", s.mission}, {"expect", s.expect},
               {"heading", s.heading == Heading::kTracked ? "tracked" : "held"}, {"run_id", r.run.run_id},
               {"truth", {{"K_P", s.K_P}, {"K_I", s.K_I}, {"K_D", s.K_D}, {"tau", s.tau}, {"T", T_pure}, {"T_effective", T_eff},
                          {"g", s.g}, {"nm_order", s.nm_order}, {"remnant_share", s.remnant_share}}},
               {"excited", ex}, {"jobs", json::array()}};
    for (const JobView& j : r.jobs) {
      const int d = j.domain == "frequency" ? 1 : 0;
      Tally& t = tally[d];
      const bool flagged = j.flagged();
      std::cout << "  " << (d ? "frequency " : "time      ");
      json jj = {{"domain", j.domain}, {"status", j.status}, {"flagged", flagged}, {"flag_reasons", j.reasons()},
                 {"flags", j.flags}, {"warnings", j.warnings}};
      if (j.status != "done") {
        std::cout << j.status << ": " << j.error << "\n";
        // an identifiable run without a result misses every bar
        for (int m = 0; m < 3; ++m) t.kp_n += ex[m];
        t.delay_n += ex[0];
      } else {
        // the delay truth: pure when the fit has a neuromuscular structure, else the lag's equivalent
        const double T_true = j.nm_fitted ? T_pure : T_eff;
        const double T_id = j.T_d + j.T_dh.value;
        std::cout << "K_P";
        for (int m = 0; m < 3; ++m) {
          const Estimate& e = j.K_P[m];
          const double rel = (e.value - s.K_P[m]) / s.K_P[m];
          const bool has_ci = std::isfinite(e.lo);
          const bool covers = has_ci && e.lo <= s.K_P[m] && s.K_P[m] <= e.hi;
          std::cout << " " << fmt(e.value) << " (" << pct(rel) << (has_ci ? covers ? " in" : " OUT" : "")
                    << (e.at_bound ? " BOUND" : "") << (ex[m] ? "" : " n/a") << ")";
          if (ex[m]) {
            // a K_P the result questions (a flag of its own, its mode or the fit withheld, no
            // convergence, a bound) counts as a miss; within the bar only if it stands
            ++t.kp_n;
            t.kp_ok += !j.kp_questioned(m) && std::abs(rel) <= opt.max_kp_error;
            if (has_ci) {
              ++t.cov_n;
              t.cov_ok += covers;
              const double bar = opt.max_kp_error * s.K_P[m];
              t.kp_expected += within_probability(e.lo, e.hi, bar);
              t.kp_se_bar.emplace_back((e.hi - e.lo) / (2 * 1.96), bar);
              if ((e.hi - e.lo) / 2 <= bar) {
                ++t.kp_precise;
                t.kp_precise_ok += std::abs(rel) <= opt.max_kp_error;
              }
            }
            const Estimate& kd = j.K_D[m];
            if (std::isfinite(kd.lo)) {
              ++t.cov_n;
              t.cov_ok += kd.lo <= s.K_D[m] && s.K_D[m] <= kd.hi;
            }
          }
        }
        std::cout << "  K_D " << fmt(j.K_D[0].value) << " " << fmt(j.K_D[1].value) << " " << fmt(j.K_D[2].value);
        std::cout << "  T " << fmt(T_id) << " s (" << (j.delay_fitted ? "fitted" : "fixed") << ", "
                  << (T_id >= T_true ? "+" : "") << fmt(T_id - T_true) << " s)";
        if (j.g.have) std::cout << "  g " << fmt(j.g.value, 2);
        std::cout << "\n";
        if (ex[0]) {
          ++t.delay_n;
          t.delay_ok += !j.delay_questioned() && std::abs(T_id - T_true) <= opt.max_delay_error;
          if (j.delay_fitted && std::isfinite(j.T_dh.lo)) {
            ++t.cov_n;
            const double dh = T_true - j.T_d;
            t.cov_ok += j.T_dh.lo <= dh && dh <= j.T_dh.hi;
            t.delay_expected += within_probability(j.T_dh.lo, j.T_dh.hi, opt.max_delay_error);
            t.delay_se_bar.emplace_back((j.T_dh.hi - j.T_dh.lo) / (2 * 1.96), opt.max_delay_error);
            if ((j.T_dh.hi - j.T_dh.lo) / 2 <= opt.max_delay_error) {
              ++t.delay_precise;
              t.delay_precise_ok += std::abs(T_id - T_true) <= opt.max_delay_error;
            }
          }
        }
        jj["K_P"] = {j.K_P[0].value, j.K_P[1].value, j.K_P[2].value};
        jj["K_D"] = {j.K_D[0].value, j.K_D[1].value, j.K_D[2].value};
        // the intervals (null where the result has none) and the truths they are scored against,
        // so that what the data allow can be recomputed from the JSON (e.g. for a longer window)
        auto ci = [](const Estimate& e) { return std::isfinite(e.lo) ? json{e.lo, e.hi} : json(nullptr); };
        jj["K_P_ci95"] = {ci(j.K_P[0]), ci(j.K_P[1]), ci(j.K_P[2])};
        jj["T_dh_ci95"] = j.delay_fitted ? ci(j.T_dh) : json(nullptr);
        jj["T_true"] = T_true;
        jj["T_d"] = j.T_d;
        jj["counted"] = {ex[0], ex[1], ex[2]};
        jj["T"] = T_id;
        jj["delay_fitted"] = j.delay_fitted;
      }
      if (s.expect != "identifiable") {
        ++t.unid_n;
        t.unid_flagged += flagged;
      } else if (!ex[0]) {
        ++t.invisible_n;
        t.invisible_flagged += flagged;
      } else {
        ++t.clean_n;
        t.clean_flagged += flagged;
      }
      std::cout << "             " << (flagged ? "FLAGGED (" + j.reasons() + ")" : std::string("not flagged"));
      for (const auto& f : j.flags) std::cout << " [flag " << f << "]";
      if (!j.warnings.empty()) std::cout << "; " << j.warnings.size() << " warning(s): " << j.warnings.front();
      for (std::size_t k = 1; k < j.warnings.size() && k < 3; ++k) std::cout << " | " << j.warnings[k];
      std::cout << "\n";
      pj["jobs"].push_back(jj);
    }
    out.push_back(pj);
  }

  // overall, per domain, against the bars
  bool pass = true;
  std::cout << "\noverall (modes counted: those tracked against a reference the frames show; a flagged or failed job "
               "of an identifiable person counts as a miss)\n";
  json overall = json::object();
  for (int d = 0; d < 2; ++d) {
    const Tally& t = tally[d];
    const char* name = d ? "frequency" : "time";
    auto share = [](int ok, int n) { return n ? double(ok) / n : NAN; };
    const bool kp = t.kp_n > 0 && share(t.kp_ok, t.kp_n) >= opt.min_share - 1e-12;
    const bool dl = t.delay_n > 0 && share(t.delay_ok, t.delay_n) >= opt.min_share - 1e-12;
    const bool cv = t.cov_n > 0 && share(t.cov_ok, t.cov_n) >= opt.min_coverage;
    const bool fl = t.unid_flagged == t.unid_n;
    std::cout << "  " << name << ":\n"
              << "    K_P within " << fmt(100 * opt.max_kp_error, 0) << "%: " << t.kp_ok << " of " << t.kp_n << " (bar "
              << fmt(100 * opt.min_share, 0) << "% of them)  " << (kp ? "PASS" : "FAIL") << "\n"
              << "    total delay within " << fmt(opt.max_delay_error, 3) << " s: " << t.delay_ok << " of " << t.delay_n
              << "  " << (dl ? "PASS" : "FAIL") << "\n"
              << "    what the intervals allow: an unbiased estimate with each result's own standard error would\n"
              << "      put K_P within the bar " << fmt(t.kp_expected, 1) << " of " << t.kp_n << " times and the delay "
              << fmt(t.delay_expected, 1) << " of " << t.delay_n << " on average\n"
              << projection(t, std::min(250.0, opt.duration))
              << "    results whose interval claims the bar (half-width within it): K_P " << t.kp_precise_ok << " of "
              << t.kp_precise << " within it, delay " << t.delay_precise_ok << " of " << t.delay_precise << "\n"
              << "    95% intervals covering the truth (K_P, K_D, T_dh): " << t.cov_ok << " of " << t.cov_n << " ("
              << fmt(100 * share(t.cov_ok, t.cov_n), 0) << "%, bar " << fmt(100 * opt.min_coverage, 0) << "%)  "
              << (t.cov_n == 0 ? "FAIL (no intervals)" : cv ? "PASS" : "FAIL") << "\n"
              << "    unidentifiable runs flagged: " << t.unid_flagged << " of " << t.unid_n << "  "
              << (fl ? "PASS" : "FAIL") << "\n"
              << "    identifiable runs flagged: " << t.clean_flagged << " of " << t.clean_n
              << "; runs whose reference frames do not show (marks without `target`, heading without it) flagged: "
              << t.invisible_flagged << " of " << t.invisible_n << "\n";
    overall[name] = {{"kp", {t.kp_ok, t.kp_n}}, {"delay", {t.delay_ok, t.delay_n}}, {"coverage", {t.cov_ok, t.cov_n}},
                     {"kp_expected", t.kp_expected}, {"delay_expected", t.delay_expected},
                     {"kp_precise", {t.kp_precise_ok, t.kp_precise}}, {"delay_precise", {t.delay_precise_ok, t.delay_precise}},
                     {"unidentifiable_flagged", {t.unid_flagged, t.unid_n}},
                     {"identifiable_flagged", {t.clean_flagged, t.clean_n}},
                     {"invisible_flagged", {t.invisible_flagged, t.invisible_n}}};
    if (opt.check) {
      // --check holds the time domain (the default method) to the thresholds given
      if (d == 0) pass = pass && kp && dl && cv && (!opt.require_flags || fl);
    }
  }
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_begin).count();
  std::cout << "\nwall time " << fmt(wall, 0) << " s\n";
  if (!opt.json_out.empty()) {
    std::ofstream f(opt.json_out);
    f << json({{"people", out}, {"overall", overall}, {"time_scale", opt.time_scale}, {"seed", opt.seed},
               {"duration", opt.duration}, {"wall_s", wall}})
             .dump(1)
      << "\n";
  }
  server->stop();
  if (!opt.keep_db.empty()) {
    std::error_code ec;
    std::filesystem::copy_file(dir.path() / "rovlab.db", opt.keep_db, std::filesystem::copy_options::overwrite_existing,
                               ec);
    std::cout << "database " << (ec ? "not kept: " + ec.message() : "kept in " + opt.keep_db) << "\n";
  }
  if (infra_error) return 2;
  if (opt.check && !pass) {
    std::cout << "person_validation: --check FAILED\n";
    return 1;
  }
  return 0;
}

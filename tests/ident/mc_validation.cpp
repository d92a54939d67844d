// mc_validation: the manual-control analysis checked on scripted people (issue 14).
//
//   mc_validation [--people N] [--time-scale K] [--seed S] [--parallel P] [--camera external|inboard|both]
//                 [--remnant-scale S] [--json OUT] [--check] [--max-param-error R]
//                 [--max-crossover-error R] [--min-frf-coverage C] [--min-param-share F] [--verbose]
//
// Starts the real `rovlab serve` (127.0.0.1, port 0, a temporary data folder, one job worker),
// drives scripted people (tests/ident/synthetic_person: an implementation of a human written apart
// from core, seeing only the `frame` messages over a WebSocket) through the multisine
// target-tracking preset, waits for each run's automatic identification jobs and reads their
// `manual_control` block. The people are compensatory (no feed-forward of the target's rate) and
// have no integral action, so each one is a simplified precision model with known parameters:
//   H_p(jw) = K_P (T_L jw + 1) e^(-jw tau_total) w_nm^2 / ((jw)^2 + 2 zeta w_nm jw + w_nm^2),
//   T_L = K_D / K_P, tau_total = T_d + the person's reaction delay.
// It prints per person and mode the FRF points against that truth (inside the confidence circle
// or not), the fitted precision model against the true parameters, and the crossover frequency and
// phase margin against the truth (the true H_p times the controlled element measured in the same
// run, crossing found on the same points), then the totals against the bars: the FRF
// within its region at >= 90 % of frequencies, K_p, T_L, tau, w_nm within 10 %, w_c and phi_m
// within 5 %. With --check the exit status is 1 when a bar fails; 2 when a run could not be driven.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <complex>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <map>
#include <mutex>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "../server/test_client.hpp"
#include "synthetic_person.hpp"
#include "validation_util.hpp"

namespace {

using nlohmann::json;
using rovlab::synth::PersonSpec;
using rovlab::synth::RunOutcome;
using rovlab::synth::fmt;
using rovlab::synth::pct;
using cplx = std::complex<double>;

constexpr const char* kAdminKey = "mc-validation-admin-key-0123456789abc";
constexpr double kPi = 3.14159265358979323846;
const char* const kModes[3] = {"x", "y", "psi"};

struct Options {
  int people = 6;
  double time_scale = 10.0;
  std::uint64_t seed = 1;
  int parallel = 2;
  std::string camera = "both";
  double remnant_scale = 1.0;
  std::string json_out;
  bool check = false;
  bool verbose = false;  // --verbose: every FRF point against the truth
  double max_param_error = 0.10;
  double max_crossover_error = 0.05;
  double min_frf_coverage = 0.90;
  double min_param_share = 1.0;  // share of the parameter checks that must hold (the bar: all)
};

[[noreturn]] void usage(const std::string& why) {
  std::cerr << "mc_validation: " << why << "\n"
            << "usage: mc_validation [--people N] [--time-scale K] [--seed S] [--parallel P]\n"
            << "                     [--camera external|inboard|both] [--remnant-scale S] [--json OUT]\n"
            << "                     [--check] [--max-param-error R] [--max-crossover-error R]\n"
            << "                     [--min-frf-coverage C] [--min-param-share F] [--verbose]\n";
  std::exit(2);
}

Options parse(int argc, char** argv) {
  Options o;
  const std::map<std::string, int*> whole = {{"--people", &o.people}, {"--parallel", &o.parallel}};
  const std::map<std::string, double*> real = {{"--time-scale", &o.time_scale},
                                               {"--remnant-scale", &o.remnant_scale},
                                               {"--max-param-error", &o.max_param_error},
                                               {"--max-crossover-error", &o.max_crossover_error},
                                               {"--min-frf-coverage", &o.min_frf_coverage},
                                               {"--min-param-share", &o.min_param_share}};
  const std::map<std::string, std::string*> text = {{"--json", &o.json_out}, {"--camera", &o.camera}};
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
      else if (a == "--seed") o.seed = std::stoull(val());
      else if (a == "--check") o.check = true;
      else if (a == "--verbose") o.verbose = true;
      else if (a == "--help" || a == "-h") usage("the manual-control analysis checked on scripted people");
      else usage("unknown option " + a);
    } catch (const std::invalid_argument&) {
      usage(a + ": not a number");
    } catch (const std::out_of_range&) {
      usage(a + ": out of range");
    }
  }
  if (o.people < 1 || o.people > 100) usage("--people is 1..100");
  if (!(o.time_scale >= 1 && o.time_scale <= 20)) usage("--time-scale is 1..20");
  if (o.parallel < 1 || o.parallel > 8) usage("--parallel is 1..8");
  if (o.camera != "external" && o.camera != "inboard" && o.camera != "both") usage("--camera is external, inboard or both");
  if (!(o.remnant_scale >= 0 && o.remnant_scale <= 4)) usage("--remnant-scale is 0..4");
  return o;
}

json api(unsigned short port, const std::string& method, const std::string& target) {
  return rovlab::synth::admin_call(port, kAdminKey, method, target);
}

// compensatory people with no integral action: a simplified precision model each. The ranges are
// those of person_family (tests/ident/synthetic_person.cpp) where they make sense for the task;
// the lead is positive on every axis (a precision model's T_L >= 0)
std::vector<PersonSpec> family(const Options& o, double duration) {
  std::mt19937_64 rng(o.seed);
  auto U = [&rng](double a, double b) { return std::uniform_real_distribution<double>(a, b)(rng); };
  std::vector<PersonSpec> out;
  for (int i = 0; i < o.people; ++i) {
    PersonSpec p;
    p.name = "M" + std::string(i < 9 ? "0" : "") + std::to_string(i + 1);
    p.camera = o.camera == "both" ? (i % 2 == 0 ? "external" : "inboard") : o.camera;
    p.mission = "multisine";
    p.duration = duration;
    p.tau = U(0.15, 0.35);
    p.nm_order = 2;
    p.omega_nm = U(6.0, 12.0);
    p.zeta_nm = U(0.3, 0.7);
    p.remnant_share = U(0.05, 0.2) * o.remnant_scale;
    p.remnant_tc = U(0.4, 1.5);
    p.g = 0.0;
    // tracking-task gains: the vehicle integrates the stick (H_c ~ Gamma / (jw)), so a person
    // who follows the forcing crosses over at K_P Gamma ~ 0.2-0.5 rad/s on x, y and ~0.6-1.1 on
    // psi, within the forced band; Table 1's K_P would cross over below its lowest frequency
    p.K_P = {U(6.0, 14.0), U(6.0, 14.0), U(0.8, 1.5)};
    p.K_I = {0.0, 0.0, 0.0};
    for (int m = 0; m < 3; ++m) p.K_D[std::size_t(m)] = p.K_P[std::size_t(m)] * U(0.2, 0.6);
    p.seed = o.seed * 1000 + std::uint64_t(i);
    p.path_seed = 11 + std::uint64_t(i);
    out.push_back(p);
  }
  return out;
}

struct Truth {
  double K_p, T_L, tau, omega_nm, zeta_nm;
};

// the scripted person's own describing function (what the FRF points are compared with): its
// error rate is a central difference over +/- kDiff, so its lead is T_L j sin(w d) / d; its law
// runs on substeps, evaluated at each one's midpoint and held over it (no delay to second order;
// evaluated at the end it led by half a substep), and each tick holds the value for its own instant
// (synthetic_person.cpp, kSendPeriod). It reads the error between frames (kFrameRate) by linear
// interpolation: a triangle of width 2 / kFrameRate, whose transform sinc^2(w / (2 kFrameRate))
// is the gain on average over where the instants fall between frames (0.995 at 7.5 rad/s). The
// rest is the precision model (the person integrates its neuromuscular lag exactly over each
// substep).
cplx person_describing_function(const Truth& t, double w) {
  constexpr double kDiff = 0.05, kFrameRate = 30.0;
  const cplx s(0, w);
  const cplx lead = 1.0 + t.T_L * cplx(0, std::sin(w * kDiff) / kDiff);
  const double x = w / (2 * kFrameRate), interp = x > 0 ? std::pow(std::sin(x) / x, 2) : 1.0;
  return interp * t.K_p * lead * std::exp(-t.tau * s) * (t.omega_nm * t.omega_nm) /
         (s * s + 2 * t.zeta_nm * t.omega_nm * s + t.omega_nm * t.omega_nm);
}

// the lowest crossing of |H| = 1 over the points (w, H), log-log interpolated, with the phase margin
// from the unwrapped phase interpolated in log w; false when |H| never crosses 1 downwards
bool crossing(const std::vector<std::pair<double, cplx>>& pts, double& wc, double& pm) {
  double prev_phase = 0;
  std::vector<double> phase;
  for (std::size_t i = 0; i < pts.size(); ++i) {
    double p = std::arg(pts[i].second) * 180 / kPi;
    if (i > 0) {
      while (p - prev_phase > 180) p -= 360;
      while (p - prev_phase < -180) p += 360;
    }
    phase.push_back(p);
    prev_phase = p;
  }
  for (std::size_t i = 1; i < pts.size(); ++i) {
    const double a = std::log(std::abs(pts[i - 1].second)), b = std::log(std::abs(pts[i].second));
    if (a >= 0 && b < 0) {
      const double r = a / (a - b);
      const double la = std::log(pts[i - 1].first), lb = std::log(pts[i].first);
      wc = std::exp(la + r * (lb - la));
      pm = 180 + phase[i - 1] + r * (phase[i] - phase[i - 1]);
      return true;
    }
  }
  return false;
}

struct Tally {
  int frf_n = 0, frf_in = 0;
  int param_n = 0, param_ok = 0;
  int domain_n[2] = {0, 0}, domain_ok[2] = {0, 0};  // the parameter checks per fit: frequency, time
  int cross_n = 0, cross_ok = 0;
};

}  // namespace

int main(int argc, char** argv) {
  const Options opt = parse(argc, argv);
  rovlab::test::TempDir dir;
  std::unique_ptr<rovlab::test::ServerProcess> server;
  try {
    server = std::make_unique<rovlab::test::ServerProcess>(
        dir.path(), std::vector<std::string>{"--workers", "1", "--admin-key", kAdminKey, "--input-rate", "4000",
                                             "--max-message", "16384"});
  } catch (const std::exception& e) {
    std::cerr << "mc_validation: " << e.what() << "\n";
    return 2;
  }
  const unsigned short port = server->port();
  double duration = 0;
  try {
    duration = api(port, "GET", "/api/scenarios/multisine_target_external").value("duration", 0.0);
  } catch (const std::exception& e) {
    std::cerr << "mc_validation: " << e.what() << "\n";
    return 2;
  }
  const std::vector<PersonSpec> people = family(opt, duration);
  std::cout << "mc_validation: " << people.size() << " people on the multisine target-tracking task (" << duration
            << " s), time scale " << opt.time_scale << ", seed " << opt.seed << ", server " << server->url() << "\n";

  std::vector<RunOutcome> runs(people.size());
  std::mutex io;
  std::size_t next = 0;
  auto worker = [&] {
    for (;;) {
      std::size_t i;
      {
        std::lock_guard<std::mutex> l(io);
        if (next >= people.size()) return;
        i = next++;
      }
      runs[i] = rovlab::synth::run_person(port, kAdminKey, people[i], opt.time_scale);
      std::lock_guard<std::mutex> l(io);
      std::cout << "  ran " << people[i].name << " (" << people[i].camera << "): "
                << (runs[i].error.empty() ? runs[i].end_status : "ERROR " + runs[i].error) << ", "
                << fmt(runs[i].t_sim, 1) << " s simulated in " << fmt(runs[i].wall_s, 1) << " s wall\n"
                << std::flush;
    }
  };
  std::vector<std::thread> threads;
  for (int k = 0; k < opt.parallel; ++k) threads.emplace_back(worker);
  for (auto& t : threads) t.join();

  bool infra_error = false;
  Tally tally;
  double confidence = 0.95;  // the regions' level, as the server states it
  json out = json::array();
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::minutes(15);
  for (std::size_t i = 0; i < people.size(); ++i) {
    const PersonSpec& s = people[i];
    const RunOutcome& run = runs[i];
    if (run.run_id.empty() || run.end_status != "completed") {
      std::cerr << "mc_validation: " << s.name << " did not complete: " << run.error << "\n";
      infra_error = true;
      continue;
    }
    // the run's first identification job that has ended with a manual_control block
    json mc;
    for (;;) {
      const json list = api(port, "GET", "/api/jobs?run_id=" + run.run_id + "&limit=50");
      bool ended = !list["jobs"].empty();
      for (const json& j : list["jobs"]) {
        const std::string st = j.value("status", "");
        ended = ended && (st == "done" || st == "failed" || st == "cancelled");
      }
      if (ended) {
        for (const json& j : list["jobs"]) {
          const json job = api(port, "GET", "/api/jobs/" + std::to_string(j["id"].get<long>()));
          if (job.value("status", "") == "done" && job.contains("result") && job["result"].contains("manual_control") &&
              job["result"]["manual_control"].is_object()) {
            mc = job["result"]["manual_control"];
            break;
          }
        }
        break;
      }
      if (std::chrono::steady_clock::now() > deadline) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(250));
    }
    if (!mc.is_object()) {
      std::cerr << "mc_validation: " << s.name << ": no job returned a manual_control block\n";
      infra_error = true;
      continue;
    }
    confidence = mc.value("confidence", confidence);
    std::cout << "\n" << s.name << "  " << s.camera << ", tau " << fmt(s.tau, 2) << " s (+ T_d " << fmt(run.video_delay, 2)
              << "), w_nm " << fmt(s.omega_nm, 1) << " rad/s, zeta " << fmt(s.zeta_nm, 2) << ", remnant "
              << fmt(100 * s.remnant_share, 0) << "% (achieved " << fmt(100 * run.remnant_share, 0) << "%), clamped "
              << fmt(100 * run.clamped_share, 0) << "%\n";
    json pj = {{"name", s.name}, {"camera", s.camera}, {"run_id", run.run_id}, {"modes", json::object()}};
    for (int m = 0; m < 3; ++m) {
      const json* mode = mc["modes"].contains(kModes[m]) ? &mc["modes"][kModes[m]] : nullptr;
      if (!mode) continue;
      const Truth truth{s.K_P[std::size_t(m)], s.K_D[std::size_t(m)] / s.K_P[std::size_t(m)], run.video_delay + s.tau,
                        s.omega_nm, s.zeta_nm};
      // the FRF points against the truth; the open loop's truth: the true H_p times the
      // controlled element H_c = H_ol / H_p measured at the same target point
      int in = 0, n = 0;
      std::vector<std::pair<double, cplx>> ol_meas, ol_true;
      for (const json& p : (*mode)["points"]) {
        const double w = p["omega"].get<double>();
        const cplx hp(p["H_p"]["re"].get<double>(), p["H_p"]["im"].get<double>());
        const double radius = p["H_p"]["radius"].get<double>();
        const cplx ht = person_describing_function(truth, w);
        ++n;
        in += std::abs(hp - ht) <= radius;
        if (opt.verbose)
          std::printf("      %-11s w %6.3f rad/s  |H/H_true| %6.3f  phase %+6.1f deg  radius/|H_true| %5.3f  %s\n",
                      p["channel"].get<std::string>().c_str(), w, std::abs(hp / ht), std::arg(hp / ht) * 180 / kPi,
                      radius / std::abs(ht), std::abs(hp - ht) <= radius ? "in" : "OUT");
        if (p["H_ol"].is_object()) {
          const cplx hol(p["H_ol"]["re"].get<double>(), p["H_ol"]["im"].get<double>());
          ol_meas.push_back({w, hol});
          ol_true.push_back({w, ht * hol / hp});
        }
      }
      tally.frf_n += n;
      tally.frf_in += in;
      std::cout << "  " << std::string(kModes[m]) << (m == 2 ? "" : "  ") << "  FRF in region " << in << "/" << n;
      // the fitted precision models against the truth
      json mj = {{"frf_in", in}, {"frf_n", n}};
      for (const json& model : (*mode)["models"]) {
        if (model.value("model", "") != "precision") continue;
        const std::string domain = model.value("domain", "");
        std::cout << "\n      precision (" << domain << "): ";
        if (!model.value("ok", false)) {
          std::cout << "not fitted: " << model.value("message", "");
          tally.param_n += 4;
          continue;
        }
        const std::map<std::string, double> want = {
            {"K_p", truth.K_p}, {"T_L", truth.T_L}, {"tau", truth.tau}, {"omega_nm", truth.omega_nm}};
        for (const auto& [name, value] : want) {
          const json& prm = model["params"];
          const double got = prm.contains(name) && prm[name]["value"].is_number() ? prm[name]["value"].get<double>() : NAN;
          const double rel = (got - value) / value;
          const bool ok = std::abs(rel) <= opt.max_param_error;
          ++tally.param_n;
          tally.param_ok += ok;
          const int d = domain == "time" ? 1 : 0;
          ++tally.domain_n[d];
          tally.domain_ok[d] += ok;
          std::cout << name << " " << fmt(got) << " (true " << fmt(value) << ", " << pct(rel, 1) << (ok ? "" : " MISS")
                    << ")  ";
          mj[domain][name] = {{"value", got}, {"truth", value}};
        }
        std::cout << "VAF " << fmt(model.value("vaf_percent", NAN), 1) << " %";
      }
      // crossover and phase margin: the server's against the truth's
      double wc_t = 0, pm_t = 0;
      const json& cr = (*mode)["crossover"];
      if (crossing(ol_true, wc_t, pm_t)) {
        tally.cross_n += 2;
        if (cr.value("found", false)) {
          const double wc = cr["omega_c"].get<double>(), pm = cr["phase_margin_deg"].get<double>();
          const double ewc = (wc - wc_t) / wc_t, epm = (pm - pm_t) / pm_t;
          tally.cross_ok += (std::abs(ewc) <= opt.max_crossover_error) + (std::abs(epm) <= opt.max_crossover_error);
          std::cout << "\n      crossover " << fmt(wc) << " rad/s (true " << fmt(wc_t) << ", " << pct(ewc, 1) << "), phase margin "
                    << fmt(pm, 1) << " deg (true " << fmt(pm_t, 1) << ", " << pct(epm, 1) << ")";
          mj["crossover"] = {{"omega_c", wc}, {"omega_c_true", wc_t}, {"phase_margin_deg", pm}, {"phase_margin_true", pm_t}};
        } else {
          std::cout << "\n      crossover NOT FOUND (true " << fmt(wc_t) << " rad/s)";
        }
      } else {
        std::cout << "\n      no crossover in the target band (truth either)";
      }
      std::cout << "\n";
      pj["modes"][kModes[m]] = mj;
    }
    out.push_back(pj);
  }

  auto share = [](int a, int b) { return b ? double(a) / b : 0.0; };
  const bool frf_ok = share(tally.frf_in, tally.frf_n) >= opt.min_frf_coverage;
  const bool param_ok = tally.param_n > 0 && tally.param_ok >= opt.min_param_share * tally.param_n;
  const bool cross_ok = tally.cross_n > 0 && tally.cross_ok == tally.cross_n;
  std::cout << "\ntotals\n"
            << "  FRF within its " << fmt(100 * confidence, 0) << "% region: " << tally.frf_in << " of "
            << tally.frf_n << " (" << fmt(100 * share(tally.frf_in, tally.frf_n), 1) << " %; bar "
            << fmt(100 * opt.min_frf_coverage, 0) << " %) " << (frf_ok ? "PASS" : "FAIL") << "\n"
            << "  precision-model K_p, T_L, tau, w_nm within " << fmt(100 * opt.max_param_error, 0) << " %: "
            << tally.param_ok << " of " << tally.param_n << " " << (param_ok ? "PASS" : "FAIL") << " (fitted to the FRF "
            << tally.domain_ok[0] << " of " << tally.domain_n[0] << ", to the deflection " << tally.domain_ok[1] << " of "
            << tally.domain_n[1] << ")\n"
            << "  crossover w_c and phase margin within " << fmt(100 * opt.max_crossover_error, 0) << " %: "
            << tally.cross_ok << " of " << tally.cross_n << " " << (cross_ok ? "PASS" : "FAIL") << "\n";
  if (!opt.json_out.empty()) {
    std::ofstream f(opt.json_out);
    f << json({{"people", out},
               {"totals", {{"frf_in", tally.frf_in}, {"frf_n", tally.frf_n}, {"param_ok", tally.param_ok},
                           {"param_n", tally.param_n}, {"crossover_ok", tally.cross_ok}, {"crossover_n", tally.cross_n}}}})
             .dump(1)
      << "\n";
  }
  if (infra_error) return 2;
  if (opt.check && !(frf_ok && param_ok && cross_ok)) return 1;
  return 0;
}

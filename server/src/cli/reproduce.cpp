// `rovlab reproduce`: the paper's case study (§3) end to end with the model operator at Table 1.
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <optional>
#include <sstream>

#include "command.hpp"
#include "rovlab/core/ident/identify.hpp"
#include "rovlab/core/ident/manual_control.hpp"
#include "rovlab/cli/commands.hpp"
#include "rovlab/io/documents.hpp"
#include "rovlab/io/ident_json.hpp"

namespace rovlab::cli {
namespace {

using namespace ident;
using nlohmann::json;

constexpr const char* kHelp =
    "usage: rovlab reproduce [--out DIR] [options]\n"
    "\n"
    "Runs the paper's case study end to end: the model operator set to Table 1 steers the vehicle\n"
    "with the external and the inboard camera, along the path of marks (time domain, 250 s\n"
    "identified, the rest not) and along the random path band-limited below 0.3 Hz (frequency\n"
    "domain, complex and magnitude-only fits, with and without the low-pass filter of §3.1). It\n"
    "identifies the operator in both domains and prints Tables 1-3 of the paper beside ours with a\n"
    "verdict per claim, and writes the series behind Figs. 5-10 as CSV and JSON in DIR. Past the\n"
    "paper, it checks the manual-control analysis on the multisine presets: their gain-only model\n"
    "operator is recovered by the crossover model (w_c = K_P Gamma) and the precision model.\n"
    "\n"
    "options:\n"
    "  --out DIR              where the series go (default: reproduce_out)\n"
    "  --remnant DEG          the model operator's remnant noise (first-order, 0.5 s) standing in\n"
    "                         for a person's variability (default 0.2 deg; 0: a noise-free operator)\n"
    "  --seed N               remnant seed (default 7)\n"
    "  --plant linear|nonlinear  closed loop fitted in the time domain (default linear)\n"
    "  --lowpass HZ           cut-off of the §3.1 reference filter (default 0.3)\n"
    "  --help                 this text\n"
    "\n"
    "exit codes: 0 the study ran and every fit converged (the verdicts are reported, not exit codes),\n"
    "1 a simulation failed or a fit did not converge (named on stderr), 2 bad usage.\n";

constexpr const char* kMode[3] = {"x", "y", "psi"};

// the paper's numbers
struct PaperCamera {
  Vec3 K_P, K_I, K_D;
  Vec3 mse_id, mse_non_id, mse_table3;
};
const PaperCamera kPaperExternal{Vec3(1.3301, 1.3301, 1.0859), Vec3(0.0117, 0.0117, 0.0117),
                                 Vec3(0.3535, 0.4512, -0.1836), Vec3(0.1175, 0.1012, 0.1627),
                                 Vec3(0.1425, 0.1227, 0.1973), Vec3(0.1269, 0.1252, 0.1631)};
const PaperCamera kPaperInboard{Vec3(1.3789, 1.3301, 1.0371), Vec3(0.0117, 0.0117, 0.0117),
                                Vec3(0.4023, 0.4512, -0.1836), Vec3(0.1171, 0.0997, 0.1675),
                                Vec3(0.1420, 0.1209, 0.2031), Vec3(0.0876, 0.0854, 0.1118)};

struct Case {
  std::string camera;  // "external" | "inboard"
  const PaperCamera* paper;
  PidParams truth;
  std::shared_ptr<const Scenario> marks, random;
  std::unique_ptr<PreparedRun> marks_run, random_run;
  IdentificationResult time, freq, freq_lp;
};

// simulate a preset with the model operator (remnant set) and prepare the run
std::unique_ptr<PreparedRun> run_preset(const std::string& name, double remnant, std::uint64_t seed,
                                        std::shared_ptr<const Scenario>& out_scenario) {
  Scenario s = io::parse_scenario(io::Catalog::builtin().scenario_document(name));
  s.model_operator.remnant_std = remnant;
  s.model_operator.remnant_seed = seed;
  auto sc = std::make_shared<const Scenario>(s);
  ModelOperator op(sc->model_operator, sc->controller.h);
  Simulation sim(*sc, &op);
  const Summary sum = sim.run();
  if (sum.failed) throw SimulationError(sum.duration, "preset " + name + ": " + sum.error);
  out_scenario = sc;
  return std::make_unique<PreparedRun>(prepare_run(sim.record(), setup_from_scenario(sc)));
}

const ModelFit& model(const IdentificationResult& r, const std::string& label) {
  for (const auto& m : r.models)
    if (m.label == label) return m;
  throw std::logic_error("no model " + label);
}

// mean relative error of K_P and K_D over the modes (K_I is poorly determined over 250 s)
// is a gain well determined by the time-domain fit (not flagged poorly determined)?
bool determined(const TimeDomainResult& r, const std::string& name) {
  for (const auto& e : r.params)
    if (e.name == name) return !e.poorly_determined;
  return false;
}

// mean relative error of the K_P and K_D the data determine (a gain the data cannot fix says
// nothing about a method's precision); `used` names them
double gain_error(const PidParams& p, const PidParams& truth, const TimeDomainResult& mask, std::string* used = nullptr) {
  static const char* kModes[3] = {"x", "y", "psi"};
  double e = 0;
  int n = 0;
  for (int i = 0; i < 3; ++i) {
    if (determined(mask, std::string("K_P_") + kModes[i])) {
      e += std::abs(p.K_P(i) / truth.K_P(i) - 1), ++n;
      if (used) *used += std::string(*used == "" ? "" : ", ") + "K_P_" + kModes[i];
    }
    if (determined(mask, std::string("K_D_") + kModes[i])) {
      e += std::abs(p.K_D(i) / truth.K_D(i) - 1), ++n;
      if (used) *used += std::string(*used == "" ? "" : ", ") + "K_D_" + kModes[i];
    }
  }
  return n ? e / n : 0.0;
}

void write_text(const std::filesystem::path& p, const std::string& text) {
  std::ofstream f(p, std::ios::binary);
  f << text;
  if (!f) throw std::runtime_error("cannot write " + p.string());
}

std::string time_series_csv(const IdentificationResult& r, const std::vector<const ModelFit*>& models) {
  std::ostringstream o;
  o << std::setprecision(8) << "t_s,x_recorded_m,y_recorded_m,psi_recorded_deg,x_intended_m,y_intended_m,psi_intended_deg";
  for (const auto* m : models) o << ",x_" << m->label << "_m,y_" << m->label << "_m,psi_" << m->label << "_deg";
  o << "\n";
  for (std::size_t n = 0; n < r.t.size(); ++n) {
    o << r.t[n];
    for (int i = 0; i < 3; ++i) o << "," << r.recorded[n](i);
    for (int i = 0; i < 3; ++i) o << "," << r.intended[n](i);
    for (const auto* m : models)
      for (int i = 0; i < 3; ++i) o << "," << m->pose[n](i);
    o << "\n";
  }
  return o.str();
}

std::string spectra_csv(const Spectra& a, const Spectra& lp) {
  std::ostringstream o;
  o << std::setprecision(8) << "f_hz,in_band";
  for (int i = 0; i < 3; ++i)
    o << ",|" << kMode[i] << "_recorded|,|" << kMode[i] << "_model|,|" << kMode[i] << "_model_lowpass|";
  o << "\n";
  for (std::size_t k = 0; k < a.f_hz.size(); ++k) {
    o << a.f_hz[k] << "," << (int(k) < a.band_bins ? 1 : 0);
    for (int i = 0; i < 3; ++i)
      o << "," << std::abs(a.mode[i].recorded[k]) << "," << std::abs(a.mode[i].model[k]) << ","
        << (k < lp.mode[i].model.size() ? std::abs(lp.mode[i].model[k]) : 0.0);
    o << "\n";
  }
  return o.str();
}

}  // namespace

int cmd_reproduce(const Args& args, std::ostream& out, std::ostream& err) {
  try {
    std::string dir = "reproduce_out";
    double remnant = 0.2, lowpass = 0.3;
    std::uint64_t seed = 7;
    Plant plant = Plant::kLinear;
    const bool go_on = walk_options(args, out, kHelp, [&](const std::string& a, auto value) {
      if (a == "--out") {
        dir = value();
      } else if (a == "--remnant") {
        remnant = parse_number(a, value());
        if (remnant < 0) throw IdentError(IdentError::Kind::kBadOption, "--remnant must not be negative");
      } else if (a == "--seed") {
        const double s = parse_number(a, value());
        if (s < 0 || s != std::floor(s)) throw IdentError(IdentError::Kind::kBadOption, "--seed must be a non-negative integer");
        seed = std::uint64_t(s);
      } else if (a == "--plant") {
        const std::string v = value();
        if (v == "linear") plant = Plant::kLinear;
        else if (v == "nonlinear") plant = Plant::kNonlinear;
        else throw IdentError(IdentError::Kind::kBadOption, "--plant must be linear or nonlinear");
      } else if (a == "--lowpass") {
        lowpass = parse_number(a, value());
      } else {
        throw IdentError(IdentError::Kind::kBadOption, a + " is not an option of rovlab reproduce (see --help)");
      }
    });
    if (!go_on) return 0;
    std::filesystem::create_directories(dir);

    Case cases[2];
    cases[0].camera = "external", cases[0].paper = &kPaperExternal;
    cases[1].camera = "inboard", cases[1].paper = &kPaperInboard;
    bool converged = true;
    for (Case& c : cases) {
      c.marks_run = run_preset("paper_marks_" + c.camera, remnant, seed, c.marks);
      c.random_run = run_preset("paper_random_" + c.camera, remnant, seed, c.random);
      c.truth = pid_from_operator(c.marks->model_operator, c.marks->video_delay);
      IdentifyOptions o;
      o.base = c.truth;  // the delays are known (Table 1); the gains are identified
      o.plant = plant;
      o.method = Method::kTime;
      // the structures compared too (issue 12): a model operator has no neuromuscular lag, so the
      // paper's PID should explain its run best
      o.structure = plant == Plant::kLinear ? Structure::kAuto : Structure::kPid;
      c.time = identify(*c.marks_run, o);
      o.structure = Structure::kPid;
      o.method = Method::kFrequency;
      c.freq = identify(*c.random_run, o);
      o.filter.cutoff_hz = lowpass;
      c.freq_lp = identify(*c.random_run, o);
      converged = converged && c.time.converged && c.freq.converged && c.freq_lp.converged;
    }

    // Table 1
    out << std::fixed;
    out << "rovlab reproduce: the paper's case study with the model operator at Table 1 (remnant " << std::setprecision(2)
        << remnant << " deg, seed " << seed << ", " << (plant == Plant::kLinear ? "linear" : "nonlinear")
        << " plant in the time domain)\n";
    out << "\nTable 1 - PID parameters: the paper's (the model operator's truth), ours identified in the time domain\n"
           "(95% interval) and in the frequency domain (complex / magnitude-only spectrum fit)\n";
    json t1 = json::array();
    for (const Case& c : cases) {
      out << "\n  " << c.camera << " camera\n  gain     paper      time domain [95%]                 freq complex  freq magnitude\n";
      const auto& tp = c.time.time->params;
      for (int g = 0; g < 3; ++g)
        for (int i = 0; i < 3; ++i) {
          const std::string name = std::string(g == 0 ? "K_P_" : g == 1 ? "K_I_" : "K_D_") + kMode[i];
          const Vec3& pv = g == 0 ? c.paper->K_P : g == 1 ? c.paper->K_I : c.paper->K_D;
          const ParamEstimate* e = nullptr;
          for (const auto& p : tp)
            if (p.name == name) e = &p;
          auto gain = [&](const PidParams& p) { return g == 0 ? p.K_P(i) : g == 1 ? p.K_I(i) : p.K_D(i); };
          const double fc = gain(c.freq.frequency_complex->pid), fm = gain(c.freq.frequency_magnitude->pid);
          out << "  " << std::left << std::setw(8) << name << std::right << std::setprecision(4) << std::setw(8) << pv(i)
              << std::setw(11) << e->value << " [" << std::setw(8) << e->lo95 << ", " << std::setw(8) << e->hi95 << "]"
              << (e->poorly_determined ? " poor" : "     ") << std::setw(13) << fc << std::setw(15) << fm << "\n";
          t1.push_back({{"camera", c.camera}, {"gain", name}, {"paper", pv(i)}, {"time", e->value},
                        {"time_ci95", {e->lo95, e->hi95}}, {"time_poorly_determined", e->poorly_determined},
                        {"frequency_complex", fc}, {"frequency_magnitude", fm}});
        }
    }

    // Table 2 and 3
    out << "\nTable 2 - MSE between the PID model (time domain) and the run: identified (0-250 s) and\n"
           "non-identified (250-400 s) interval; x, y [m^2], psi [deg^2] (the paper states no units)\n"
           "  mode  camera     paper id  paper non-id    ours id  ours non-id\n";
    json t2 = json::array(), t3 = json::array();
    for (int i = 0; i < 3; ++i)
      for (const Case& c : cases) {
        const FitMetrics& m = model(c.time, "time").metrics;
        out << "  " << std::left << std::setw(5) << kMode[i] << " " << std::setw(9) << c.camera << std::right
            << std::setprecision(4) << std::setw(10) << c.paper->mse_id(i) << std::setw(13) << c.paper->mse_non_id(i)
            << std::scientific << std::setprecision(3) << std::setw(11) << m.mse_identified(i) << std::setw(13)
            << m.mse_validation(i) << std::fixed << "\n";
        t2.push_back({{"mode", kMode[i]}, {"camera", c.camera}, {"paper_identified", c.paper->mse_id(i)},
                      {"paper_non_identified", c.paper->mse_non_id(i)}, {"identified", m.mse_identified(i)},
                      {"non_identified", m.mse_validation(i)}});
      }
    out << "\nTable 3 - MSE over the whole run per mode and camera (time-domain model)\n"
           "  mode   paper ext   paper inb     ours ext     ours inb\n";
    for (int i = 0; i < 3; ++i) {
      const double e = model(cases[0].time, "time").metrics.mse_run(i), b = model(cases[1].time, "time").metrics.mse_run(i);
      out << "  " << std::left << std::setw(5) << kMode[i] << std::right << std::setprecision(4) << std::setw(11)
          << kPaperExternal.mse_table3(i) << std::setw(12) << kPaperInboard.mse_table3(i) << std::scientific
          << std::setprecision(3) << std::setw(13) << e << std::setw(13) << b << std::fixed << "\n";
      t3.push_back({{"mode", kMode[i]}, {"paper_external", kPaperExternal.mse_table3(i)},
                    {"paper_inboard", kPaperInboard.mse_table3(i)}, {"external", e}, {"inboard", b}});
    }

    // verdicts: each computed from the fits above, with its evidence; a claim the data cannot
    // decide (no gain determined well enough to compare) is reported as not evaluable
    json verdicts = json::array();
    bool all_evaluable = true;
    auto verdict = [&](const std::string& claim, std::optional<bool> holds, const std::string& criterion,
                       const std::string& evidence) {
      out << "  [" << (!holds ? "not evaluable" : *holds ? "holds" : "does not hold") << "] " << claim << "\n      "
          << criterion << "\n      " << evidence << "\n";
      verdicts.push_back({{"claim", claim}, {"holds", holds ? json(*holds) : json(nullptr)}, {"evaluable", bool(holds)},
                          {"criterion", criterion}, {"evidence", evidence}});
      all_evaluable = all_evaluable && bool(holds);
    };
    out << "\nVerdicts\n";
    {
      // precision against the truth, on the gains the time-domain fit determines (a gain the data
      // cannot fix says nothing about a method's precision)
      std::optional<bool> holds = true;
      std::ostringstream ev;
      ev << std::fixed << std::setprecision(1);
      for (const Case& c : cases) {
        std::string used;
        const TimeDomainResult& mask = *c.time.time;
        const double et = gain_error(c.time.time->pid, c.truth, mask, &used);
        const double ec = gain_error(c.freq.frequency_complex->pid, c.truth, mask);
        const double em = gain_error(c.freq.frequency_magnitude->pid, c.truth, mask);
        if (used.empty()) {
          holds.reset();
          ev << c.camera << ": no gain determined; ";
          continue;
        }
        if (holds) holds = *holds && et < std::min(ec, em);
        ev << c.camera << " (" << used << "): " << 100 * et << "% time, " << 100 * ec << "% complex, " << 100 * em
           << "% magnitude; ";
      }
      verdict("the PID identification is more precise in the time domain than in the frequency domain", holds,
              "mean |relative error| against the truth of the K_P, K_D the time-domain fit determines (95% "
              "half-width within 50%), lower for the time domain than for both spectrum fits, with both cameras",
              ev.str());
    }
    {
      std::ostringstream ev;
      ev << std::fixed << std::setprecision(1);
      double worst = 0;
      std::string worst_name;
      int compared = 0;
      for (int g = 0; g < 2; ++g)
        for (int i = 0; i < 3; ++i) {
          const std::string name = std::string(g == 0 ? "K_P_" : "K_D_") + kMode[i];
          if (!determined(*cases[0].time.time, name) || !determined(*cases[1].time.time, name)) continue;
          const auto& pe = cases[0].time.time->pid;
          const auto& pi = cases[1].time.time->pid;
          const double a = g == 0 ? pe.K_P(i) : pe.K_D(i), b = g == 0 ? pi.K_P(i) : pi.K_D(i);
          const double d = std::abs(a - b) / std::max(1e-12, 0.5 * (std::abs(a) + std::abs(b)));
          ev << name << " " << 100 * d << "%; ";
          ++compared;
          if (d > worst) worst = d, worst_name = name;
        }
      std::optional<bool> holds;
      if (compared) holds = worst < 0.25;
      ev << "largest " << 100 * worst << "% (" << (compared ? worst_name : "none") << "); the paper's own Table 1 "
         << "differs by up to 13% (K_D_x)";
      verdict("the PID parameters are very similar between the inboard and the external camera", holds,
              "the largest external/inboard difference (relative to their mean) of the K_P, K_D both time-domain "
              "fits determine is below 25%",
              ev.str());
    }
    {
      std::ostringstream ev;
      ev << std::setprecision(2) << "non-identified / identified MSE: ";
      double log_sum = 0;
      int k = 0;
      for (const Case& c : cases) {
        const FitMetrics& m = model(c.time, "time").metrics;
        for (int i = 0; i < 3; ++i) {
          if (!(m.mse_identified(i) > 0) || !(m.mse_validation(i) > 0)) continue;
          const double ratio = m.mse_validation(i) / m.mse_identified(i);
          log_sum += std::log(ratio), ++k;
          ev << c.camera << " " << kMode[i] << " " << ratio << "; ";
        }
      }
      std::optional<bool> holds;
      const double gm = k ? std::exp(log_sum / k) : 0.0;
      if (k) holds = gm > 0.5 && gm < 2.0;
      ev << "geometric mean " << gm << "; the paper's ratios are 1.21 throughout";
      verdict("the MSE is not too different between the identified and the non-identified interval", holds,
              "the geometric mean over modes and cameras of the non-identified / identified MSE ratio lies within "
              "0.5-2 (each ratio alone varies widely: with a model operator the MSE is the loop's response to the "
              "remnant, a slow random process, over 150 s against 250 s)",
              ev.str());
    }
    {
      std::ostringstream ev;
      ev << std::scientific << std::setprecision(3);
      int lower = 0;
      for (int i = 0; i < 3; ++i) {
        const double e = model(cases[0].time, "time").metrics.mse_run(i), b = model(cases[1].time, "time").metrics.mse_run(i);
        lower += b < e;
        ev << kMode[i] << " " << b << " inboard vs " << e << " external; ";
      }
      ev << "(with a model operator the difference reflects the run, not a person's skill with each view)";
      verdict("the inboard camera gives the tighter model (Table 3)", std::optional<bool>(lower == 3),
              "every mode's whole-run MSE of the time-domain model lower with the inboard camera", ev.str());
    }
    // the new models re-checked: the structure comparison picks the paper's PID for the model
    // operator (which has no lag), and the flags of every fit
    {
      std::ostringstream ev;
      int pid_best = 0, compared = 0;
      ev << std::fixed << std::setprecision(1);
      for (const Case& c : cases) {
        if (c.time.structures.empty()) continue;
        ++compared;
        for (const auto& st : c.time.structures) {
          ev << c.camera << " " << structure_name(st.structure) << " BIC " << st.bic << (st.best ? " (best)" : "")
             << "; ";
          if (st.best && st.structure == Structure::kPid) ++pid_best;
        }
      }
      verdict("a lag-free operator is best explained by the paper's PID (structure comparison)",
              compared ? std::optional<bool>(pid_best == compared) : std::nullopt,
              "the PID has the lowest BIC of pid, pid+lag1, pid+lag2 on the path-of-marks run of every camera "
              "(linear plant)",
              ev.str());
      out << "\nflags of the fits (core/IDENTIFICATION.md):\n";
      for (const Case& c : cases)
        for (const IdentificationResult* r : {&c.time, &c.freq, &c.freq_lp}) {
          if (r->flags.empty()) continue;
          for (const Flag& f : r->flags)
            out << "  " << c.camera << ": " << f.code << (f.withheld ? " WITHHELD" : "") << " - " << f.message << "\n";
        }
    }

    // issue 14, past the paper: the manual-control analysis recovers a model operator of known
    // structure. The multisine presets' operator is a gain K_P with the delay T = T_d + T_dh and
    // no feed-forward; the vehicle integrates the stick (H_c ~ Gamma / (jw)), so the loop is
    // McRuer's crossover model with w_c = K_P Gamma (0.33 rad/s on x, y; 0.9 on psi) and
    // tau_e = T plus the vehicle's small lag; the precision model reads K_p = K_P, tau = T.
    json manual = json::object();
    {
      out << "\nManual control (issue 14): the multisine target-tracking presets with their gain-only model "
             "operator\n  camera    mode  w_c model [rad/s] (K_P Gamma)  tau_e [s]  w_c measured  phase margin"
             "  precision K_p (K_P)  tau + 2 zeta/w_nm [s] (T)\n";
      std::ostringstream ev;
      ev << std::fixed;
      int held = 0, checked = 0;
      for (const Case& c : cases) {
        std::shared_ptr<const Scenario> sc;
        const auto run = run_preset("multisine_target_" + c.camera, remnant, seed, sc);
        const auto forcing = forcing_of(*sc);
        if (!forcing) throw std::logic_error("the multisine preset has no forcing");
        const ManualControlResult mc = analyse_manual_control(*run, *forcing);
        manual[c.camera] = io::manual_control_to_json(mc);
        const double T = sc->video_delay + sc->model_operator.T_dh;
        for (const ModeAnalysis& m : mc.modes) {
          const double K = sc->model_operator.K_P(m.mode), wc_true = K * sc->model_operator.gamma(m.mode);
          const FittedModel* co = find_model(m, "crossover", "frequency");
          const FittedModel* pr = find_model(m, "precision", "frequency");
          const double wc = co && co->ok ? param(*co, "omega_c").value : NAN;
          const double te = co && co->ok ? param(*co, "tau_e").value : NAN;
          const double kp = pr && pr->ok ? param(*pr, "K_p").value : NAN;
          // the delay with the neuromuscular term's low-frequency equivalent 2 zeta / w_nm: a
          // lag-free operator's fit puts a fast w_nm above the band that takes a share of T
          const double tau = pr && pr->ok ? param(*pr, "tau").value + 2 * param(*pr, "zeta_nm").value /
                                                                        param(*pr, "omega_nm").value
                                          : NAN;
          out << "  " << std::left << std::setw(9) << c.camera << " " << std::setw(5) << kMode[m.mode] << std::right
              << std::setprecision(3) << std::setw(8) << wc << " (" << wc_true << ")" << std::setw(16) << te
              << std::setw(12) << m.omega_c << std::setprecision(1) << std::setw(11) << m.phase_margin << " deg"
              << std::setprecision(3) << std::setw(12) << kp << " (" << K << ")" << std::setw(10) << tau << " (" << T
              << ")\n";
          checked += 3;
          held += std::abs(wc / wc_true - 1) <= 0.1;
          held += std::abs(kp / K - 1) <= 0.1;
          held += std::abs(tau / T - 1) <= 0.1;
          ev << c.camera << " " << kMode[m.mode] << ": w_c " << std::setprecision(3) << wc << " vs " << wc_true
             << ", K_p " << kp << " vs " << K << ", tau " << tau << " vs " << T << "; ";
        }
      }
      verdict("the crossover and precision models recover a model operator of known structure (issue 14)",
              std::optional<bool>(checked > 0 && held == checked),
              "on the multisine presets, the crossover model's w_c within 10 % of K_P Gamma and the precision "
              "model's K_p and delay (tau + 2 zeta_nm / w_nm, the lag's low-frequency share) within 10 % of K_P and "
              "T_d + T_dh, every mode and camera",
              ev.str());
    }

    // the series behind Figs. 5-10
    const std::filesystem::path d(dir);
    json figs;
    for (const Case& c : cases) {
      const ModelFit& fc = model(c.freq, "frequency_complex");
      const ModelFit& fm = model(c.freq, "frequency_magnitude");
      ModelFit lpc = model(c.freq_lp, "frequency_complex");
      lpc.label = "frequency_complex_lowpass";
      write_text(d / ("fig5_6_" + c.camera + "_time.csv"), time_series_csv(c.freq, {&fc, &fm, &lpc}));
      write_text(d / ("fig5_6_" + c.camera + "_spectra.csv"),
                 spectra_csv(c.freq.frequency_complex->spectra, c.freq_lp.frequency_complex->spectra));
      const ModelFit& tm = model(c.time, "time");
      write_text(d / ("fig7_8_9_" + c.camera + ".csv"), time_series_csv(c.time, {&tm}));
      figs[c.camera] = {{"time_domain", io::identification_to_json(c.time)},
                        {"frequency_domain", io::identification_to_json(c.freq)},
                        {"frequency_domain_lowpass", io::identification_to_json(c.freq_lp)}};
    }
    {
      std::ostringstream o;
      o << std::setprecision(8) << "t_s,x_intended_m,y_intended_m,x_external_m,y_external_m,x_inboard_m,y_inboard_m\n";
      const auto& e = cases[0].time;
      const auto& b = cases[1].time;
      for (std::size_t n = 0; n < std::min(e.t.size(), b.t.size()); ++n)
        o << e.t[n] << "," << e.intended[n](0) << "," << e.intended[n](1) << "," << e.recorded[n](0) << ","
          << e.recorded[n](1) << "," << b.recorded[n](0) << "," << b.recorded[n](1) << "\n";
      write_text(d / "fig10_paths.csv", o.str());
    }
    json doc = {{"remnant_deg", remnant}, {"seed", seed}, {"plant", plant == Plant::kLinear ? "linear" : "nonlinear"},
                {"lowpass_hz", lowpass}, {"table1", t1}, {"table2", t2}, {"table3", t3}, {"verdicts", verdicts},
                {"figures", figs}, {"manual_control", manual}, {"converged", converged},
                {"verdicts_evaluable", all_evaluable}};
    write_text(d / "reproduce.json", doc.dump() + "\n");
    out << "\nseries written to " << dir << "/: fig5_6_{external,inboard}_{time,spectra}.csv (Figs. 5-6), "
        << "fig7_8_9_{external,inboard}.csv (Figs. 7-9), fig10_paths.csv (Fig. 10), reproduce.json (all)\n";
    if (!converged) {
      err << "rovlab reproduce: an optimisation did not converge:";
      for (const Case& c : cases) {
        if (!c.time.converged) err << " " << c.camera << " time domain (" << c.time.time->status << ");";
        for (const auto* r : {&c.freq, &c.freq_lp})
          for (const auto* f : {&r->frequency_complex, &r->frequency_magnitude})
            if (*f && !(*f)->converged)
              err << " " << c.camera << " frequency " << ((*f)->fit == SpectrumFit::kComplex ? "complex" : "magnitude")
                  << (r == &c.freq_lp ? " low-pass" : "") << " (" << (*f)->status << ");";
      }
      err << " the tables show their best points\n";
      return 1;
    }
    return 0;
  } catch (...) {
    return command_error("reproduce", err);
  }
}

}  // namespace rovlab::cli

// `rovlab identify`: the operator's PID-like parameters from a recorded run (§3).
#include <chrono>
#include <cmath>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <sstream>

#include "command.hpp"
#include "rovlab/core/ident/identify.hpp"
#include "rovlab/core/ident/manual_control.hpp"
#include "rovlab/cli/commands.hpp"
#include "rovlab/io/documents.hpp"
#include "rovlab/io/ident_json.hpp"
#include "rovlab/io/run_io.hpp"

namespace rovlab::cli {
namespace {

using namespace ident;

constexpr const char* kHelp =
    "usage: rovlab identify RUN.(csv|json) [options]\n"
    "\n"
    "Identifies the PID-like operator of a recorded run (a person's or the model operator's):\n"
    "K_P, K_I, K_D per teleoperated mode (and, if asked, the reaction delay) with 95% intervals,\n"
    "and how well the fitted closed loop reproduces the run: MSE on the identified window and on\n"
    "the rest of the run (x, y [m^2], psi [deg^2]) and VAF [%]. Prints a table; --out writes the\n"
    "whole result (parameters, intervals, metrics, trajectories, spectra) as JSON.\n"
    "\n"
    "options:\n"
    "  --method time|frequency|both|frf|mcruer   time domain: output error (default); frequency domain:\n"
    "                         complex and magnitude-only spectrum fits over the band; frf: only the\n"
    "                         manual-control analysis of a run with forcing functions (a multisine\n"
    "                         mission): the describing function H_p and open loop H_ol at the excited\n"
    "                         frequencies, coherence, remnant, crossover frequency and phase margin,\n"
    "                         the crossover and precision models (mcruer: the same). A multisine run\n"
    "                         gets this analysis with every method.\n"
    "  --window SECONDS       identification window from --window-start (default 250, the paper's)\n"
    "  --window-start SECONDS (default 0)\n"
    "  --modes x,y,psi        modes to identify (default all three)\n"
    "  --estimate-delays      estimate the reaction delay T_dh in both domains (fractional; T^ =\n"
    "                         T_d + T_dh); the default for a person's run (\"operator\": \"human\")\n"
    "  --fixed-delays         keep T_dh and T^ fixed (the scenario's model operator's, or --t-dh)\n"
    "  --structure pid|pid+lag1|pid+lag2|auto  time domain: the paper's PID, or the PID with a first-\n"
    "                         or second-order neuromuscular lag before the stick; auto fits the PID\n"
    "                         (the headline) and compares all three by VAF, BIC and residual\n"
    "                         whiteness (default: auto for a person's run, pid otherwise)\n"
    "  --plant linear|nonlinear  closed loop fitted in the time domain: the linear controlled-ROV\n"
    "                         model (15)-(18) (default, fast) or the full nested loop with the run's\n"
    "                         disturbances replayed (needs a JSON run: it carries the scenario)\n"
    "  --per-mode             fit one mode at a time (linear plant; default: jointly)\n"
    "  --band HZ              frequency band of the spectrum fits (default 0.3)\n"
    "  --lowpass HZ           frequency domain: low-pass filter after the references, with the\n"
    "                         compensating time lead 1/(2 pi HZ) (§3.1; default off)\n"
    "  --camera inboard|external   for a CSV run (no scenario): the camera (default inboard)\n"
    "  --video-delay SECONDS  for a CSV run: T_d (default 0.5)\n"
    "  --t-dh SECONDS         reaction delay assumed when not estimated (default: the scenario's, 0.2)\n"
    "  --feedforward-gain G|estimate  the share g in [0, 1] of the intended cruise the operator feeds\n"
    "                         forward: assumed G, or fitted with the gains (default: estimated for a\n"
    "                         person's run and a CSV run; a model-operator run's own g otherwise)\n"
    "  --out FILE.json        write the result\n"
    "  --help                 this text\n"
    "\n"
    "Every result is judged: flags (printed as FLAG code [fit/mode/param]: message) say when a mode\n"
    "was not excited, the stick was clamped, a parameter or delay sits on a bound, an interval has\n"
    "zero width, the VAF is negative, the model does not cross-validate or its residual is not\n"
    "white; WITHHELD values are not results (core/IDENTIFICATION.md lists the codes).\n"
    "\n"
    "exit codes: 0 done, 1 an optimisation did not converge (its best point is printed and written,\n"
    "            marked as such) or the run could not be simulated, 2 bad usage or bad input (a\n"
    "            message names what is wrong: too short for the window, a missing mode, gaps, NaN,\n"
    "            non-uniform time, a window or band outside the data).\n";

void print_fit_table(std::ostream& out, const IdentificationResult& r) {
  static const char* names[3] = {"x", "y", "psi"};
  for (const auto& m : r.models) {
    out << "\n" << m.label << " model: MSE (x, y [m^2], psi [deg^2]) and VAF [%]\n";
    out << "  mode   identified   non-identified   whole run    VAF traj   VAF tracking\n";
    for (int i = 0; i < 3; ++i) {
      if (!(r.fitted_modes & mode_bit(i))) continue;
      out << "  " << std::left << std::setw(5) << names[i] << std::right << std::scientific << std::setprecision(3)
          << std::setw(12) << m.metrics.mse_identified(i) << "   ";
      if (m.metrics.has_validation) out << std::setw(14) << m.metrics.mse_validation(i);
      else out << std::setw(14) << "-";
      out << "   " << std::setw(10) << m.metrics.mse_run(i) << std::fixed << std::setprecision(2) << std::setw(11)
          << m.metrics.vaf(i) << std::setw(14) << m.metrics.vaf_tracking(i) << "\n";
    }
  }
}

// the flag withholding a parameter of a fit (its own, its mode's, its fit's or the data's), or null
const Flag* withholding(const IdentificationResult& r, const std::string& fit, const std::string& param) {
  std::string mode;
  for (const char* m : {"_psi", "_x", "_y"}) {
    const std::string suf = m;
    if (param.size() > suf.size() && param.compare(param.size() - suf.size(), suf.size(), suf) == 0) {
      mode = suf.substr(1);
      break;
    }
  }
  for (const Flag& f : r.flags) {
    if (!f.withheld || (!f.fit.empty() && f.fit != fit)) continue;
    if (f.param == param || (f.param.empty() && !mode.empty() && f.mode == mode) || (f.param.empty() && f.mode.empty()))
      return &f;
  }
  return nullptr;
}

void print_params(std::ostream& out, const IdentificationResult& r, const std::string& fit,
                  const std::vector<ParamEstimate>& ps) {
  out << "  parameter         value        95% interval              unit          seed (equation error)\n";
  bool jackknife = false;
  for (const auto& p : ps) {
    const Flag* w = withholding(r, fit, p.name);
    out << "  " << std::left << std::setw(10) << p.name << std::right << std::setw(12) << std::fixed
        << std::setprecision(4) << p.value << "   [" << std::setw(9) << p.lo95 << ", " << std::setw(9) << p.hi95
        << "]" << (p.jackknife ? "*" : " ") << "  " << std::left << std::setw(13) << p.unit << std::right
        << std::setw(9) << p.seed
        << (w ? "  WITHHELD (" + w->code + ")" : p.poorly_determined ? "  poorly determined" : "") << "\n";
    jackknife = jackknife || p.jackknife;
  }
  if (jackknife)
    out << "  * the block jackknife's interval (" << kPersonJackknifeBlocks
        << " blocks of the window), wider than the Jacobian's: how far the estimate moves with the data\n";
}

void print_pid(std::ostream& out, const char* title, const PidParams& p, unsigned modes, bool with_g) {
  static const char* names[3] = {"x", "y", "psi"};
  out << "\n" << title << "\n  mode        K_P        K_I        K_D\n" << std::fixed << std::setprecision(4);
  for (int i = 0; i < 3; ++i)
    if (modes & mode_bit(i))
      out << "  " << std::left << std::setw(5) << names[i] << std::right << std::setw(11) << p.K_P(i) << std::setw(11)
          << p.K_I(i) << std::setw(11) << p.K_D(i) << "\n";
  if (with_g) out << "  feed-forward share g " << p.feedforward_gain << "\n";
}

void write_out(const std::string& out_path, const nlohmann::json& doc) {
  std::ofstream f(out_path, std::ios::binary);
  if (!f) throw IdentError(IdentError::Kind::kBadOption, "--out: cannot write '" + out_path + "'");
  f << doc.dump() << "\n";
  if (!f) throw IdentError(IdentError::Kind::kBadOption, "--out: writing '" + out_path + "' failed");
}

void print_manual_control(std::ostream& out, const ManualControlResult& mc) {
  static const char* names[3] = {"x", "y", "psi"};
  const ForcingSpec& f = mc.forcing;
  out << "\nmanual control (forcing functions: T_m = " << std::fixed << std::setprecision(2) << f.measurement_time
      << " s, " << f.periods << " periods from " << f.start << " s; 95% regions)\n";
  for (const auto& m : mc.modes) {
    const char* unit = m.mode == 2 ? "deg/deg" : "deg/m";
    out << "  mode " << names[m.mode] << ": linear share of the deflection " << std::setprecision(2)
        << m.linear_share;
    if (m.crossover_found)
      out << "; crossover " << std::setprecision(3) << m.omega_c << " +/- " << m.omega_c_se << " rad/s, phase margin "
          << std::setprecision(1) << m.phase_margin << " +/- " << m.phase_margin_se << " deg";
    else
      out << "; no crossover in the target band";
    out << "\n     f [Hz]  channel       |H_p| [" << unit << "]  phase [deg]  radius   coherence      |H_ol|  phase [deg]\n";
    for (const auto& p : m.points) {
      out << "   " << std::setw(8) << std::setprecision(4) << p.f_hz << "  " << std::left << std::setw(12)
          << (p.target ? "target" : "disturbance") << std::right << std::setw(12) << std::setprecision(4)
          << std::abs(p.H_p) << std::setw(13) << std::setprecision(1) << std::arg(p.H_p) / kDeg << std::setw(9)
          << std::setprecision(4) << p.H_p_radius << std::setw(12) << std::setprecision(3) << p.coherence;
      if (p.has_open_loop)
        out << std::setw(12) << std::setprecision(4) << std::abs(p.H_ol) << std::setw(13) << std::setprecision(1)
            << std::arg(p.H_ol) / kDeg;
      out << "\n";
    }
    for (const auto& fm : m.models) {
      out << "     " << fm.model << " model (" << fm.domain << " domain): ";
      if (!fm.ok) {
        out << "not fitted: " << fm.message << "\n";
        continue;
      }
      if (fm.model == "pid") {
        // the PID of the same run against the FRF: its values, not a fit to the FRF
        for (const auto& q : fm.params) out << q.name << " " << std::setprecision(4) << q.value << "; ";
        out << "VAF of the FRF " << std::setprecision(1) << fm.vaf << " %; " << fm.message << "\n";
        continue;
      }
      for (const auto& q : fm.params)
        out << q.name << " " << std::setprecision(4) << q.value << " [" << q.lo << ", " << q.hi << "]"
            << (q.at_bound ? " AT BOUND" : "") << "; ";
      out << "VAF " << std::setprecision(1) << fm.vaf << " %, BIC " << fm.bic << "\n";
    }
    for (const auto& w : m.warnings) out << "     warning: " << w << "\n";
  }
  for (const auto& w : mc.warnings) out << "  warning: " << w << "\n";
}

}  // namespace

int cmd_identify(const Args& args, std::ostream& out, std::ostream& err) {
  try {
    std::string path, out_path;
    IdentifyOptions o;
    std::optional<Camera> camera;
    std::optional<double> video_delay, t_dh, ff_gain;
    bool estimate_g = false;
    std::optional<bool> delays;
    std::optional<Structure> structure;
    bool frf_only = false;
    const bool go_on = walk_options(args, out, kHelp, [&](const std::string& a, auto value) {
      if (a == "--method") {
        const std::string v = value();
        if (v == "time") o.method = Method::kTime;
        else if (v == "frequency") o.method = Method::kFrequency;
        else if (v == "both") o.method = Method::kBoth;
        else if (v == "frf" || v == "mcruer") frf_only = true;  // the FRF and McRuer's models
        else throw IdentError(IdentError::Kind::kBadOption, "--method must be time, frequency, both or frf (mcruer)");
      } else if (a == "--window") {
        o.window = parse_number(a, value());
      } else if (a == "--window-start") {
        o.window_start = parse_number(a, value());
      } else if (a == "--modes") {
        o.modes = parse_modes(value());
      } else if (a == "--estimate-delays") {
        delays = true;
      } else if (a == "--fixed-delays") {
        delays = false;
      } else if (a == "--structure") {
        structure = parse_structure(value());
      } else if (a == "--plant") {
        const std::string v = value();
        if (v == "linear") o.plant = Plant::kLinear;
        else if (v == "nonlinear") o.plant = Plant::kNonlinear;
        else throw IdentError(IdentError::Kind::kBadOption, "--plant must be linear or nonlinear");
      } else if (a == "--per-mode") {
        o.coupling = Coupling::kPerMode;
      } else if (a == "--band") {
        o.band_hz = parse_number(a, value());
      } else if (a == "--lowpass") {
        o.filter.cutoff_hz = parse_number(a, value());
      } else if (a == "--camera") {
        const std::string v = value();
        if (v == "inboard") camera = Camera::kInboard;
        else if (v == "external") camera = Camera::kExternal;
        else throw IdentError(IdentError::Kind::kBadOption, "--camera must be inboard or external");
      } else if (a == "--video-delay") {
        video_delay = parse_number(a, value());
      } else if (a == "--t-dh") {
        t_dh = parse_number(a, value());
      } else if (a == "--feedforward-gain") {
        const std::string v = value();
        if (v == "estimate") {
          estimate_g = true;
        } else {
          ff_gain = parse_number(a, v);
          if (*ff_gain < 0 || *ff_gain > 1)
            throw IdentError(IdentError::Kind::kBadOption, "--feedforward-gain must lie in [0, 1] or be 'estimate'");
        }
      } else if (a == "--out") {
        out_path = value();
      } else if (!a.empty() && a[0] == '-') {
        throw IdentError(IdentError::Kind::kBadOption, a + " is not an option of rovlab identify (see --help)");
      } else if (path.empty()) {
        path = a;
      } else {
        throw IdentError(IdentError::Kind::kBadOption, "only one run may be given");
      }
    });
    if (!go_on) return 0;
    if (path.empty()) throw IdentError(IdentError::Kind::kBadOption, "no run given (rovlab identify RUN.csv|RUN.json)");

    // the run, and how it was made: from its scenario (JSON), else from the options (CSV)
    io::RunData data = io::run_from_text(read_file(path));
    RunSetup setup;
    std::optional<ForcingSpec> forcing;
    if (data.scenario.is_object()) {
      auto sc = std::make_shared<const Scenario>(io::parse_scenario(data.scenario));
      forcing = forcing_of(*sc);
      setup = setup_from_scenario(sc);
      o.base = pid_from_operator(sc->model_operator, sc->video_delay);
      if (camera && *camera != setup.camera)
        throw IdentError(IdentError::Kind::kBadOption, "--camera contradicts the run's own scenario");
    } else {
      if (camera) setup.camera = *camera;
      if (video_delay) setup.video_delay = *video_delay;
      setup.gamma = gamma_from_samples(data.samples, setup.gamma);
      o.base.T_hat = setup.video_delay + o.base.T_dh;
    }
    if (t_dh) {
      o.base.T_dh = *t_dh;
      o.base.T_hat = setup.video_delay + *t_dh;
    }
    // the feed-forward share: a model-operator run's own is known; a person's (and a CSV run's,
    // which says nothing of who made it) is fitted unless given
    if (ff_gain) o.base.feedforward_gain = *ff_gain;
    else if (estimate_g || !data.scenario.is_object() || data.operator_kind == "human")
      o.estimate_feedforward_gain = true;
    // a person's reaction delay is nobody's to assume: estimated unless told otherwise
    const bool person = data.operator_kind == "human";
    o.person = person;
    o.estimate_delays = delays.value_or(person);
    o.structure = structure.value_or(person && o.plant == Plant::kLinear ? Structure::kAuto : Structure::kPid);
    if (frf_only && !forcing)
      throw IdentError(IdentError::Kind::kBadOption,
                       "--method frf needs a run with forcing functions (a JSON run of a multisine mission)");
    const PreparedRun run = prepare_run(std::move(data.samples), std::move(setup));
    std::optional<ManualControlResult> mc;
    std::string mc_not_made;  // why a forced run's analysis was not made (the PID goes on)
    if (forcing) {
      ManualControlOptions mo;
      mo.modes = o.modes;
      const auto t0 = std::chrono::steady_clock::now();
      try {
        mc = analyse_manual_control(run, *forcing, mo);
        mc->elapsed_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      } catch (const IdentError& e) {
        // --method frf has nothing else to do: the error is its answer; with a PID to fit (a
        // run stopped before its measurement window ended, say) it is a warning, as in the job
        if (frf_only) throw;
        mc_not_made = std::string("manual-control analysis not made: ") + e.what();
      }
    }
    if (frf_only) {
      out << "run            " << path << " (" << (run.setup.camera == Camera::kInboard ? "inboard" : "external")
          << " camera, " << std::fixed << std::setprecision(1) << run.duration() << " s, h = " << run.h << " s)\n";
      print_manual_control(out, *mc);
      if (!out_path.empty()) {
        nlohmann::json doc = {{"request", {{"method", "frf"}, {"modes", modes_text(o.modes)}}},
                              {"manual_control", io::manual_control_to_json(*mc)}};
        write_out(out_path, doc);
      }
      return 0;
    }
    const IdentificationResult r = identify(run, o);
    if (mc) add_pid_checks(*mc, r);

    // the table
    out << "run            " << path << " (" << (r.camera == Camera::kInboard ? "inboard" : "external") << " camera, "
        << std::fixed << std::setprecision(1) << r.duration << " s, h = " << r.h << " s)\n";
    out << "window         [" << r.window_start << ", " << r.window_end << "] s identified; modes "
        << modes_text(r.modes) << "\n";
    if (r.time) {
      const auto& t = *r.time;
      out << "\ntime domain (output error, " << (r.plant == Plant::kLinear ? "linear plant (15)-(18)" : "nonlinear nested loop")
          << "): " << (t.converged ? "converged" : "NOT CONVERGED - best point shown") << ", " << t.evaluations
          << " simulations\n";
      print_params(out, r, "time", t.params);
    }
    if (r.frequency_complex) {
      print_pid(out, (std::string("frequency domain, complex spectrum (") +
                      (r.frequency_complex->converged ? "converged" : "NOT CONVERGED - best point") + "):").c_str(),
                r.frequency_complex->pid, r.fitted_modes, r.estimate_feedforward_gain);
      print_params(out, r, "frequency_complex", r.frequency_complex->params);
    }
    if (r.frequency_magnitude) {
      const auto& f = *r.frequency_magnitude;
      print_pid(out, (std::string("frequency domain, magnitude only (") + (f.converged ? "converged" : "NOT CONVERGED - best point") +
                      "; minimum " + std::to_string(f.chosen) + " of " + std::to_string(f.minima.size()) + " starts):").c_str(),
                f.pid, r.fitted_modes, r.estimate_feedforward_gain);
      print_params(out, r, "frequency_magnitude", f.params);
    }
    out << "\ndelays         T_d = " << std::setprecision(3) << r.video_delay << " s (known); "
        << (r.estimate_delays ? "T_dh fitted in every domain (fractional), T^ tied to T_d + T_dh"
                              : "T_dh = " + std::to_string(r.T_dh_fixed).substr(0, 5) + " s and T^ = " +
                                    std::to_string(r.T_hat_fixed).substr(0, 5) + " s FIXED (not estimated)")
        << "\n";
    if (!r.structures.empty()) {
      out << "\nstructures (time domain; the PID above is the headline)\n"
          << "  structure        BIC           VAF tracking x/y/psi [%]    Ljung-Box p x/y/psi      lag\n";
      for (const auto& st : r.structures) {
        out << "  " << std::left << std::setw(10) << structure_name(st.structure) << std::right << std::setw(14)
            << std::setprecision(1) << st.bic << "   ";
        for (int i = 0; i < 3; ++i)
          out << std::setw(8) << std::setprecision(1) << ((r.fitted_modes & mode_bit(i)) ? st.vaf_tracking(i) : 0.0);
        out << "    ";
        for (int i = 0; i < 3; ++i) out << std::setw(8) << std::setprecision(3) << st.fit.whiteness[i].p;
        if (st.fit.pid.lag == 1) out << "   T_n = " << std::setprecision(3) << st.fit.pid.T_n << " s";
        if (st.fit.pid.lag == 2)
          out << "   omega_nm = " << std::setprecision(2) << st.fit.pid.omega_nm << " rad/s, zeta_nm = "
              << st.fit.pid.zeta_nm;
        out << (st.best ? "   <- best (lowest BIC)" : "") << "\n";
      }
    }
    print_fit_table(out, r);
    if (mc) print_manual_control(out, *mc);
    if (!mc_not_made.empty()) out << "warning: " << mc_not_made << "\n";
    for (const auto& w : r.warnings) out << "warning: " << w << "\n";
    if (r.flags.empty()) out << "\nflags: none\n";
    for (const auto& f : r.flags) {
      std::string where = f.fit;
      for (const std::string* s : {&f.mode, &f.param})
        if (!s->empty()) where += (where.empty() ? "" : "/") + *s;
      out << "FLAG " << f.code << (where.empty() ? "" : " [" + where + "]") << (f.withheld ? " WITHHELD" : "") << ": "
          << f.message << "\n";
    }

    if (!out_path.empty()) {
      nlohmann::json doc = io::identification_to_json(r);
      if (mc) doc["manual_control"] = io::manual_control_to_json(*mc);
      if (!mc_not_made.empty()) {
        doc["manual_control"] = nullptr;
        doc["warnings"].push_back(mc_not_made);
      }
      write_out(out_path, doc);
    }
    if (!r.converged) {
      err << "rovlab identify: an optimisation did not converge; the parameters shown are its best point\n";
      return 1;
    }
    return 0;
  } catch (...) {
    return command_error("identify", err);
  }
}

}  // namespace rovlab::cli

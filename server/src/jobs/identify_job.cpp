// The identification job: a stored run -> PreparedRun -> IdentificationResult -> ident_json,
// as `rovlab identify` does for a file (server/src/cli/identify.cpp).
#include <chrono>
#include <cmath>
#include <nlohmann/json.hpp>

#include "rovlab/core/ident/identify.hpp"
#include "rovlab/core/ident/manual_control.hpp"
#include "rovlab/io/documents.hpp"
#include "rovlab/io/ident_json.hpp"
#include "rovlab/jobs/jobs.hpp"
#include "rovlab/io/json_parse.hpp"

namespace rovlab::jobs {

using nlohmann::json;

namespace {

constexpr double kDefaultWindow = 250.0;  // the paper's; shortened to the run when longer
constexpr std::chrono::milliseconds kInterruptEvery{200};  // how often a running fit checks its job

struct Parsed {
  ident::IdentifyOptions o;
  std::optional<double> window;  // unset: min(250 s, the run after window_start)
  // unset: estimated for a person's run (whose share of the cruise feed-forward nobody knows),
  // the scenario's model operator's own for a model run, as `rovlab identify` does
  std::optional<bool> estimate_g;
  // unset: estimated for a person's run (whose reaction delay nobody knows: the scenario's model
  // operator's T_dh says nothing of it), the model operator's own for a model run
  std::optional<bool> estimate_delays;
  // unset: "auto" (the PID headline and the lag structures compared) for a person's run, "pid" else
  std::optional<ident::Structure> structure;
};

// parse(), an IdentError of it refused as a bad value of the option at f
template <class Parse>
auto named_as(const std::string& f, Parse&& parse) {
  try {
    return parse();
  } catch (const ident::IdentError& e) {
    throw BadJobOptions(f, e.what());
  }
}

Parsed parse_options(const json& j) {
  if (!j.is_object()) throw BadJobOptions("/", "the options are a JSON object");
  Parsed p;
  p.o.method = ident::Method::kBoth;
  for (const auto& [k, v] : j.items()) {
    const std::string f = "/" + k;
    if (k == "method") {
      if (v == "time") p.o.method = ident::Method::kTime;
      else if (v == "frequency") p.o.method = ident::Method::kFrequency;
      else if (v == "both") p.o.method = ident::Method::kBoth;
      else throw BadJobOptions(f, "method is \"time\", \"frequency\" or \"both\"");
    } else if (k == "window" || k == "window_start") {
      if (!v.is_number() || !std::isfinite(v.get<double>()))
        throw BadJobOptions(f, k + " is a number of seconds");
      const double d = v.get<double>();
      if (k == "window") {
        if (!(d > 0) || d > 86400) throw BadJobOptions(f, "window is a length in (0, 86400] seconds");
        p.window = d;
      } else {
        if (d < 0 || d > 86400) throw BadJobOptions(f, "window_start is in [0, 86400] seconds");
        p.o.window_start = d;
      }
    } else if (k == "modes") {
      std::string list;
      if (v.is_string()) list = v.get<std::string>();
      else if (v.is_array()) {
        for (const auto& m : v) {
          if (!m.is_string()) throw BadJobOptions(f, "modes are \"x\", \"y\" and \"psi\"");
          list += (list.empty() ? "" : ",") + m.get<std::string>();
        }
      } else {
        throw BadJobOptions(f, "modes is an array of \"x\", \"y\", \"psi\"");
      }
      p.o.modes = named_as(f, [&] { return ident::parse_modes(list); });
    } else if (k == "estimate_delays") {
      if (!v.is_boolean()) throw BadJobOptions(f, "estimate_delays is true or false");
      p.estimate_delays = v.get<bool>();
    } else if (k == "structure") {
      if (!v.is_string()) throw BadJobOptions(f, "structure is \"pid\", \"pid+lag1\", \"pid+lag2\" or \"auto\"");
      const std::string name = v.get<std::string>();  // (a structured binding: not captured)
      p.structure = named_as(f, [&] { return ident::parse_structure(name); });
    } else if (k == "estimate_feedforward_gain") {
      if (!v.is_boolean()) throw BadJobOptions(f, "estimate_feedforward_gain is true or false");
      p.estimate_g = v.get<bool>();
    } else if (k == "plant") {
      if (v == "linear") p.o.plant = ident::Plant::kLinear;
      else if (v == "nonlinear") p.o.plant = ident::Plant::kNonlinear;
      else throw BadJobOptions(f, "plant is \"linear\" or \"nonlinear\"");
    } else {
      throw BadJobOptions(f, "unknown option '" + k + "'");
    }
  }
  return p;
}

const char* method_name(ident::Method m) {
  return m == ident::Method::kTime ? "time" : m == ident::Method::kFrequency ? "frequency" : "both";
}

}  // namespace

std::string normalise_identify_options(const std::string& options_json) {
  const json j = io::parse_json_or_discarded(options_json);
  if (j.is_discarded()) throw BadJobOptions("/", "the options are not valid JSON");
  const Parsed p = parse_options(j);
  json out = {{"method", method_name(p.o.method)},
              {"window_start", p.o.window_start},
              {"modes", json::array()},
              {"plant", p.o.plant == ident::Plant::kLinear ? "linear" : "nonlinear"}};
  if (p.estimate_delays) out["estimate_delays"] = *p.estimate_delays;
  if (p.structure) out["structure"] = ident::structure_name(*p.structure);
  static const char* names[3] = {"x", "y", "psi"};
  for (int i = 0; i < 3; ++i)
    if (p.o.modes & ident::mode_bit(i)) out["modes"].push_back(names[i]);
  if (p.window) out["window"] = *p.window;
  if (p.estimate_g) out["estimate_feedforward_gain"] = *p.estimate_g;
  return out.dump();
}

std::optional<IdentifyOutcome> run_identify_job(storage::StorageReader& reader, const storage::JobRecord& job,
                                                const std::function<bool(double)>& progress) {
  const json j = io::parse_json_or_discarded(job.options_json);
  if (j.is_discarded()) throw BadJobOptions("/", "the job's options are not valid JSON");
  Parsed p = parse_options(j);
  auto run = reader.get_run(job.run_id);
  if (!run) throw BadJobOptions("/run_id", "the run '" + job.run_id + "' no longer exists");
  if (!progress(0.1)) return std::nullopt;
  const json scenario = io::parse_json_or_discarded(run->scenario_json);
  if (!scenario.is_object()) throw BadJobOptions("/run_id", "the run's stored scenario is not readable");
  auto sc = std::make_shared<const Scenario>(io::parse_scenario(scenario));
  ident::RunSetup setup = ident::setup_from_scenario(sc);
  p.o.base = ident::pid_from_operator(sc->model_operator, sc->video_delay);
  const bool person = run->header.operator_kind == "human";
  p.o.person = person;
  p.o.estimate_feedforward_gain = p.estimate_g.value_or(person);
  p.o.estimate_delays = p.estimate_delays.value_or(person);
  p.o.structure = p.structure.value_or(person && p.o.plant == ident::Plant::kLinear ? ident::Structure::kAuto
                                                                                    : ident::Structure::kPid);
  const double duration = run->samples.empty() ? 0.0 : run->samples.back().t - run->samples.front().t;
  p.o.window = p.window ? *p.window : std::min(kDefaultWindow, duration - p.o.window_start);
  const ident::PreparedRun prepared = ident::prepare_run(std::move(run->samples), std::move(setup));
  if (!progress(0.2)) return std::nullopt;
  // the identification asks between its evaluations, at most every 0.2 s: the time limit (the
  // hook throws JobTimedOut) and a cancel (false) end it mid-way, not only once it has ended
  struct Abandoned {};
  auto next_check = std::chrono::steady_clock::now() + kInterruptEvery;
  p.o.interrupt = [&] {
    const auto now = std::chrono::steady_clock::now();
    if (now < next_check) return;
    next_check = now + kInterruptEvery;
    if (!progress(0.2)) throw Abandoned{};
  };
  std::optional<ident::IdentificationResult> identified;
  try {
    identified = ident::identify(prepared, p.o);
  } catch (const Abandoned&) {
    return std::nullopt;
  }
  const ident::IdentificationResult& r = *identified;
  if (!progress(0.9)) return std::nullopt;
  json doc = io::identification_to_json(r);
  // a run with forcing functions (a multisine mission) gets the manual-control analysis too: the
  // describing function, crossover and the field's operator models beside the paper's PID. Its
  // failure (a window outside a shortened run, say) is reported, not the job's.
  if (const auto forcing = ident::forcing_of(*sc)) {
    ident::ManualControlOptions mo;
    mo.modes = p.o.modes;
    try {
      const auto t0 = std::chrono::steady_clock::now();
      ident::ManualControlResult mc = ident::analyse_manual_control(prepared, *forcing, mo);
      ident::add_pid_checks(mc, r);
      mc.elapsed_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      doc["manual_control"] = io::manual_control_to_json(mc);
    } catch (const ident::IdentError& e) {
      doc["manual_control"] = nullptr;
      doc["warnings"].push_back(std::string("manual-control analysis not made: ") + e.what());
    }
  }
  if (!progress(0.95)) return std::nullopt;
  return IdentifyOutcome{doc.dump(), io::identification_headline(doc).dump()};
}

}  // namespace rovlab::jobs

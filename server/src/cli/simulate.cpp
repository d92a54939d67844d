// `rovlab simulate`: run a scenario with the model operator, faster than real time.
#include <chrono>
#include <cmath>
#include <optional>
#include <cstdio>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <sstream>

#include "command.hpp"
#include "rovlab/cli/commands.hpp"
#include "rovlab/io/documents.hpp"
#include "rovlab/io/run_io.hpp"

namespace rovlab::cli {
namespace {

constexpr const char* kHelp =
    "usage: rovlab simulate [SCENARIO.json | PRESET] [options]\n"
    "\n"
    "Runs a scenario with the PID-like model operator at full speed (not in real time) and prints a\n"
    "summary: duration, marks reached, tracking MSE per teleoperated mode (x, y [m^2], psi [deg^2])\n"
    "and the time spent in thrust saturation. Without a scenario it runs the default preset.\n"
    "\n"
    "arguments:\n"
    "  SCENARIO.json          a scenario document (schema: api/scenario.schema.json)\n"
    "  PRESET                 or the name of a built-in preset (see --list)\n"
    "\n"
    "options:\n"
    "  --out FILE             write the recorded run: FILE ending in .csv (one row per control tick)\n"
    "                         or .json (the run document the REST API serves)\n"
    "  --camera inboard|external   override the scenario's camera\n"
    "  --duration SECONDS     override the scenario's duration\n"
    "  --seed N               override the disturbance seed\n"
    "  --json                 print the summary as JSON instead of text\n"
    "  --list                 list the built-in presets and exit\n"
    "  --help                 this text\n"
    "\n"
    "exit codes: 0 done, 1 the simulation failed numerically (the summary says why),\n"
    "            2 bad usage or a bad scenario (the message names the field).\n";

bool ends_with(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

}  // namespace

int cmd_simulate(const Args& args, std::ostream& out, std::ostream& err) {
  std::string source, out_path, camera;
  std::optional<double> duration;
  std::optional<std::uint64_t> seed;
  bool as_json = false;
  const io::Catalog& catalog = io::Catalog::builtin();
  try {
    const bool go_on = walk_options(args, out, kHelp, [&](const std::string& a, auto value) {
      if (a == "--list") {
        for (const auto& n : catalog.scenario_names())
          out << n << "\t" << catalog.scenario_document(n).value("description", "") << "\n";
        return false;
      } else if (a == "--out") {
        out_path = value();
        if (!ends_with(out_path, ".csv") && !ends_with(out_path, ".json"))
          throw io::DocumentError("--out", "'" + out_path + "' must end in .csv or .json");
      } else if (a == "--camera") {
        camera = value();
        if (camera != "inboard" && camera != "external")
          throw io::DocumentError("--camera", "must be inboard or external");
      } else if (a == "--duration") {
        duration = parse_number(a, value());
      } else if (a == "--seed") {
        const double s = parse_number(a, value());
        if (s < 0 || s != std::floor(s)) throw io::DocumentError("--seed", "must be a non-negative integer");
        seed = std::uint64_t(s);
      } else if (a == "--json") {
        as_json = true;
      } else if (!a.empty() && a[0] == '-') {
        throw io::DocumentError(a, "is not an option of rovlab simulate (see --help)");
      } else if (source.empty()) {
        source = a;
      } else {
        throw io::DocumentError(a, "only one scenario may be given");
      }
      return true;
    });
    if (!go_on) return 0;
    if (source.empty()) source = catalog.default_scenario();

    // the scenario: a file, or a preset by name
    nlohmann::json doc;
    if (ends_with(source, ".json") || source.find('/') != std::string::npos) {
      doc = io::parse_json_text(read_file(source));
    } else {
      doc = catalog.scenario_document(source);
    }
    if (!camera.empty()) doc["camera"] = camera;
    if (duration) doc["duration"] = *duration;
    if (seed) {
      if (!doc.contains("disturbances")) doc["disturbances"] = nlohmann::json::object();
      doc["disturbances"]["seed"] = *seed;
    }
    const Scenario scenario = io::parse_scenario(doc, catalog);

    // run it with the model operator
    ModelOperator op(scenario.model_operator, scenario.controller.h);
    Simulation sim(scenario, &op);
    const auto t0 = std::chrono::steady_clock::now();
    const Summary summary = sim.run();
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

    if (!out_path.empty()) {
      io::RunData run{io::scenario_to_json(scenario), "model", sim.record(), summary, {}, scenario.vehicle->thruster_count()};
      std::ofstream f(out_path, std::ios::binary);
      if (!f) throw io::DocumentError("--out", "cannot write '" + out_path + "'");
      if (ends_with(out_path, ".csv")) f << io::run_to_csv(run);
      else f << io::run_to_json(run).dump();
      if (!f) throw io::DocumentError("--out", "writing '" + out_path + "' failed");
    }

    if (as_json) {
      nlohmann::json j = io::summary_to_json(summary);
      j["scenario"] = scenario.name;
      j["wall_time"] = wall;
      out << j.dump(1) << "\n";
    } else {
      const char* cam = scenario.camera == Camera::kInboard ? "inboard" : "external";
      const char* mission = scenario.mission == MissionKind::kMarks       ? "marks"
                            : scenario.mission == MissionKind::kRandom    ? "random path"
                            : scenario.mission == MissionKind::kMultisine ? "multisine"
                                                                          : "open loop";
      out << std::fixed;
      out << "scenario       " << scenario.name << " (" << cam << " camera, " << mission << ", vehicle "
          << scenario.vehicle->params().name << ")\n";
      out << "duration       " << std::setprecision(1) << summary.duration << " s simulated in " << std::setprecision(1)
          << wall * 1e3 << " ms (" << std::setprecision(0) << (wall > 0 ? summary.duration / wall : 0.0)
          << "x real time)\n";
      if (scenario.mission == MissionKind::kMarks)
        out << "marks reached  " << summary.marks_reached << " / " << summary.marks_total << "\n";
      if (scenario.mission != MissionKind::kOpenLoop)
        out << "tracking MSE   x " << std::setprecision(4) << summary.mse(0) << " m^2   y " << summary.mse(1)
            << " m^2   psi " << summary.mse(2) << " deg^2\n";
      out << "saturation     " << std::setprecision(1) << summary.saturation_time << " s ("
          << (summary.duration > 0 ? 100.0 * summary.saturation_time / summary.duration : 0.0)
          << " %) with at least one thruster at its limit\n";
      if (summary.clamped_sqrt > 0)
        out << "correction     the printed square root of (10) was clamped on " << summary.clamped_sqrt << " ticks\n";
      if (!out_path.empty()) out << "run written to " << out_path << "\n";
      if (summary.failed) out << "FAILED         " << summary.error << "\n";
    }
    return summary.failed ? 1 : 0;
  } catch (...) {
    return command_error("simulate", err);
  }
}

}  // namespace rovlab::cli

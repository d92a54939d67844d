// Runs as files and documents: the recorded samples of a Simulation as JSON or CSV, and back
// (the run importer of `rovlab identify`). The JSON form is the one the REST API serves.
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "rovlab/core/simulation.hpp"
#include "rovlab/io/documents.hpp"

namespace rovlab::io {

// a run as stored: the scenario document, the samples and the summary
struct RunData {
  nlohmann::json scenario;       // scenario_to_json of the scenario that ran
  std::string operator_kind;     // "model" or "human"
  std::vector<Sample> samples;
  Summary summary;
  std::vector<std::string> columns;  // the columns present when imported (all, when simulated)
  int thrusters = 8;                 // how many thruster-force columns f1..fN the run carries
};

nlohmann::json summary_to_json(const Summary& s);
Summary summary_from_json(const nlohmann::json& j);
nlohmann::json run_to_json(const RunData& run);
// CSV: one header line, one row per tick (columns listed by csv_columns())
std::string run_to_csv(const RunData& run);
const std::vector<std::string>& csv_columns();

// parse a run document (JSON) or CSV text; DocumentError names what is wrong (missing column,
// NaN, non-uniform time, gaps). CSV carries no scenario: its scenario is null.
RunData run_from_json(const nlohmann::json& doc);
RunData run_from_csv(const std::string& text);
// by content: '{' -> JSON, otherwise CSV
RunData run_from_text(const std::string& text);

}  // namespace rovlab::io

// The documents of a stored run (PROTOCOL.md, "Runs"): its header as GET /api/runs lists it, its
// inputs, and the whole run of GET /api/runs/{id} (io::run_to_json of the samples with the
// stored summary, the live figures and the inputs). Built from the storage records; the net
// layer only serialises them.
#pragma once

#include <nlohmann/json.hpp>
#include <vector>

#include "rovlab/io/run_io.hpp"
#include "rovlab/storage/storage.hpp"

namespace rovlab::app {

// a run's row in GET /api/runs: id, status, scenario, camera, operator, participant, experiment
// and trial, times, duration and the stored summary (null when there is none or it is unreadable);
// never the session's token
nlohmann::json run_header_json(const storage::RunHeader& h);

// the inputs as stored: seq, the three clocks, the tick that applied each (null when none) and the
// axes
nlohmann::json run_inputs_json(const std::vector<storage::InputRecord>& inputs);

// the samples with the scenario and the operator kind, for io::run_to_json / io::run_to_csv (an
// unreadable stored scenario becomes null)
io::RunData run_data(const storage::StoredRun& run);

// GET /api/runs/{id}: io::run_to_json of the samples, the header's fields, the summary, the error,
// the live figures and the inputs
nlohmann::json run_document(const storage::StoredRun& run, const std::vector<storage::InputRecord>& inputs);

}  // namespace rovlab::app

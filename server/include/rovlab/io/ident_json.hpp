// The identification result as a JSON document: what `rovlab identify --out` writes and what the
// REST API and the results pages serve. Units are in the field names or listed under "units";
// angles in degrees (the wire convention of api/PROTOCOL.md).
#pragma once

#include <nlohmann/json.hpp>

#include "rovlab/core/ident/identify.hpp"

namespace rovlab::io {

// the gains of the modes outside `fitted` are null (not fitted: not shown as if they were)
nlohmann::json pid_to_json(const ident::PidParams& p, unsigned fitted = ident::kAllModes);
nlohmann::json metrics_to_json(const ident::FitMetrics& m);
// the whole result; with series = false, no per-sample trajectories or spectra (a summary)
nlohmann::json identification_to_json(const ident::IdentificationResult& r, bool series = true);

// A result's headline, what a listing shows of it (the batch summary table): its first model's
// label, gains and identified MSE, {"model", "K_P", "K_I", "K_D", "mse_identified"}, each null
// where the document has none. It reads a document of identification_to_json's shape (a stored
// result, series or not), so it serves results of earlier versions alike.
nlohmann::json identification_headline(const nlohmann::json& doc);

}  // namespace rovlab::io

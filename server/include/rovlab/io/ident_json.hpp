// The identification result as a JSON document: what `rovlab identify --out` writes and what the
// REST API and the results pages serve. Units are in the field names or listed under "units";
// angles in degrees (the wire convention of api/PROTOCOL.md).
#pragma once

#include <nlohmann/json.hpp>

#include "rovlab/core/ident/identify.hpp"
#include "rovlab/core/ident/manual_control.hpp"

namespace rovlab::io {

// the gains of the modes outside `fitted` are null (not fitted: not shown as if they were)
nlohmann::json pid_to_json(const ident::PidParams& p, unsigned fitted = ident::kAllModes);
nlohmann::json metrics_to_json(const ident::FitMetrics& m);
// the whole result; with series = false, no per-sample trajectories or spectra (a summary)
nlohmann::json identification_to_json(const ident::IdentificationResult& r, bool series = true);

// The manual-control analysis of a run with forcing functions (issue 14): the forcing, per mode
// the describing function H_p and open loop H_ol at each excited frequency (magnitude, phase
// unwrapped along frequency, the confidence circle's radius), coherence, the remnant spectrum,
// the crossover and phase margin, and each fitted model with its parameters and its curves over
// the forcing band (what the run page's Bode plot draws).
nlohmann::json manual_control_to_json(const ident::ManualControlResult& r, double confidence = 0.95);

// A result's headline, what a listing shows of it (the batch summary table): its first model's
// label, gains and identified MSE, {"model", "K_P", "K_I", "K_D", "mse_identified"}, and a forced
// run's crossover {"omega_c", "phase_margin_deg"} per mode (issue 14; only when the document has a
// manual_control block), each null
// where the document has none. It reads a document of identification_to_json's shape (a stored
// result, series or not), so it serves results of earlier versions alike.
nlohmann::json identification_headline(const nlohmann::json& doc);

}  // namespace rovlab::io

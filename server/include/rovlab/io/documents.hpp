// Vehicle and scenario documents (JSON, schemas in api/): strict parsing into core structs.
// Every error names the field as a JSON pointer ("/controller/K_v/0") and the reason; unknown
// fields, wrong types, NaN/infinity (as strings or out-of-range numbers) are refused.
#pragma once

#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "rovlab/core/simulation.hpp"
#include "rovlab/core/vehicle.hpp"

namespace rovlab::io {

// A bad document: field is a JSON pointer into it, message says why. The CLI exits 2 on it; the
// HTTP layer answers 400 {"error": {"code": "invalid_document", "field": ..., "message": ...}}.
class DocumentError : public std::runtime_error {
 public:
  DocumentError(std::string field, const std::string& reason)
      : std::runtime_error((field.empty() ? std::string("/") : field) + ": " + reason),
        field_(field.empty() ? "/" : std::move(field)), reason_(reason) {}
  const std::string& field() const { return field_; }
  const std::string& reason() const { return reason_; }

 private:
  std::string field_, reason_;
};

// parse text as JSON; a syntax error is a DocumentError at "/" saying where
nlohmann::json parse_json_text(const std::string& text);

// vehicle document -> params (validated as a document; the model validates the physics)
VehicleParams parse_vehicle(const nlohmann::json& doc);
nlohmann::json vehicle_to_json(const VehicleParams& p);

// The built-in presets (embedded in the binary): vehicles by name and scenario documents by name.
class Catalog {
 public:
  static const Catalog& builtin();
  // the vehicle model of that name, built once and shared; throws DocumentError if unknown
  std::shared_ptr<const VehicleModel> vehicle(const std::string& name) const;
  const nlohmann::json& vehicle_document(const std::string& name) const;
  const nlohmann::json& scenario_document(const std::string& name) const;
  std::vector<std::string> vehicle_names() const;
  std::vector<std::string> scenario_names() const;
  const std::string& default_scenario() const { return default_scenario_; }

 private:
  Catalog();
  std::map<std::string, nlohmann::json> vehicles_, scenarios_;
  std::map<std::string, std::shared_ptr<const VehicleModel>> models_;
  std::string default_scenario_;
};

// scenario document -> Scenario (vehicle by preset name or inline document). Also checks the
// physics (VehicleModel, controller bounds (13)-(14)) and reports those as DocumentErrors with
// the field of the document they come from.
Scenario parse_scenario(const nlohmann::json& doc, const Catalog& catalog = Catalog::builtin());

// the scenario back as a document (for storing with a run): inline vehicle, resolved fields
// (a multisine mission's also carries its design, output only: "forcing", see below)
nlohmann::json scenario_to_json(const Scenario& s);

// a multisine design as the scenario document's read-only "forcing" block: base_hz [Hz], start
// (of the measurement window) [s], periods, duration [s], the k of each channel per mode
// (frequency k * base_hz) and each channel's crest factor (null where the channel is not forced)
nlohmann::json multisine_forcing_json(const MultisineForcing& f);

}  // namespace rovlab::io

// The identification result as JSON; see ident_json.hpp.
#include "rovlab/io/ident_json.hpp"

#include <cmath>

namespace rovlab {
namespace {

using nlohmann::json;


// a finite number or null (JSON has no NaN)
json num(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

json modes3(const Vec3& v) { return json{{"x", num(v(0))}, {"y", num(v(1))}, {"psi", num(v(2))}}; }

json column(const std::vector<Vec3>& v, int i) {
  json a = json::array();
  for (const Vec3& p : v) a.push_back(num(p(i)));
  return a;
}

json series3(const std::vector<Vec3>& v) {
  return json{{"x", column(v, 0)}, {"y", column(v, 1)}, {"psi", column(v, 2)}};
}

json minima_to_json(const std::vector<ident::LocalMinimum>& ms, int chosen) {
  json a = json::array();
  for (std::size_t k = 0; k < ms.size(); ++k) {
    const auto& m = ms[k];
    a.push_back({{"start", std::vector<double>(m.start.data(), m.start.data() + m.start.size())},
                 {"x", std::vector<double>(m.x.data(), m.x.data() + m.x.size())},
                 {"cost", num(m.cost)},
                 {"evaluations", m.evaluations},
                 {"converged", m.converged},
                 {"chosen", int(k) == chosen}});
  }
  return a;
}

json spectra_to_json(const ident::Spectra& s) {
  json modes = json::object();
  static const char* names[3] = {"x", "y", "psi"};
  for (int i = 0; i < 3; ++i) {
    json rec = json::array(), mod = json::array(), rp = json::array(), mp = json::array();
    for (const auto& c : s.mode[i].recorded) rec.push_back(std::abs(c)), rp.push_back(std::arg(c) / kDeg);
    for (const auto& c : s.mode[i].model) mod.push_back(std::abs(c)), mp.push_back(std::arg(c) / kDeg);
    modes[names[i]] = {{"recorded_magnitude", rec}, {"model_magnitude", mod},
                       {"recorded_phase_deg", rp}, {"model_phase_deg", mp}};
  }
  return {{"f_hz", s.f_hz}, {"band_bins", s.band_bins}, {"modes", modes},
          {"units", "magnitude of the FFT times h: x, y [m s], psi [deg s]"}};
}

}  // namespace

json pid_to_json(const ident::PidParams& p) {
  return {{"K_P", modes3(p.K_P)}, {"K_I", modes3(p.K_I)}, {"K_D", modes3(p.K_D)},
          {"T_dh", num(p.T_dh)}, {"T_hat", num(p.T_hat)}, {"feedforward", p.feedforward},
          {"feedforward_gain", num(p.feedforward_gain)},
          {"units", {{"K_P", "deg/m (x, y), deg/deg (psi)"},
                     {"K_I", "deg/(m s) (x, y), deg/(deg s) (psi)"},
                     {"K_D", "deg s/m (x, y), deg s/deg (psi)"},
                     {"T_dh", "s"}, {"T_hat", "s"}}}};
}

json metrics_to_json(const ident::FitMetrics& m) {
  return {{"mse_identified", modes3(m.mse_identified)},
          {"mse_non_identified", m.has_validation ? modes3(m.mse_validation) : json(nullptr)},
          {"mse_run", modes3(m.mse_run)},
          {"vaf_percent", modes3(m.vaf)},
          {"vaf_tracking_percent", modes3(m.vaf_tracking)},
          {"mse_run_vs_intended", modes3(m.mse_intended)},
          {"units", "MSE: x, y [m^2], psi [deg^2]; VAF [%]"}};
}

json identification_to_json(const ident::IdentificationResult& r, bool series) {
  json doc;
  doc["request"] = {{"camera", r.camera == Camera::kInboard ? "inboard" : "external"},
                    {"h", r.h},
                    {"duration", r.duration},
                    {"window", {r.window_start, r.window_end}},
                    {"modes", ident::modes_text(r.modes)},
                    {"method", r.method == ident::Method::kTime ? "time"
                               : r.method == ident::Method::kFrequency ? "frequency" : "both"},
                    {"plant", r.plant == ident::Plant::kLinear ? "linear" : "nonlinear"},
                    {"video_delay", r.video_delay},
                    {"path_rebuilt", r.path_rebuilt},
                    {"estimate_feedforward_gain", r.estimate_feedforward_gain}};
  doc["converged"] = r.converged;
  doc["warnings"] = r.warnings;
  if (r.time) {
    const auto& t = *r.time;
    json params = json::array();
    for (const auto& p : t.params)
      params.push_back({{"name", p.name}, {"unit", p.unit}, {"value", num(p.value)}, {"se", num(p.se)},
                        {"ci95", {num(p.lo95), num(p.hi95)}}, {"seed", num(p.seed)},
                        {"at_bound", p.at_bound}, {"poorly_determined", p.poorly_determined}});
    json corr = json::array();
    for (Eigen::Index a = 0; a < t.correlation.rows(); ++a) {
      json row = json::array();
      for (Eigen::Index b = 0; b < t.correlation.cols(); ++b) row.push_back(num(t.correlation(a, b)));
      corr.push_back(row);
    }
    doc["time_domain"] = {{"pid", pid_to_json(t.pid)},
                          {"parameters", params},
                          {"correlation", corr},
                          {"equation_error_seed", pid_to_json(t.seed.pid)},
                          {"equation_error_fit", modes3(t.seed.fit)},
                          {"cost", num(t.cost)},
                          {"prewhitened", t.prewhitened},
                          {"ar_order", {{"x", t.ar_order[0]}, {"y", t.ar_order[1]}, {"psi", t.ar_order[2]}}},
                          {"whitened_cost", num(t.whitened_cost)},
                          {"converged", t.converged},
                          {"status", t.status},
                          {"evaluations", t.evaluations},
                          {"minima", minima_to_json(t.minima, t.chosen)},
                          {"warnings", t.warnings}};
  }
  auto freq = [&](const ident::FrequencyResult& f) {
    json j = {{"fit", f.fit == ident::SpectrumFit::kComplex ? "complex" : "magnitude"},
              {"pid", pid_to_json(f.pid)},
              {"start", pid_to_json(f.start)},
              {"cost", num(f.cost)},
              {"complex_cost", num(f.complex_cost)},
              {"magnitude_cost", num(f.magnitude_cost)},
              {"converged", f.converged},
              {"status", f.status},
              {"evaluations", f.evaluations},
              {"minima", minima_to_json(f.minima, f.chosen)},
              {"chosen", f.chosen},
              {"start_basin_worse", f.start_basin_worse},
              {"phase_mismatch", f.phase_mismatch},
              {"warnings", f.warnings}};
    if (series) j["spectra"] = spectra_to_json(f.spectra);
    return j;
  };
  if (r.frequency_complex) doc["frequency_complex"] = freq(*r.frequency_complex);
  if (r.frequency_magnitude) doc["frequency_magnitude"] = freq(*r.frequency_magnitude);
  json models = json::array();
  for (const auto& m : r.models) {
    json j = {{"label", m.label}, {"pid", pid_to_json(m.pid)}, {"metrics", metrics_to_json(m.metrics)}};
    if (series) j["pose"] = series3(m.pose), j["delta_deg"] = series3(m.delta);
    models.push_back(j);
  }
  doc["models"] = models;
  if (series)
    doc["series"] = {{"t", r.t},
                     {"recorded", series3(r.recorded)},
                     {"intended", series3(r.intended)},
                     {"delta_deg", series3(r.delta)},
                     {"units", "t [s]; x, y [m]; psi [deg]; delta [deg]"}};
  return doc;
}

}  // namespace rovlab

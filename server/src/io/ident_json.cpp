// The identification result as JSON; see ident_json.hpp.
#include "rovlab/io/ident_json.hpp"

#include <cmath>

namespace rovlab::io {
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

json params_to_json(const std::vector<ident::ParamEstimate>& ps) {
  json params = json::array();
  for (const auto& p : ps)
    params.push_back({{"name", p.name}, {"unit", p.unit}, {"value", num(p.value)}, {"se", num(p.se)},
                      {"ci95", {num(p.lo95), num(p.hi95)}}, {"seed", num(p.seed)},
                      {"at_bound", p.at_bound}, {"poorly_determined", p.poorly_determined},
                      {"interval", p.jackknife ? "jackknife" : "jacobian"}});
  return params;
}

json whiteness_to_json(const ident::TimeDomainResult& t, unsigned modes) {
  json j = json::object();
  static const char* names[3] = {"x", "y", "psi"};
  for (int i = 0; i < 3; ++i) {
    if (!(modes & ident::mode_bit(i)) || t.whiteness[i].lags == 0) {
      j[names[i]] = nullptr;
      continue;
    }
    j[names[i]] = {{"lags", t.whiteness[i].lags}, {"Q", num(t.whiteness[i].Q)}, {"p", num(t.whiteness[i].p)}};
  }
  return j;
}

}  // namespace

json pid_to_json(const ident::PidParams& p, unsigned fitted) {
  auto gains = [&](const Vec3& v) {
    json j = modes3(v);
    static const char* names[3] = {"x", "y", "psi"};
    for (int i = 0; i < 3; ++i)
      if (!(fitted & ident::mode_bit(i))) j[names[i]] = nullptr;
    return j;
  };
  json j = {{"K_P", gains(p.K_P)}, {"K_I", gains(p.K_I)}, {"K_D", gains(p.K_D)},
            {"T_dh", num(p.T_dh)}, {"T_hat", num(p.T_hat)}, {"feedforward", p.feedforward},
            {"feedforward_gain", num(p.feedforward_gain)},
            {"lag", p.lag == 0 ? json(nullptr)
                    : p.lag == 1 ? json{{"order", 1}, {"T_n", num(p.T_n)}}
                                 : json{{"order", 2}, {"omega_nm", num(p.omega_nm)}, {"zeta_nm", num(p.zeta_nm)}}},
            {"units", {{"K_P", "deg/m (x, y), deg/deg (psi)"},
                       {"K_I", "deg/(m s) (x, y), deg/(deg s) (psi)"},
                       {"K_D", "deg s/m (x, y), deg s/deg (psi)"},
                       {"T_dh", "s"}, {"T_hat", "s"}, {"T_n", "s"}, {"omega_nm", "rad/s"}, {"zeta_nm", "1"}}}};
  return j;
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
  doc["request"]["estimate_delays"] = r.estimate_delays;
  doc["request"]["structure"] = ident::structure_name(r.structure);
  doc["converged"] = r.converged;
  doc["warnings"] = r.warnings;
  // which delays were fitted and which fixed (T_d is the scenario's, always known)
  doc["delays"] = {
      {"T_d", {{"status", "known"}, {"value", num(r.video_delay)}}},
      {"T_dh", r.estimate_delays ? json{{"status", "fitted"}, {"value", nullptr}}
                                 : json{{"status", "fixed"}, {"value", num(r.T_dh_fixed)}}},
      {"T_hat", r.estimate_delays ? json{{"status", "tied"}, {"value", nullptr}}
                                  : json{{"status", "fixed"}, {"value", num(r.T_hat_fixed)}}},
      {"note", r.estimate_delays ? "T_dh fitted in every domain (fractional); T_hat tied to T_d + T_dh; the values "
                                   "are each fit's pid"
                                 : "T_dh and T_hat fixed at the values given (the scenario's model operator's "
                                   "unless set)"}};
  json flags = json::array();
  for (const auto& f : r.flags)
    flags.push_back({{"code", f.code},
                     {"fit", f.fit.empty() ? json(nullptr) : json(f.fit)},
                     {"mode", f.mode.empty() ? json(nullptr) : json(f.mode)},
                     {"param", f.param.empty() ? json(nullptr) : json(f.param)},
                     {"withheld", f.withheld},
                     {"message", f.message}});
  doc["flags"] = flags;
  {
    static const char* names[3] = {"x", "y", "psi"};
    json ms = json::object();
    for (int i = 0; i < 3; ++i)
      ms[names[i]] = !(r.modes & ident::mode_bit(i))        ? "not_fitted"
                     : (r.withheld_modes & ident::mode_bit(i)) ? "withheld"
                                                               : "fitted";
    doc["mode_status"] = ms;
  }
  if (!r.structures.empty()) {
    json st = json::array();
    for (const auto& s : r.structures)
      st.push_back({{"structure", ident::structure_name(s.structure)},
                    {"best", s.best},
                    {"bic", num(s.bic)},
                    {"vaf_tracking_percent", modes3(s.vaf_tracking)},
                    {"innovation_var", modes3(s.fit.innovation_var)},
                    {"whiteness", whiteness_to_json(s.fit, r.fitted_modes)},
                    {"pid", pid_to_json(s.fit.pid, r.fitted_modes)},
                    {"parameters", params_to_json(s.fit.params)},
                    {"converged", s.fit.converged}});
    doc["structures"] = st;
  }
  if (r.time) {
    const auto& t = *r.time;
    const json params = params_to_json(t.params);
    json corr = json::array();
    for (Eigen::Index a = 0; a < t.correlation.rows(); ++a) {
      json row = json::array();
      for (Eigen::Index b = 0; b < t.correlation.cols(); ++b) row.push_back(num(t.correlation(a, b)));
      corr.push_back(row);
    }
    doc["time_domain"] = {{"pid", pid_to_json(t.pid, r.fitted_modes)},
                          {"parameters", params},
                          {"correlation", corr},
                          {"equation_error_seed", pid_to_json(t.seed.pid, r.fitted_modes)},
                          {"equation_error_fit", modes3(t.seed.fit)},
                          {"cost", num(t.cost)},
                          {"prewhitened", t.prewhitened},
                          {"ar_order", {{"x", t.ar_order[0]}, {"y", t.ar_order[1]}, {"psi", t.ar_order[2]}}},
                          {"whitened_cost", num(t.whitened_cost)},
                          {"whiteness", whiteness_to_json(t, r.fitted_modes)},
                          {"bic", num(t.bic)},
                          {"info_rcond", num(t.info_rcond)},
                          {"converged", t.converged},
                          {"status", t.status},
                          {"evaluations", t.evaluations},
                          {"minima", minima_to_json(t.minima, t.chosen)},
                          {"warnings", t.warnings}};
  }
  auto freq = [&](const ident::FrequencyResult& f) {
    json j = {{"fit", f.fit == ident::SpectrumFit::kComplex ? "complex" : "magnitude"},
              {"pid", pid_to_json(f.pid, r.fitted_modes)},
              {"start", pid_to_json(f.start, r.fitted_modes)},
              {"parameters", params_to_json(f.params)},
              {"info_rcond", num(f.info_rcond)},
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
    json j = {{"label", m.label}, {"pid", pid_to_json(m.pid, r.fitted_modes)}, {"metrics", metrics_to_json(m.metrics)}};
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

nlohmann::json identification_headline(const nlohmann::json& doc) {
  json head = {{"model", nullptr}, {"K_P", nullptr}, {"K_I", nullptr}, {"K_D", nullptr}, {"mse_identified", nullptr}};
  // a forced run's crossover per mode (issue 14): what a batch sweep of the operator shows beside
  // its gains (null where the mode has no crossover); absent without a manual-control analysis,
  // so the headlines stored before it (migration 0007 wrote them) keep their shape
  if (doc.is_object() && doc.contains("manual_control") && doc["manual_control"].is_object() &&
      doc["manual_control"].contains("modes") && doc["manual_control"]["modes"].is_object()) {
    json wc = {{"x", nullptr}, {"y", nullptr}, {"psi", nullptr}}, pm = wc;
    for (const char* m : {"x", "y", "psi"}) {
      const json& modes = doc["manual_control"]["modes"];
      if (!modes.contains(m) || !modes[m].is_object() || !modes[m].contains("crossover")) continue;
      const json& c = modes[m]["crossover"];
      if (!c.is_object() || !c.value("found", false)) continue;
      wc[m] = c.value("omega_c", json(nullptr));
      pm[m] = c.value("phase_margin_deg", json(nullptr));
    }
    head["omega_c"] = wc;
    head["phase_margin_deg"] = pm;
  }
  if (!doc.is_object() || !doc.contains("models") || !doc["models"].is_array() || doc["models"].empty())
    return head;
  const json& m = doc["models"][0];
  if (!m.is_object()) return head;
  if (m.contains("label")) head["model"] = m["label"];
  if (m.contains("pid") && m["pid"].is_object())
    for (const char* g : {"K_P", "K_I", "K_D"})
      if (m["pid"].contains(g)) head[g] = m["pid"][g];
  if (m.contains("metrics") && m["metrics"].is_object() && m["metrics"].contains("mse_identified"))
    head["mse_identified"] = m["metrics"]["mse_identified"];
  return head;
}

}  // namespace rovlab::io

namespace rovlab::io {
namespace {

// a complex value as the Bode plot reads it: magnitude and phase [deg], plus its parts
json complex_point(std::complex<double> z, double phase_deg, double radius) {
  return {{"re", num(z.real())}, {"im", num(z.imag())}, {"magnitude", num(std::abs(z))},
          {"phase_deg", num(phase_deg)}, {"radius", num(radius)}};
}

// phases [deg] unwrapped along the sequence (each within 180 deg of the one before), the first
// in (-180, 180]: an operator's lead at the lowest frequency reads as a lead
std::vector<double> unwrapped_phases(const std::vector<std::complex<double>>& zs) {
  std::vector<double> out;
  out.reserve(zs.size());
  for (const auto& z : zs) {
    double p = std::arg(z) / kDeg;
    if (!out.empty()) {
      while (p - out.back() > 180.0) p -= 360.0;
      while (p - out.back() < -180.0) p += 360.0;
    }
    out.push_back(p);
  }
  return out;
}

const ident::FittedParam* param_named(const ident::FittedModel& m, const std::string& name) {
  for (const auto& p : m.params)
    if (p.name == name) return &p;
  return nullptr;
}

std::string param_unit(const std::string& name, int mode) {
  if (name == "K_p" || name == "K_P") return mode == 2 ? "deg/deg" : "deg/m";
  if (name == "K_I") return mode == 2 ? "deg/(deg s)" : "deg/(m s)";
  if (name == "K_D") return mode == 2 ? "deg s/deg" : "deg s/m";
  if (name == "omega_nm" || name == "omega_c") return "rad/s";
  if (name == "zeta_nm") return "1";
  return "s";
}

// the model's curve over [f_lo, f_hi], 48 log-spaced points: H_p (precision) or H_ol (crossover)
json model_curve(const ident::FittedModel& m, double f_lo, double f_hi) {
  if (!m.ok || !(f_lo > 0) || !(f_hi > f_lo)) return nullptr;
  auto value = [&](const char* name, double fallback) {
    const ident::FittedParam* p = param_named(m, name);
    return p ? p->value : fallback;
  };
  constexpr int kPoints = 48;
  std::vector<double> f(kPoints);
  std::vector<std::complex<double>> h(kPoints);
  for (int i = 0; i < kPoints; ++i) {
    f[i] = f_lo * std::pow(f_hi / f_lo, double(i) / (kPoints - 1));
    const double w = 2 * kPi * f[i];
    if (m.model == "crossover") {
      h[i] = ident::crossover_model(value("omega_c", 0), value("tau_e", 0), w);
    } else if (m.model == "pid") {
      // the PID back from pid_against_frf's parameters (mode 0 holds this mode's gains; tau is
      // T_d + T_dh whole), through core's own describing function
      ident::PidParams pid;
      pid.K_P(0) = value("K_P", 0), pid.K_I(0) = value("K_I", 0), pid.K_D(0) = value("K_D", 0);
      pid.T_dh = value("tau", 0);
      if (param_named(m, "T_n")) pid.lag = 1, pid.T_n = value("T_n", 0);
      if (param_named(m, "omega_nm")) pid.lag = 2, pid.omega_nm = value("omega_nm", 0), pid.zeta_nm = value("zeta_nm", 0);
      h[i] = ident::pid_describing_function(pid, 0, 0.0, w);
    } else
      h[i] = ident::precision_model(value("K_p", 0), value("T_L", 0), value("T_I", 0), value("tau", 0),
                                    value("omega_nm", 0), value("zeta_nm", 0), w);
  }
  const std::vector<double> ph = unwrapped_phases(h);
  json mag = json::array(), phase = json::array();
  for (int i = 0; i < kPoints; ++i) mag.push_back(num(std::abs(h[i]))), phase.push_back(num(ph[i]));
  return {{"of", m.model == "crossover" ? "H_ol" : "H_p"}, {"f_hz", f}, {"magnitude", mag}, {"phase_deg", phase}};
}

}  // namespace

json manual_control_to_json(const ident::ManualControlResult& r, double confidence) {
  static const char* names[3] = {"x", "y", "psi"};
  json forcing = {{"measurement_time", num(r.forcing.measurement_time)},
                  {"base_hz", num(r.forcing.measurement_time > 0 ? 1.0 / r.forcing.measurement_time : 0.0)},
                  {"start", num(r.forcing.start)},
                  {"periods", r.forcing.periods},
                  {"target", json::object()},
                  {"disturbance", json::object()}};
  for (int i = 0; i < 3; ++i) {
    forcing["target"][names[i]] = r.forcing.target_k[i];
    forcing["disturbance"][names[i]] = r.forcing.disturbance_k[i];
  }
  json modes = json::object();
  for (const auto& m : r.modes) {
    const bool rot = m.mode == 2;
    std::vector<std::complex<double>> hp, hol;
    for (const auto& p : m.points) {
      hp.push_back(p.H_p);
      if (p.has_open_loop) hol.push_back(p.H_ol);
    }
    // the phases' branches: a point's wrapped phase alone cannot say how many turns of delay lie
    // behind it (0.7 s of delay turns the phase by 160 deg between the top two bins), so H_p's
    // is taken nearest to the fitted precision model's continuous phase where there is one (else
    // unwrapped along frequency), and H_ol's is H_p's plus the controlled element's,
    // arg(H_ol / H_p) read in (-270, 90] (an integrator with a lag: about -90 to -135 deg)
    std::vector<double> hp_phase = unwrapped_phases(hp), hol_phase;
    if (const ident::FittedModel* pm = ident::find_model(m, "precision", "frequency"); pm && pm->ok) {
      auto value = [&](const char* name) {
        const ident::FittedParam* q = param_named(*pm, name);
        return q ? q->value : 0.0;
      };
      for (std::size_t i = 0; i < m.points.size(); ++i) {
        const double w = m.points[i].omega, wn = value("omega_nm"), z = value("zeta_nm");
        double guide = std::atan(w * value("T_L")) - std::atan(w * value("T_I")) - w * value("tau");
        if (wn > 0) guide += std::atan2(-2 * z * wn * w, wn * wn - w * w);
        double ph = std::arg(m.points[i].H_p) / kDeg;
        ph += 360.0 * std::round((guide / kDeg - ph) / 360.0);
        hp_phase[i] = ph;
      }
    }
    for (std::size_t i = 0; i < m.points.size(); ++i) {
      if (!m.points[i].has_open_loop) continue;
      double c = std::arg(m.points[i].H_ol / m.points[i].H_p) / kDeg;
      if (c > 90.0) c -= 360.0;
      hol_phase.push_back(hp_phase[i] + c);
    }
    json points = json::array();
    double f_lo = 0, f_hi = 0;
    for (std::size_t i = 0, j = 0; i < m.points.size(); ++i) {
      const auto& p = m.points[i];
      if (f_lo == 0 || p.f_hz < f_lo) f_lo = p.f_hz;
      f_hi = std::max(f_hi, p.f_hz);
      points.push_back({{"k", p.k}, {"f_hz", num(p.f_hz)}, {"omega", num(p.omega)},
                        {"channel", p.target ? "target" : "disturbance"},
                        {"H_p", complex_point(p.H_p, hp_phase[i], p.H_p_radius)},
                        {"coherence", num(p.coherence)},
                        {"H_ol", p.has_open_loop ? complex_point(p.H_ol, hol_phase[j++], p.H_ol_radius) : json(nullptr)}});
    }
    json remnant = json::array();
    for (const auto& q : m.remnant) remnant.push_back({{"f_hz", num(q.f_hz)}, {"power", num(q.power)}});
    json models = json::array();
    for (const auto& fm : m.models) {
      json params = json::object();
      for (const auto& q : fm.params)
        params[q.name] = {{"value", num(q.value)}, {"se", num(q.se)}, {"ci", {num(q.lo), num(q.hi)}},
                          {"at_bound", q.at_bound}, {"unit", param_unit(q.name, m.mode)}};
      models.push_back({{"model", fm.model}, {"domain", fm.domain}, {"ok", fm.ok}, {"message", fm.message},
                        {"params", params}, {"vaf_percent", num(fm.vaf)}, {"cost", num(fm.cost)},
                        {"bic", num(fm.bic)}, {"curve", model_curve(fm, f_lo, f_hi * 1.5)}});
    }
    modes[names[m.mode]] = {
        {"points", points},
        {"remnant", remnant},
        {"linear_share", num(m.linear_share)},
        {"crossover", m.crossover_found ? json{{"found", true}, {"omega_c", num(m.omega_c)}, {"omega_c_se", num(m.omega_c_se)},
                                               {"phase_margin_deg", num(m.phase_margin)},
                                               {"phase_margin_se", num(m.phase_margin_se)}}
                                        : json{{"found", false}}},
        {"models", models},
        {"warnings", m.warnings},
        {"units", {{"H_p", rot ? "deg/deg" : "deg/m"}, {"H_ol", "1"}, {"remnant", "deg^2"}, {"omega", "rad/s"}}}};
  }
  return {{"forcing", forcing}, {"confidence", confidence}, {"modes", modes}, {"warnings", r.warnings},
          {"elapsed_s", num(r.elapsed_s)},
          {"method", "Fourier coefficients of the error and the deflection averaged over the measured periods "
                     "(van Paassen & Mulder); crossover model (McRuer & Jex 1967) fitted to H_ol, precision "
                     "model to H_p and, in the time domain, to the deflection"}};
}

}  // namespace rovlab::io

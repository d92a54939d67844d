// An experiment's export (rovlab/app/export.hpp): the CSV files, their data dictionary, the zip.
// Each file's columns are declared once here with their type, unit and description; the
// dictionary is written from the same declarations, so it covers every column by construction.
#include "rovlab/app/export.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <set>

#include "rovlab/app/runs.hpp"
#include "rovlab/app/trials.hpp"
#include "rovlab/app/zip.hpp"
#include "rovlab/io/json_parse.hpp"
#include "rovlab/io/run_io.hpp"

namespace rovlab::app {

using nlohmann::json;

namespace {

struct Column {
  std::string name, type, unit, description;
};

// one file: its columns (for the header and the dictionary) and its rows as they are written
struct File {
  std::string name;
  std::vector<Column> columns;
};

// ---- CSV ---------------------------------------------------------------------------------------

// a field: numbers in their shortest form that reads back exactly, booleans true/false, text
// quoted when it needs it (RFC 4180), null empty; objects and arrays as their JSON text
std::string csv_field(const json& v) {
  if (v.is_null()) return "";
  if (v.is_boolean()) return v.get<bool>() ? "true" : "false";
  if (v.is_number()) {
    if (v.is_number_float() && !std::isfinite(v.get<double>())) return "";
    return v.dump();
  }
  const std::string s = v.is_string() ? v.get<std::string>() : v.dump();
  if (s.find_first_of(",\"\n\r") == std::string::npos) return s;
  std::string out = "\"";
  for (char c : s) out += c == '"' ? std::string("\"\"") : std::string(1, c);
  return out + "\"";
}

std::string csv_line(const std::vector<json>& fields) {
  std::string out;
  for (std::size_t i = 0; i < fields.size(); ++i) {
    if (i) out += ',';
    out += csv_field(fields[i]);
  }
  out += '\n';
  return out;
}

std::string header(const File& f) {
  std::vector<json> names;
  for (const auto& c : f.columns) names.emplace_back(c.name);
  return csv_line(names);
}

template <class T>
json opt(const std::optional<T>& v) {
  return v ? json(*v) : json(nullptr);
}

// a scalar of a JSON document as a CSV value: strings, numbers and booleans as they are, the rest
// as JSON text
json scalar(const json& v) {
  if (v.is_object() || v.is_array()) return v.dump();
  return v;
}

json parsed(const std::string& text) {
  json j = io::parse_json_or_discarded(text);
  return j.is_discarded() ? json(nullptr) : j;
}

// ---- the columns -------------------------------------------------------------------------------

const char* kMs = "ms since 1970-01-01 UTC";

File participants_file(const std::vector<std::string>& params) {
  File f{"participants.csv",
         {{"participant", "string", "", "the participant's code in this experiment (the experimenter's, or S0001... for a public enrolment)"},
          {"source", "string", "", "personal (added by the experimenter, a personal link) or public (enrolled by the public link)"},
          {"external_id", "string", "", "the recruitment platform's id of the participant (the id_param's value; empty for personal)"},
          {"state", "string", "", "enrolled | screened_out | consented | in_progress | completed at the time of the export"},
          {"created_at", "number", kMs, "when the participant joined"},
          {"order", "string", "", "the protocol trial indices in the participant's order, as a JSON array (practice first); [] = protocol order"},
          {"order_seed", "integer", "", "the seed of the participant's random trial order (order random; else empty)"},
          {"latin_row", "integer", "", "the row of the balanced Latin square the order is (order latin_square; else empty)"}}};
  for (const auto& p : params)
    f.columns.push_back({"param_" + p, "string", "",
                         "the URL parameter " + p + " the participant arrived with (public enrolment; empty if absent)"});
  return f;
}

File trials_file() {
  return {"trials.csv",
          {{"participant", "string", "", "the participant's code"},
           {"trial_index", "integer", "", "the trial's 0-based index in the experiment's protocol"},
           {"position", "integer", "", "the trial's 0-based place in this participant's order"},
           {"label", "string", "", "the experimenter's name for the trial"},
           {"practice", "boolean", "", "a practice trial (not identified, not in the report)"},
           {"camera", "string", "", "inboard | external: the view the participant had"},
           {"scenario_name", "string", "", "the scenario the trial runs"},
           {"duration", "number", "s", "the trial's length in simulated time"},
           {"status", "string", "", "pending | running | completed | invalid | aborted | interrupted | failed (of run_id)"},
           {"run_id", "string", "", "the run the status is of (the completed one if any, else the latest); empty if none"},
           {"valid", "boolean", "", "the completed run meets the study's validity criteria (empty: not judged or no criteria)"},
           {"invalid_reason", "string", "", "too_short | inactive when valid is false"}}};
}

File runs_file() {
  return {"runs.csv",
          {{"run_id", "string", "", "the run's id (also in samples.csv, inputs.csv, identification.csv)"},
           {"participant", "string", "", "the participant's code"},
           {"trial_index", "integer", "", "the protocol trial the run is of"},
           {"status", "string", "", "completed | aborted | interrupted | failed (running: still live)"},
           {"operator", "string", "", "human (a person at the joystick) or model"},
           {"scenario_name", "string", "", "the scenario that ran"},
           {"camera", "string", "", "inboard | external"},
           {"created_at", "number", kMs, "when the run started"},
           {"ended_at", "number", kMs, "when it ended (empty while running)"},
           {"duration", "number", "s", "simulated time recorded"},
           {"marks_reached", "integer", "", "marks of the path reached"},
           {"marks_total", "integer", "", "marks of the path"},
           {"mse_x", "number", "m^2", "mean squared error of x against the intended path over the run"},
           {"mse_y", "number", "m^2", "mean squared error of y against the intended path over the run"},
           {"mse_psi", "number", "deg^2", "mean squared error of the heading against the intended path over the run"},
           {"saturation_fraction", "number", "1", "share of the run with at least one thruster at its limit"},
           {"effective_delay_ms_mean", "number", "ms", "mean measured delay from simulation to display (live.effective_delay_ms.mean)"},
           {"frames_dropped", "integer", "", "frames the participant's connection dropped"},
           {"error", "string", "", "why a failed run failed"},
           {"sim_seconds", "number", "s", "simulated time the validity criteria judged"},
           {"input_activity", "number", "1", "share of input ticks with |any stick axis| > 0.02"},
           {"valid", "boolean", "", "the run meets the study's validity criteria (empty: not judged)"},
           {"invalid_reason", "string", "", "too_short | inactive when valid is false"}}};
}

// unit and meaning of a sample column (io/run_io.cpp's columns)
Column sample_column(const std::string& n) {
  static const std::map<std::string, std::pair<std::string, std::string>> known = [] {
    std::map<std::string, std::pair<std::string, std::string>> m;
    m["t"] = {"s", "simulated time of the control tick"};
    const char* pose[6] = {"x", "y", "z", "phi_deg", "theta_deg", "psi_deg"};
    const char* pose_what[6] = {"north position (NED)", "east position (NED)", "depth (NED, down)", "roll",
                                "pitch", "yaw (heading)"};
    const char* vel[6] = {"u", "v", "w", "p_dps", "q_dps", "r_dps"};
    const char* vel_what[6] = {"surge velocity (body)", "sway velocity (body)", "heave velocity (body)", "roll rate",
                               "pitch rate", "yaw rate"};
    for (int i = 0; i < 6; ++i) {
      const std::string u = i < 3 ? "m" : "deg", uv = i < 3 ? "m/s" : "deg/s";
      m[pose[i]] = {u, std::string("vehicle ") + pose_what[i]};
      m[vel[i]] = {uv, std::string("vehicle ") + vel_what[i]};
      std::string pr = pose[i], vr = vel[i];
      pr = i < 3 ? pr + "_r" : pr.substr(0, pr.size() - 4) + "_r_deg";
      vr = i < 3 ? vr + "_r" : vr.substr(0, vr.size() - 4) + "_r_dps";
      m[pr] = {u, std::string("the inner controller's reference: ") + pose_what[i]};
      m[vr] = {uv, std::string("the inner controller's reference: ") + vel_what[i]};
    }
    m["x_hr"] = {"m", "the intended path point the operator tracks (eta_h,r): north"};
    m["y_hr"] = {"m", "the intended path point the operator tracks (eta_h,r): east"};
    m["psi_hr_deg"] = {"deg", "the intended path point the operator tracks (eta_h,r): heading"};
    m["delta_x_deg"] = {"deg", "joystick deflection, surge axis"};
    m["delta_y_deg"] = {"deg", "joystick deflection, sway axis"};
    m["delta_psi_deg"] = {"deg", "joystick deflection, yaw axis"};
    m["cmd_x"] = {"m/s", "commanded surge rate"};
    m["cmd_y"] = {"m/s", "commanded sway rate"};
    m["cmd_psi_dps"] = {"deg/s", "commanded yaw rate"};
    const char* dof[6] = {"X", "Y", "Z", "K", "M", "N"};
    for (int i = 0; i < 6; ++i) {
      const std::string u = i < 3 ? "N" : "N m";
      m[std::string("tau_") + dof[i]] = {u, std::string("generalised force asked by the controller, ") + dof[i]};
      m[std::string("taua_") + dof[i]] = {u, std::string("generalised force applied after allocation and saturation, ") + dof[i]};
      m[std::string("tauc_") + dof[i]] = {u, std::string("disturbance force (cable tug, forcing), ") + dof[i]};
    }
    m["saturated"] = {"", "bit mask of the thrusters at their limit in this tick (bit i: thruster i+1)"};
    m["vc_n"] = {"m/s", "sea current, north"};
    m["vc_e"] = {"m/s", "sea current, east"};
    m["vc_d"] = {"m/s", "sea current, down"};
    m["marks_reached"] = {"", "marks reached so far"};
    return m;
  }();
  if (n.size() > 1 && n[0] == 'f' && std::isdigit(static_cast<unsigned char>(n[1])))
    return {n, "number", "N", "force of thruster " + n.substr(1) + " (empty for a vehicle with fewer thrusters)"};
  const auto it = known.find(n);
  if (it == known.end()) return {n, "number", "", "sample column " + n};
  const bool integer = n == "saturated" || n == "marks_reached";
  return {n, integer ? "integer" : "number", it->second.first, it->second.second};
}

File samples_file(int thrusters) {
  File f{"samples.csv", {{"run_id", "string", "", "the run (runs.csv); one row per control tick, as GET /api/runs/{id}/samples.csv"}}};
  for (const auto& c : io::csv_columns()) {
    if (c.size() > 1 && c[0] == 'f' && std::isdigit(static_cast<unsigned char>(c[1]))) continue;
    f.columns.push_back(sample_column(c));
  }
  for (int i = 1; i <= thrusters; ++i) f.columns.push_back(sample_column("f" + std::to_string(i)));
  return f;
}

File inputs_file() {
  return {"inputs.csv",
          {{"run_id", "string", "", "the run (runs.csv); one row per joystick input received"},
           {"seq", "integer", "", "the client's sequence number of the input"},
           {"t_client", "number", kMs, "the participant's clock when the input was sent"},
           {"t_server", "number", kMs, "the server's clock when it arrived"},
           {"t_sim", "number", "s", "simulated time at its arrival"},
           {"tick", "integer", "", "the control tick that applied it (empty: superseded before a tick, or after the last)"},
           {"surge", "number", "1", "stick axis in [-1, 1], forward positive"},
           {"sway", "number", "1", "stick axis in [-1, 1], right positive"},
           {"yaw", "number", "1", "stick axis in [-1, 1], clockwise positive"}}};
}

File identification_file() {
  return {"identification.csv",
          {{"run_id", "string", "", "the run identified (runs.csv)"},
           {"job_id", "integer", "", "the identification job (newest per run and domain is what the report uses)"},
           {"domain", "string", "", "time | frequency | both: the job's method"},
           {"model", "string", "", "the model the value is of (time, frequency_complex, ...; manual_control for crossover values)"},
           {"mode", "string", "", "x | y | psi (empty for a value of no one mode)"},
           {"parameter", "string", "", "K_P | K_I | K_D | T_dh | T_hat | mse_identified | mse_non_identified | mse_run | vaf_percent | omega_c | phase_margin_deg"},
           {"value", "number", "", "K_P deg/m (x, y), deg/deg (psi); K_I deg/(m s), deg/(deg s); K_D deg s/m, deg s/deg; T_dh, T_hat s; mse m^2 (x, y), deg^2 (psi); vaf %; omega_c rad/s; phase_margin_deg deg"},
           {"ci95_lo", "number", "", "lower end of the fit's own 95% interval (time-domain gains; else empty), unit of value"},
           {"ci95_hi", "number", "", "upper end of that interval"}}};
}

File questionnaires_file() {
  return {"questionnaires.csv",
          {{"participant", "string", "", "the participant's code"},
           {"questionnaire", "string", "", "the questionnaire's id in the study (demographics, tlx, ...)"},
           {"trial_index", "integer", "", "the protocol trial it followed (empty for before_trials / after_trials)"},
           {"item", "string", "", "the item's id (NASA-TLX: mental, physical, temporal, performance, effort, frustration, weights; plus the scores raw_tlx, weighted_tlx)"},
           {"value", "string", "", "the answer: likert 1..points, slider number, choice string, text, pairs as a JSON array; scores 0..100"},
           {"at", "number", kMs, "when the questionnaire was answered"}}};
}

File consent_file() {
  return {"consent.csv",
          {{"participant", "string", "", "the participant's code"},
           {"at", "number", kMs, "when the participant consented"},
           {"version", "string", "", "the consent text's version (the experiment's consent_version)"},
           {"text_sha256", "string", "", "hex SHA-256 of the consent text (UTF-8) they saw"}}};
}

File prechecks_file() {
  return {"prechecks.csv",
          {{"participant", "string", "", "the participant's code; one row per check"},
           {"passed", "boolean", "", "the server's verdict over all checks"},
           {"check", "string", "", "webgl | fps | screen | input | rtt_ms"},
           {"ok", "boolean", "", "this check passed"},
           {"value", "string", "", "what was measured: webgl bool, fps frames/s, screen {w,h} px as JSON, input devices as JSON, rtt_ms ms"},
           {"user_agent", "string", "", "the browser's user agent"}}};
}

File comprehension_file() {
  return {"comprehension.csv",
          {{"participant", "string", "", "the participant's code; one row per attempt"},
           {"answer", "integer", "", "the 0-based choice answered"},
           {"correct", "boolean", "", "it was the right one"},
           {"at", "number", kMs, "when"}}};
}

File dictionary_file() {
  return {"data_dictionary.csv",
          {{"file", "string", "", "the file of the export"},
           {"column", "string", "", "a column of it"},
           {"type", "string", "", "string | integer | number | boolean (true/false); empty cells are missing values"},
           {"unit", "string", "", "the unit of the column's values (empty: none)"},
           {"description", "string", "", "what the column holds"}}};
}

std::string safe_name(const std::string& s) {
  std::string out;
  for (char c : s) {
    const bool ok = std::isalnum(static_cast<unsigned char>(c)) || c == '.' || c == '_' || c == '-';
    out += ok ? c : '_';
    if (out.size() >= 80) break;
  }
  return out.empty() ? "experiment" : out;
}

int thrusters_of(const std::string& scenario_json) {
  const json s = parsed(scenario_json);
  if (s.is_object() && s.contains("vehicle") && s["vehicle"].is_object() && s["vehicle"].contains("thrusters") &&
      s["vehicle"]["thrusters"].is_array())
    return int(s["vehicle"]["thrusters"].size());
  return 8;
}

// a time-domain fit's own 95% interval of a named parameter (K_P_x), if it has one
std::pair<json, json> ci_of(const json& result, const std::string& name) {
  if (!result.contains("time_domain") || !result["time_domain"].is_object()) return {nullptr, nullptr};
  const json& params = result["time_domain"].value("parameters", json::array());
  if (!params.is_array()) return {nullptr, nullptr};
  for (const auto& p : params)
    if (p.is_object() && p.value("name", "") == name && p.contains("ci95") && p["ci95"].is_array() &&
        p["ci95"].size() == 2)
      return {p["ci95"][0], p["ci95"][1]};
  return {nullptr, nullptr};
}

void identification_rows(std::string& out, const storage::ExportJob& j) {
  const json result = j.result_json ? parsed(*j.result_json) : json(nullptr);
  if (!result.is_object()) return;
  const json opts = parsed(j.options_json);
  const std::string domain = opts.is_object() ? opts.value("method", "both") : "both";
  const char* modes[3] = {"x", "y", "psi"};
  auto row = [&](const std::string& model, const std::string& mode, const std::string& parameter, const json& value,
                 const json& lo, const json& hi) {
    if (!value.is_number()) return;
    out += csv_line({j.run_id, j.id, domain, model, mode, parameter, value, lo, hi});
  };
  for (const auto& m : result.value("models", json::array())) {
    if (!m.is_object()) continue;
    const std::string label = m.value("label", "");
    const json pid = m.value("pid", json::object());
    for (const char* g : {"K_P", "K_I", "K_D"}) {
      if (!pid.contains(g) || !pid[g].is_object()) continue;
      for (const char* mode : modes) {
        const auto ci = label == "time" ? ci_of(result, std::string(g) + "_" + mode) : std::pair<json, json>{};
        row(label, mode, g, pid[g].value(mode, json(nullptr)), ci.first, ci.second);
      }
    }
    for (const char* d : {"T_dh", "T_hat"})
      if (pid.contains(d)) row(label, "", d, pid[d], nullptr, nullptr);
    const json metrics = m.value("metrics", json::object());
    for (const char* k : {"mse_identified", "mse_non_identified", "mse_run", "vaf_percent"}) {
      if (!metrics.contains(k) || !metrics[k].is_object()) continue;
      for (const char* mode : modes) row(label, mode, k, metrics[k].value(mode, json(nullptr)), nullptr, nullptr);
    }
  }
  if (result.contains("manual_control") && result["manual_control"].is_object()) {
    const json mc = result["manual_control"].value("modes", json::object());
    for (const char* mode : modes) {
      if (!mc.contains(mode) || !mc[mode].is_object() || !mc[mode].contains("crossover")) continue;
      const json& c = mc[mode]["crossover"];
      if (!c.is_object() || !c.value("found", false)) continue;
      row("manual_control", mode, "omega_c", c.value("omega_c", json(nullptr)), nullptr, nullptr);
      row("manual_control", mode, "phase_margin_deg", c.value("phase_margin_deg", json(nullptr)), nullptr, nullptr);
    }
  }
}

}  // namespace

const std::vector<std::string>& export_files() {
  static const std::vector<std::string> files = {"participants.csv", "trials.csv",         "runs.csv",
                                                 "samples.csv",      "inputs.csv",         "identification.csv",
                                                 "questionnaires.csv", "consent.csv",     "prechecks.csv",
                                                 "comprehension.csv", "data_dictionary.csv"};
  return files;
}

std::optional<ExportArchive> export_experiment(storage::ExportReader& reader, const std::string& experiment_id,
                                               double now_ms) {
  const auto experiment = reader.open(experiment_id);
  if (!experiment) return std::nullopt;
  const auto people = reader.participants();
  const auto runs = reader.runs();
  std::vector<File> files;
  ZipWriter zip(std::int64_t(now_ms / 1000.0));
  auto put = [&](const File& f, const std::string& body) {
    zip.begin(f.name);
    zip.write(header(f));
    zip.write(body);
    zip.end();
    files.push_back(f);
  };

  // participants, with their URL parameters as columns (the union of the names, sorted)
  std::set<std::string> param_names;
  std::map<std::string, json> params_of;  // code -> {name: value}
  for (const auto& p : people) {
    const json params = parsed(p.params_json);
    params_of[p.code] = params.is_object() ? params : json::object();
    for (const auto& [k, v] : params_of[p.code].items()) param_names.insert(k);
  }
  {
    const std::vector<std::string> names(param_names.begin(), param_names.end());
    std::string body;
    for (const auto& p : people) {
      std::vector<json> row = {p.code,       p.source, opt(p.external_id), p.state, p.created_at, p.order_json,
                               opt(p.order_seed), opt(p.latin_row)};
      const json& params = params_of[p.code];
      for (const auto& n : names) row.push_back(params.contains(n) ? scalar(params[n]) : json(nullptr));
      body += csv_line(row);
    }
    put(participants_file(names), body);
  }

  // trials: participant x protocol trial
  {
    const json trials = parsed(experiment->trials_json);
    const std::size_t n_trials = trials.is_array() ? trials.size() : 0;
    std::map<std::string, const storage::ExportRun*> by_id;
    for (const auto& r : runs) by_id[r.header.id] = &r;
    std::string body;
    for (const auto& p : people) {
      std::vector<storage::TrialRun> mine;
      for (const auto& r : runs)
        if (r.header.participant == p.code && r.header.trial_index) {
          // a completed run judged invalid does not settle its trial (it stays next, to be
          // repeated): its status is invalid, as the participant's page shows it
          const bool invalid = r.header.status == "completed" && r.valid && *r.valid == 0;
          mine.push_back({p.code, *r.header.trial_index, r.header.id, invalid ? "invalid" : r.header.status,
                          r.header.camera, r.header.created_at});
        }
      const auto states = trial_states(n_trials, mine);
      const json order = parsed(p.order_json);
      for (std::size_t i = 0; i < n_trials; ++i) {
        const json& t = trials[i];
        json position = json(i);
        if (order.is_array() && !order.empty()) {
          position = nullptr;
          for (std::size_t k = 0; k < order.size(); ++k)
            if (order[k].is_number_integer() && order[k].get<std::int64_t>() == std::int64_t(i)) position = k;
        }
        const auto& s = states[i];
        std::string status = s.status;
        json valid = nullptr, reason = nullptr;
        if (s.run_id) {
          const auto* r = by_id.at(*s.run_id);
          if (r->valid) {
            valid = *r->valid != 0;
            reason = opt(r->invalid_reason);
          }
        }
        body += csv_line({p.code, i, position, t.value("label", ""), t.value("practice", false),
                          t.value("camera", ""), t.value("scenario_name", ""), t.value("duration", json(nullptr)),
                          status, opt(s.run_id), valid, reason});
      }
    }
    put(trials_file(), body);
  }

  // runs
  int thrusters = 0;
  {
    std::string body;
    for (const auto& r : runs) {
      const auto& h = r.header;
      thrusters = std::max(thrusters, thrusters_of(r.scenario_json));
      const json summary = h.summary_json ? parsed(*h.summary_json) : json(nullptr);
      const json live = h.live_json ? parsed(*h.live_json) : json(nullptr);
      auto from = [](const json& doc, std::initializer_list<const char*> path) -> json {
        const json* at = &doc;
        for (const char* k : path) {
          if (!at->is_object() || !at->contains(k)) return nullptr;
          at = &(*at)[k];
        }
        return *at;
      };
      body += csv_line({h.id, opt(h.participant), opt(h.trial_index), h.status, h.operator_kind, h.scenario_name,
                        h.camera, h.created_at, opt(h.ended_at), h.duration, from(summary, {"marks_reached"}),
                        from(summary, {"marks_total"}), from(summary, {"mse", "x_m2"}), from(summary, {"mse", "y_m2"}),
                        from(summary, {"mse", "psi_deg2"}), from(summary, {"saturation_fraction"}),
                        from(live, {"effective_delay_ms", "mean"}), from(live, {"frames_dropped"}), opt(h.error),
                        opt(r.sim_seconds), opt(r.input_activity), r.valid ? json(*r.valid != 0) : json(nullptr),
                        opt(r.invalid_reason)});
    }
    put(runs_file(), body);
  }

  // samples, one run at a time (never the whole file uncompressed); a vehicle with fewer
  // thrusters than the most of any run gets empty cells for the rest
  {
    if (runs.empty()) thrusters = 8;  // no run yet: the default vehicle's (BlueROV2 Heavy) columns
    const File f = samples_file(thrusters);
    zip.begin(f.name);
    zip.write(header(f));
    for (const auto& r : runs) {
      io::RunData d;
      d.scenario = parsed(r.scenario_json);
      d.operator_kind = r.header.operator_kind;
      d.samples = reader.samples(r.header.id);
      const int own = thrusters_of(r.scenario_json);
      const std::string csv = io::run_to_csv(d);
      const std::string prefix = csv_field(r.header.id) + ",";
      const std::string pad(std::size_t(std::max(0, thrusters - own)), ',');
      std::string chunk;
      std::size_t at = csv.find('\n');  // past the header
      while (at != std::string::npos && at + 1 < csv.size()) {
        const std::size_t next = csv.find('\n', at + 1);
        chunk += prefix;
        chunk.append(csv, at + 1, next - at - 1);
        chunk += pad;
        chunk += '\n';
        at = next;
      }
      zip.write(chunk);
    }
    zip.end();
    files.push_back(f);
  }

  // inputs
  {
    const File f = inputs_file();
    zip.begin(f.name);
    zip.write(header(f));
    for (const auto& r : runs) {
      std::string chunk;
      for (const auto& in : reader.inputs(r.header.id))
        chunk += csv_line({r.header.id, in.seq, in.t_client, in.t_server, in.t_sim, opt(in.tick), in.axes[0],
                           in.axes[1], in.axes[2]});
      zip.write(chunk);
    }
    zip.end();
    files.push_back(f);
  }

  // identification results, long: one value a row
  {
    std::string body;
    for (const auto& j : reader.jobs())
      if (j.kind == "identify" && j.status == "done") identification_rows(body, j);
    put(identification_file(), body);
  }

  // questionnaire answers, long: one item a row, the scores as items of their own
  {
    std::string body;
    for (const auto& a : reader.answers()) {
      const json answers = parsed(a.answers_json);
      if (answers.is_object())
        for (const auto& [item, value] : answers.items())
          body += csv_line({a.participant, a.questionnaire, opt(a.trial_index), item, scalar(value), a.at});
      const json scores = parsed(a.scores_json);
      if (scores.is_object())
        for (const auto& [item, value] : scores.items())
          if (!value.is_null())
            body += csv_line({a.participant, a.questionnaire, opt(a.trial_index), item, scalar(value), a.at});
    }
    put(questionnaires_file(), body);
  }

  {
    std::string body;
    for (const auto& c : reader.consent()) body += csv_line({c.participant, c.at, c.version, c.text_sha256});
    put(consent_file(), body);
  }

  // pre-checks, long: one check a row
  {
    std::string body;
    for (const auto& p : people) {
      if (!p.prechecks_json) continue;
      const json pc = parsed(*p.prechecks_json);
      if (!pc.is_object()) continue;
      const json passed = pc.contains("passed") ? pc["passed"] : json(nullptr);
      const json ua = pc.contains("user_agent") ? pc["user_agent"] : json(nullptr);
      const json checks = pc.value("checks", json::object());
      if (!checks.is_object() || checks.empty()) {
        body += csv_line({p.code, passed, nullptr, nullptr, nullptr, ua});
        continue;
      }
      for (const auto& [name, check] : checks.items()) {
        const json ok = check.is_object() && check.contains("ok") ? check["ok"] : json(nullptr);
        const json value = check.is_object() && check.contains("value") ? scalar(check["value"]) : json(nullptr);
        body += csv_line({p.code, passed, name, ok, value, ua});
      }
    }
    put(prechecks_file(), body);
  }

  {
    std::string body;
    for (const auto& c : reader.comprehension()) body += csv_line({c.participant, c.answer, c.correct != 0, c.at});
    put(comprehension_file(), body);
  }

  // the dictionary: every column of every file, itself included
  {
    const File d = dictionary_file();
    files.push_back(d);
    std::string body;
    for (const auto& f : files)
      for (const auto& c : f.columns) body += csv_line({f.name, c.name, c.type, c.unit, c.description});
    zip.begin(d.name);
    zip.write(header(d));
    zip.write(body);
    zip.end();
  }

  return ExportArchive{safe_name(experiment->name) + "-" + safe_name(experiment->id) + ".zip", zip.finish()};
}

}  // namespace rovlab::app

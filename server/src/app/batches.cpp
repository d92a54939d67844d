// Batches: the sweep's expansion and checks, a batch's status, its summary table, and the
// service over the job queue (rovlab/app/batches.hpp). An error from the scenario parser is
// mapped from its pointer in the scenario document to the place in the batch body it came from
// (a sweep value, or the scenario itself).
#include "rovlab/app/batches.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <sstream>

#include "rovlab/app/job_options.hpp"
#include "rovlab/io/documents.hpp"
#include "rovlab/io/json_parse.hpp"
#include "rovlab/jobs/jobs.hpp"

namespace rovlab::app {

using nlohmann::json;

namespace {

ServiceError bad(const std::string& field, const std::string& message) {
  return invalid("invalid_batch", field + ": " + message, field);
}

// ---- the sweep's parameters ------------------------------------------------------------------

enum class Value { kNumber, kGain, kCamera, kSeed };  // kGain: a number (all modes) or [x, y, psi]

struct ParamSpec {
  const char* name;
  const char* pointer;  // where it goes in the scenario document
  Value type;
  int mode = -1;        // a per-mode gain: its index in the gain's [x, y, psi]
};

const ParamSpec kParams[] = {
    {"K_P", "/operator/K_P", Value::kGain},         {"K_I", "/operator/K_I", Value::kGain},
    {"K_D", "/operator/K_D", Value::kGain},         {"K_P_x", "/operator/K_P", Value::kNumber, 0},
    {"K_P_y", "/operator/K_P", Value::kNumber, 1},  {"K_P_psi", "/operator/K_P", Value::kNumber, 2},
    {"K_I_x", "/operator/K_I", Value::kNumber, 0},  {"K_I_y", "/operator/K_I", Value::kNumber, 1},
    {"K_I_psi", "/operator/K_I", Value::kNumber, 2}, {"K_D_x", "/operator/K_D", Value::kNumber, 0},
    {"K_D_y", "/operator/K_D", Value::kNumber, 1},  {"K_D_psi", "/operator/K_D", Value::kNumber, 2},
    {"T_dh", "/operator/T_dh", Value::kNumber},     {"T_hat_d", "/operator/T_hat_d", Value::kNumber},
    {"T_hat_dh", "/operator/T_hat_dh", Value::kNumber}, {"feedforward_gain", "/operator/feedforward_gain", Value::kNumber},
    {"remnant_std", "/operator/remnant_std", Value::kNumber}, {"video_delay", "/video_delay", Value::kNumber},
    {"duration", "/duration", Value::kNumber},      {"camera", "/camera", Value::kCamera},
    {"seed", "/disturbances/seed", Value::kSeed},
};

std::string param_names() {
  std::string s;
  for (const auto& p : kParams) s += (s.empty() ? "" : ", ") + std::string(p.name);
  return s;
}

struct Param {
  const ParamSpec* spec;
  std::string field;         // /sweep/<name>
  bool range = false;        // given as {from, to, steps}: errors point at the range
  std::vector<json> values;
};

// one value of a parameter, checked for its type (the scenario parser checks its range)
json check_value(const ParamSpec& p, const json& v, const std::string& field) {
  switch (p.type) {
    case Value::kNumber:
      if (!v.is_number()) throw bad(field, std::string(p.name) + " values are numbers");
      return v;
    case Value::kGain:
      if (v.is_number()) return json::array({v, v, v});  // the same gain in x, y and psi
      if (v.is_array() && v.size() == 3 && v[0].is_number() && v[1].is_number() && v[2].is_number()) return v;
      throw bad(field, std::string(p.name) + " values are numbers (the same in x, y, psi) or [x, y, psi] arrays");
    case Value::kCamera:
      if (v != "inboard" && v != "external") throw bad(field, "camera values are \"inboard\" or \"external\"");
      return v;
    case Value::kSeed:
      if (!v.is_number_unsigned()) throw bad(field, "seed values are non-negative integers");
      return v;
  }
  return v;
}

Param parse_param(const std::string& name, const json& v) {
  const ParamSpec* spec = nullptr;
  for (const auto& p : kParams)
    if (name == p.name) spec = &p;
  const std::string field = "/sweep/" + name;
  if (!spec) throw bad(field, "unknown sweep parameter '" + name + "' (known: " + param_names() + ")");
  Param out{spec, field, false, {}};
  if (v.is_array()) {
    if (v.empty() || v.size() > std::size_t(kMaxSweepValues))
      throw bad(field, "a list of 1 to " + std::to_string(kMaxSweepValues) + " values");
    for (std::size_t i = 0; i < v.size(); ++i)
      out.values.push_back(check_value(*spec, v[i], field + "/" + std::to_string(i)));
    return out;
  }
  if (!v.is_object())
    throw bad(field, "a list of values or a range {\"from\", \"to\", \"steps\"}");
  out.range = true;
  for (const auto& [k, x] : v.items())
    if (k != "from" && k != "to" && k != "steps") throw bad(field + "/" + k, "unknown field of a range");
  if (!v.contains("from") || !v["from"].is_number()) throw bad(field + "/from", "a range needs from (a number)");
  if (!v.contains("to") || !v["to"].is_number()) throw bad(field + "/to", "a range needs to (a number)");
  if (spec->type == Value::kCamera) throw bad(field, "camera takes a list: [\"inboard\", \"external\"]");
  const double from = v["from"].get<double>(), to = v["to"].get<double>();
  if (spec->type == Value::kSeed) {
    // seeds: every integer from..to
    if (v.contains("steps")) throw bad(field + "/steps", "a seed range is every integer from..to; no steps");
    if (!v["from"].is_number_unsigned() || !v["to"].is_number_unsigned() || to < from)
      throw bad(field, "a seed range is from..to, non-negative integers with from <= to");
    if (to - from + 1 > kMaxSweepValues) throw bad(field, "at most " + std::to_string(kMaxSweepValues) + " seeds");
    for (auto s = v["from"].get<std::uint64_t>(); s <= v["to"].get<std::uint64_t>(); ++s) out.values.push_back(s);
    return out;
  }
  if (!v.contains("steps") || !v["steps"].is_number_integer() || v["steps"].get<std::int64_t>() < 1 ||
      v["steps"].get<std::int64_t>() > kMaxSweepValues)
    throw bad(field + "/steps", "steps is an integer in [1, " + std::to_string(kMaxSweepValues) + "]");
  const int steps = int(v["steps"].get<std::int64_t>());
  for (int i = 0; i < steps; ++i) {
    const double x = steps == 1 ? from : from + (to - from) * double(i) / double(steps - 1);
    // 12 significant digits: 1.2, not 1.2000000000000002, in the table and the stored scenario
    char text[32];
    std::snprintf(text, sizeof text, "%.12g", x);
    out.values.push_back(check_value(*spec, std::strtod(text, nullptr), field));
  }
  return out;
}

// ---- the request ---------------------------------------------------------------------------

struct BaseScenario {
  json doc;             // as given (a preset's document, or inline), with the batch's duration
  json resolved;        // io::scenario_to_json of it: the values a per-mode gain starts from
  std::string field;    // /scenarios/<i>
  bool inline_doc = false;
};

// a scenario parser's error at `pointer` of a combination's document -> the batch body's field
ServiceError map_scenario_error(const BaseScenario& base, const std::vector<Param>& sweep,
                             const std::vector<std::size_t>& at, const std::string& pointer,
                             const std::string& reason, bool from_duration) {
  for (std::size_t k = 0; k < sweep.size(); ++k) {
    const std::string p = sweep[k].spec->pointer;
    if (pointer == p || pointer.starts_with(p + "/")) {
      const std::string field = sweep[k].range ? sweep[k].field : sweep[k].field + "/" + std::to_string(at[k]);
      std::ostringstream v;
      v << sweep[k].values[at[k]].dump();
      return invalid("invalid_document",
                       field + ": " + sweep[k].spec->name + " = " + v.str() + " is refused by the scenario (" +
                           pointer + ": " + reason + ")",
                       field);
    }
  }
  if (from_duration && pointer == "/duration")
    return invalid("invalid_document", "/duration: " + reason, "/duration");
  const std::string field = base.inline_doc ? base.field + (pointer == "/" ? std::string() : pointer) : base.field;
  return invalid("invalid_document", field + ": " + (base.inline_doc ? "" : pointer + ": ") + reason, field);
}

// a ModelError's text without its "field: " prefix
std::string model_reason(const ModelError& e) {
  const std::string w = e.what(), prefix = e.field() + ": ";
  return w.starts_with(prefix) ? w.substr(prefix.size()) : w;
}

}  // namespace

BatchPlan plan_batch(const json& b) {
  if (!b.is_object()) throw invalid("invalid_document", "the body is a JSON object", "/");
  for (const auto& [k, v] : b.items())
    if (k != "name" && k != "scenarios" && k != "duration" && k != "sweep" && k != "identify" && k != "timeout_s")
      throw bad("/" + k, "unknown field (known: name, scenarios, duration, sweep, identify, timeout_s)");
  BatchPlan plan;
  std::vector<BaseScenario> scenarios;  // as given, each parsed once
  std::vector<Param> sweep;             // the swept parameters, in the order given
  if (b.contains("name")) {
    if (!b["name"].is_string() || b["name"].get_ref<const std::string&>().size() > 200)
      throw bad("/name", "name is a text of at most 200 characters");
    plan.name = b["name"].get<std::string>();
  }
  if (b.contains("timeout_s")) plan.timeout = parse_timeout(b["timeout_s"], "/timeout_s");

  // identify: options of POST /api/jobs (without run_id), or false
  plan.identify = json({{"method", "time"}});
  if (b.contains("identify")) {
    const json& id = b["identify"];
    if (id.is_boolean() && !id.get<bool>()) plan.identify = false;
    else if (id.is_boolean()) plan.identify = json({{"method", "time"}});
    else if (id.is_object()) plan.identify = id;
    else throw invalid("invalid_option", "identify is an object of identification options, or false", "/identify");
  }
  if (plan.identify.is_object()) {
    try {
      plan.identify = io::parse_json(jobs::normalise_identify_options(plan.identify.dump()));
    } catch (const jobs::BadJobOptions& e) {
      const std::string field = "/identify" + (e.field == "/" ? std::string() : e.field);
      throw invalid("invalid_option", e.what(), field);
    }
  }

  // the scenarios: preset names or inline documents
  if (!b.contains("scenarios") || !b["scenarios"].is_array())
    throw bad("/scenarios", "scenarios is a list of preset names or scenario documents");
  const json& scs = b["scenarios"];
  if (scs.empty()) throw bad("/scenarios", "the batch needs at least one scenario");
  if (scs.size() > std::size_t(kMaxBatchScenarios))
    throw bad("/scenarios", "at most " + std::to_string(kMaxBatchScenarios) + " scenarios per batch");
  std::optional<json> duration;
  if (b.contains("duration")) {
    if (!b["duration"].is_number()) throw bad("/duration", "duration is a number of seconds");
    duration = b["duration"];
  }
  const io::Catalog& cat = io::Catalog::builtin();
  const auto presets = cat.scenario_names();
  for (std::size_t i = 0; i < scs.size(); ++i) {
    BaseScenario base;
    base.field = "/scenarios/" + std::to_string(i);
    if (scs[i].is_string()) {
      const std::string name = scs[i].get<std::string>();
      if (std::find(presets.begin(), presets.end(), name) == presets.end())
        throw invalid("invalid_document", base.field + ": no scenario preset named '" + name + "'", base.field);
      base.doc = cat.scenario_document(name);
    } else if (scs[i].is_object()) {
      base.doc = scs[i];
      base.inline_doc = true;
    } else {
      throw bad(base.field, "a scenario is a preset name or a scenario document");
    }
    if (duration) base.doc["duration"] = *duration;
    try {
      base.resolved = io::scenario_to_json(io::parse_scenario(base.doc, cat));
    } catch (const io::DocumentError& e) {
      throw map_scenario_error(base, {}, {}, e.field(), e.reason(), bool(duration));
    } catch (const ModelError& e) {
      throw map_scenario_error(base, {}, {}, e.field(), model_reason(e), bool(duration));
    }
    scenarios.push_back(std::move(base));
  }

  // the sweep: each parameter a list or a range; the batch is every combination
  if (b.contains("sweep")) {
    if (!b["sweep"].is_object()) throw bad("/sweep", "sweep is an object: parameter -> list of values or range");
    for (const auto& [k, v] : b["sweep"].items()) sweep.push_back(parse_param(k, v));
  }
  std::int64_t combinations = std::int64_t(scenarios.size());
  for (const auto& p : sweep) {
    combinations *= std::int64_t(p.values.size());
    if (combinations > kMaxBatchRuns) break;
  }
  if (combinations > kMaxBatchRuns) {
    std::int64_t n = std::int64_t(scenarios.size());
    std::string how = std::to_string(n) + " scenario" + (n == 1 ? "" : "s");
    for (const auto& p : sweep) {
      how += " x " + std::to_string(p.values.size()) + " " + p.spec->name;
      n = std::min<std::int64_t>(n * std::int64_t(p.values.size()), std::int64_t(1) << 40);
    }
    throw invalid("batch_too_large",
                    "the batch has " + std::to_string(n) + " combinations (" + how + "); the limit is " +
                        std::to_string(kMaxBatchRuns) + " runs per batch",
                    sweep.empty() ? "/scenarios" : "/sweep");
  }

  // every combination, checked by the scenario parser before anything is queued
  std::int64_t index = 0;
  for (const auto& base : scenarios) {
    std::vector<std::size_t> at(sweep.size(), 0);
    for (;;) {
      json doc = base.doc;
      json params = json::object();
      for (std::size_t k = 0; k < sweep.size(); ++k) {
        const ParamSpec& s = *sweep[k].spec;
        const json& v = sweep[k].values[at[k]];
        params[s.name] = v;
        const json::json_pointer ptr(s.pointer);
        if (s.mode >= 0) {
          if (!doc.contains(ptr) || !doc[ptr].is_array() || doc[ptr].size() != 3) doc[ptr] = base.resolved[ptr];
          doc[ptr][std::size_t(s.mode)] = v;
        } else {
          doc[ptr] = v;
        }
      }
      try {
        (void)io::parse_scenario(doc, cat);
      } catch (const io::DocumentError& e) {
        throw map_scenario_error(base, sweep, at, e.field(), e.reason(), bool(duration));
      } catch (const ModelError& e) {
        throw map_scenario_error(base, sweep, at, e.field(), model_reason(e), bool(duration));
      }
      // the identification window must fit the run
      if (plan.identify.is_object()) {
        const double d = doc.value("duration", base.resolved.value("duration", 0.0));
        char run[48];
        std::snprintf(run, sizeof run, "%g s run", d);
        const double start = plan.identify.value("window_start", 0.0);
        if (start >= d)
          throw invalid("invalid_option", "/identify/window_start: past the end of a " + std::string(run),
                          "/identify/window_start");
        if (plan.identify.contains("window") && start + plan.identify["window"].get<double>() > d + 1e-9)
          throw invalid("invalid_option",
                          "/identify/window: window_start + window must fit in a " + std::string(run),
                          "/identify/window");
      }
      plan.job_options.push_back(
          json({{"index", index}, {"scenario", doc}, {"parameters", params}, {"identify", plan.identify}}).dump());
      ++index;
      // the next combination (the last parameter fastest)
      bool more = false;
      for (std::size_t k = sweep.size(); k-- > 0;) {
        if (++at[k] < sweep[k].values.size()) {
          more = true;
          break;
        }
        at[k] = 0;
      }
      if (!more) break;
    }
  }
  return plan;
}

namespace {

// ---- documents -----------------------------------------------------------------------------

json parsed(const std::optional<std::string>& text) {
  if (!text) return nullptr;
  json j = io::parse_json_or_discarded(*text);
  return j.is_discarded() ? json(nullptr) : j;
}

// {"x": a, "y": b, "psi": c} -> [a, b, c]
json modes_array(const json& m) {
  if (!m.is_object()) return nullptr;
  return json::array({m.value("x", json(nullptr)), m.value("y", json(nullptr)), m.value("psi", json(nullptr))});
}

bool job_ended(const std::string& s) { return s == "done" || s == "failed" || s == "cancelled"; }

}  // namespace

BatchProgress batch_progress(const storage::BatchRecord& b, const std::vector<storage::BatchCount>& counts,
                             const std::function<std::optional<std::string>()>& storage_failure) {
  BatchProgress out;
  out.counts = {{"simulate", {{"queued", 0}, {"running", 0}, {"done", 0}, {"failed", 0}, {"cancelled", 0}}},
                {"identify", {{"queued", 0}, {"running", 0}, {"done", 0}, {"failed", 0}, {"cancelled", 0}}}};
  int sim_total = 0, sim_open = 0, sim_started = 0, ident_total = 0, ident_open = 0;
  double work = 0;
  for (const auto& x : counts) {
    out.counts[x.kind][x.status] = x.count;
    const bool end = job_ended(x.status);
    work += end ? double(x.count) : x.progress;
    if (x.kind == "simulate") {
      sim_total += x.count;
      if (!end) sim_open += x.count;
      if (x.status != "queued") sim_started += x.count;
    } else {
      ident_total += x.count;
      if (!end) ident_open += x.count;
    }
  }
  const int sims_ended = sim_total - sim_open;
  // an ended simulation with no identification queued (failed, cancelled, failed run) has no
  // identification to wait for
  if (b.identify) work += double(std::max(0, sims_ended - ident_total));
  const double units = double(b.combinations) * (b.identify ? 2.0 : 1.0);
  out.status = "running";
  if (b.cancelled_at) out.status = "cancelled";
  else if (sim_open == 0 && ident_open == 0) out.status = "done";
  else if (sim_started == 0) out.status = "queued";
  out.progress = out.status == "done" ? 1.0 : std::min(1.0, units > 0 ? work / units : 0.0);
  // a job that ended on a storage failure fails the batch, with its reason (the runs it could
  // not store are not there; the others are)
  if (out.status == "done" && storage_failure &&
      (out.counts["simulate"]["failed"].get<int>() > 0 || out.counts["identify"]["failed"].get<int>() > 0)) {
    if (const auto why = storage_failure()) {
      out.status = "failed";
      out.error = *why;
    }
  }
  return out;
}

// the summary table: one row per combination
json summary_rows(const std::vector<storage::BatchRow>& batch_rows) {
  json rows = json::array();
  for (const auto& r : batch_rows) {
    const json o = parsed(r.options_json);
    const json sc = o.is_object() ? o.value("scenario", json::object()) : json::object();
    const json sum = parsed(r.summary_json);
    json row = {{"index", o.is_object() ? o.value("index", json(nullptr)) : json(nullptr)},
                {"scenario", sc.value("name", json(nullptr))},
                {"camera", sc.value("camera", json("inboard"))},
                {"parameters", o.is_object() ? o.value("parameters", json::object()) : json::object()},
                {"job_id", r.sim_job},
                {"status", r.sim_status},
                {"error", r.sim_error ? json(*r.sim_error) : json(nullptr)},
                {"run_id", r.run_id ? json(*r.run_id) : json(nullptr)},
                {"summary", nullptr},
                {"identification", nullptr}};
    if (sum.is_object()) {
      row["run_status"] = sum.value("failed", false) ? "failed" : "completed";
      row["summary"] = {{"duration", sum.value("duration", json(nullptr))},
                        {"marks_reached", sum.value("marks_reached", json(nullptr))},
                        {"marks_total", sum.value("marks_total", json(nullptr))},
                        {"mse", sum.value("mse", json(nullptr))},
                        {"saturation_fraction", sum.value("saturation_fraction", json(nullptr))}};
    }
    if (r.ident_job) {
      const json head = parsed(r.ident_headline_json);
      auto field = [&](const char* name) { return head.is_object() ? head.value(name, json(nullptr)) : json(nullptr); };
      const json model = field("model");
      row["identification"] = {{"job_id", *r.ident_job},
                               {"status", r.ident_status ? json(*r.ident_status) : json(nullptr)},
                               {"error", r.ident_error ? json(*r.ident_error) : json(nullptr)},
                               {"model", model.is_string() ? model : json(nullptr)},
                               {"K_P", modes_array(field("K_P"))},
                               {"K_I", modes_array(field("K_I"))},
                               {"K_D", modes_array(field("K_D"))},
                               {"mse_identified", modes_array(field("mse_identified"))},
                               {"omega_c", modes_array(field("omega_c"))},
                               {"phase_margin_deg", modes_array(field("phase_margin_deg"))}};
    }
    rows.push_back(std::move(row));
  }
  return rows;
}

namespace {

std::string csv_cell(const json& v) {
  if (v.is_null()) return "";
  if (v.is_string()) {
    const std::string s = v.get<std::string>();
    if (s.find_first_of(",\"\n\r") == std::string::npos) return s;
    std::string q = "\"";
    for (char ch : s) q += ch == '"' ? std::string("\"\"") : std::string(1, ch);
    return q + "\"";
  }
  if (v.is_array()) {  // a gain vector [x, y, psi] in one cell
    std::string s;
    for (const auto& x : v) s += (s.empty() ? "" : ";") + x.dump();
    return s;
  }
  return v.dump();
}

}  // namespace

std::string rows_csv(const json& rows) {
  // the swept parameters' columns, in the order they first appear
  std::vector<std::string> params;
  for (const auto& r : rows)
    for (const auto& [k, v] : r["parameters"].items())
      if (std::find(params.begin(), params.end(), k) == params.end()) params.push_back(k);
  std::ostringstream out;
  out << "index,scenario,camera";
  for (const auto& p : params) out << ",sweep_" << p;  // sweep_K_P: never the identified K_P_x, ...
  out << ",job_id,status,run_id,run_status,duration,marks_reached,marks_total,mse_x_m2,mse_y_m2,mse_psi_deg2,"
         "saturation_fraction,ident_job_id,ident_status,model,K_P_x,K_P_y,K_P_psi,K_I_x,K_I_y,K_I_psi,K_D_x,"
         "K_D_y,K_D_psi,mse_ident_x,mse_ident_y,mse_ident_psi,omega_c_x,omega_c_y,omega_c_psi,phase_margin_x_deg,"
         "phase_margin_y_deg,phase_margin_psi_deg,error\n";
  const json none = nullptr;
  for (const auto& r : rows) {
    out << csv_cell(r["index"]) << "," << csv_cell(r["scenario"]) << "," << csv_cell(r["camera"]);
    for (const auto& p : params) out << "," << csv_cell(r["parameters"].value(p, none));
    out << "," << r["job_id"] << "," << csv_cell(r["status"]) << "," << csv_cell(r["run_id"]) << ","
        << csv_cell(r.value("run_status", none));
    const json& s = r["summary"];
    const json mse = s.is_object() ? s.value("mse", json::object()) : json::object();
    for (const char* k : {"duration", "marks_reached", "marks_total"})
      out << "," << csv_cell(s.is_object() ? s.value(k, none) : none);
    for (const char* k : {"x_m2", "y_m2", "psi_deg2"}) out << "," << csv_cell(mse.is_object() ? mse.value(k, none) : none);
    out << "," << csv_cell(s.is_object() ? s.value("saturation_fraction", none) : none);
    const json& id = r["identification"];
    auto ident = [&](const char* k) { return id.is_object() ? id.value(k, none) : none; };
    out << "," << csv_cell(ident("job_id")) << "," << csv_cell(ident("status")) << "," << csv_cell(ident("model"));
    for (const char* k : {"K_P", "K_I", "K_D", "mse_identified", "omega_c", "phase_margin_deg"}) {
      const json v = ident(k);
      for (std::size_t m = 0; m < 3; ++m) out << "," << csv_cell(v.is_array() && v.size() == 3 ? v[m] : none);
    }
    std::string error = r["error"].is_string() ? r["error"].get<std::string>() : "";
    if (error.empty() && id.is_object() && id["error"].is_string()) error = "identification: " + id["error"].get<std::string>();
    out << "," << csv_cell(error.empty() ? none : json(error)) << "\n";
  }
  return out.str();
}

std::int64_t parse_batch_id(const std::string& s) {
  std::int64_t v = 0;
  const auto r = std::from_chars(s.data(), s.data() + s.size(), v);
  if (r.ec != std::errc() || r.ptr != s.data() + s.size() || v <= 0)
    throw ServiceError(ServiceError::Kind::kNotFound, "not_found", "no batch '" + s + "' (batch ids are positive integers)");
  return v;
}

// ---- the service -----------------------------------------------------------------------------

storage::BatchRecord Batches::find(std::int64_t id) {
  auto b = jobs_.get_batch(id);
  if (!b) throw ServiceError(ServiceError::Kind::kNotFound, "not_found", "no batch " + std::to_string(id));
  return *b;
}

std::optional<std::string> Batches::storage_failure(std::int64_t id) {
  storage::JobFilter f;
  f.batch_id = id;
  f.status = "failed";
  f.limit = 1000;
  std::int64_t total = 0;
  const auto failed = jobs_.list(f, total);  // newest first: the reason is the first failure's
  for (auto it = failed.rbegin(); it != failed.rend(); ++it)
    if (it->error && it->error->starts_with(jobs::kStorageReason))
      return "job " + std::to_string(it->id) + ": " + *it->error;
  return std::nullopt;
}

BatchProgress Batches::progress(const storage::BatchRecord& b) {
  return batch_progress(b, jobs_.batch_counts(b.id), [&] { return storage_failure(b.id); });
}

json Batches::document(const storage::BatchRecord& b) {
  const BatchProgress p = progress(b);
  return {{"id", b.id},
          {"name", b.name ? json(*b.name) : json(nullptr)},
          {"status", p.status},
          {"error", p.error},
          {"combinations", b.combinations},
          {"identify", b.identify},
          {"counts", p.counts},
          {"progress", p.progress},
          {"created_at", b.created_at},
          {"cancelled_at", b.cancelled_at ? json(*b.cancelled_at) : json(nullptr)},
          {"request", parsed(b.request_json)}};
}

json Batches::create(const json& body, double now_ms) {
  const BatchPlan plan = plan_batch(body);
  const std::int64_t id =
      jobs_.create_batch(plan.name, body.dump(), plan.identify.is_object(), plan.job_options, plan.timeout, now_ms);
  if (wake_) wake_();
  return document(find(id));
}

json Batches::list(int limit, int offset) {
  std::int64_t total = 0;
  json list = json::array();
  for (const auto& b : jobs_.list_batches(limit, offset, total)) {
    json j = document(b);
    j.erase("request");
    list.push_back(std::move(j));
  }
  return {{"batches", list}, {"total", total}, {"limit", limit}, {"offset", offset}};
}

json Batches::get(std::int64_t id) {
  json j = document(find(id));
  j["summary"] = summary_rows(jobs_.batch_rows(id));
  return j;
}

json Batches::results(std::int64_t id) {
  const storage::BatchRecord b = find(id);
  return {{"batch", document(b)}, {"rows", summary_rows(jobs_.batch_rows(id))}};
}

std::string Batches::results_csv(std::int64_t id) {
  (void)find(id);
  return rows_csv(summary_rows(jobs_.batch_rows(id)));
}

json Batches::cancel(std::int64_t id, double now_ms) {
  const storage::BatchRecord b = find(id);
  const BatchProgress before = progress(b);
  if (before.ended())
    throw ServiceError(ServiceError::Kind::kConflict, "batch_ended",
                       "batch " + std::to_string(id) + " has already ended (" + before.status + ")");
  const int n = jobs_.cancel_batch(id, now_ms);
  json j = document(find(id));
  j["cancelled_jobs"] = n;
  return j;
}

}  // namespace rovlab::app

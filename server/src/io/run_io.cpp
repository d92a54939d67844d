// Runs as JSON documents and CSV files, and back; see run_io.hpp.
#include "rovlab/io/run_io.hpp"

#include <charconv>
#include <cmath>
#include <cstdio>
#include <functional>
#include <map>
#include <sstream>

#include "rovlab/core/types.hpp"

namespace rovlab::io {

using nlohmann::json;

namespace {

constexpr double kRad2Deg = 180.0 / kPi;

// one column: its name, how to read it from a sample, how to write it into one
struct Column {
  std::string name;
  std::function<double(const Sample&)> get;
  std::function<void(Sample&, double)> set;
};

template <typename V>
void add_vec(std::vector<Column>& cols, const std::vector<std::string>& names, V Sample::*member,
             const std::vector<double>& scale) {
  for (std::size_t i = 0; i < names.size(); ++i) {
    const int k = int(i);
    const double sc = scale[i];
    cols.push_back({names[i], [member, k, sc](const Sample& s) { return (s.*member)(k) * sc; },
                    [member, k, sc](Sample& s, double v) { (s.*member)(k) = v / sc; }});
  }
}

// a cell of an integer column: a whole number in [0, max] (converting anything else, e.g. -1.7
// to unsigned, is undefined behaviour; found by fuzz_run_import)
double whole(const char* column, double v, double max) {
  if (!(v >= 0 && v <= max && v == std::floor(v)))
    throw DocumentError(std::string("/samples/") + column, "must be a whole number in [0, " +
                                                               std::to_string(std::int64_t(max)) + "]");
  return v;
}

const std::vector<Column>& base_columns() {
  static const std::vector<Column> cols = [] {
    std::vector<Column> c;
    const double d = kRad2Deg;
    c.push_back({"t", [](const Sample& s) { return s.t; }, [](Sample& s, double v) { s.t = v; }});
    add_vec(c, {"x", "y", "z", "phi_deg", "theta_deg", "psi_deg"}, &Sample::eta, {1, 1, 1, d, d, d});
    add_vec(c, {"u", "v", "w", "p_dps", "q_dps", "r_dps"}, &Sample::nu, {1, 1, 1, d, d, d});
    add_vec(c, {"x_r", "y_r", "z_r", "phi_r_deg", "theta_r_deg", "psi_r_deg"}, &Sample::eta_r, {1, 1, 1, d, d, d});
    add_vec(c, {"u_r", "v_r", "w_r", "p_r_dps", "q_r_dps", "r_r_dps"}, &Sample::nu_r, {1, 1, 1, d, d, d});
    add_vec(c, {"x_hr", "y_hr", "psi_hr_deg"}, &Sample::eta_hr, {1, 1, d});
    add_vec(c, {"delta_x_deg", "delta_y_deg", "delta_psi_deg"}, &Sample::delta, {1, 1, 1});
    add_vec(c, {"cmd_x", "cmd_y", "cmd_psi_dps"}, &Sample::command, {1, 1, d});
    add_vec(c, {"tau_X", "tau_Y", "tau_Z", "tau_K", "tau_M", "tau_N"}, &Sample::tau, {1, 1, 1, 1, 1, 1});
    add_vec(c, {"taua_X", "taua_Y", "taua_Z", "taua_K", "taua_M", "taua_N"}, &Sample::tau_applied, {1, 1, 1, 1, 1, 1});
    c.push_back({"saturated", [](const Sample& s) { return double(s.saturated); },
                 [](Sample& s, double v) { s.saturated = unsigned(whole("saturated", v, 4294967295.0)); }});
    add_vec(c, {"vc_n", "vc_e", "vc_d"}, &Sample::v_c, {1, 1, 1});
    add_vec(c, {"tauc_X", "tauc_Y", "tauc_Z", "tauc_K", "tauc_M", "tauc_N"}, &Sample::tau_c, {1, 1, 1, 1, 1, 1});
    c.push_back({"marks_reached", [](const Sample& s) { return double(s.marks_reached); },
                 [](Sample& s, double v) { s.marks_reached = int(whole("marks_reached", v, 2147483647.0)); }});
    return c;
  }();
  return cols;
}

std::vector<Column> columns_for(int thrusters) {
  std::vector<Column> c = base_columns();
  for (int i = 0; i < thrusters; ++i) {
    const auto k = static_cast<std::size_t>(i);
    c.push_back({"f" + std::to_string(i + 1), [k](const Sample& s) { return s.f[k]; },
                 [k](Sample& s, double v) { s.f[k] = v; }});
  }
  return c;
}

int thruster_count(const RunData& run) {
  if (run.scenario.is_object() && run.scenario.contains("vehicle") && run.scenario["vehicle"].is_object() &&
      run.scenario["vehicle"].contains("thrusters"))
    return int(run.scenario["vehicle"]["thrusters"].size());
  return run.thrusters;
}

const std::vector<std::string> kRequired = {"t", "x", "y", "z", "phi_deg", "theta_deg", "psi_deg"};

// checks shared by both importers: required columns, finite values, uniform time
void check_run(const RunData& run) {
  for (const auto& r : kRequired)
    if (std::find(run.columns.begin(), run.columns.end(), r) == run.columns.end())
      throw DocumentError("/samples/" + r, "is missing: a run needs the columns t, x, y, z, phi_deg, theta_deg, psi_deg");
  if (run.samples.size() < 2) throw DocumentError("/samples", "holds fewer than two samples");
  const double dt = run.samples[1].t - run.samples[0].t;
  if (!(dt > 0)) throw DocumentError("/samples/t/1", "time must increase");
  for (std::size_t i = 1; i < run.samples.size(); ++i) {
    const double step = run.samples[i].t - run.samples[i - 1].t;
    if (std::abs(step - dt) > 1e-6 * std::max(1.0, dt) + 1e-9) {
      std::ostringstream os;
      os << "time is not uniform: step " << step << " s after t = " << run.samples[i - 1].t << " s where the run's step is "
         << dt << " s (" << (step > dt ? "a gap" : "a repeated or early sample") << ")";
      throw DocumentError("/samples/t/" + std::to_string(i), os.str());
    }
  }
}

std::string fmt17(double v) {
  char buf[32];
  auto r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}

}  // namespace

json summary_to_json(const Summary& s) {
  return {{"duration", s.duration},
          {"ticks", s.ticks},
          {"marks_total", s.marks_total},
          {"marks_reached", s.marks_reached},
          {"mse", {{"x_m2", s.mse(0)}, {"y_m2", s.mse(1)}, {"psi_deg2", s.mse(2)}}},
          {"saturation_time", s.saturation_time},
          {"saturation_fraction", s.duration > 0 ? s.saturation_time / s.duration : 0.0},
          {"thruster_saturation_time", s.thruster_saturation_time},
          {"clamped_sqrt", s.clamped_sqrt},
          {"failed", s.failed},
          {"error", s.error}};
}

Summary summary_from_json(const json& j) {
  Summary s;
  if (!j.is_object()) return s;
  s.duration = j.value("duration", 0.0);
  s.ticks = j.value("ticks", std::int64_t(0));
  s.marks_total = j.value("marks_total", 0);
  s.marks_reached = j.value("marks_reached", 0);
  if (j.contains("mse") && j["mse"].is_object())
    s.mse = Vec3(j["mse"].value("x_m2", 0.0), j["mse"].value("y_m2", 0.0), j["mse"].value("psi_deg2", 0.0));
  s.saturation_time = j.value("saturation_time", 0.0);
  if (j.contains("thruster_saturation_time") && j["thruster_saturation_time"].is_array())
    s.thruster_saturation_time = j["thruster_saturation_time"].get<std::vector<double>>();
  s.clamped_sqrt = j.value("clamped_sqrt", std::int64_t(0));
  s.failed = j.value("failed", false);
  s.error = j.value("error", std::string());
  return s;
}

const std::vector<std::string>& csv_columns() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> n;
    for (const auto& c : columns_for(8)) n.push_back(c.name);
    return n;
  }();
  return names;
}

json run_to_json(const RunData& run) {
  const auto cols = columns_for(thruster_count(run));
  json samples = json::object();
  for (const auto& c : cols) {
    std::vector<double> v;
    v.reserve(run.samples.size());
    for (const auto& s : run.samples) v.push_back(c.get(s));
    samples[c.name] = std::move(v);
  }
  return {{"format", "rovlab-run"},
          {"version", 1},
          {"operator", run.operator_kind},
          {"scenario", run.scenario},
          {"summary", summary_to_json(run.summary)},
          {"samples", std::move(samples)}};
}

std::string run_to_csv(const RunData& run) {
  const auto cols = columns_for(thruster_count(run));
  std::string out;
  out.reserve(run.samples.size() * cols.size() * 12 + 256);
  for (std::size_t i = 0; i < cols.size(); ++i) {
    if (i) out += ',';
    out += cols[i].name;
  }
  out += '\n';
  for (const auto& s : run.samples) {
    for (std::size_t i = 0; i < cols.size(); ++i) {
      if (i) out += ',';
      out += fmt17(cols[i].get(s));
    }
    out += '\n';
  }
  return out;
}

RunData run_from_json(const json& doc) {
  if (!doc.is_object()) throw DocumentError("/", "a run document must be a JSON object");
  RunData run;
  if (doc.contains("format") && doc["format"] != "rovlab-run")
    throw DocumentError("/format", "must be \"rovlab-run\"");
  run.scenario = doc.value("scenario", json());
  run.operator_kind = doc.value("operator", std::string("model"));
  if (doc.contains("summary")) run.summary = summary_from_json(doc["summary"]);
  if (!doc.contains("samples") || !doc["samples"].is_object())
    throw DocumentError("/samples", "is required: an object of equally long columns");
  const json& cols = doc["samples"];
  std::size_t n = 0;
  bool first = true;
  int thr = 0;
  for (auto it = cols.begin(); it != cols.end(); ++it) {
    if (!it.value().is_array()) throw DocumentError("/samples/" + it.key(), "must be an array of numbers");
    if (first) n = it.value().size();
    else if (it.value().size() != n)
      throw DocumentError("/samples/" + it.key(), "has " + std::to_string(it.value().size()) + " values, the others " +
                                                      std::to_string(n));
    first = false;
    if (it.key().size() > 1 && it.key()[0] == 'f' && std::isdigit(static_cast<unsigned char>(it.key()[1])))
      thr = std::max(thr, std::atoi(it.key().c_str() + 1));
  }
  run.thrusters = std::min(thr, Allocation::kMaxThrusters);
  run.samples.resize(n);
  for (const auto& c : columns_for(run.thrusters)) {
    if (!cols.contains(c.name)) continue;
    run.columns.push_back(c.name);
    const json& a = cols[c.name];
    for (std::size_t i = 0; i < n; ++i) {
      const json& v = a[i];
      if (!v.is_number() || !std::isfinite(v.get<double>()))
        throw DocumentError("/samples/" + c.name + "/" + std::to_string(i), "must be a finite number");
      c.set(run.samples[i], v.get<double>());
    }
  }
  check_run(run);
  return run;
}

RunData run_from_csv(const std::string& text) {
  RunData run;
  run.operator_kind = "unknown";
  std::istringstream in(text);
  std::string line;
  if (!std::getline(in, line)) throw DocumentError("/", "the CSV file is empty");
  if (!line.empty() && line.back() == '\r') line.pop_back();
  std::vector<std::string> header;
  {
    std::stringstream ls(line);
    std::string cell;
    while (std::getline(ls, cell, ',')) header.push_back(cell);
  }
  int thr = 0;
  for (const auto& h : header)
    if (h.size() > 1 && h[0] == 'f' && std::isdigit(static_cast<unsigned char>(h[1]))) thr = std::max(thr, std::atoi(h.c_str() + 1));
  run.thrusters = std::min(thr, Allocation::kMaxThrusters);
  const auto cols = columns_for(run.thrusters);
  std::map<std::string, const Column*> by_name;
  for (const auto& c : cols) by_name[c.name] = &c;
  std::vector<const Column*> order;
  for (const auto& h : header) {
    auto it = by_name.find(h);
    order.push_back(it == by_name.end() ? nullptr : it->second);  // unknown columns are ignored
    if (it != by_name.end()) run.columns.push_back(h);
  }
  std::size_t row = 0;
  while (std::getline(in, line)) {
    ++row;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty()) continue;
    Sample s;
    std::size_t col = 0, start = 0;
    while (start <= line.size()) {
      const std::size_t end = std::min(line.find(',', start), line.size());
      if (col >= header.size())
        throw DocumentError("/samples/row/" + std::to_string(row), "has more cells than the header");
      const std::string cell = line.substr(start, end - start);
      if (order[col]) {
        double v = 0;
        const auto r = std::from_chars(cell.data(), cell.data() + cell.size(), v);
        if (r.ec != std::errc() || r.ptr != cell.data() + cell.size() || !std::isfinite(v))
          throw DocumentError("/samples/" + header[col] + "/" + std::to_string(row - 1),
                              "'" + cell + "' is not a finite number");
        order[col]->set(s, v);
      }
      ++col;
      start = end + 1;
    }
    if (col != header.size())
      throw DocumentError("/samples/row/" + std::to_string(row), "has " + std::to_string(col) + " cells, the header " +
                                                                     std::to_string(header.size()));
    run.samples.push_back(s);
  }
  check_run(run);
  run.summary.ticks = std::int64_t(run.samples.size());
  run.summary.duration = double(run.samples.size()) * (run.samples[1].t - run.samples[0].t);
  return run;
}

RunData run_from_text(const std::string& text) {
  const auto first = text.find_first_not_of(" \t\r\n");
  if (first != std::string::npos && text[first] == '{') return run_from_json(parse_json_text(text));
  return run_from_csv(text);
}

}  // namespace rovlab::io

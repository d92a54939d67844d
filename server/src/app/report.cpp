// The experiment's report: the paper's Tables 1-3 (§3.2) per participant and over participants,
// from the identification results of the participants' completed runs. A pure function: the
// routes gather the runs and their jobs, this turns them into tables.
//
// Which recorded quantity each row uses (ident_json, docs/EXPERIMENTS.md):
// - Table 1 (the identified PID gains): models[].pid.K_P / K_I / K_D of the run's time-domain
//   model ("time") and frequency-domain model ("frequency_complex"); the interval of one run is
//   the time-domain fit's own 95% interval (time_domain.parameters[].ci95), of several runs the
//   Student-t interval of their mean. A gain a withholding flag covers (ident_json `flags`: the
//   mode not excited, no input, the stick clamped; the parameter at a bound or of zero width;
//   the fit singular; negative VAF) is left out of the mean; each row counts them per gain
//   (`withheld`) and names the flags (`withheld_reasons`).
// - Table 2 (MSE model vs recorded on the identified and the non-identified interval):
//   models[].metrics.mse_identified / mse_non_identified (null when the window is the whole run).
// - Table 3 (MSE per mode and camera, whole run): the time-domain model's metrics.mse_run.
// - Manual control (issue 14; runs flown with multisine forcing functions): per camera and mode,
//   the crossover frequency omega_c and phase margin phase_margin_deg the analysis measured
//   (manual_control.modes[mode].crossover, when found), the crossover model's tau_e and the
//   frequency-domain precision model's K_p, T_L, tau, omega_nm (models[].params), from the newest
//   done job whose result has a manual_control object. A value the analysis does not stand
//   behind (no crossover found, the fit not ok, a parameter at a search bound) is left out of the
//   mean and counted per quantity (`excluded`, `excluded_reasons`). Rows only where some run has
//   manual_control; none at all for an experiment without forcing.
#include <cmath>
#include <map>
#include <set>

#include "rovlab/app/report.hpp"

namespace rovlab::app {

using nlohmann::json;

namespace {

constexpr const char* kModes[3] = {"x", "y", "psi"};
constexpr const char* kDomains[2] = {"time", "frequency"};
constexpr const char* kGains[3] = {"K_P", "K_I", "K_D"};

const char* mse_unit(const std::string& mode) { return mode == "psi" ? "deg^2" : "m^2"; }
std::string gain_unit(const std::string& gain, const std::string& mode) {
  const std::string per = mode == "psi" ? "deg" : "m";
  if (gain == "K_P") return "deg/" + per;
  if (gain == "K_I") return "deg/(" + per + " s)";
  return "deg s/" + per;
}

// a mean, the sample standard deviation and the t interval of the mean
struct Stat {
  std::size_t n = 0;
  double mean = 0, sd = 0, lo = 0, hi = 0;
};

Stat summarise(const std::vector<double>& v) {
  Stat s;
  s.n = v.size();
  if (v.empty()) return s;
  for (double x : v) s.mean += x;
  s.mean /= double(v.size());
  if (v.size() >= 2) {
    double ss = 0;
    for (double x : v) ss += (x - s.mean) * (x - s.mean);
    s.sd = std::sqrt(ss / double(v.size() - 1));
    const double half = t975(int(v.size()) - 1) * s.sd / std::sqrt(double(v.size()));
    s.lo = s.mean - half;
    s.hi = s.mean + half;
  }
  return s;
}

json mean_or_null(const Stat& s) { return s.n ? json(s.mean) : json(nullptr); }
json sd_or_null(const Stat& s) { return s.n >= 2 ? json(s.sd) : json(nullptr); }
json ci_or_null(const Stat& s) { return s.n >= 2 ? json::array({s.lo, s.hi}) : json(nullptr); }

std::optional<double> number_at(const json& j, std::initializer_list<const char*> path) {
  const json* p = &j;
  for (const char* k : path) {
    if (!p->is_object() || !p->contains(k)) return std::nullopt;
    p = &(*p)[k];
  }
  if (!p->is_number()) return std::nullopt;
  return p->get<double>();
}

// the fitted model of a job's result that stands for its domain
const json* model_of(const json& result, const std::string& domain) {
  if (!result.is_object() || !result.contains("models") || !result["models"].is_array()) return nullptr;
  const json& models = result["models"];
  const char* want = domain == "time" ? "time" : "frequency_complex";
  for (const auto& m : models)
    if (m.is_object() && m.value("label", "") == want) return &m;
  for (const auto& m : models)
    if (m.is_object() && m.value("label", "").rfind(domain, 0) == 0) return &m;
  return nullptr;
}

// the time-domain fit's 95% interval of a parameter ("K_P_x"), when both ends are numbers
json fit_interval(const json& result, const std::string& name) {
  if (!result.is_object() || !result.contains("time_domain")) return nullptr;
  const json& td = result["time_domain"];
  if (!td.is_object() || !td.contains("parameters") || !td["parameters"].is_array()) return nullptr;
  for (const auto& p : td["parameters"]) {
    if (!p.is_object() || p.value("name", "") != name) continue;
    const json ci = p.value("ci95", json(nullptr));
    if (ci.is_array() && ci.size() == 2 && ci[0].is_number() && ci[1].is_number()) return ci;
    return nullptr;
  }
  return nullptr;
}

// the withholding flag (ident_json `flags`) of a gain of a mode in a fitted model, if any: the
// code of a data flag on the mode, or of a flag of that fit on the mode, the parameter or the
// whole fit. A withheld gain is no result: it stays out of the means.
std::optional<std::string> withheld_by(const json& result, const json& model, const std::string& gain,
                                       const std::string& mode) {
  if (!result.is_object() || !result.contains("flags") || !result["flags"].is_array()) return std::nullopt;
  const std::string label = model.is_object() ? model.value("label", "") : "";
  const std::string param = gain + "_" + mode;
  for (const auto& f : result["flags"]) {
    if (!f.is_object() || !f.value("withheld", false)) continue;
    const json fit = f.value("fit", json(nullptr)), fm = f.value("mode", json(nullptr)), fp = f.value("param", json(nullptr));
    if (fit.is_string() && fit.get<std::string>() != label) continue;
    const bool on_mode = fm.is_string() && fm.get<std::string>() == mode && !fp.is_string();
    const bool on_param = fp.is_string() && fp.get<std::string>() == param;
    const bool on_fit = !fm.is_string() && !fp.is_string() && fit.is_string();
    if (on_mode || on_param || on_fit) return f.value("code", std::string("withheld"));
  }
  return std::nullopt;
}

// one run's model of a domain: the newest done job's
struct Fit {
  const json* result = nullptr;
  const json* model = nullptr;
};

std::optional<Fit> fit_of(const ReportRun& r, const std::string& domain) {
  const ReportJob* best = nullptr;
  for (const auto& j : r.jobs)
    if (j.domain == domain && j.status == "done" && (!best || j.id > best->id)) best = &j;
  if (!best) return std::nullopt;
  const json* m = model_of(best->result, domain);
  if (!m) return std::nullopt;
  return Fit{&best->result, m};
}

// the tables of one participant, and the per-participant values the overall rows summarise
struct Tables {
  json table1 = json::array(), table2 = json::array(), table3 = json::array(), manual_control = json::array();
};

// ---- manual control ----

// the quantities of a manual-control row: where each comes from and its unit
struct McQuantity {
  const char* name;
  const char* model;  // nullptr: the crossover the analysis measured; else the model's params
  const char* param;
};
constexpr McQuantity kMcQuantities[] = {
    {"omega_c", nullptr, "omega_c"},       {"phase_margin_deg", nullptr, "phase_margin_deg"},
    {"tau_e", "crossover", "tau_e"},       {"K_p", "precision", "K_p"},
    {"T_L", "precision", "T_L"},           {"tau", "precision", "tau"},
    {"omega_nm", "precision", "omega_nm"},
};

std::string mc_unit(const std::string& q, const std::string& mode) {
  if (q == "omega_c" || q == "omega_nm") return "rad/s";
  if (q == "phase_margin_deg") return "deg";
  if (q == "K_p") return mode == "psi" ? "deg/deg" : "deg/m";
  return "s";
}

// the run's manual_control document: the newest done job's whose result has one (null there:
// the analysis failed, so the run has none)
const json* manual_control_of(const ReportRun& r) {
  const ReportJob* best = nullptr;
  for (const auto& j : r.jobs)
    if (j.status == "done" && j.result.is_object() && j.result.contains("manual_control") &&
        j.result["manual_control"].is_object() && (!best || j.id > best->id))
      best = &j;
  return best ? &best->result["manual_control"] : nullptr;
}

// one quantity of a mode of a manual_control document: its value and (a model parameter) the
// fit's own interval, or why it is not a result
struct McValue {
  std::optional<double> value;
  json ci = nullptr;
  std::string excluded;  // "" (a value), or no_crossover | fit_failed | at_bound | missing
};

McValue mc_value(const json& mode, const McQuantity& q) {
  McValue v;
  if (!q.model) {
    const json cr = mode.value("crossover", json(nullptr));
    if (!cr.is_object() || !cr.value("found", false)) {
      v.excluded = "no_crossover";
      return v;
    }
    v.value = number_at(cr, {q.param});
    if (!v.value) v.excluded = "missing";
    return v;
  }
  // (a pointer into the document itself: value() would return a copy that dies with the loop)
  const json* model = nullptr;
  if (mode.contains("models") && mode["models"].is_array())
    for (const auto& m : mode["models"])
      if (m.is_object() && m.value("model", "") == q.model && m.value("domain", "") == "frequency") model = &m;
  if (!model) {
    v.excluded = "missing";
    return v;
  }
  if (!model->value("ok", false)) {
    v.excluded = "fit_failed";
    return v;
  }
  const json p = model->contains("params") && (*model)["params"].is_object()
                     ? (*model)["params"].value(q.param, json(nullptr))
                     : json(nullptr);
  if (!p.is_object() || !number_at(p, {"value"})) {
    v.excluded = "missing";
    return v;
  }
  if (p.value("at_bound", false)) {
    v.excluded = "at_bound";
    return v;
  }
  v.value = number_at(p, {"value"});
  const json ci = p.value("ci", json(nullptr));
  if (ci.is_array() && ci.size() == 2 && ci[0].is_number() && ci[1].is_number()) v.ci = ci;
  return v;
}

// key of a row across participants: camera/domain/mode (table 3: camera/mode)
using Key = std::string;
struct Pooled {
  std::map<std::string, std::vector<double>> values;  // quantity -> one value per participant
  std::int64_t runs = 0;
  std::size_t participants = 0;  // participants with at least one run in the row
  std::map<std::string, std::int64_t> withheld;  // gain -> runs whose value a flag withheld
  std::set<std::string> reasons;                 // the withholding flags' codes
};

void add_value(Pooled& p, const std::string& q, const json& v) {
  if (v.is_number()) p.values[q].push_back(v.get<double>());
}

// the manual-control rows of one participant and camera (camera/mode keys into pool)
void manual_control_rows(const std::string& camera, const std::vector<const ReportRun*>& cam, json& rows,
                         std::map<Key, Pooled>& pool) {
  std::vector<const json*> docs;
  for (const ReportRun* r : cam)
    if (const json* mc = manual_control_of(*r)) docs.push_back(mc);
  for (const char* mode_name : kModes) {
    const std::string mode = mode_name;
    std::vector<const json*> modes;
    for (const json* mc : docs)
      if (mc->contains("modes") && (*mc)["modes"].is_object() && (*mc)["modes"].contains(mode) &&
          (*mc)["modes"][mode].is_object())
        modes.push_back(&(*mc)["modes"][mode]);
    if (modes.empty()) continue;
    json row = {{"camera", camera}, {"mode", mode}, {"domain", "frequency"}};
    json units = json::object(), excluded = json::object();
    std::set<std::string> reasons;
    Pooled& p = pool[camera + "/" + mode];
    for (const McQuantity& q : kMcQuantities) {
      std::vector<double> v;
      std::int64_t out = 0;
      json one_ci = nullptr;
      for (const json* m : modes) {
        McValue x = mc_value(*m, q);
        if (!x.value) {
          ++out;
          reasons.insert(x.excluded);
          continue;
        }
        v.push_back(*x.value);
        one_ci = x.ci;
      }
      const Stat st = summarise(v);
      row[q.name] = mean_or_null(st);
      // one run: the fit's own interval (the crossover has an se, no interval); several: the t
      // interval of their mean
      row[std::string(q.name) + "_ci95"] = st.n == 1 && modes.size() == 1 ? one_ci : ci_or_null(st);
      units[q.name] = mc_unit(q.name, mode);
      excluded[q.name] = out;
      add_value(p, q.name, row[q.name]);
      p.withheld[q.name] += out;
    }
    row["units"] = units;
    row["runs"] = modes.size();
    row["excluded"] = excluded;
    row["excluded_reasons"] = std::vector<std::string>(reasons.begin(), reasons.end());
    p.reasons.insert(reasons.begin(), reasons.end());
    p.runs += std::int64_t(modes.size());
    ++p.participants;
    rows.push_back(std::move(row));
  }
}

Tables participant_tables(const std::vector<std::string>& cameras, const std::vector<const ReportRun*>& runs,
                          std::map<Key, Pooled>& pool1, std::map<Key, Pooled>& pool2, std::map<Key, Pooled>& pool3,
                          std::map<Key, Pooled>& pool_mc) {
  Tables t;
  for (const auto& camera : cameras) {
    std::vector<const ReportRun*> cam;
    for (const ReportRun* r : runs)
      if (r->camera == camera && r->status == "completed") cam.push_back(r);
    for (const char* domain : kDomains) {
      std::vector<Fit> fits;
      for (const ReportRun* r : cam)
        if (auto f = fit_of(*r, domain)) fits.push_back(*f);
      for (int i = 0; i < 3; ++i) {
        const std::string mode = kModes[i];
        const Key key = camera + "/" + domain + "/" + mode;
        json row1 = {{"camera", camera}, {"domain", domain}, {"mode", mode}};
        json units = json::object();
        json withheld = json::object();
        std::set<std::string> reasons;
        for (const char* gain : kGains) {
          std::vector<double> v;
          int held = 0;
          for (const Fit& f : fits) {
            if (auto why = withheld_by(*f.result, *f.model, gain, mode)) {
              reasons.insert(*why);
              ++held;
              continue;
            }
            if (auto x = number_at(*f.model, {"pid", gain, kModes[i]})) v.push_back(*x);
          }
          withheld[gain] = held;
          const Stat s = summarise(v);
          row1[gain] = mean_or_null(s);
          json ci = ci_or_null(s);
          if (s.n == 1 && fits.size() == 1 && held == 0 && std::string(domain) == "time")
            ci = fit_interval(*fits[0].result, std::string(gain) + "_" + mode);
          row1[std::string(gain) + "_ci95"] = ci;
          units[gain] = gain_unit(gain, mode);
        }
        row1["units"] = units;
        row1["runs"] = fits.size();
        row1["withheld"] = withheld;
        row1["withheld_reasons"] = std::vector<std::string>(reasons.begin(), reasons.end());
        json row2 = {{"camera", camera}, {"domain", domain}, {"mode", mode}};
        for (const char* q : {"mse_identified", "mse_non_identified"}) {
          std::vector<double> v;
          for (const Fit& f : fits)
            if (auto x = number_at(*f.model, {"metrics", q, kModes[i]})) v.push_back(*x);
          row2[q] = mean_or_null(summarise(v));
        }
        row2["unit"] = mse_unit(mode);
        row2["runs"] = fits.size();
        if (!fits.empty()) {
          Pooled& p1 = pool1[key];
          for (const char* gain : kGains) {
            add_value(p1, gain, row1[gain]);
            p1.withheld[gain] += row1["withheld"][gain].get<std::int64_t>();
          }
          p1.reasons.insert(reasons.begin(), reasons.end());
          p1.runs += std::int64_t(fits.size());
          ++p1.participants;
          Pooled& p2 = pool2[key];
          for (const char* q : {"mse_identified", "mse_non_identified"}) add_value(p2, q, row2[q]);
          p2.runs += std::int64_t(fits.size());
          ++p2.participants;
        }
        t.table1.push_back(std::move(row1));
        t.table2.push_back(std::move(row2));
      }
    }
    // Table 3: the time-domain model over the whole run
    std::vector<Fit> fits;
    for (const ReportRun* r : cam)
      if (auto f = fit_of(*r, "time")) fits.push_back(*f);
    for (int i = 0; i < 3; ++i) {
      const std::string mode = kModes[i];
      std::vector<double> v;
      std::int64_t withheld3 = 0;
      std::set<std::string> reasons3;
      for (const Fit& f : fits) {
        if (auto x = number_at(*f.model, {"metrics", "mse_run", kModes[i]})) {
          v.push_back(*x);
        } else if (auto why = withheld_by(*f.result, *f.model, "K_P", mode)) {
          // a mode the data withheld is not fitted: the model has no MSE of it
          ++withheld3;
          reasons3.insert(*why);
        }
      }
      json row3 = {{"camera", camera}, {"mode", mode}, {"domain", "time"}, {"mse", mean_or_null(summarise(v))},
                   {"unit", mse_unit(mode)}, {"runs", fits.size()}, {"withheld", withheld3},
                   {"withheld_reasons", std::vector<std::string>(reasons3.begin(), reasons3.end())}};
      if (!fits.empty()) {
        Pooled& p3 = pool3[camera + "/" + mode];
        add_value(p3, "mse", row3["mse"]);
        p3.runs += std::int64_t(fits.size());
        ++p3.participants;
      }
      t.table3.push_back(std::move(row3));
    }
    manual_control_rows(camera, cam, t.manual_control, pool_mc);
  }
  return t;
}

// the overall row's statistics of one quantity: q (mean), q_sd, q_ci95
void put_overall(json& row, const Pooled* p, const std::string& q) {
  static const std::vector<double> none;
  const std::vector<double>* v = &none;
  if (p) {
    const auto it = p->values.find(q);
    if (it != p->values.end()) v = &it->second;
  }
  const Stat s = summarise(*v);
  row[q] = mean_or_null(s);
  row[q + "_sd"] = sd_or_null(s);
  row[q + "_ci95"] = ci_or_null(s);
}

const Pooled* find(const std::map<Key, Pooled>& m, const Key& k) {
  const auto it = m.find(k);
  return it == m.end() ? nullptr : &it->second;
}

}  // namespace

double t975(int df) {
  // Student's t, 97.5% quantile, df = 1..30; beyond, the Cornish-Fisher expansion about the
  // normal quantile (within 1e-4 at df = 30, better above)
  static constexpr double kTable[30] = {12.7062, 4.3027, 3.1824, 2.7764, 2.5706, 2.4469, 2.3646, 2.3060,
                                        2.2622,  2.2281, 2.2010, 2.1788, 2.1604, 2.1448, 2.1314, 2.1199,
                                        2.1098,  2.1009, 2.0930, 2.0860, 2.0796, 2.0739, 2.0687, 2.0639,
                                        2.0595,  2.0555, 2.0518, 2.0484, 2.0452, 2.0423};
  if (df < 1) return std::nan("");
  if (df <= 30) return kTable[df - 1];
  const double z = 1.959964, n = double(df);
  return z + (z * z * z + z) / (4 * n) + (5 * std::pow(z, 5) + 16 * z * z * z + 3 * z) / (96 * n * n);
}

json report(const std::vector<std::string>& cameras, const std::vector<std::string>& participants,
            const std::vector<ReportRun>& runs) {
  std::map<Key, Pooled> pool1, pool2, pool3, pool_mc;
  json parts = json::array();
  std::int64_t pending = 0, failed = 0;
  for (const auto& code : participants) {
    std::vector<const ReportRun*> mine;
    for (const auto& r : runs)
      if (r.participant == code) mine.push_back(&r);
    Tables t = participant_tables(cameras, mine, pool1, pool2, pool3, pool_mc);
    json jobs = {{"queued", 0}, {"running", 0}, {"done", 0}, {"failed", 0}, {"cancelled", 0}};
    std::int64_t completed = 0;
    for (const ReportRun* r : mine) {
      if (r->status != "completed") continue;
      ++completed;
      for (const auto& j : r->jobs) {
        if (jobs.contains(j.status)) jobs[j.status] = jobs[j.status].get<std::int64_t>() + 1;
        if (j.status == "queued" || j.status == "running") ++pending;
        if (j.status == "failed") ++failed;
      }
    }
    parts.push_back({{"code", code},
                     {"runs_completed", completed},
                     {"jobs", jobs},
                     {"table1", std::move(t.table1)},
                     {"table2", std::move(t.table2)},
                     {"table3", std::move(t.table3)},
                     {"manual_control", std::move(t.manual_control)}});
  }

  json o1 = json::array(), o2 = json::array(), o3 = json::array(), omc = json::array();
  for (const auto& camera : cameras) {
    for (const char* domain : kDomains) {
      for (const char* mode : kModes) {
        const Key key = camera + "/" + domain + "/" + mode;
        const Pooled* p1 = find(pool1, key);
        json row1 = {{"camera", camera}, {"domain", domain}, {"mode", mode}};
        json units = json::object();
        for (const char* gain : kGains) {
          put_overall(row1, p1, gain);
          units[gain] = gain_unit(gain, mode);
        }
        row1["units"] = units;
        row1["runs"] = p1 ? p1->runs : 0;
        row1["participants"] = p1 ? p1->participants : 0;
        json held = json::object();
        for (const char* gain : kGains) {
          const auto it = p1 ? p1->withheld.find(gain) : std::map<std::string, std::int64_t>::const_iterator{};
          held[gain] = p1 && it != p1->withheld.end() ? it->second : 0;
        }
        row1["withheld"] = held;
        row1["withheld_reasons"] =
            p1 ? std::vector<std::string>(p1->reasons.begin(), p1->reasons.end()) : std::vector<std::string>{};
        o1.push_back(std::move(row1));
        const Pooled* p2 = find(pool2, key);
        json row2 = {{"camera", camera}, {"domain", domain}, {"mode", mode}};
        put_overall(row2, p2, "mse_identified");
        put_overall(row2, p2, "mse_non_identified");
        row2["unit"] = mse_unit(mode);
        row2["runs"] = p2 ? p2->runs : 0;
        row2["participants"] = p2 ? p2->participants : 0;
        o2.push_back(std::move(row2));
      }
    }
    for (const char* mode : kModes) {
      const Pooled* p3 = find(pool3, camera + "/" + mode);
      json row3 = {{"camera", camera}, {"mode", mode}, {"domain", "time"}};
      put_overall(row3, p3, "mse");
      row3["unit"] = mse_unit(mode);
      row3["runs"] = p3 ? p3->runs : 0;
      row3["participants"] = p3 ? p3->participants : 0;
      o3.push_back(std::move(row3));
    }
    for (const char* mode : kModes) {
      const Pooled* p = find(pool_mc, camera + "/" + mode);
      if (!p) continue;  // no participant has a run with manual_control here
      json row = {{"camera", camera}, {"mode", mode}, {"domain", "frequency"}};
      json units = json::object(), excluded = json::object();
      for (const McQuantity& q : kMcQuantities) {
        put_overall(row, p, q.name);
        units[q.name] = mc_unit(q.name, mode);
        const auto it = p->withheld.find(q.name);
        excluded[q.name] = it != p->withheld.end() ? it->second : 0;
      }
      row["units"] = units;
      row["runs"] = p->runs;
      row["participants"] = p->participants;
      row["excluded"] = excluded;
      row["excluded_reasons"] = std::vector<std::string>(p->reasons.begin(), p->reasons.end());
      omc.push_back(std::move(row));
    }
  }
  return {{"participants", std::move(parts)},
          {"overall",
           {{"table1", std::move(o1)},
            {"table2", std::move(o2)},
            {"table3", std::move(o3)},
            {"manual_control", std::move(omc)}}},
          {"pending_jobs", pending},
          {"failed_jobs", failed}};
}

void add_tlx(json& report, const std::vector<std::string>& cameras, const std::vector<std::string>& participants,
             const std::vector<TlxAnswer>& answers) {
  static const char* kScales[] = {"mental", "physical", "temporal", "performance", "effort", "frustration"};
  auto mean = [](const std::vector<double>& v) -> json {
    if (v.empty()) return nullptr;
    double s = 0;
    for (double x : v) s += x;
    return s / double(v.size());
  };
  // per participant and camera: the means of their answers
  struct Cell {
    json raw, weighted;
    std::map<std::string, json> scales;
    std::int64_t n = 0;
  };
  std::map<std::pair<std::string, std::string>, Cell> cells;
  for (const auto& who : participants)
    for (const auto& camera : cameras) {
      std::vector<double> raw, weighted;
      std::map<std::string, std::vector<double>> scales;
      std::int64_t n = 0;
      for (const auto& a : answers) {
        if (a.participant != who || a.camera != camera) continue;
        ++n;
        if (a.raw) raw.push_back(*a.raw);
        if (a.weighted) weighted.push_back(*a.weighted);
        for (const auto& kv : a.subscales) scales[kv.first].push_back(kv.second);
      }
      Cell c;
      c.raw = mean(raw);
      c.weighted = mean(weighted);
      for (const char* sc : kScales) c.scales[sc] = mean(scales[sc]);
      c.n = n;
      cells[{who, camera}] = std::move(c);
    }
  json& parts = report["participants"];
  for (auto& p : parts) {
    const std::string who = p.value("code", "");
    json rows = json::array();
    for (const auto& camera : cameras) {
      const Cell& c = cells[{who, camera}];
      json sub = json::object();
      for (const char* sc : kScales) sub[sc] = c.scales.at(sc);
      rows.push_back({{"camera", camera}, {"raw_tlx", c.raw}, {"weighted_tlx", c.weighted}, {"subscales", sub},
                      {"answers", c.n}});
    }
    p["tlx"] = std::move(rows);
  }
  json overall = json::array();
  for (const auto& camera : cameras) {
    std::vector<double> raw, weighted;
    std::map<std::string, std::vector<double>> scales;
    std::int64_t n = 0, people = 0;
    for (const auto& who : participants) {
      const Cell& c = cells[{who, camera}];
      if (c.n == 0) continue;
      ++people;
      n += c.n;
      if (c.raw.is_number()) raw.push_back(c.raw.get<double>());
      if (c.weighted.is_number()) weighted.push_back(c.weighted.get<double>());
      for (const char* sc : kScales)
        if (c.scales.at(sc).is_number()) scales[sc].push_back(c.scales.at(sc).get<double>());
    }
    json row = {{"camera", camera}};
    const Stat r = summarise(raw), w = summarise(weighted);
    row["raw_tlx"] = mean_or_null(r);
    row["raw_tlx_sd"] = sd_or_null(r);
    row["raw_tlx_ci95"] = ci_or_null(r);
    row["weighted_tlx"] = mean_or_null(w);
    row["weighted_tlx_sd"] = sd_or_null(w);
    row["weighted_tlx_ci95"] = ci_or_null(w);
    json sub = json::object();
    for (const char* sc : kScales) sub[sc] = mean_or_null(summarise(scales[sc]));
    row["subscales"] = std::move(sub);
    row["participants"] = people;
    row["answers"] = n;
    overall.push_back(std::move(row));
  }
  report["overall"]["tlx"] = overall;
  report["tlx"] = std::move(overall);
}

namespace {

// a CSV field: numbers in their shortest form that reads back exactly, text quoted when it needs it
std::string csv_field(const json& v) {
  if (v.is_null()) return "";
  if (v.is_number()) return v.dump();
  const std::string s = v.is_string() ? v.get<std::string>() : v.dump();
  if (s.find_first_of(",\"\n\r") == std::string::npos) return s;
  std::string out = "\"";
  for (char c : s) out += c == '"' ? std::string("\"\"") : std::string(1, c);
  return out + "\"";
}

void csv_line(std::string& out, std::initializer_list<json> fields) {
  bool first = true;
  for (const auto& f : fields) {
    if (!first) out += ',';
    out += csv_field(f);
    first = false;
  }
  out += '\n';
}

json ci_end(const json& ci, int i) { return ci.is_array() && ci.size() == 2 ? ci[std::size_t(i)] : json(nullptr); }

void csv_rows(std::string& out, const std::string& who, const json& tables, bool overall) {
  const json none = nullptr;
  for (const auto& r : tables.value("table1", json::array()))
    for (const char* gain : kGains) {
      const std::string g = gain;
      const json ci = r.value(g + "_ci95", none);
      csv_line(out, {"table1", who, r["camera"], r["domain"], r["mode"], g, r.value(g, none),
                     overall ? r.value(g + "_sd", none) : none, ci_end(ci, 0), ci_end(ci, 1),
                     r["units"].value(g, ""), r["runs"], overall ? r.value("participants", none) : json(1)});
    }
  for (const auto& r : tables.value("table2", json::array()))
    for (const char* q : {"mse_identified", "mse_non_identified"}) {
      const std::string k = q;
      const json ci = overall ? r.value(k + "_ci95", none) : none;
      csv_line(out, {"table2", who, r["camera"], r["domain"], r["mode"], k, r.value(k, none),
                     overall ? r.value(k + "_sd", none) : none, ci_end(ci, 0), ci_end(ci, 1), r["unit"], r["runs"],
                     overall ? r.value("participants", none) : json(1)});
    }
  for (const auto& r : tables.value("table3", json::array())) {
    const json ci = overall ? r.value("mse_ci95", none) : none;
    csv_line(out, {"table3", who, r["camera"], r["domain"], r["mode"], "mse", r.value("mse", none),
                   overall ? r.value("mse_sd", none) : none, ci_end(ci, 0), ci_end(ci, 1), r["unit"], r["runs"],
                   overall ? r.value("participants", none) : json(1)});
  }
  for (const auto& r : tables.value("tlx", json::array())) {
    for (const char* q : {"raw_tlx", "weighted_tlx"}) {
      const std::string k = q;
      const json ci = overall ? r.value(k + "_ci95", none) : none;
      csv_line(out, {"tlx", who, r["camera"], "", "", k, r.value(k, none), overall ? r.value(k + "_sd", none) : none,
                     ci_end(ci, 0), ci_end(ci, 1), "", r.value("answers", none),
                     overall ? r.value("participants", none) : json(1)});
    }
    const json subscales = r.value("subscales", json::object());  // (items() of a temporary would dangle)
    for (const auto& sc : subscales.items())
      csv_line(out, {"tlx", who, r["camera"], "", "", sc.key(), sc.value(), none, none, none, "",
                     r.value("answers", none), overall ? r.value("participants", none) : json(1)});
  }
  for (const auto& r : tables.value("manual_control", json::array()))
    for (const McQuantity& q : kMcQuantities) {
      const std::string k = q.name;
      const json ci = r.value(k + "_ci95", none);
      csv_line(out, {"manual_control", who, r["camera"], r["domain"], r["mode"], k, r.value(k, none),
                     overall ? r.value(k + "_sd", none) : none, ci_end(ci, 0), ci_end(ci, 1),
                     r["units"].value(k, ""), r["runs"], overall ? r.value("participants", none) : json(1)});
    }
}

}  // namespace

std::string report_csv(const json& report) {
  std::string out =
      "table,participant,camera,domain,mode,quantity,value,sd,ci95_lo,ci95_hi,unit,runs,participants\n";
  for (const auto& p : report.value("participants", json::array()))
    csv_rows(out, p.value("code", ""), p, false);
  csv_rows(out, "overall", report.value("overall", json::object()), true);
  return out;
}

}  // namespace rovlab::app

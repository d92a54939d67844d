// Strict JSON documents for vehicles and scenarios; see documents.hpp.
#include "rovlab/io/documents.hpp"

#include <algorithm>
#include <cmath>
#include <functional>
#include <memory>
#include <mutex>
#include <set>
#include <unordered_map>

#include "rovlab/core/kinematics.hpp"
#include "rovlab/io/embedded.hpp"
#include "rovlab/io/json_parse.hpp"

namespace rovlab::io {

using nlohmann::json;

namespace {

std::string type_name(const json& j) {
  switch (j.type()) {
    case json::value_t::null: return "null";
    case json::value_t::boolean: return "a boolean";
    case json::value_t::string: return "a string";
    case json::value_t::array: return "an array";
    case json::value_t::object: return "an object";
    default: return "a number";
  }
}

// A view of one JSON object that remembers which keys were read, so that unknown keys are
// refused by finish(). Every accessor names the field as a JSON pointer in its error.
class Obj {
 public:
  Obj(const json& j, std::string path) : j_(j), path_(std::move(path)) {
    if (!j_.is_object()) throw DocumentError(path_, "must be an object, not " + type_name(j_));
  }
  std::string field(const std::string& key) const { return path_ + "/" + key; }
  bool has(const std::string& key) const { return j_.contains(key); }
  const json* get(const std::string& key) {
    seen_.insert(key);
    auto it = j_.find(key);
    return it == j_.end() ? nullptr : &*it;
  }
  const json& need(const std::string& key) {
    const json* v = get(key);
    if (!v) throw DocumentError(field(key), "is required");
    return *v;
  }
  double number(const std::string& key, double fallback, bool required = false) {
    const json* v = required ? &need(key) : get(key);
    if (!v) return fallback;
    return as_number(*v, field(key));
  }
  std::string string(const std::string& key, const std::string& fallback, bool required = false) {
    const json* v = required ? &need(key) : get(key);
    if (!v) return fallback;
    if (!v->is_string()) throw DocumentError(field(key), "must be a string, not " + type_name(*v));
    return v->get<std::string>();
  }
  bool boolean(const std::string& key, bool fallback) {
    const json* v = get(key);
    if (!v) return fallback;
    if (!v->is_boolean()) throw DocumentError(field(key), "must be true or false, not " + type_name(*v));
    return v->get<bool>();
  }
  std::uint64_t seed(const std::string& key, std::uint64_t fallback) {
    const json* v = get(key);
    if (!v) return fallback;
    if (!v->is_number_unsigned() && !(v->is_number_integer() && v->get<std::int64_t>() >= 0))
      throw DocumentError(field(key), "must be a non-negative integer");
    return v->get<std::uint64_t>();
  }
  template <int N>
  Eigen::Matrix<double, N, 1> vec(const std::string& key, const Eigen::Matrix<double, N, 1>& fallback,
                                  bool required = false, bool scalar_ok = false) {
    const json* v = required ? &need(key) : get(key);
    if (!v) return fallback;
    return as_vec<N>(*v, field(key), scalar_ok);
  }
  // refuse keys that were never read
  void finish() const {
    for (auto it = j_.begin(); it != j_.end(); ++it)
      if (!seen_.count(it.key())) throw DocumentError(field(it.key()), "is not a known field");
  }

  static double as_number(const json& v, const std::string& f) {
    if (!v.is_number()) throw DocumentError(f, "must be a number, not " + type_name(v));
    const double d = v.get<double>();
    if (!std::isfinite(d)) throw DocumentError(f, "must be a finite number");
    return d;
  }
  template <int N>
  static Eigen::Matrix<double, N, 1> as_vec(const json& v, const std::string& f, bool scalar_ok) {
    Eigen::Matrix<double, N, 1> out;
    if (scalar_ok && v.is_number()) {
      out.setConstant(as_number(v, f));
      return out;
    }
    if (!v.is_array() || v.size() != std::size_t(N))
      throw DocumentError(f, "must be an array of " + std::to_string(N) + " numbers" +
                                 (scalar_ok ? " (or one number for all)" : ""));
    for (int i = 0; i < N; ++i) out(i) = as_number(v[std::size_t(i)], f + "/" + std::to_string(i));
    return out;
  }

 private:
  const json& j_;
  std::string path_;
  std::set<std::string> seen_;
};

json vec_json(const Eigen::VectorXd& v) {
  json a = json::array();
  for (Eigen::Index i = 0; i < v.size(); ++i) a.push_back(v(i));
  return a;
}

VehicleParams parse_vehicle_at(const json& doc, const std::string& at) {
  Obj o(doc, at);
  VehicleParams p;
  p.name = o.string("name", "", true);
  if (p.name.empty()) throw DocumentError(o.field("name"), "must not be empty");
  o.string("description", "");
  if (const json* src = o.get("sources"); src && !src->is_object())
    throw DocumentError(o.field("sources"), "must be an object of source notes");
  if (const json* env = o.get("environment")) {
    Obj e(*env, o.field("environment"));
    p.g = e.number("g", p.g);
    p.rho = e.number("rho", p.rho);
    e.finish();
  }
  {
    Obj rb(o.need("rigid_body"), o.field("rigid_body"));
    p.mass = rb.number("mass", 0, true);
    p.volume = rb.number("volume", 0, true);
    p.inertia = rb.vec<3>("inertia", Vec3::Zero(), true);
    p.products = rb.vec<3>("products", Vec3::Zero());
    p.r_g = rb.vec<3>("r_g", Vec3::Zero());
    p.r_b = rb.vec<3>("r_b", Vec3::Zero());
    rb.finish();
  }
  p.added_mass = o.vec<6>("added_mass", Vec6::Zero(), true);
  p.d_lin = o.vec<6>("damping_linear", Vec6::Zero(), true);
  p.d_quad = o.vec<6>("damping_quadratic", Vec6::Zero(), true);
  const json& thr = o.need("thrusters");
  if (!thr.is_array()) throw DocumentError(o.field("thrusters"), "must be an array of thrusters");
  for (std::size_t i = 0; i < thr.size(); ++i) {
    Obj t(thr[i], o.field("thrusters") + "/" + std::to_string(i));
    ThrusterParams tp;
    tp.name = t.string("name", "T" + std::to_string(i + 1));
    tp.position = t.vec<3>("position", Vec3::Zero(), true);
    tp.direction = t.vec<3>("direction", Vec3::Zero(), true);
    tp.f_min = t.number("f_min", 0, true);
    tp.f_max = t.number("f_max", 0, true);
    t.finish();
    p.thrusters.push_back(tp);
  }
  o.finish();
  return p;
}

// build the model, reporting physics errors at their place in the document
std::shared_ptr<const VehicleModel> build_vehicle(VehicleParams p, const std::string& at) {
  try {
    return std::make_shared<const VehicleModel>(std::move(p));
  } catch (const ModelError& e) {
    const std::string what = e.what();
    throw DocumentError(at + e.field(), what.substr(e.field().size() + 2));
  }
}

std::string model_reason(const ModelError& e) {
  const std::string what = e.what();
  return what.substr(e.field().size() + 2);
}

}  // namespace

json parse_json_text(const std::string& text) {
  try {
    return parse_json(text);
  } catch (const JsonParseError& e) {
    // "it is not valid JSON (...)", "it nests ... deeper than 64 levels (the limit)"
    throw DocumentError("/", std::string(e.what()).substr(3));
  }
}

VehicleParams parse_vehicle(const json& doc) { return parse_vehicle_at(doc, ""); }

json vehicle_to_json(const VehicleParams& p) {
  json thr = json::array();
  for (const auto& t : p.thrusters)
    thr.push_back({{"name", t.name}, {"position", vec_json(t.position)}, {"direction", vec_json(t.direction)},
                   {"f_min", t.f_min}, {"f_max", t.f_max}});
  return {{"name", p.name},
          {"environment", {{"g", p.g}, {"rho", p.rho}}},
          {"rigid_body",
           {{"mass", p.mass}, {"volume", p.volume}, {"inertia", vec_json(p.inertia)}, {"products", vec_json(p.products)},
            {"r_g", vec_json(p.r_g)}, {"r_b", vec_json(p.r_b)}}},
          {"added_mass", vec_json(p.added_mass)},
          {"damping_linear", vec_json(p.d_lin)},
          {"damping_quadratic", vec_json(p.d_quad)},
          {"thrusters", thr}};
}

Catalog::Catalog() {
  for (const auto& f : embedded_vehicles()) {
    json doc = parse_json(f.contents);
    const std::string name = doc.at("name").get<std::string>();
    models_[name] = build_vehicle(parse_vehicle(doc), "");
    vehicles_[name] = std::move(doc);
  }
  for (const auto& f : embedded_scenarios()) {
    json doc = parse_json(f.contents);
    const std::string name = doc.at("name").get<std::string>();
    scenarios_[name] = std::move(doc);
  }
  default_scenario_ = "paper_marks_inboard";
}

const Catalog& Catalog::builtin() {
  static const Catalog catalog;  // built once, immutable afterwards
  return catalog;
}

std::shared_ptr<const VehicleModel> Catalog::vehicle(const std::string& name) const {
  auto it = models_.find(name);
  if (it == models_.end()) throw DocumentError("/vehicle", "'" + name + "' is not a known vehicle preset");
  return it->second;
}

const json& Catalog::vehicle_document(const std::string& name) const {
  auto it = vehicles_.find(name);
  if (it == vehicles_.end()) throw DocumentError("/vehicle", "'" + name + "' is not a known vehicle preset");
  return it->second;
}

const json& Catalog::scenario_document(const std::string& name) const {
  auto it = scenarios_.find(name);
  if (it == scenarios_.end()) throw DocumentError("/scenario", "'" + name + "' is not a known scenario preset");
  return it->second;
}

std::vector<std::string> Catalog::vehicle_names() const {
  std::vector<std::string> v;
  for (const auto& [k, _] : vehicles_) v.push_back(k);
  return v;
}

std::vector<std::string> Catalog::scenario_names() const {
  std::vector<std::string> v;
  for (const auto& [k, _] : scenarios_) v.push_back(k);
  return v;
}

namespace {
// a disturbance's random part (sigma, time_constant) from its object: current and cable alike
void read_gauss_markov(Obj& o, GaussMarkovParams& p) {
  p.sigma = o.number("sigma", p.sigma);
  p.time_constant = o.number("time_constant", p.time_constant);
}

// The scenarios parsed from one mission share its intended path (and a multisine's design):
// built once, read only, and kept while a parsed scenario holds it. A study's participants run
// the same trials, and a batch runs one scenario many times, so a server with 1,000 live sessions
// holds a few paths instead of 1,000 (a marks path of the paper's presets is 0.35 MB; a random
// path's grows with the run's duration), and the frames of its sessions read one table.
// `key` is everything the build reads: the mission object as given and the scenario's fields
// the builder takes (duration, control period). Equal keys build equal objects (the builders are
// deterministic); a key that differs only in spelling ("1" and "1.0") builds its own.
template <class T>
std::shared_ptr<const T> shared_build(const std::string& key, const std::function<T()>& build) {
  // one table per kind of object, for the process
  static std::mutex mutex;
  static std::unordered_map<std::string, std::weak_ptr<const T>> by_key;
  static std::size_t prune_at = 64;
  {
    const std::lock_guard<std::mutex> lock(mutex);
    if (auto it = by_key.find(key); it != by_key.end())
      if (auto held = it->second.lock()) return held;
  }
  // outside the lock: a multisine design's phase search takes a while, and a failure (ModelError)
  // leaves nothing behind
  auto made = std::make_shared<const T>(build());
  const std::lock_guard<std::mutex> lock(mutex);
  if (by_key.size() >= prune_at) {  // the expired go, at amortised O(1) per insertion
    for (auto it = by_key.begin(); it != by_key.end();) it = it->second.expired() ? by_key.erase(it) : std::next(it);
    prune_at = 2 * by_key.size() + 64;
  }
  auto& slot = by_key[key];
  if (auto held = slot.lock()) return held;  // another thread built it meanwhile
  slot = made;
  return made;
}

// the mission object and the one scenario field the builder also reads (0 for none)
std::string build_key(const char* kind, const json& mission, double field = 0) {
  std::string key = kind;
  key += '|';
  key.append(reinterpret_cast<const char*>(&field), sizeof field);
  key += mission.dump();
  return key;
}
}  // namespace

Scenario parse_scenario(const json& doc, const Catalog& catalog) {
  Obj o(doc, "");
  Scenario s;
  s.name = o.string("name", "", true);
  if (s.name.empty()) throw DocumentError("/name", "must not be empty");
  s.description = o.string("description", "");

  // vehicle: a preset name or an inline document
  const json& v = o.need("vehicle");
  if (v.is_string()) s.vehicle = catalog.vehicle(v.get<std::string>());
  else if (v.is_object()) s.vehicle = build_vehicle(parse_vehicle_at(v, "/vehicle"), "/vehicle");
  else throw DocumentError("/vehicle", "must be a preset name or a vehicle document, not " + type_name(v));

  // required, except for a multisine mission, where it defaults to the run-in and the measured
  // periods (set below, once the mission is read)
  const json* duration = o.get("duration");
  if (duration) s.duration = Obj::as_number(*duration, "/duration");
  const std::string camera = o.string("camera", "inboard");
  if (camera == "inboard") s.camera = Camera::kInboard;
  else if (camera == "external") s.camera = Camera::kExternal;
  else throw DocumentError("/camera", "must be \"inboard\" or \"external\"");
  s.video_delay = o.number("video_delay", 0.5);

  if (const json* c = o.get("controller")) {
    Obj co(*c, "/controller");
    s.controller.K_p = co.vec<6>("K_p", s.controller.K_p, false, true);
    s.controller.K_v = co.vec<6>("K_v", s.controller.K_v, false, true);
    s.controller.h = co.number("h", s.controller.h);
    const double sub = co.number("substeps", s.substeps);
    if (sub != std::floor(sub)) throw DocumentError("/controller/substeps", "must be an integer");
    s.substeps = int(std::clamp(sub, -1.0, 1000.0));
    const std::string corr = co.string("correction", "none");
    if (corr == "none") s.controller.correction = ControllerParams::Correction::kNone;
    else if (corr == "printed") s.controller.correction = ControllerParams::Correction::kPrinted;
    else throw DocumentError("/controller/correction", "must be \"none\" or \"printed\"");
    s.controller.correction_sign = co.number("correction_sign", s.controller.correction_sign);
    s.controller.disturbance_observer = co.boolean("disturbance_observer", s.controller.disturbance_observer);
    s.controller.observer_gain = co.number("observer_gain", s.controller.observer_gain);
    const std::string alloc = co.string("allocation", "prioritised");
    if (alloc == "prioritised") s.controller.prioritised_allocation = true;
    else if (alloc == "clip") s.controller.prioritised_allocation = false;
    else throw DocumentError("/controller/allocation", "must be \"prioritised\" or \"clip\"");
    s.controller.max_lead = co.number("max_lead", s.controller.max_lead);
    s.controller.max_lead_psi = co.number("max_lead_psi_deg", s.controller.max_lead_psi / kDeg) * kDeg;
    co.finish();
  }

  if (const json* op = o.get("operator")) {
    Obj p(*op, "/operator");
    auto& m = s.model_operator;
    m.K_P = p.vec<3>("K_P", m.K_P);
    m.K_I = p.vec<3>("K_I", m.K_I);
    m.K_D = p.vec<3>("K_D", m.K_D);
    m.T_dh = p.number("T_dh", m.T_dh);
    m.T_hat_d = p.number("T_hat_d", m.T_hat_d);
    m.T_hat_dh = p.number("T_hat_dh", m.T_hat_dh);
    m.gamma = p.vec<3>("gamma", m.gamma);
    m.delta_max = p.number("delta_max", m.delta_max);
    m.feedforward = p.boolean("feedforward", m.feedforward);
    m.feedforward_gain = p.number("feedforward_gain", m.feedforward_gain);
    m.remnant_std = p.number("remnant_std", m.remnant_std);
    m.remnant_time_constant = p.number("remnant_time_constant", m.remnant_time_constant);
    m.remnant_seed = p.seed("remnant_seed", m.remnant_seed);
    p.finish();
  }

  if (const json* d = o.get("disturbances")) {
    Obj dd(*d, "/disturbances");
    s.disturbances.seed = dd.seed("seed", s.disturbances.seed);
    if (const json* c = dd.get("current")) {
      Obj cc(*c, "/disturbances/current");
      auto& cur = s.disturbances.current;
      cur.constant_ned = cc.vec<3>("constant_ned", cur.constant_ned);
      read_gauss_markov(cc, cur.random);
      cur.vertical_ratio = cc.number("vertical_ratio", cur.vertical_ratio);
      cc.finish();
    }
    if (const json* c = dd.get("cable")) {
      Obj cc(*c, "/disturbances/cable");
      auto& cab = s.disturbances.cable;
      cab.constant_body = cc.vec<6>("constant_body", cab.constant_body);
      read_gauss_markov(cc, cab.random);
      cab.moment_ratio = cc.number("moment_ratio", cab.moment_ratio);
      cc.finish();
    }
    dd.finish();
  }

  if (const json* init = o.get("initial")) {
    Obj io(*init, "/initial");
    Vec6 eta = Vec6::Zero();
    const Vec3 pos = io.vec<3>("position", Vec3::Zero(), true);
    const Vec3 att = io.vec<3>("attitude_deg", Vec3::Zero());
    eta << pos, att * kDeg;
    s.eta0 = eta;
    s.nu0 = io.vec<6>("nu", Vec6::Zero());
    io.finish();
  }

  // the mission
  {
    const json& mission = o.need("mission");
    Obj m(mission, "/mission");
    const std::string type = m.string("type", "", true);
    if (type == "marks") {
      s.mission = MissionKind::kMarks;
      auto& mp = s.marks_mission;
      const json& marks = m.need("marks");
      if (!marks.is_array()) throw DocumentError("/mission/marks", "must be an array of [x, y] marks");
      for (std::size_t i = 0; i < marks.size(); ++i) {
        const auto xy = Obj::as_vec<2>(marks[i], "/mission/marks/" + std::to_string(i), false);
        mp.marks.push_back({xy(0), xy(1)});
      }
      mp.cruise_speed = m.number("cruise_speed", mp.cruise_speed);
      mp.turn_rate = m.number("turn_rate_deg", mp.turn_rate / kDeg) * kDeg;
      mp.reach_radius = m.number("reach_radius", mp.reach_radius);
      mp.depth = m.number("depth", mp.depth);
      m.finish();
      try {
        s.path = shared_build<IntendedPath>(build_key("marks", mission), [&mp] { return build_marks_path(mp); });
      } catch (const ModelError& e) {
        throw DocumentError(e.field(), model_reason(e));
      }
      s.marks = mp.marks;
      s.reach_radius = mp.reach_radius;
    } else if (type == "random") {
      s.mission = MissionKind::kRandom;
      auto& rp = s.random_mission;
      if (!duration) throw DocumentError("/duration", "is required");
      rp.duration = s.duration;
      rp.band_hz = m.number("band_hz", rp.band_hz);
      rp.low_hz = m.number("low_hz", rp.low_hz);
      rp.grid_hz = m.number("grid_hz", rp.grid_hz);
      const double comps = m.number("components", rp.components);
      if (comps != std::floor(comps)) throw DocumentError("/mission/components", "must be an integer");
      rp.components = int(std::clamp(comps, -1.0, 1e6));
      const auto amp = m.vec<2>("amplitude", Eigen::Vector2d(rp.amplitude(0), rp.amplitude(1)));
      rp.amplitude = Vec3(amp(0), amp(1), m.number("amplitude_psi_deg", rp.amplitude(2) / kDeg) * kDeg);
      const auto drift = m.vec<2>("drift", Eigen::Vector2d(rp.drift(0), rp.drift(1)));
      rp.drift = Vec3(drift(0), drift(1), m.number("drift_psi_deg", rp.drift(2) / kDeg) * kDeg);
      rp.depth = m.number("depth", rp.depth);
      rp.seed = m.seed("seed", rp.seed);
      s.reach_radius = m.number("reach_radius", s.reach_radius);
      m.finish();
      try {
        s.path = shared_build<IntendedPath>(build_key("random", mission, rp.duration),
                                            [&rp] { return build_random_path(rp); });
      } catch (const ModelError& e) {
        throw DocumentError(e.field(), model_reason(e));
      }
    } else if (type == "multisine") {
      s.mission = MissionKind::kMultisine;
      auto& mp = s.multisine_mission;
      auto integer = [&m](const std::string& key, int fallback) {
        const double n = m.number(key, fallback);
        if (n != std::floor(n)) throw DocumentError(m.field(key), "must be an integer");
        return int(std::clamp(n, -1.0, 1e6));
      };
      mp.measurement_time = m.number("measurement_time", mp.measurement_time);
      mp.periods = integer("periods", mp.periods);
      mp.run_in = m.number("run_in", mp.run_in);
      mp.band_hz = m.number("band_hz", mp.band_hz);
      mp.components = integer("components", mp.components);
      mp.profile = m.string("profile", mp.profile);
      mp.corner_hz = m.number("corner_hz", mp.corner_hz);
      mp.floor = m.number("floor", mp.floor);
      if (const json* t = m.get("target")) {
        Obj to(*t, "/mission/target");
        mp.target = Vec3(to.number("x", 0.0), to.number("y", 0.0), to.number("psi_deg", 0.0) * kDeg);
        to.finish();
      }
      if (const json* d = m.get("disturbance")) {
        Obj dd(*d, "/mission/disturbance");
        mp.disturbance = Vec3(dd.number("x", 0.0), dd.number("y", 0.0), dd.number("psi", 0.0));
        dd.finish();
      }
      // the design scenario_to_json writes (frequencies, crest factors): output only, so a stored
      // scenario parses again; it is rebuilt from the parameters above, never read
      if (const json* out = m.get("forcing"); out && !out->is_object())
        throw DocumentError("/mission/forcing", "must be an object (it is output only, and ignored)");
      mp.depth = m.number("depth", mp.depth);
      mp.seed = m.seed("seed", mp.seed);
      // the path is sampled at the control period, so the window and the ticks line up
      mp.dt = s.controller.h;
      s.reach_radius = m.number("reach_radius", s.reach_radius);
      m.finish();
      try {
        const std::string key = build_key("multisine", mission, mp.dt);
        s.multisine = shared_build<MultisineForcing>(key, [&mp] { return design_multisine(mp); });
        s.path = shared_build<IntendedPath>(key, [&s] { return build_multisine_path(*s.multisine); });
      } catch (const ModelError& e) {
        throw DocumentError(e.field(), model_reason(e));
      }
      if (!duration) s.duration = s.multisine->duration();
    } else if (type == "open_loop") {
      s.mission = MissionKind::kOpenLoop;
      const json& sched = m.need("schedule");
      if (!sched.is_array() || sched.empty())
        throw DocumentError("/mission/schedule", "must be a non-empty array of {t, tau} steps");
      for (std::size_t i = 0; i < sched.size(); ++i) {
        Obj st(sched[i], "/mission/schedule/" + std::to_string(i));
        OpenLoopStep step;
        step.t = st.number("t", 0, true);
        step.tau = st.vec<6>("tau", Vec6::Zero(), true);
        st.finish();
        s.open_loop.push_back(step);
      }
      s.open_loop_through_thrusters = m.boolean("through_thrusters", false);
      const double depth = m.number("depth", 5.0);
      m.finish();
      if (!s.eta0) {
        Vec6 eta = Vec6::Zero();
        eta(kZ) = depth;
        s.eta0 = eta;
      }
    } else {
      throw DocumentError("/mission/type", "must be \"marks\", \"random\", \"multisine\" or \"open_loop\"");
    }
  }
  if (!duration && s.mission != MissionKind::kMultisine) throw DocumentError("/duration", "is required");
  o.finish();

  // the physics checks of the core, mapped onto the document
  try {
    validate_scenario(s);
  } catch (const ModelError& e) {
    throw DocumentError(e.field(), model_reason(e));
  }
  return s;
}

json multisine_forcing_json(const MultisineForcing& f) {
  static const char* const kMode[3] = {"x", "y", "psi"};
  json target = json::object(), dist = json::object(), crest = json::object();
  json crest_target = json::object(), crest_dist = json::object();
  for (int m = 0; m < 3; ++m) {
    json kt = json::array(), kd = json::array();
    for (const auto& c : f.target[m]) kt.push_back(c.k);
    for (const auto& c : f.disturbance[m]) kd.push_back(c.k);
    target[kMode[m]] = std::move(kt);
    dist[kMode[m]] = std::move(kd);
    crest_target[kMode[m]] = f.target[m].empty() ? json(nullptr) : json(crest_factor(f.target[m], f.p.measurement_time, f.p.dt));
    crest_dist[kMode[m]] =
        f.disturbance[m].empty() ? json(nullptr) : json(crest_factor(f.disturbance[m], f.p.measurement_time, f.p.dt));
  }
  return {{"base_hz", f.base_hz()},
          {"start", f.start()},
          {"periods", f.p.periods},
          {"duration", f.duration()},
          {"target", std::move(target)},
          {"disturbance", std::move(dist)},
          {"crest_factor", {{"target", std::move(crest_target)}, {"disturbance", std::move(crest_dist)}}}};
}

json scenario_to_json(const Scenario& s) {
  const auto& c = s.controller;
  const auto& m = s.model_operator;
  const auto& d = s.disturbances;
  json doc = {
      {"name", s.name},
      {"description", s.description},
      {"vehicle", vehicle_to_json(s.vehicle->params())},
      {"duration", s.duration},
      {"camera", s.camera == Camera::kInboard ? "inboard" : "external"},
      {"video_delay", s.video_delay},
      {"controller",
       {{"K_p", vec_json(c.K_p)}, {"K_v", vec_json(c.K_v)}, {"h", c.h}, {"substeps", s.substeps},
        {"correction", c.correction == ControllerParams::Correction::kPrinted ? "printed" : "none"},
        {"correction_sign", c.correction_sign}, {"disturbance_observer", c.disturbance_observer},
        {"observer_gain", c.observer_gain},
        {"allocation", c.prioritised_allocation ? "prioritised" : "clip"},
        {"max_lead", c.max_lead},
        {"max_lead_psi_deg", c.max_lead_psi / kDeg}}},
      {"operator",
       {{"K_P", vec_json(m.K_P)}, {"K_I", vec_json(m.K_I)}, {"K_D", vec_json(m.K_D)}, {"T_dh", m.T_dh},
        {"T_hat_d", m.T_hat_d}, {"T_hat_dh", m.T_hat_dh}, {"gamma", vec_json(m.gamma)}, {"delta_max", m.delta_max},
        {"feedforward", m.feedforward}, {"feedforward_gain", m.feedforward_gain}, {"remnant_std", m.remnant_std},
        {"remnant_time_constant", m.remnant_time_constant}, {"remnant_seed", m.remnant_seed}}},
      {"disturbances",
       {{"seed", d.seed},
        {"current",
         {{"constant_ned", vec_json(d.current.constant_ned)}, {"sigma", d.current.random.sigma},
          {"time_constant", d.current.random.time_constant}, {"vertical_ratio", d.current.vertical_ratio}}},
        {"cable",
         {{"constant_body", vec_json(d.cable.constant_body)}, {"sigma", d.cable.random.sigma},
          {"time_constant", d.cable.random.time_constant}, {"moment_ratio", d.cable.moment_ratio}}}}}};
  if (s.eta0) {
    const Vec6& e = *s.eta0;
    doc["initial"] = {{"position", {e(0), e(1), e(2)}},
                      {"attitude_deg", {e(3) / kDeg, e(4) / kDeg, e(5) / kDeg}},
                      {"nu", vec_json(s.nu0)}};
  }
  if (s.mission == MissionKind::kMarks) {
    const auto& mp = s.marks_mission;
    json marks = json::array();
    for (const auto& mk : mp.marks) marks.push_back({mk.x, mk.y});
    doc["mission"] = {{"type", "marks"}, {"marks", marks}, {"cruise_speed", mp.cruise_speed},
                      {"turn_rate_deg", mp.turn_rate / kDeg}, {"reach_radius", mp.reach_radius}, {"depth", mp.depth}};
  } else if (s.mission == MissionKind::kRandom) {
    const auto& rp = s.random_mission;
    doc["mission"] = {{"type", "random"},         {"band_hz", rp.band_hz},
                      {"low_hz", rp.low_hz},      {"grid_hz", rp.grid_hz},
                      {"components", rp.components},
                      {"amplitude", {rp.amplitude(0), rp.amplitude(1)}},
                      {"amplitude_psi_deg", rp.amplitude(2) / kDeg},
                      {"drift", {rp.drift(0), rp.drift(1)}},
                      {"drift_psi_deg", rp.drift(2) / kDeg},
                      {"depth", rp.depth},        {"seed", rp.seed},
                      {"reach_radius", s.reach_radius}};
  } else if (s.mission == MissionKind::kMultisine) {
    const auto& mp = s.multisine_mission;
    doc["mission"] = {{"type", "multisine"},
                      {"measurement_time", mp.measurement_time},
                      {"periods", mp.periods},
                      {"run_in", mp.run_in},
                      {"band_hz", mp.band_hz},
                      {"components", mp.components},
                      {"profile", mp.profile},
                      {"corner_hz", mp.corner_hz},
                      {"floor", mp.floor},
                      {"target", {{"x", mp.target(0)}, {"y", mp.target(1)}, {"psi_deg", mp.target(2) / kDeg}}},
                      {"disturbance", {{"x", mp.disturbance(0)}, {"y", mp.disturbance(1)}, {"psi", mp.disturbance(2)}}},
                      {"depth", mp.depth},
                      {"seed", mp.seed},
                      {"reach_radius", s.reach_radius}};
    if (s.multisine) doc["mission"]["forcing"] = multisine_forcing_json(*s.multisine);
  } else {
    json sched = json::array();
    for (const auto& st : s.open_loop) sched.push_back({{"t", st.t}, {"tau", vec_json(st.tau)}});
    doc["mission"] = {{"type", "open_loop"}, {"schedule", sched},
                      {"through_thrusters", s.open_loop_through_thrusters},
                      {"depth", s.eta0 ? (*s.eta0)(kZ) : 5.0}};
  }
  return doc;
}

}  // namespace rovlab::io

// Holds the documents to their contract: every preset validates against api/scenario.schema.json
// and api/vehicle.schema.json, and what the parser refuses for its shape the schema refuses too;
// the identification result (ident_json) validates against api/identification.schema.json.
// A small validator for the subset of JSON Schema the files use (type, also as a list, properties,
// required, additionalProperties, items, min/maxItems, enum, const, oneOf, $ref to another file
// or to #/$defs, pattern, numeric bounds).
#include <gtest/gtest.h>

#include <fstream>
#include <functional>
#include <initializer_list>
#include <regex>
#include <sstream>

#include "ident_test_util.hpp"
#include "rovlab/io/documents.hpp"
#include "rovlab/io/ident_json.hpp"
#include "rovlab/live/live.hpp"

namespace rovlab {
namespace {

using nlohmann::json;

json load(const std::string& name) {
  std::ifstream in(std::string(ROVLAB_SOURCE_DIR) + "/api/" + name);
  std::stringstream ss;
  ss << in.rdbuf();
  return json::parse(ss.str());
}

class Validator {
 public:
  Validator()
      : scenario_(load("scenario.schema.json")),
        vehicle_(load("vehicle.schema.json")),
        identification_(load("identification.schema.json")) {}
  const json& scenario() const { return scenario_; }
  const json& vehicle() const { return vehicle_; }
  const json& identification() const { return identification_; }

  // empty when valid, else the first violation with its JSON pointer
  std::string check(const json& schema, const json& v, const std::string& at = "") const {
    // a document's root ($id) is what its local references (#/$defs/...) resolve against
    if (schema.contains("$id")) root_ = &schema;
    if (schema.contains("$ref")) {
      const std::string ref = schema["$ref"];
      if (ref.rfind("#/", 0) == 0) return check((*root_)[json::json_pointer(ref.substr(1))], v, at);
      return check(ref == "vehicle.schema.json" ? vehicle_ : scenario_, v, at);
    }
    if (schema.contains("oneOf")) {
      int ok = 0;
      std::string last;
      for (const auto& s : schema["oneOf"]) {
        const std::string r = check(s, v, at);
        if (r.empty()) ++ok;
        else last = r;
      }
      if (ok != 1) return at + ": matches " + std::to_string(ok) + " of oneOf (" + last + ")";
      return "";
    }
    if (schema.contains("const") && v != schema["const"]) return at + ": not the constant";
    if (schema.contains("enum")) {
      bool found = false;
      for (const auto& e : schema["enum"]) found |= (e == v);
      if (!found) return at + ": not in the enum";
    }
    if (schema.contains("type")) {
      const json types = schema["type"].is_array() ? schema["type"] : json::array({schema["type"]});
      bool ok = false;
      for (const auto& tj : types) {
        const std::string t = tj;
        ok = ok || (t == "object" && v.is_object()) || (t == "array" && v.is_array()) ||
             (t == "string" && v.is_string()) || (t == "boolean" && v.is_boolean()) ||
             (t == "number" && v.is_number()) || (t == "null" && v.is_null()) ||
             (t == "integer" && (v.is_number_integer() || v.is_number_unsigned()));
      }
      if (!ok) return at + ": not of type " + types.dump();
    }
    if (v.is_string() && schema.contains("pattern") &&
        !std::regex_search(v.get<std::string>(), std::regex(schema["pattern"].get<std::string>())))
      return at + ": does not match " + schema["pattern"].get<std::string>();
    if (v.is_number()) {
      const double d = v.get<double>();
      if (schema.contains("minimum") && d < schema["minimum"].get<double>()) return at + ": below minimum";
      if (schema.contains("maximum") && d > schema["maximum"].get<double>()) return at + ": above maximum";
      if (schema.contains("exclusiveMinimum") && d <= schema["exclusiveMinimum"].get<double>()) return at + ": not above";
      if (schema.contains("exclusiveMaximum") && d >= schema["exclusiveMaximum"].get<double>()) return at + ": not below";
    }
    if (v.is_array()) {
      if (schema.contains("minItems") && v.size() < schema["minItems"].get<std::size_t>()) return at + ": too few items";
      if (schema.contains("maxItems") && v.size() > schema["maxItems"].get<std::size_t>()) return at + ": too many items";
      if (schema.contains("items"))
        for (std::size_t i = 0; i < v.size(); ++i)
          if (auto r = check(schema["items"], v[i], at + "/" + std::to_string(i)); !r.empty()) return r;
    }
    if (v.is_object()) {
      if (schema.contains("required"))
        for (const auto& r : schema["required"])
          if (!v.contains(r.get<std::string>())) return at + "/" + r.get<std::string>() + ": required";
      const json props = schema.value("properties", json::object());
      for (auto it = v.begin(); it != v.end(); ++it) {
        if (props.contains(it.key())) {
          if (auto r = check(props[it.key()], it.value(), at + "/" + it.key()); !r.empty()) return r;
        } else if (schema.contains("additionalProperties")) {
          const json& ap = schema["additionalProperties"];
          if (ap.is_boolean() && !ap.get<bool>()) return at + "/" + it.key() + ": not a known field";
          if (ap.is_object())
            if (auto r = check(ap, it.value(), at + "/" + it.key()); !r.empty()) return r;
        }
      }
    }
    return "";
  }

 private:
  json scenario_, vehicle_, identification_;
  mutable const json* root_ = nullptr;
};

TEST(Schemas, EveryPresetValidates) {
  const Validator v;
  const io::Catalog& c = io::Catalog::builtin();
  for (const auto& n : c.scenario_names()) {
    EXPECT_EQ(v.check(v.scenario(), c.scenario_document(n)), "") << n;
    // the resolved document stored with each run, too
    EXPECT_EQ(v.check(v.scenario(), io::scenario_to_json(io::parse_scenario(c.scenario_document(n)))), "") << n;
  }
  for (const auto& n : c.vehicle_names()) EXPECT_EQ(v.check(v.vehicle(), c.vehicle_document(n)), "") << n;
}

// the documents `base` becomes under each edit (one document an edit, each from `base`)
std::vector<json> edited(const json& base, std::initializer_list<std::function<void(json&)>> edits) {
  std::vector<json> out;
  for (const auto& f : edits) {
    json d = base;
    f(d);
    out.push_back(d);
  }
  return out;
}

TEST(Schemas, WhatTheParserRefusesForItsShapeTheSchemaRefuses) {
  const Validator v;
  const std::vector<json> bad = edited(io::Catalog::builtin().scenario_document("paper_marks_inboard"), {
      [](json& d) { d["unknown"] = 1; },
      [](json& d) { d["controller"]["K_q"] = 1; },
      [](json& d) { d.erase("duration"); },
      [](json& d) { d["camera"] = "periscope"; },
      [](json& d) { d["operator"]["K_P"] = {1, 2}; },
      [](json& d) { d["mission"]["type"] = "spiral"; },
      [](json& d) { d["mission"]["marks"] = {{0, 0}}; },
      [](json& d) { d["video_delay"] = -1; },
      [](json& d) { d["controller"]["substeps"] = 0; }
  });
  for (const auto& d : bad) {
    EXPECT_THROW(io::parse_scenario(d), io::DocumentError) << d.dump();
    EXPECT_NE(v.check(v.scenario(), d), "") << d.dump();
  }
}

// one identification in both domains of a short model-operator run with a remnant (so every
// field carries a real value), made once
const ident::IdentificationResult& both_domains() {
  static const ident::IdentificationResult r = [] {
    const auto syn = test::synthetic("paper_random_inboard", {{"duration", 100.0}}, 0.2);
    ident::IdentifyOptions o;
    o.method = ident::Method::kBoth;
    o.window = 80.0;
    o.base = syn.truth;
    return ident::identify(syn.run, o);
  }();
  return r;
}

TEST(Schemas, TheIdentificationResultValidatesInFullAndAsASummary) {
  const Validator v;
  const json full = io::identification_to_json(both_domains());
  ASSERT_TRUE(full.contains("time_domain") && full.contains("frequency_magnitude") && full.contains("series"));
  EXPECT_EQ(v.check(v.identification(), full), "");
  EXPECT_EQ(v.check(v.identification(), io::identification_to_json(both_domains(), false)), "");
  // the time-domain-only form of a run that the window covers (no non-identified interval)
  const auto syn = test::synthetic("paper_marks_external", {{"duration", 60.0}});
  ident::IdentifyOptions o;
  o.window = 60.0;
  o.base = syn.truth;
  o.estimate_feedforward_gain = true;  // parameter "g" too
  const json time_only = io::identification_to_json(ident::identify(syn.run, o));
  EXPECT_TRUE(time_only["models"][0]["metrics"]["mse_non_identified"].is_null());
  EXPECT_EQ(v.check(v.identification(), time_only), "");
}

TEST(Headline, TheFirstModelsLabelGainsAndIdentifiedMseFromAResultOfEitherForm) {
  const json full = io::identification_to_json(both_domains());
  const json head = io::identification_headline(full);
  const json& m = full["models"][0];
  EXPECT_EQ(head["model"], m["label"]);
  EXPECT_EQ(head["K_P"], m["pid"]["K_P"]);
  EXPECT_EQ(head["K_I"], m["pid"]["K_I"]);
  EXPECT_EQ(head["K_D"], m["pid"]["K_D"]);
  EXPECT_EQ(head["mse_identified"], m["metrics"]["mse_identified"]);
  EXPECT_EQ(head.size(), 5u);  // no manual-control analysis: no crossover fields
  EXPECT_TRUE(head["K_P"]["x"].is_number());
  // the summary form (no series) has the same headline
  EXPECT_EQ(io::identification_headline(io::identification_to_json(both_domains(), false)), head);
  // a document without models (or not one at all): every field null
  for (const json& none : {json::object(), json::parse(R"({"models":[]})"), json::parse(R"({"models":[3]})"),
                           json::array(), json(nullptr)}) {
    const json h = io::identification_headline(none);
    ASSERT_EQ(h.size(), 5u) << none.dump();
    for (const auto& [k, v] : h.items()) EXPECT_TRUE(v.is_null()) << k << " of " << none.dump();
  }
}

TEST(Schemas, APersonsIdentificationWithFlagsAndStructuresValidates) {
  // a person's defaults: delays fitted in both domains, the structures compared; a 40 s window
  // (window_too_short) and psi not requested (mode_status not_fitted, its gains null)
  const Validator v;
  const auto syn = test::synthetic("paper_random_inboard", {{"duration", 60.0}}, 0.3);
  ident::IdentifyOptions o;
  o.method = ident::Method::kBoth;
  o.window = 40.0;
  o.modes = ident::parse_modes("x,y");
  o.base = syn.truth;
  o.person = true;
  o.estimate_delays = true;
  o.structure = ident::Structure::kAuto;
  const json doc = io::identification_to_json(ident::identify(syn.run, o), false);
  ASSERT_EQ(doc["structures"].size(), 3u);
  ASSERT_FALSE(doc["flags"].empty());
  EXPECT_EQ(doc["mode_status"]["psi"], "not_fitted");
  EXPECT_EQ(doc["delays"]["T_dh"]["status"], "fitted");
  EXPECT_EQ(v.check(v.identification(), doc), "");
  json bad = doc;
  bad["flags"][0]["code"] = "looks_fine";
  EXPECT_NE(v.check(v.identification(), bad), "");
  bad = doc;
  bad["structures"][0]["structure"] = "pid+lag3";
  EXPECT_NE(v.check(v.identification(), bad), "");
}

TEST(Schemas, TheIdentificationSchemaRefusesWhatTheResultNeverHolds) {
  // the schema is strict: a field the result does not write, or one it always writes gone, fails
  const Validator v;
  const std::vector<json> bad = edited(io::identification_to_json(both_domains(), false), {
      [](json& d) { d["unknown"] = 1; },
      [](json& d) { d.erase("models"); },
      [](json& d) { d["request"]["method"] = "spectral"; },
      [](json& d) { d["request"]["modes"] = "x,z"; },
      [](json& d) { d["time_domain"]["parameters"][0].erase("ci95"); },
      [](json& d) { d["time_domain"]["parameters"][0]["name"] = "K_Q_x"; },
      [](json& d) { d["models"][0]["pid"]["K_P"].erase("psi"); },
      [](json& d) { d["models"][0]["metrics"]["mse_run"]["x"] = "0.1"; },
      [](json& d) { d["frequency_complex"]["fit"] = "phase"; },
      [](json& d) { d["frequency_magnitude"]["minima"] = json::array(); }
  });
  for (const auto& d : bad) EXPECT_NE(v.check(v.identification(), d), "") << d.dump().substr(0, 200);
}

// a multisine run's manual-control block (issue 14) validates, and the schema holds its shape
TEST(Schemas, TheManualControlBlockOfAMultisineRunValidates) {
  const Validator v;
  const auto syn = test::synthetic("multisine_target_inboard", json::object(), 0.3);
  const auto forcing = ident::forcing_of(*syn.scenario);
  ASSERT_TRUE(forcing.has_value());
  ident::IdentifyOptions o;
  o.window = 250.0;
  o.base = syn.truth;
  const ident::IdentificationResult r = ident::identify(syn.run, o);
  json doc = io::identification_to_json(r, false);
  ident::ManualControlResult mc = ident::analyse_manual_control(syn.run, *forcing);
  ident::add_pid_checks(mc, r);
  doc["manual_control"] = io::manual_control_to_json(mc);
  const json& x = doc["manual_control"]["modes"]["x"];
  ASSERT_EQ(x["points"].size(), forcing->target_k[0].size());
  EXPECT_TRUE(x["crossover"]["found"].get<bool>());
  ASSERT_EQ(x["models"].size(), 4u);  // crossover, precision (frequency, time), the time-domain PID
  for (const json& m : x["models"]) EXPECT_TRUE(m["curve"].is_object()) << m.dump().substr(0, 200);
  EXPECT_EQ(v.check(v.identification(), doc), "");
  // the headline carries the crossover per mode
  const json head = io::identification_headline(doc);
  EXPECT_EQ(head.size(), 7u);
  EXPECT_EQ(head["omega_c"]["x"], x["crossover"]["omega_c"]);
  EXPECT_EQ(head["phase_margin_deg"]["psi"], doc["manual_control"]["modes"]["psi"]["crossover"]["phase_margin_deg"]);
  doc["manual_control"] = nullptr;  // an analysis that could not be made
  EXPECT_EQ(v.check(v.identification(), doc), "");
  const std::vector<json> bad = edited(doc, {
      [](json& d) { d["manual_control"] = json::object(); },
  });
  for (const auto& d : bad) EXPECT_NE(v.check(v.identification(), d), "") << d.dump().substr(0, 200);
  json full = doc;
  full["manual_control"] = io::manual_control_to_json(ident::analyse_manual_control(syn.run, *forcing));
  const std::vector<json> bad_full = edited(full, {
      [](json& d) { d["manual_control"]["modes"]["x"]["points"][0]["channel"] = "noise"; },
      [](json& d) { d["manual_control"]["modes"]["x"]["points"][0]["H_p"].erase("radius"); },
      [](json& d) { d["manual_control"]["modes"]["x"]["models"][0]["model"] = "mcruer"; },
      [](json& d) { d["manual_control"]["modes"]["z"] = d["manual_control"]["modes"]["x"]; },
  });
  for (const auto& d : bad_full) EXPECT_NE(v.check(v.identification(), d), "") << d.dump().substr(0, 200);
}

// the WebSocket messages the server writes by hand: every frame, with its `target`, and the
// hello's scenario view (path points [x, y, psi_deg]) validate against api/ws/*.schema.json
TEST(Schemas, FramesAndHelloValidateWithTheTrackedTarget) {
  const Validator v;
  const json frame_schema = load("ws/frame.schema.json");
  const json hello_schema = load("ws/hello.schema.json");
  for (const char* name : {"paper_marks_inboard", "paper_random_external", "open_loop_surge", "multisine_target_inboard",
                           "multisine_disturbance_external"}) {
    const Scenario s = io::parse_scenario(io::Catalog::builtin().scenario_document(name));
    live::FramePose f;
    f.k = 95;
    f.t = 95.0 / 30.0;
    f.eta = Vec6::Zero();
    live::FrameExtras x;
    x.t_server = 1.7e12;
    x.delay_ms = 512.5;
    const json frame = json::parse(live::frame_message(s, f, x));
    EXPECT_EQ(v.check(frame_schema, frame), "") << name;
    EXPECT_EQ(frame["target"].is_null(), s.mission == MissionKind::kOpenLoop) << name;
    if (s.mission == MissionKind::kMultisine) {
      // the target is the sum of sines itself at t_sim (not the chord between the path's samples);
      // and its one mark
      ASSERT_NE(s.multisine, nullptr);
      const PathPoint p = multisine_target(*s.multisine, f.t);
      EXPECT_NEAR(frame["target"]["x"].get<double>(), p.pose(0), 1e-4) << name;
      EXPECT_NEAR(frame["target"]["y"].get<double>(), p.pose(1), 1e-4) << name;
      EXPECT_NEAR(frame["target"]["vx"].get<double>(), p.rate(0), 1e-4) << name;
      ASSERT_EQ(frame["marks"].size(), 1u) << name;
      EXPECT_EQ(frame["marks"][0]["x"], frame["target"]["x"]) << name;
      EXPECT_EQ(live::scenario_view(s, 30.0)["mission"], "multisine") << name;
    }
    const json hello = {{"type", "hello"}, {"v", 1}, {"session", "s"}, {"state", "ready"},
                        {"scenario", live::scenario_view(s, 30.0)}};
    EXPECT_EQ(v.check(hello_schema, hello), "") << name;
    // the schema refuses a frame without its target, or a target without its heading
    json bad = frame;
    bad.erase("target");
    EXPECT_NE(v.check(frame_schema, bad), "") << name;
    if (!frame["target"].is_null()) {
      bad = frame;
      bad["target"].erase("psi_deg");
      EXPECT_NE(v.check(frame_schema, bad), "") << name;
      bad = hello;
      bad["scenario"]["path"][0] = json::array({1.0, 2.0});
      EXPECT_NE(v.check(hello_schema, bad), "") << name;
    }
  }
}

}  // namespace
}  // namespace rovlab

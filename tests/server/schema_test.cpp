// Holds the documents to their contract: every preset validates against api/scenario.schema.json
// and api/vehicle.schema.json, and what the parser refuses for its shape the schema refuses too.
// A small validator for the subset of JSON Schema the files use (type, properties, required,
// additionalProperties, items, min/maxItems, enum, const, oneOf, $ref, numeric bounds).
#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

#include "rovlab/server/documents.hpp"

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
  Validator() : scenario_(load("scenario.schema.json")), vehicle_(load("vehicle.schema.json")) {}
  const json& scenario() const { return scenario_; }
  const json& vehicle() const { return vehicle_; }

  // empty when valid, else the first violation with its JSON pointer
  std::string check(const json& schema, const json& v, const std::string& at = "") const {
    if (schema.contains("$ref")) return check(schema["$ref"] == "vehicle.schema.json" ? vehicle_ : scenario_, v, at);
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
      const std::string t = schema["type"];
      const bool ok = (t == "object" && v.is_object()) || (t == "array" && v.is_array()) ||
                      (t == "string" && v.is_string()) || (t == "boolean" && v.is_boolean()) ||
                      (t == "number" && v.is_number()) ||
                      (t == "integer" && (v.is_number_integer() || v.is_number_unsigned()));
      if (!ok) return at + ": not of type " + t;
    }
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
  json scenario_, vehicle_;
};

TEST(Schemas, EveryPresetValidates) {
  const Validator v;
  const Catalog& c = Catalog::builtin();
  for (const auto& n : c.scenario_names()) {
    EXPECT_EQ(v.check(v.scenario(), c.scenario_document(n)), "") << n;
    // the resolved document stored with each run, too
    EXPECT_EQ(v.check(v.scenario(), scenario_to_json(parse_scenario(c.scenario_document(n)))), "") << n;
  }
  for (const auto& n : c.vehicle_names()) EXPECT_EQ(v.check(v.vehicle(), c.vehicle_document(n)), "") << n;
}

TEST(Schemas, WhatTheParserRefusesForItsShapeTheSchemaRefuses) {
  const Validator v;
  const json base = Catalog::builtin().scenario_document("paper_marks_inboard");
  std::vector<json> bad;
  auto with = [&](const std::function<void(json&)>& f) {
    json d = base;
    f(d);
    bad.push_back(d);
  };
  with([](json& d) { d["unknown"] = 1; });
  with([](json& d) { d["controller"]["K_q"] = 1; });
  with([](json& d) { d.erase("duration"); });
  with([](json& d) { d["camera"] = "periscope"; });
  with([](json& d) { d["operator"]["K_P"] = {1, 2}; });
  with([](json& d) { d["mission"]["type"] = "spiral"; });
  with([](json& d) { d["mission"]["marks"] = {{0, 0}}; });
  with([](json& d) { d["video_delay"] = -1; });
  with([](json& d) { d["controller"]["substeps"] = 0; });
  for (const auto& d : bad) {
    EXPECT_THROW(parse_scenario(d), DocumentError) << d.dump();
    EXPECT_NE(v.check(v.scenario(), d), "") << d.dump();
  }
}

}  // namespace
}  // namespace rovlab

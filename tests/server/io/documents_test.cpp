// Tests of server/src/io/documents.cpp: presets, strict parsing, errors that name the field.
#include "rovlab/io/documents.hpp"

#include <gtest/gtest.h>

#include "rovlab/io/json_parse.hpp"

namespace rovlab {
namespace {

using nlohmann::json;

json preset_doc(const std::string& name = "paper_marks_inboard") { return io::Catalog::builtin().scenario_document(name); }

// the field a bad document is refused at
std::string refused_at(const json& doc) {
  try {
    io::parse_scenario(doc);
  } catch (const io::DocumentError& e) {
    return e.field();
  }
  return "(accepted)";
}

TEST(Documents, EveryPresetParsesAndRoundTrips) {
  const io::Catalog& c = io::Catalog::builtin();
  ASSERT_GE(c.scenario_names().size(), 5u);
  for (const auto& name : c.scenario_names()) {
    const Scenario s = io::parse_scenario(c.scenario_document(name));
    EXPECT_EQ(s.name, name);
    // the resolved document (inline vehicle) describes the same scenario
    const Scenario again = io::parse_scenario(io::scenario_to_json(s));
    EXPECT_EQ(io::scenario_to_json(again), io::scenario_to_json(s)) << name;
  }
  EXPECT_EQ(c.vehicle("bluerov2_heavy")->thruster_count(), 8);
  EXPECT_EQ(c.vehicle("bluerov2_heavy").get(), c.vehicle("bluerov2_heavy").get());  // shared, built once
}

TEST(Documents, RefusesUnknownMissingAndMistypedFields) {
  json d = preset_doc();
  d["controller"]["K_q"] = 1;
  EXPECT_EQ(refused_at(d), "/controller/K_q");
  d = preset_doc();
  d.erase("duration");
  EXPECT_EQ(refused_at(d), "/duration");
  d = preset_doc();
  d["video_delay"] = "half a second";
  EXPECT_EQ(refused_at(d), "/video_delay");
  d = preset_doc();
  d["operator"]["K_P"] = {1, 2};
  EXPECT_EQ(refused_at(d), "/operator/K_P");
  d = preset_doc();
  d["mission"]["marks"][2] = {1, "x"};
  EXPECT_EQ(refused_at(d), "/mission/marks/2/1");
  d = preset_doc();
  d["camera"] = "periscope";
  EXPECT_EQ(refused_at(d), "/camera");
  d = preset_doc();
  d["mission"]["type"] = "spiral";
  EXPECT_EQ(refused_at(d), "/mission/type");
}

TEST(Documents, RefusesNonFiniteNumbers) {
  // JSON has no NaN; a number too large for a double is refused by the parser
  EXPECT_THROW(io::parse_json_text(R"({"duration":1e999})"), io::DocumentError);
  EXPECT_THROW(io::parse_json_text("{\"duration\": NaN}"), io::DocumentError);
  // and a document built in code with infinity is refused at the field
  json d = preset_doc();
  d["duration"] = std::numeric_limits<double>::infinity();
  EXPECT_EQ(refused_at(d), "/duration");
  d = preset_doc();
  d["operator"]["K_D"][1] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(refused_at(d), "/operator/K_D/1");
}

TEST(Documents, RefusesNonPhysicalVehiclesAtTheirField) {
  json d = preset_doc();
  d["vehicle"] = io::Catalog::builtin().vehicle_document("bluerov2_heavy");
  d["vehicle"]["rigid_body"]["mass"] = -13.5;
  EXPECT_EQ(refused_at(d), "/vehicle/rigid_body/mass");
  d["vehicle"] = io::Catalog::builtin().vehicle_document("bluerov2_heavy");
  d["vehicle"]["rigid_body"]["products"] = {0.5, 0.5, 0.5};  // M not positive definite
  EXPECT_EQ(refused_at(d), "/vehicle/rigid_body/inertia");
  d["vehicle"] = io::Catalog::builtin().vehicle_document("bluerov2_heavy");
  for (auto& t : d["vehicle"]["thrusters"]) t["direction"] = {0, 0, -1};  // only vertical thrust
  EXPECT_EQ(refused_at(d), "/vehicle/thrusters");
  d = preset_doc();
  d["vehicle"] = "nautilus";
  EXPECT_EQ(refused_at(d), "/vehicle");
}

TEST(Documents, RefusesGainsOutsideTheControllerBounds) {
  json d = preset_doc();
  d["controller"]["K_v"] = 25.0;
  try {
    io::parse_scenario(d);
    FAIL();
  } catch (const io::DocumentError& e) {
    EXPECT_EQ(e.field(), "/controller/K_v/0");
    EXPECT_NE(e.reason().find("(14)"), std::string::npos) << e.what();
  }
}

TEST(Documents, ScalarGainsApplyToEveryDof) {
  json d = preset_doc();
  d["controller"]["K_p"] = 2.0;
  d["controller"]["K_v"] = {10, 10, 11, 12, 12, 13};
  const Scenario s = io::parse_scenario(d);
  EXPECT_EQ(s.controller.K_p, Vec6::Constant(2.0));
  EXPECT_EQ(s.controller.K_v(5), 13.0);
}

// levels of {"a": ...} around 1, as a text
std::string nested_objects(std::size_t levels) {
  std::string t;
  for (std::size_t i = 0; i < levels; ++i) t += "{\"a\":";
  t += "1";
  t.append(levels, '}');
  return t;
}

TEST(JsonDepth, SixtyFourLevelsParseAndTheNextIsRefusedWhileParsing) {
  EXPECT_NO_THROW(io::parse_json(nested_objects(io::kMaxJsonDepth)));
  EXPECT_NO_THROW(io::parse_json(std::string(io::kMaxJsonDepth, '[') + std::string(io::kMaxJsonDepth, ']')));
  try {
    io::parse_json(nested_objects(io::kMaxJsonDepth + 1));
    FAIL() << "65 levels were accepted";
  } catch (const io::JsonParseError& e) {
    EXPECT_TRUE(e.too_deep());
    EXPECT_NE(std::string(e.what()).find("64 levels"), std::string::npos) << e.what();
  }
  // arrays and objects mixed, inside a field; and a text cut short deep inside: the depth stops
  // the parse before the syntax error is reached
  EXPECT_TRUE(io::parse_json_or_discarded("{\"scenario\":" + nested_objects(100000) + "}").is_discarded());
  std::string why;
  EXPECT_TRUE(io::parse_json_or_discarded(std::string(200000, '['), &why).is_discarded());
  EXPECT_NE(why.find("deeper than 64 levels"), std::string::npos) << why;
  // a syntax error is not called a depth
  try {
    io::parse_json("{\"a\": [1, 2");
    FAIL();
  } catch (const io::JsonParseError& e) {
    EXPECT_FALSE(e.too_deep());
    EXPECT_NE(std::string(e.what()).find("not valid JSON"), std::string::npos) << e.what();
  }
}

TEST(JsonDepth, ADeepScenarioFileIsADocumentErrorNamingTheLimit) {
  try {
    io::parse_json_text("{\"name\": \"x\", \"vehicle\": " + nested_objects(100000) + "}");
    FAIL() << "accepted";
  } catch (const io::DocumentError& e) {
    EXPECT_EQ(e.field(), "/");
    EXPECT_NE(e.reason().find("deeper than 64 levels"), std::string::npos) << e.what();
  }
  // every preset is far below the limit
  for (const auto& name : io::Catalog::builtin().scenario_names())
    EXPECT_NO_THROW(io::parse_json_text(io::Catalog::builtin().scenario_document(name).dump()));
}

}  // namespace
}  // namespace rovlab

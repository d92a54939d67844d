// Tests of server/src/io/documents.cpp: presets, strict parsing, errors that name the field.
#include "rovlab/io/documents.hpp"

#include <gtest/gtest.h>

#include <functional>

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

bool same_path(const IntendedPath& a, const IntendedPath& b) {
  if (a.dt() != b.dt() || a.samples().size() != b.samples().size()) return false;
  for (std::size_t i = 0; i < a.samples().size(); ++i)
    if (a.samples()[i].pose != b.samples()[i].pose || a.samples()[i].rate != b.samples()[i].rate) return false;
  return true;
}

TEST(Documents, ScenariosOfOneMissionShareItsPathAndADifferentMissionGetsItsOwn) {
  // marks: the two cameras fly the same mission, so they share its path, which is the one the
  // builder makes; the cache holds no reference of its own (the path goes with its last scenario)
  {
    const Scenario a = io::parse_scenario(preset_doc("paper_marks_inboard"));
    EXPECT_EQ(a.path.use_count(), 1);
    const Scenario b = io::parse_scenario(preset_doc("paper_marks_external"));
    EXPECT_EQ(a.path.get(), b.path.get());
    EXPECT_EQ(a.path.use_count(), 2);
    EXPECT_TRUE(same_path(*a.path, build_marks_path(a.marks_mission)));
    json d = preset_doc("paper_marks_inboard");
    d["mission"]["cruise_speed"] = 0.25;
    const Scenario slower = io::parse_scenario(d);
    EXPECT_NE(slower.path.get(), a.path.get());
    EXPECT_TRUE(same_path(*slower.path, build_marks_path(slower.marks_mission)));
    EXPECT_FALSE(same_path(*slower.path, *a.path));
  }
  // random: the duration (outside the mission object) and the seed are part of the path
  {
    const Scenario a = io::parse_scenario(preset_doc("paper_random_inboard"));
    const Scenario b = io::parse_scenario(preset_doc("paper_random_inboard"));
    EXPECT_EQ(a.path.get(), b.path.get());
    json d = preset_doc("paper_random_inboard");
    d["duration"] = 200.0;
    const Scenario shorter = io::parse_scenario(d);
    EXPECT_NE(shorter.path.get(), a.path.get());
    EXPECT_TRUE(same_path(*shorter.path, build_random_path(shorter.random_mission)));
    d = preset_doc("paper_random_inboard");
    d["mission"]["seed"] = 4;
    const Scenario other = io::parse_scenario(d);
    EXPECT_NE(other.path.get(), a.path.get());
    EXPECT_FALSE(same_path(*other.path, *a.path));
  }
  // multisine: the design and its path, and the control period the path is sampled at
  {
    const Scenario a = io::parse_scenario(preset_doc("multisine_target_inboard"));
    const Scenario b = io::parse_scenario(preset_doc("multisine_target_external"));
    EXPECT_EQ(a.multisine.get(), b.multisine.get());
    EXPECT_EQ(a.path.get(), b.path.get());
    json d = preset_doc("multisine_target_inboard");
    d["controller"]["h"] = 0.05;
    const Scenario finer = io::parse_scenario(d);
    EXPECT_NE(finer.multisine.get(), a.multisine.get());
    EXPECT_NE(finer.path.get(), a.path.get());
    EXPECT_EQ(finer.path->dt(), 0.05);
    EXPECT_TRUE(same_path(*finer.path, build_multisine_path(*finer.multisine)));
  }
}

TEST(Documents, MultisineScenarioParsesDefaultsItsDurationAndRoundTripsWithItsDesign) {
  json d = preset_doc("multisine_disturbance_inboard");
  d.erase("duration");  // defaults to run_in + periods * measurement_time
  const Scenario s = io::parse_scenario(d);
  ASSERT_EQ(s.mission, MissionKind::kMultisine);
  ASSERT_NE(s.multisine, nullptr);
  EXPECT_EQ(s.duration, 20.0 + 4 * 60.0);
  EXPECT_EQ(s.multisine_mission.disturbance, Vec3(25.0, 25.0, 2.5));
  EXPECT_EQ(s.multisine_mission.target, Vec3::Zero());
  EXPECT_EQ(s.multisine_mission.dt, s.controller.h);  // the path on the control ticks
  EXPECT_EQ(s.multisine_mission.components, 8);
  EXPECT_EQ(s.multisine_mission.seed, 3u);
  // the stored document carries the design: the k of every channel, as design_multisine gives
  const json out = io::scenario_to_json(s);
  const json& f = out["mission"]["forcing"];
  EXPECT_DOUBLE_EQ(f["base_hz"].get<double>(), 1.0 / 60.0);
  EXPECT_EQ(f["start"], 20.0);
  EXPECT_EQ(f["periods"], 4);
  const MultisineForcing again = design_multisine(s.multisine_mission);
  const char* modes[3] = {"x", "y", "psi"};
  for (int m = 0; m < 3; ++m) {
    ASSERT_EQ(f["disturbance"][modes[m]].size(), again.disturbance[m].size());
    for (std::size_t i = 0; i < again.disturbance[m].size(); ++i)
      EXPECT_EQ(f["disturbance"][modes[m]][i], again.disturbance[m][i].k);
    EXPECT_TRUE(f["target"][modes[m]].empty());
    EXPECT_TRUE(f["crest_factor"]["target"][modes[m]].is_null());
    EXPECT_GT(f["crest_factor"]["disturbance"][modes[m]].get<double>(), 1.0);
  }
  // and it parses again (the output block ignored) to the same scenario
  const Scenario back = io::parse_scenario(out);
  EXPECT_EQ(io::scenario_to_json(back), out);
  EXPECT_EQ(back.duration, s.duration);
  for (int m = 0; m < 3; ++m)
    for (std::size_t i = 0; i < s.multisine->disturbance[m].size(); ++i) {
      EXPECT_EQ(back.multisine->disturbance[m][i].k, s.multisine->disturbance[m][i].k);
      EXPECT_EQ(back.multisine->disturbance[m][i].phase, s.multisine->disturbance[m][i].phase);
    }
  // the target preset forces the target: its path moves, on its own k
  const Scenario t = io::parse_scenario(preset_doc("multisine_target_external"));
  EXPECT_EQ(t.multisine_mission.target, Vec3(0.5, 0.5, 5 * kDeg));
  EXPECT_GT(t.path->at(100.0).pose.head<2>().norm(), 0.0);
  EXPECT_EQ(t.path->at(100.0).pose, build_multisine_path(*t.multisine).at(100.0).pose);
}

TEST(Documents, RefusesBadMultisineMissionsAtTheirField) {
  auto refused = [](const std::function<void(json&)>& edit) {
    json d = preset_doc("multisine_target_inboard");
    edit(d);
    return refused_at(d);
  };
  EXPECT_EQ(refused([](json& d) { d["duration"] = 200.0; }), "/duration");  // shorter than 260 s
  EXPECT_EQ(refused([](json& d) { d["mission"]["target"]["z"] = 1.0; }), "/mission/target/z");
  EXPECT_EQ(refused([](json& d) { d["mission"]["disturbance"]["psi_deg"] = 1.0; }), "/mission/disturbance/psi_deg");
  EXPECT_EQ(refused([](json& d) { d["mission"]["target"]["x"] = -1.0; }), "/mission/target/x");
  EXPECT_EQ(refused([](json& d) { d["mission"]["target"]["psi_deg"] = "five"; }), "/mission/target/psi_deg");
  EXPECT_EQ(refused([](json& d) { d["mission"]["profile"] = "pink"; }), "/mission/profile");
  EXPECT_EQ(refused([](json& d) { d["mission"]["periods"] = 2.5; }), "/mission/periods");
  EXPECT_EQ(refused([](json& d) { d["mission"]["periods"] = 1; }), "/mission/periods");
  // three channels of 25 need 75 k; the preset's band 1.2 Hz of a 60 s period holds 72
  EXPECT_EQ(refused([](json& d) { d["mission"]["components"] = 25; }), "/mission/components");
  EXPECT_EQ(refused([](json& d) { d["mission"]["measurement_time"] = 60.05; }), "/mission/measurement_time");
  EXPECT_EQ(refused([](json& d) { d["mission"]["run_in"] = 20.05; }), "/mission/run_in");
  EXPECT_EQ(refused([](json& d) { d["mission"]["band_hz"] = 6.0; }), "/mission/band_hz");  // past 1/(2h)
  EXPECT_EQ(refused([](json& d) { d["mission"]["forcing"] = 3; }), "/mission/forcing");
  EXPECT_EQ(refused([](json& d) { d["mission"]["phases"] = json::array(); }), "/mission/phases");
  EXPECT_EQ(refused([](json& d) { d["mission"]["target"] = json::object(); }), "/mission/target");  // forces nothing
  // the other missions still need their duration
  json d = preset_doc("paper_random_inboard");
  d.erase("duration");
  EXPECT_EQ(refused_at(d), "/duration");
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

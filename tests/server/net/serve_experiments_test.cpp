// Integration: experiments on the real `rovlab serve`. An experimenter (the admin key) defines a
// protocol of two short trials and adds two participants; each participant, with only their
// access code, runs their trials in order over the WebSocket; the runs carry the participant and
// the trial, are identified automatically, and the report has both cameras per participant and
// overall. A participant reaches nothing but their own trials and runs; bad protocols get errors
// naming the field.
#include <gtest/gtest.h>

#include <functional>
#include <set>
#include <thread>

#include "../live_driver.hpp"
#include "../http_expect.hpp"

namespace rovlab::test {
namespace {

const std::string kKey = "test-admin-key-experiments-0123";

HttpResult admin(unsigned short port, const std::string& method, const std::string& target,
                 const std::string& body = {}) {
  return call(port, method, target, kKey, body);
}

json two_trials(double duration) {
  return {{"name", "cameras"},
          {"instructions", "Follow the marks as closely as you can."},
          {"consent", "I agree to take part."},
          {"break_seconds", 5},
          {"trials",
           {{{"scenario", "paper_marks_inboard"}, {"label", "inboard"}, {"duration", duration}},
            {{"scenario", "paper_marks_inboard"}, {"camera", "external"}, {"label", "external"},
             {"duration", duration}}}}};
}

std::string create_experiment(unsigned short port, const json& body) {
  const HttpResult r = admin(port, "POST", "/api/experiments", body.dump());
  EXPECT_EQ(r.status, 201) << r.body;
  return r.body_json().value("id", "");
}

TEST(ServeExperiments, MalformedProtocolsNameTheField) {
  TempDir dir;
  ServerProcess server(dir.path(), {"--workers", "1", "--admin-key", kKey});
  const unsigned short p = server.port();
  auto post = [&](const json& b) { return admin(p, "POST", "/api/experiments", b.dump()); };
  auto with = [&](const std::string& k, const json& v) {
    json b = two_trials(20);
    b[k] = v;
    return b;
  };
  auto trial = [&](int i, const std::string& k, const json& v) {
    json b = two_trials(20);
    b["trials"][std::size_t(i)][k] = v;
    return b;
  };
  expect_error(admin(p, "POST", "/api/experiments", "{nope"), 400, "invalid_json", "");
  expect_error(post(json::array()), 400, "invalid_document", "/");
  json no_name = two_trials(20);
  no_name.erase("name");
  expect_error(post(no_name), 400, "invalid_document", "/name");
  expect_error(post(with("name", "  ")), 400, "invalid_document", "/name");
  expect_error(post(with("name", 7)), 400, "invalid_document", "/name");
  json no_instructions = two_trials(20);
  no_instructions.erase("instructions");
  expect_error(post(no_instructions), 400, "invalid_document", "/instructions");
  expect_error(post(with("consent", json::object())), 400, "invalid_document", "/consent");
  expect_error(post(with("break_seconds", 601)), 400, "invalid_document", "/break_seconds");
  expect_error(post(with("break_seconds", -1)), 400, "invalid_document", "/break_seconds");
  expect_error(post(with("colour", "red")), 400, "invalid_document", "/colour");
  expect_error(post(with("trials", json::array())), 400, "invalid_document", "/trials");
  expect_error(post(with("trials", "paper_marks_inboard")), 400, "invalid_document", "/trials");
  json many = two_trials(20);
  for (int i = 0; i < 49; ++i) many["trials"].push_back(many["trials"][0]);
  expect_error(post(many), 400, "invalid_document", "/trials");  // 51 > 50
  expect_error(post(with("trials", {7})), 400, "invalid_document", "/trials/0");
  expect_error(post(trial(1, "scenario", "no_such_preset")), 400, "invalid_document", "/trials/1/scenario");
  expect_error(post(trial(1, "scenario", 3)), 400, "invalid_document", "/trials/1/scenario");
  json no_scenario = two_trials(20);
  no_scenario["trials"][0].erase("scenario");
  expect_error(post(no_scenario), 400, "invalid_document", "/trials/0/scenario");
  expect_error(post(trial(1, "camera", "side")), 400, "invalid_document", "/trials/1/camera");
  expect_error(post(trial(0, "duration", -1)), 400, "invalid_document", "/trials/0/duration");
  expect_error(post(trial(0, "duration", 7200)), 400, "invalid_document", "/trials/0/duration");
  expect_error(post(trial(0, "duration", "long")), 400, "invalid_document", "/trials/0/duration");
  expect_error(post(trial(0, "label", 5)), 400, "invalid_document", "/trials/0/label");
  expect_error(post(trial(0, "speed", 5)), 400, "invalid_document", "/trials/0/speed");
  // an inline scenario document: the pointer goes into it
  json doc = short_scenario(p, "paper_marks_external", 20);
  doc["duration"] = "long";
  json bad_inline = trial(1, "scenario", doc);
  bad_inline["trials"][1].erase("duration");  // the trial's duration would replace the document's
  expect_error(post(bad_inline), 400, "invalid_document", "/trials/1/scenario/duration");
  // none of them was stored
  EXPECT_EQ(admin(p, "GET", "/api/experiments").body_json()["total"], 0);

  // an inline scenario that is right is resolved and kept
  json ok = two_trials(20);
  ok["trials"][1]["scenario"] = short_scenario(p, "paper_marks_external", 30);
  ok["trials"][1].erase("duration");
  ok["trials"][1].erase("camera");
  const std::string id = create_experiment(p, ok);
  const json e = admin(p, "GET", "/api/experiments/" + id).body_json();
  EXPECT_EQ(e["trials"][1]["camera"], "external");
  EXPECT_EQ(e["trials"][1]["duration"], 30.0);
  EXPECT_EQ(e["trials"][1]["scenario_name"], "paper_marks_external");
  EXPECT_EQ(e["break_seconds"], 5.0);

  // participant codes
  const std::string parts = "/api/experiments/" + id + "/participants";
  auto add = [&](const json& b) { return admin(p, "POST", parts, b.dump()); };
  expect_error(add(json::object()), 400, "invalid_document", "/code");
  expect_error(add({{"code", "P 01"}}), 400, "invalid_document", "/code");
  expect_error(add({{"code", std::string(33, 'p')}}), 400, "invalid_document", "/code");
  expect_error(add({{"code", 1}}), 400, "invalid_document", "/code");
  expect_error(add({{"code", "P01"}, {"age", 30}}), 400, "invalid_document", "/age");
  const HttpResult first = add({{"code", "P01"}});
  ASSERT_EQ(first.status, 201) << first.body;
  expect_error(add({{"code", "P01"}}), 409, "duplicate_participant", "/code");
  // a lost link is handed out again by the admin
  const json one = admin(p, "GET", parts + "/P01").body_json();
  EXPECT_EQ(one["access_code"], first.body_json()["access_code"]);
  EXPECT_EQ(one["link"], first.body_json()["link"]);
  EXPECT_EQ(one["trials"].size(), 2u);
  expect_error(admin(p, "GET", parts + "/P99"), 404, "not_found", "");
  expect_error(call(p, "GET", parts + "/P01", first.body_json()["access_code"]), 403, "forbidden", "");
  // the participant's session takes no options
  const std::string code = first.body_json()["access_code"];
  expect_error(call(p, "POST", "/api/participant/trials/0/session", code, R"({"camera":"inboard"})"), 400,
               "invalid_document", "/camera");
  expect_error(call(p, "POST", "/api/participant/trials/0/session", code, "{nope"), 400, "invalid_json", "");
  expect_error(call(p, "GET", "/api/participant/trials/0/session", code), 405, "method_not_allowed", "");
  expect_error(call(p, "PUT", "/api/participant", code), 405, "method_not_allowed", "");
  EXPECT_EQ(http(p, "GET", "/api/sessions").body_json()["sessions"].size(), 0u);  // none was opened
  expect_error(admin(p, "POST", "/api/experiments/nope/participants", json({{"code", "P01"}}).dump()), 404,
               "not_found", "");
  expect_error(admin(p, "GET", "/api/experiments/nope"), 404, "not_found", "");
  expect_error(admin(p, "GET", "/api/experiments/" + id + "/report?format=xml"), 400, "invalid_parameter", "format");
  expect_error(admin(p, "GET", "/api/experiments?colour=red"), 400, "invalid_parameter", "colour");
  expect_error(admin(p, "PUT", "/api/experiments"), 405, "method_not_allowed", "");
  EXPECT_EQ(admin(p, "GET", "/api/experiments/" + id).body_json()["participants"], 1);

  // the admin key guards every experiment endpoint
  for (const std::string& target : std::vector<std::string>{"/api/experiments", "/api/experiments/" + id, parts,
                                                            "/api/experiments/" + id + "/report"}) {
    expect_error(call(p, "GET", target, ""), 401, "unauthorized", "");
    expect_error(call(p, "GET", target, "wrong-key-0123456789"), 403, "forbidden", "");
    expect_error(call(p, "GET", target, first.body_json()["access_code"]), 403, "forbidden", "");
  }
  expect_error(call(p, "POST", "/api/experiments", "", two_trials(20).dump()), 401, "unauthorized", "");
}

// one participant's trial: a session from their access code, driven to its end
struct Trial {
  json created;
  std::unique_ptr<LiveDriver> driver;
};

Trial open_trial(unsigned short port, const std::string& access, int index) {
  Trial t;
  const HttpResult r = call(port, "POST", "/api/participant/trials/" + std::to_string(index) + "/session", access);
  EXPECT_EQ(r.status, 201) << r.body;
  t.created = r.body_json();
  t.driver = std::make_unique<LiveDriver>(port, t.created);
  t.driver->begin();
  return t;
}

// drives the trials together to their natural end; the run ids
std::vector<std::string> run_together(std::vector<Trial*> trials, double duration) {
  std::vector<LiveDriver*> drivers;
  for (Trial* t : trials) drivers.push_back(t->driver.get());
  stream_together(drivers, duration + 3.0);
  std::vector<std::string> ids;
  for (LiveDriver* d : drivers) {
    EXPECT_TRUE(d->wait_end(10s));
    if (!d->end) return {};
    EXPECT_EQ((*d->end)["status"], "completed") << d->end->dump();
    ids.push_back((*d->end)["run_id"]);
  }
  return ids;
}

const json* report_row(const json& table, const std::string& camera, const std::string& domain,
                       const std::string& mode) {
  for (const auto& r : table)
    if (r["camera"] == camera && r["mode"] == mode && (domain.empty() || r["domain"] == domain)) return &r;
  return nullptr;
}

TEST(ServeExperiments, TwoParticipantsRunTheirTrialsAndTheReportComparesTheCameras) {
  TempDir dir;
  // a participant who leaves mid-trial is aborted once the reconnect grace (1 s here) is over
  ServerProcess server(dir.path(), {"--workers", "2", "--admin-key", kKey, "--reconnect-grace", "1"});
  const unsigned short p = server.port();
  const double duration = 12.0;
  const std::string id = create_experiment(p, two_trials(duration));
  ASSERT_FALSE(id.empty());
  const json e = admin(p, "GET", "/api/experiments/" + id).body_json();
  ASSERT_EQ(e["trials"].size(), 2u);
  EXPECT_EQ(e["trials"][0]["camera"], "inboard");
  EXPECT_EQ(e["trials"][1]["camera"], "external");
  EXPECT_EQ(e["trials"][1]["label"], "external");
  EXPECT_EQ(e["trials"][0]["duration"], duration);
  const json listed = admin(p, "GET", "/api/experiments").body_json();
  EXPECT_EQ(listed["total"], 1);
  EXPECT_EQ(listed["experiments"][0]["id"], id);

  std::map<std::string, std::string> access;  // code -> access code
  for (const std::string code : {"P01", "P02"}) {
    const HttpResult r = admin(p, "POST", "/api/experiments/" + id + "/participants", json({{"code", code}}).dump());
    ASSERT_EQ(r.status, 201) << r.body;
    const json b = r.body_json();
    EXPECT_EQ(b["code"], code);
    const std::string a = b["access_code"];
    EXPECT_EQ(a.size(), 64u);  // 256 bits, hex
    EXPECT_EQ(b["link"], "/experiment.html?access=" + a);
    access[code] = a;
  }
  EXPECT_NE(access["P01"], access["P02"]);

  // what a participant sees first
  const json view = call(p, "GET", "/api/participant", access["P01"]).body_json();
  EXPECT_EQ(view["code"], "P01");
  EXPECT_EQ(view["experiment"]["id"], id);
  EXPECT_EQ(view["experiment"]["instructions"], "Follow the marks as closely as you can.");
  EXPECT_EQ(view["experiment"]["consent"], "I agree to take part.");
  EXPECT_EQ(view["experiment"]["break_seconds"], 5.0);
  ASSERT_EQ(view["trials"].size(), 2u);
  EXPECT_EQ(view["trials"][0]["status"], "pending");
  EXPECT_TRUE(view["trials"][0]["run_id"].is_null());
  EXPECT_EQ(view["trials"][1]["scenario_name"], "paper_marks_inboard");
  EXPECT_EQ(view["next"], 0);
  expect_error(call(p, "GET", "/api/participant", ""), 401, "unauthorized", "");
  expect_error(call(p, "GET", "/api/participant", kKey), 403, "forbidden", "");
  expect_error(call(p, "GET", "/api/participant", std::string(64, '0')), 403, "forbidden", "");

  // trials run in order
  expect_error(call(p, "POST", "/api/participant/trials/1/session", access["P01"]), 409, "trial_out_of_order", "");
  expect_error(call(p, "POST", "/api/participant/trials/2/session", access["P01"]), 404, "not_found", "");
  expect_error(call(p, "POST", "/api/participant/trials/x/session", access["P01"]), 404, "not_found", "");
  expect_error(call(p, "POST", "/api/participant/trials/0/session", ""), 401, "unauthorized", "");

  // P01 leaves the first attempt: aborted, and the trial stays next, to be repeated
  {
    Trial quit = open_trial(p, access["P01"], 0);
    EXPECT_EQ(quit.created["scenario"]["camera"], "inboard");
    EXPECT_EQ(quit.created["scenario"]["duration"], duration);
    stream_together({quit.driver.get()}, 0.5);
    quit.driver->ws.drop();
    const auto deadline = std::chrono::steady_clock::now() + 10s;
    json v;
    while (std::chrono::steady_clock::now() < deadline) {
      v = call(p, "GET", "/api/participant", access["P01"]).body_json();
      if (v["trials"][0]["status"] == "aborted") break;
      std::this_thread::sleep_for(50ms);
    }
    EXPECT_EQ(v["trials"][0]["status"], "aborted");
    EXPECT_EQ(v["next"], 0);
  }

  // trial 0 for both together, then trial 1 for both
  std::map<std::string, std::vector<std::string>> runs;  // code -> run ids by trial
  std::map<std::string, std::string> tokens;              // code -> the token of their trial 0
  for (int index = 0; index < 2; ++index) {
    Trial a = open_trial(p, access["P01"], index);
    Trial b = open_trial(p, access["P02"], index);
    EXPECT_EQ(a.created["scenario"]["camera"], index == 0 ? "inboard" : "external");
    if (index == 0) {
      tokens["P01"] = a.created["token"];
      tokens["P02"] = b.created["token"];
    }
    const auto ids = run_together({&a, &b}, duration);
    ASSERT_EQ(ids.size(), 2u);
    runs["P01"].push_back(ids[0]);
    runs["P02"].push_back(ids[1]);
    const json v = call(p, "GET", "/api/participant", access["P01"]).body_json();
    EXPECT_EQ(v["trials"][std::size_t(index)]["status"], "completed");
    EXPECT_EQ(v["trials"][std::size_t(index)]["run_id"], ids[0]);
    if (index == 0) {
      EXPECT_EQ(v["next"], 1);
      expect_error(call(p, "POST", "/api/participant/trials/0/session", access["P01"]), 409, "trial_out_of_order", "");
    } else {
      EXPECT_TRUE(v["next"].is_null());
    }
  }
  expect_error(call(p, "POST", "/api/participant/trials/1/session", access["P02"]), 409, "trial_out_of_order", "");

  // the runs record who and which trial
  const json mine = admin(p, "GET", "/api/runs/" + runs["P01"][1]).body_json();
  EXPECT_EQ(mine["participant"], "P01");
  EXPECT_EQ(mine["experiment_id"], id);
  EXPECT_EQ(mine["trial_index"], 1);
  EXPECT_EQ(mine["camera"], "external");
  EXPECT_FALSE(mine.contains("session_token"));
  EXPECT_EQ(admin(p, "GET", "/api/runs?experiment=" + id).body_json()["total"], 5);  // with the aborted one
  EXPECT_EQ(admin(p, "GET", "/api/runs?experiment=" + id + "&participant=P02").body_json()["total"], 2);
  EXPECT_EQ(admin(p, "GET", "/api/runs?experiment=" + id + "&participant=P02&camera=external").body_json()["total"], 1);
  EXPECT_EQ(admin(p, "GET", "/api/runs?experiment=nope").body_json()["total"], 0);

  // isolation: a participant reads their own runs and nothing else
  for (const std::string& run : runs["P01"]) {
    EXPECT_EQ(call(p, "GET", "/api/runs/" + run, access["P01"]).status, 200);
    EXPECT_EQ(call(p, "GET", "/api/runs/" + run + "/inputs", access["P01"]).status, 200);
    expect_error(call(p, "GET", "/api/runs/" + run, access["P02"]), 403, "forbidden", "");
    expect_error(call(p, "GET", "/api/runs/" + run + "/samples.csv", access["P02"]), 403, "forbidden", "");
    expect_error(call(p, "GET", "/api/runs/" + run + "/inputs", access["P02"]), 403, "forbidden", "");
    expect_error(call(p, "GET", "/api/runs/" + run, ""), 401, "unauthorized", "");
  }
  for (const std::string& target :
       std::vector<std::string>{"/api/runs", "/api/runs?participant=P01", "/api/experiments", "/api/experiments/" + id,
                                "/api/experiments/" + id + "/participants", "/api/experiments/" + id + "/report",
                                "/api/jobs"})
    expect_error(call(p, "GET", target, access["P01"]), 403, "forbidden", "");
  expect_error(call(p, "POST", "/api/experiments/" + id + "/participants", access["P01"], json({{"code", "P03"}}).dump()),
               403, "forbidden", "");
  // a session's token reads its own run (the link of the end message), not another
  EXPECT_EQ(call(p, "GET", "/api/runs/" + runs["P01"][0], tokens["P01"]).status, 200);
  expect_error(call(p, "GET", "/api/runs/" + runs["P02"][0], tokens["P01"]), 403, "forbidden", "");
  expect_error(call(p, "GET", "/api/runs/" + runs["P01"][1], tokens["P01"]), 403, "forbidden", "");
  expect_error(call(p, "GET", "/api/runs", tokens["P01"]), 403, "forbidden", "");

  // the participants' progress, without their secrets
  const HttpResult pl = admin(p, "GET", "/api/experiments/" + id + "/participants");
  ASSERT_EQ(pl.status, 200);
  EXPECT_EQ(pl.body.find(access["P01"]), std::string::npos);
  EXPECT_EQ(pl.body.find("access_code"), std::string::npos);
  const json plist = pl.body_json()["participants"];
  ASSERT_EQ(plist.size(), 2u);
  EXPECT_EQ(plist[1]["code"], "P02");
  EXPECT_EQ(plist[1]["trials"][1]["status"], "completed");
  EXPECT_EQ(plist[1]["trials"][1]["run_id"], runs["P02"][1]);

  // every completed run is identified (time and frequency); the report waits for none of them
  const auto deadline = std::chrono::steady_clock::now() + 120s;
  json rep;
  std::set<std::int64_t> pending_seen;
  while (std::chrono::steady_clock::now() < deadline) {
    const HttpResult r = admin(p, "GET", "/api/experiments/" + id + "/report");
    ASSERT_EQ(r.status, 200) << r.body;
    rep = r.body_json();
    pending_seen.insert(rep["pending_jobs"].get<std::int64_t>());
    if (rep["pending_jobs"] == 0) break;
    std::this_thread::sleep_for(200ms);
  }
  ASSERT_EQ(rep["pending_jobs"], 0) << rep.dump().substr(0, 500);
  EXPECT_EQ(rep["failed_jobs"], 0);
  EXPECT_EQ(rep["experiment"]["id"], id);
  ASSERT_EQ(rep["participants"].size(), 2u);
  for (const auto& part : rep["participants"]) {
    EXPECT_EQ(part["runs_completed"], 2) << part["code"];
    EXPECT_EQ(part["jobs"]["done"], 4) << part["code"];
    for (const std::string camera : {"inboard", "external"}) {
      for (const std::string domain : {"time", "frequency"}) {
        const json* t1 = report_row(part["table1"], camera, domain, "x");
        ASSERT_NE(t1, nullptr) << camera << domain;
        EXPECT_EQ((*t1)["runs"], 1);
        // a 12 s trial cannot identify a PID: a gain is a number, or withheld with the flags named
        // (issue 12: never a bare number, never a bare blank)
        for (const char* g : {"K_P", "K_D"})
          EXPECT_TRUE((*t1)[g].is_number() ||
                      ((*t1)["withheld"][g].get<int>() > 0 && !(*t1)["withheld_reasons"].empty()))
              << t1->dump();
        const json* t2 = report_row(part["table2"], camera, domain, "psi");
        ASSERT_NE(t2, nullptr);
        EXPECT_TRUE((*t2)["mse_identified"].is_number()) << t2->dump();
      }
      const json* t3 = report_row(part["table3"], camera, "", "y");
      ASSERT_NE(t3, nullptr);
      // a number, or the mode withheld with the flags named (a 12 s trial may not excite y)
      EXPECT_TRUE((*t3)["mse"].is_number() ||
                  ((*t3)["withheld"].get<int>() > 0 && !(*t3)["withheld_reasons"].empty()))
          << t3->dump();
      EXPECT_EQ((*t3)["unit"], "m^2");
    }
  }
  // the report's numbers are the runs' own identification results
  const json run_doc = admin(p, "GET", "/api/runs/" + runs["P02"][1]).body_json();
  for (const auto& ident : run_doc["identification"]) {
    if (ident["domain"] != "time") continue;
    const json* t1 = report_row(rep["participants"][1]["table1"], "external", "time", "y");
    ASSERT_NE(t1, nullptr);
    // (or, when the run's own flags withhold it - a 12 s run seldom determines a gain - null with
    // the flags named)
    if ((*t1)["withheld"]["K_P"].get<int>() > 0) {
      EXPECT_TRUE((*t1)["K_P"].is_null());
      EXPECT_FALSE(ident["result"]["flags"].empty());
    } else {
      EXPECT_EQ((*t1)["K_P"], ident["result"]["models"][0]["pid"]["K_P"]["y"]);
    }
  }
  // over participants: both, with their spread
  for (const std::string camera : {"inboard", "external"}) {
    const json* o = report_row(rep["overall"]["table1"], camera, "time", "psi");
    ASSERT_NE(o, nullptr);
    EXPECT_EQ((*o)["participants"], 2);
    EXPECT_EQ((*o)["runs"], 2);
    if ((*o)["withheld"]["K_P"].get<int>() == 0) {
      EXPECT_TRUE((*o)["K_P"].is_number());
      EXPECT_TRUE((*o)["K_P_sd"].is_number());
      EXPECT_TRUE((*o)["K_P_ci95"].is_array());
    } else {
      EXPECT_FALSE((*o)["withheld_reasons"].empty()) << o->dump();
    }
    const json* o3 = report_row(rep["overall"]["table3"], camera, "", "x");
    ASSERT_NE(o3, nullptr);
    EXPECT_EQ((*o3)["participants"], 2);
  }
  // and as CSV
  const HttpResult csv = admin(p, "GET", "/api/experiments/" + id + "/report?format=csv");
  ASSERT_EQ(csv.status, 200);
  EXPECT_NE(csv.content_type.find("text/csv"), std::string::npos);
  EXPECT_EQ(csv.body.rfind("table,participant,camera,domain,mode,quantity,value,", 0), 0u);
  EXPECT_NE(csv.body.find("\ntable1,P01,inboard,time,x,K_P,"), std::string::npos);
  EXPECT_NE(csv.body.find("\ntable3,overall,external,time,psi,mse,"), std::string::npos);
}

TEST(ServeExperiments, ATrialCutShortByACrashIsInterruptedAndNextAgain) {
  TempDir dir;
  std::string id, access, run_id;
  {
    ServerProcess server(dir.path(), {"--checkpoint-interval", "0.5", "--workers", "0", "--admin-key", kKey});
    const unsigned short p = server.port();
    id = create_experiment(p, two_trials(60));
    const HttpResult r = admin(p, "POST", "/api/experiments/" + id + "/participants", json({{"code", "P01"}}).dump());
    ASSERT_EQ(r.status, 201) << r.body;
    access = r.body_json()["access_code"];
    Trial t = open_trial(p, access, 0);
    run_id = t.created["id"];  // a run keeps its session's id
    stream_together({t.driver.get()}, 1.5);
    t.driver->sync();
    // the checkpoints are in; the trial is running
    const json v = call(p, "GET", "/api/participant", access).body_json();
    EXPECT_EQ(v["trials"][0]["status"], "running");
    expect_error(call(p, "POST", "/api/participant/trials/0/session", access), 409, "trial_running", "");
    server.kill();  // SIGKILL: no shutdown at all
  }
  ServerProcess again(dir.path(), {"--checkpoint-interval", "0.5", "--workers", "0", "--admin-key", kKey});
  const unsigned short p = again.port();
  // the same link still works; the trial is interrupted, with its data, and next again
  const json v = call(p, "GET", "/api/participant", access).body_json();
  EXPECT_EQ(v["trials"][0]["status"], "interrupted") << v.dump();
  EXPECT_EQ(v["trials"][0]["run_id"], run_id);
  EXPECT_EQ(v["next"], 0);
  const json run = call(p, "GET", "/api/runs/" + run_id, access).body_json();
  EXPECT_EQ(run["status"], "interrupted");
  EXPECT_EQ(run["trial_index"], 0);
  EXPECT_GT(run["samples"]["t"].size(), 5u);
  Trial retry = open_trial(p, access, 0);
  EXPECT_EQ(retry.created["state"], "ready");
  // the report counts nothing identified yet, and hides nothing
  const json rep = admin(p, "GET", "/api/experiments/" + id + "/report").body_json();
  EXPECT_EQ(rep["participants"][0]["runs_completed"], 0);
  EXPECT_EQ(rep["pending_jobs"], 0);
}

}  // namespace
}  // namespace rovlab::test

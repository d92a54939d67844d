// Integration: an online study (issue 15) on the real `rovlab serve`. Participants arrive by the
// public link with their platform id (idempotent; quota; open/closed), pass or fail the
// pre-checks, consent (recorded with the text's version and hash), answer the demographics, do a
// practice trial (not identified), answer the comprehension question and run two counterbalanced
// trials (a balanced Latin square) with a NASA-TLX after each; a trial cut short is invalid and
// repeated. The monitor counts them, the report has the TLX per camera and leaves out practice
// and invalid runs. An experiment without `study` keeps behaving as before (serve_experiments_test).
#include <gtest/gtest.h>

#include <set>
#include <thread>

#include "../http_expect.hpp"
#include "../live_driver.hpp"
#include "rovlab/app/study.hpp"

namespace rovlab::test {
namespace {

const std::string kKey = "test-admin-key-study-0123456789";
const std::string kConsent = "I agree that my inputs are recorded for this study.";

HttpResult admin(unsigned short port, const std::string& method, const std::string& target,
                 const std::string& body = {}) {
  return call(port, method, target, kKey, body);
}

json study_experiment(double practice_s, double trial_s) {
  return {{"name", "cameras online"},
          {"instructions", "Follow the marks."},
          {"consent", kConsent},
          {"consent_version", "2026-12-v1"},
          {"break_seconds", 0},
          {"trials",
           {{{"scenario", "paper_marks_inboard"}, {"label", "practice"}, {"practice", true}, {"duration", practice_s}},
            {{"scenario", "paper_marks_inboard"}, {"label", "inboard"}, {"duration", trial_s}},
            {{"scenario", "paper_marks_inboard"}, {"camera", "external"}, {"label", "external"}, {"duration", trial_s}}}},
          {"study",
           {{"order", "latin_square"},
            {"enrolment", {{"quota", 2}}},
            {"completion_url", "https://app.prolific.com/submissions/complete?cc=C1A2B3"},
            {"completion_code", "C1A2B3"},
            {"screened_out_url", "https://app.prolific.com/submissions/complete?cc=SCREEN"},
            {"screened_out_code", "SCREEN"},
            {"prechecks", {{"min_fps", 30}, {"min_width", 360}, {"input", "any"}}},
            {"comprehension", {{"question", "What do you follow?"}, {"choices", {"the marks", "nothing"}}, {"answer", 0}}},
            {"validity", {{"min_seconds", trial_s - 1.0}}},
            {"questionnaires",
             {{{"id", "demo"}, {"kind", "demographics"}, {"when", "before_trials"}},
              {{"id", "tlx"}, {"kind", "nasa_tlx"}, {"when", "after_each_trial"}}}}}}};
}

json good_checks() {
  return {{"passed", true},
          {"checks",
           {{"webgl", {{"ok", true}, {"value", true}}},
            {"fps", {{"ok", true}, {"value", 60}}},
            {"screen", {{"ok", true}, {"value", {{"w", 390}, {"h", 844}}}}},
            {"input", {{"ok", true}, {"value", {"keyboard"}}}},
            {"rtt_ms", {{"ok", true}, {"value", 12}}}}},
          {"user_agent", "test"}};
}

json tlx_answers(int base) {
  return {{"mental", base}, {"physical", base + 10}, {"temporal", base + 20},
          {"performance", base}, {"effort", base + 10}, {"frustration", base + 20}};
}

// a trial run to its end (or stopped after `stop_after` s of wall time); the end message
json run_trial(unsigned short port, const std::string& access, int index, double duration, double stop_after = -1) {
  const HttpResult r = call(port, "POST", "/api/participant/trials/" + std::to_string(index) + "/session", access);
  EXPECT_EQ(r.status, 201) << r.body;
  if (r.status != 201) return nullptr;
  LiveDriver d(port, r.body_json());
  d.begin();
  if (stop_after >= 0) {
    stream_together({&d}, stop_after);
    d.ws.send({{"type", "stop"}});
  } else {
    stream_together({&d}, duration + 3.0);
  }
  EXPECT_TRUE(d.wait_end(10s));
  return d.end ? *d.end : json(nullptr);
}

json view(unsigned short port, const std::string& access) {
  const HttpResult r = call(port, "GET", "/api/participant", access);
  EXPECT_EQ(r.status, 200) << r.body;
  return r.body_json();
}

TEST(ServeStudy, TheStudyBlockIsCheckedAndShownWithItsDefaults) {
  TempDir dir;
  ServerProcess server(dir.path(), {"--workers", "0", "--admin-key", kKey});
  const unsigned short p = server.port();
  auto post = [&](const json& b) { return admin(p, "POST", "/api/experiments", b.dump()); };
  auto with_study = [&](const std::string& k, const json& v) {
    json b = study_experiment(2, 3);
    b["study"][k] = v;
    return b;
  };
  expect_error(post(with_study("order", "alphabetical")), 400, "invalid_document", "/study/order");
  expect_error(post(with_study("enrolment", {{"quota", 0}})), 400, "invalid_document", "/study/enrolment/quota");
  expect_error(post(with_study("completion_url", "ftp://x")), 400, "invalid_document", "/study/completion_url");
  expect_error(post(with_study("questionnaires", {{{"id", "a"}, {"kind", "nasa_tlx"}, {"when", "after_trials"}},
                                                  {{"id", "b"}, {"kind", "custom"}, {"when", "after_trials"},
                                                   {"items", {{{"id", "x"}, {"type", "radio"}, {"label", "X"}}}}}})),
               400, "invalid_document", "/study/questionnaires/1/items/0/type");
  expect_error(post(with_study("prechecks", {{"input", "mouse"}})), 400, "invalid_document", "/study/prechecks/input");
  json bad_practice = study_experiment(2, 3);
  bad_practice["trials"][0]["practice"] = "yes";
  expect_error(post(bad_practice), 400, "invalid_document", "/trials/0/practice");
  json bad_version = study_experiment(2, 3);
  bad_version["consent_version"] = std::string(65, 'v');
  expect_error(post(bad_version), 400, "invalid_document", "/consent_version");
  json all_practice = study_experiment(2, 3);
  for (auto& t : all_practice["trials"]) t["practice"] = true;
  expect_error(post(all_practice), 400, "invalid_document", "/trials");
  EXPECT_EQ(admin(p, "GET", "/api/experiments").body_json()["total"], 0);  // none stored

  // without a study: the defaults, no public link, and the study endpoints know nothing of it
  json plain = study_experiment(2, 3);
  plain.erase("study");
  plain.erase("consent_version");
  const HttpResult made = post(plain);
  ASSERT_EQ(made.status, 201) << made.body;
  const std::string plain_id = made.body_json()["id"];
  const json pe = admin(p, "GET", "/api/experiments/" + plain_id).body_json();
  EXPECT_EQ(pe["consent_version"], "1");
  EXPECT_EQ(pe["study"]["order"], "fixed");
  EXPECT_TRUE(pe["study"]["enrolment"].is_null());
  EXPECT_TRUE(pe["public_link"].is_null());
  EXPECT_EQ(pe["trials"][0]["practice"], true);
  expect_error(http(p, "GET", "/api/studies/" + plain_id), 404, "not_found");
  expect_error(http(p, "POST", "/api/studies/" + plain_id + "/enrol", R"({"params":{"PROLIFIC_PID":"x"}})"), 404,
               "not_found");
  expect_error(admin(p, "PATCH", "/api/experiments/" + plain_id + "/study", R"({"open":false})"), 409, "conflict");
  // a personal participant of it: protocol order, no gates (the consent stays the page's checkbox)
  const HttpResult pp = admin(p, "POST", "/api/experiments/" + plain_id + "/participants", R"({"code":"P01"})");
  ASSERT_EQ(pp.status, 201) << pp.body;
  const json pv = view(p, pp.body_json()["access_code"]);
  EXPECT_EQ(pv["order"], json({0, 1, 2}));
  EXPECT_EQ(pv["state"], "enrolled");
  EXPECT_TRUE(pv["pending_questionnaire"].is_null());

  // with one: normalised, the answer of the comprehension question never shown to participants
  const HttpResult ms = post(study_experiment(2, 3));
  ASSERT_EQ(ms.status, 201) << ms.body;
  const std::string id = ms.body_json()["id"];
  const json se = admin(p, "GET", "/api/experiments/" + id).body_json();
  EXPECT_EQ(se["public_link"], "/experiment.html?study=" + id);
  EXPECT_EQ(se["consent_version"], "2026-12-v1");
  EXPECT_EQ(se["study"]["enrolment"]["id_param"], "PROLIFIC_PID");
  EXPECT_EQ(se["study"]["enrolment"]["extra_params"], json({"STUDY_ID", "SESSION_ID"}));
  EXPECT_EQ(se["study"]["comprehension"]["answer"], 0);
  EXPECT_EQ(se["study"]["questionnaires"][1]["items"].size(), 6u);
  const json face = http(p, "GET", "/api/studies/" + id).body_json();
  EXPECT_EQ(face["open"], true);
  EXPECT_EQ(face["full"], false);
  EXPECT_EQ(face["id_param"], "PROLIFIC_PID");
  EXPECT_EQ(face["prechecks"]["min_fps"], 30.0);
  EXPECT_EQ(face["consent_version"], "2026-12-v1");
  EXPECT_FALSE(face.contains("comprehension"));
  expect_error(http(p, "GET", "/api/studies/nope"), 404, "not_found");
  // the enrolment's errors
  const std::string enrol = "/api/studies/" + id + "/enrol";
  expect_error(http(p, "POST", enrol, "{nope"), 400, "invalid_json");
  expect_error(http(p, "POST", enrol, R"({"params":{}})"), 400, "invalid_document", "/params/PROLIFIC_PID");
  expect_error(http(p, "POST", enrol, R"({"params":{"PROLIFIC_PID":"a b"}})"), 400, "invalid_document",
               "/params/PROLIFIC_PID");
  expect_error(http(p, "POST", enrol, R"({"params":{"PROLIFIC_PID":"ok","STUDY_ID":5}})"), 400, "invalid_document",
               "/params/STUDY_ID");
  expect_error(http(p, "POST", enrol, R"({"params":[]})"), 400, "invalid_document", "/params");
  expect_error(http(p, "POST", enrol, R"({"params":{"PROLIFIC_PID":"ok"},"x":1})"), 400, "invalid_document", "/x");
  expect_error(http(p, "GET", enrol), 405, "method_not_allowed");
  expect_error(admin(p, "PATCH", "/api/experiments/" + id + "/study", R"({"quota":0})"), 400, "invalid_document",
               "/quota");
  expect_error(admin(p, "PATCH", "/api/experiments/" + id + "/study", R"({"shut":true})"), 400, "invalid_document",
               "/shut");
  expect_error(call(p, "PATCH", "/api/experiments/" + id + "/study", "", R"({"open":false})"), 401, "unauthorized");
  expect_error(call(p, "GET", "/api/experiments/" + id + "/monitor", ""), 401, "unauthorized");

  // personal participants of a study get their order by its rule: a random one records its seed
  json rnd = study_experiment(2, 3);
  rnd["study"]["order"] = "random";
  rnd["trials"].push_back(rnd["trials"][1]);
  rnd["trials"].push_back(rnd["trials"][2]);
  const std::string rid = post(rnd).body_json()["id"];
  for (const std::string code : {"R1", "R2", "R3"}) {
    const HttpResult r = admin(p, "POST", "/api/experiments/" + rid + "/participants", json({{"code", code}}).dump());
    ASSERT_EQ(r.status, 201) << r.body;
    const json b = r.body_json();
    ASSERT_TRUE(b["order_seed"].is_number_integer()) << b.dump();
    EXPECT_EQ(b["order"][0], 0);  // the practice trial first
    // the order is the seeded shuffle of the real trials, reproducible from the recorded seed
    const auto expect = app::seeded_shuffle({1, 2, 3, 4}, b["order_seed"].get<std::uint64_t>());
    EXPECT_EQ(b["order"], json({0, expect[0], expect[1], expect[2], expect[3]}));
    EXPECT_EQ(b["source"], "personal");
  }
}

TEST(ServeStudy, PublicLinkPrechecksConsentPracticeCounterbalancedTrialsAndTlx) {
  TempDir dir;
  ServerProcess server(dir.path(), {"--workers", "0", "--admin-key", kKey});
  const unsigned short p = server.port();
  const double practice_s = 2.0, trial_s = 3.0;
  const HttpResult made = admin(p, "POST", "/api/experiments", study_experiment(practice_s, trial_s).dump());
  ASSERT_EQ(made.status, 201) << made.body;
  const std::string id = made.body_json()["id"];
  const std::string enrol = "/api/studies/" + id + "/enrol";
  auto join = [&](const std::string& pid) {
    return http(p, "POST", enrol,
                json({{"params", {{"PROLIFIC_PID", pid}, {"STUDY_ID", "st1"}, {"SESSION_ID", "se-" + pid}, {"other", "x"}}}})
                    .dump());
  };

  // two arrive by the public link; the same id again is the same participant
  const HttpResult a1 = join("5f0a");
  ASSERT_EQ(a1.status, 201) << a1.body;
  EXPECT_EQ(a1.body_json()["code"], "S0001");
  EXPECT_EQ(a1.body_json()["rejoined"], false);
  const std::string A = a1.body_json()["access_code"];
  EXPECT_EQ(a1.body_json()["link"], "/experiment.html?access=" + A);
  const HttpResult again = join("5f0a");
  ASSERT_EQ(again.status, 200) << again.body;
  EXPECT_EQ(again.body_json()["rejoined"], true);
  EXPECT_EQ(again.body_json()["access_code"], A);
  const HttpResult b1 = join("6e1b");
  ASSERT_EQ(b1.status, 201) << b1.body;
  EXPECT_EQ(b1.body_json()["code"], "S0002");
  const std::string B = b1.body_json()["access_code"];
  // the quota (2) is reached: a new id is refused, a known one still rejoins
  expect_error(join("7d2c"), 409, "quota_full");
  EXPECT_EQ(http(p, "GET", "/api/studies/" + id).body_json()["full"], true);
  EXPECT_EQ(join("6e1b").status, 200);
  // the experimenter raises the quota; a third comes and fails the pre-checks
  const HttpResult patched = admin(p, "PATCH", "/api/experiments/" + id + "/study", R"({"quota":3})");
  ASSERT_EQ(patched.status, 200) << patched.body;
  EXPECT_EQ(patched.body_json()["study"]["enrolment"]["quota"], 3);
  const HttpResult c1 = join("7d2c");
  ASSERT_EQ(c1.status, 201) << c1.body;
  const std::string C = c1.body_json()["access_code"];
  json slow = good_checks();
  slow["checks"]["fps"]["value"] = 12;  // the page said passed; the server judges the value
  const HttpResult screened = call(p, "POST", "/api/participant/prechecks", C, slow.dump());
  ASSERT_EQ(screened.status, 200) << screened.body;
  EXPECT_EQ(screened.body_json()["state"], "screened_out");
  EXPECT_EQ(screened.body_json()["redirect"], "https://app.prolific.com/submissions/complete?cc=SCREEN");
  EXPECT_EQ(screened.body_json()["code"], "SCREEN");
  EXPECT_EQ(screened.body_json()["reasons"], json({"fps"}));
  expect_error(call(p, "GET", "/api/participant", C), 403, "forbidden");
  expect_error(call(p, "POST", "/api/participant/trials/0/session", C), 403, "forbidden");
  // closed: nobody new
  ASSERT_EQ(admin(p, "PATCH", "/api/experiments/" + id + "/study", R"({"open":false,"quota":null})").status, 200);
  expect_error(join("8c3d"), 409, "enrolment_closed");
  EXPECT_EQ(http(p, "GET", "/api/studies/" + id).body_json()["open"], false);
  EXPECT_EQ(join("5f0a").status, 200);  // a rejoin still works

  // counterbalanced: a balanced Latin square over the two real trials, by order of arrival
  json va = view(p, A), vb = view(p, B);
  EXPECT_EQ(va["order"], json({0, 1, 2}));
  EXPECT_EQ(va["latin_row"], 0);
  EXPECT_EQ(vb["order"], json({0, 2, 1}));
  EXPECT_EQ(vb["latin_row"], 1);
  EXPECT_EQ(va["source"], "public");
  EXPECT_EQ(va["external_id"], "5f0a");
  EXPECT_EQ(va["params"], json({{"STUDY_ID", "st1"}, {"SESSION_ID", "se-5f0a"}}));  // only the named ones
  EXPECT_EQ(va["state"], "enrolled");
  EXPECT_TRUE(va["consent"].is_null());
  EXPECT_FALSE(va["experiment"]["study"]["comprehension"].contains("answer"));
  EXPECT_EQ(va["experiment"]["study"]["comprehension"]["choices"].size(), 2u);
  EXPECT_EQ(va["experiment"]["consent_sha256"], app::sha256_hex(kConsent));
  EXPECT_EQ(va["trials"][2]["position"], 2);
  EXPECT_EQ(vb["trials"][2]["position"], 1);
  EXPECT_EQ(vb["trials"][0]["practice"], true);
  EXPECT_EQ(va["pending_questionnaire"]["id"], "demo");
  EXPECT_EQ(va["pending_questionnaire"]["items"].size(), 5u);
  EXPECT_EQ(va["questionnaires"].size(), 3u);  // demo, tlx after trial 1, tlx after trial 2
  EXPECT_EQ(va["questionnaires"][1]["trial_index"], 1);
  EXPECT_EQ(vb["questionnaires"][1]["trial_index"], 2);  // in B's order

  const std::string consent_body =
      json({{"version", "2026-12-v1"}, {"text_sha256", app::sha256_hex(kConsent)}}).dump();
  for (const std::string& who : {A, B}) {
    ASSERT_EQ(call(p, "POST", "/api/participant/prechecks", who, good_checks().dump()).status, 200);
    // consent first
    expect_error(call(p, "POST", "/api/participant/trials/0/session", who), 409, "consent_required");
    expect_error(call(p, "POST", "/api/participant/questionnaires/demo", who, R"({"answers":{}})"), 409,
                 "consent_required");
    expect_error(call(p, "POST", "/api/participant/consent", who,
                      json({{"version", "2026-12-v0"}, {"text_sha256", app::sha256_hex(kConsent)}}).dump()),
                 409, "consent_changed", "/version");
    expect_error(call(p, "POST", "/api/participant/consent", who,
                      json({{"version", "2026-12-v1"}, {"text_sha256", app::sha256_hex("other")}}).dump()),
                 409, "consent_changed", "/text_sha256");
    expect_error(call(p, "POST", "/api/participant/consent", who, R"({"version":"2026-12-v1"})"), 400,
                 "invalid_document", "/text_sha256");
    const HttpResult consented = call(p, "POST", "/api/participant/consent", who, consent_body);
    ASSERT_EQ(consented.status, 201) << consented.body;
    EXPECT_EQ(consented.body_json()["version"], "2026-12-v1");
    const HttpResult twice = call(p, "POST", "/api/participant/consent", who, consent_body);
    EXPECT_EQ(twice.status, 200);  // kept, not asked again
    EXPECT_EQ(twice.body_json()["at"], consented.body_json()["at"]);
    // the demographics are due before any trial
    expect_error(call(p, "POST", "/api/participant/trials/0/session", who), 409, "questionnaire_pending");
    expect_error(call(p, "POST", "/api/participant/questionnaires/demo", who,
                      R"({"answers":{"age":"30","gender":"woman","handedness":"right","gaming":3,"rov_experience":"none"}})"),
                 400, "invalid_document", "/answers/age");
    expect_error(call(p, "POST", "/api/participant/questionnaires/demo", who,
                      R"({"trial_index":1,"answers":{}})"),
                 400, "invalid_document", "/trial_index");
    expect_error(call(p, "POST", "/api/participant/questionnaires/nope", who, R"({"answers":{}})"), 404, "not_found");
    const std::string demo =
        R"({"answers":{"age":"25-34","gender":"woman","handedness":"right","gaming":3,"rov_experience":"none"}})";
    const HttpResult d = call(p, "POST", "/api/participant/questionnaires/demo", who, demo);
    ASSERT_EQ(d.status, 201) << d.body;
    EXPECT_TRUE(d.body_json()["trial_index"].is_null());
    expect_error(call(p, "POST", "/api/participant/questionnaires/demo", who, demo), 409, "already_answered");
  }
  const json consented_view = view(p, A);
  EXPECT_EQ(consented_view["state"], "consented");
  EXPECT_EQ(consented_view["consent"]["text_sha256"], app::sha256_hex(kConsent));
  EXPECT_TRUE(consented_view["pending_questionnaire"].is_null());
  EXPECT_EQ(consented_view["prechecks"]["passed"], true);
  EXPECT_EQ(consented_view["prechecks"]["checks"]["fps"]["value"], 60);

  // the practice trial first, for both
  std::map<std::string, std::string> practice_run;
  for (const std::string& who : {A, B}) {
    expect_error(call(p, "POST", "/api/participant/trials/1/session", who), 409, "trial_out_of_order");
    const json end = run_trial(p, who, 0, practice_s);
    ASSERT_TRUE(end.is_object());
    EXPECT_EQ(end["status"], "completed");
    practice_run[who] = end["run_id"];
  }
  // the practice run is not identified
  EXPECT_EQ(admin(p, "GET", "/api/runs/" + practice_run[A]).body_json()["identification"].size(), 0u);
  va = view(p, A);
  EXPECT_EQ(va["state"], "in_progress");
  EXPECT_EQ(va["next"], 1);
  EXPECT_TRUE(va["pending_questionnaire"].is_null());  // no TLX after a practice trial
  // the comprehension question before the first real trial (every attempt counted)
  expect_error(call(p, "POST", "/api/participant/trials/1/session", A), 409, "comprehension_required");
  expect_error(call(p, "POST", "/api/participant/comprehension", A, R"({"answer":5})"), 400, "invalid_document",
               "/answer");
  const json wrong = call(p, "POST", "/api/participant/comprehension", A, R"({"answer":1})").body_json();
  EXPECT_EQ(wrong["correct"], false);
  EXPECT_EQ(wrong["attempts"], 1);
  EXPECT_EQ(view(p, A)["comprehension_passed"], false);
  const json right = call(p, "POST", "/api/participant/comprehension", A, R"({"answer":0})").body_json();
  EXPECT_EQ(right["correct"], true);
  EXPECT_EQ(right["attempts"], 2);
  EXPECT_EQ(call(p, "POST", "/api/participant/comprehension", B, R"({"answer":0})").body_json()["correct"], true);

  // A stops trial 1 at once: completed, but shorter than the minimum: invalid, and next again
  const json short_end = run_trial(p, A, 1, trial_s, 0.3);
  ASSERT_TRUE(short_end.is_object());
  EXPECT_EQ(short_end["status"], "completed");
  va = view(p, A);
  EXPECT_EQ(va["trials"][1]["status"], "invalid");
  EXPECT_EQ(va["trials"][1]["invalid_reason"], "too_short");
  EXPECT_EQ(va["next"], 1);
  expect_error(call(p, "POST", "/api/participant/questionnaires/tlx", A,
                    json({{"trial_index", 1}, {"answers", tlx_answers(40)}}).dump()),
               409, "questionnaire_not_due", "/trial_index");

  // each runs their two real trials in their own order, a TLX after each
  std::map<std::string, std::vector<std::string>> runs;
  for (const std::string& who : {A, B}) {
    const json v0 = view(p, who);
    for (std::size_t pos = 1; pos < 3; ++pos) {
      const int index = v0["order"][pos];
      const json end = run_trial(p, who, index, trial_s);
      ASSERT_TRUE(end.is_object());
      ASSERT_EQ(end["status"], "completed");
      runs[who].push_back(end["run_id"]);
      const json v = view(p, who);
      ASSERT_EQ(v["trials"][std::size_t(index)]["status"], "completed") << v.dump();
      ASSERT_EQ(v["pending_questionnaire"]["id"], "tlx");
      ASSERT_EQ(v["pending_questionnaire"]["trial_index"], index);
      if (pos == 1) {
        const int after = v0["order"][2];
        expect_error(call(p, "POST", "/api/participant/trials/" + std::to_string(after) + "/session", who), 409,
                     "questionnaire_pending");
      }
      // the inboard trial (1) rated 40 + ..., the external (2) 20 + ...; B rates 10 higher
      const int base = (index == 1 ? 40 : 20) + (who == B ? 10 : 0);
      json bad = tlx_answers(base);
      bad["mental"] = 41;
      expect_error(call(p, "POST", "/api/participant/questionnaires/tlx", who,
                        json({{"trial_index", index}, {"answers", bad}}).dump()),
                   400, "invalid_document", "/answers/mental");
      const HttpResult t = call(p, "POST", "/api/participant/questionnaires/tlx", who,
                                json({{"trial_index", index}, {"answers", tlx_answers(base)}}).dump());
      ASSERT_EQ(t.status, 201) << t.body;
      EXPECT_DOUBLE_EQ(t.body_json()["scores"]["raw_tlx"].get<double>(), base + 10.0);
      EXPECT_FALSE(t.body_json()["scores"].contains("weighted_tlx"));
    }
    const json done = view(p, who);
    EXPECT_EQ(done["state"], "completed") << done.dump();
    EXPECT_TRUE(done["next"].is_null());
    EXPECT_EQ(done["completion"]["url"], "https://app.prolific.com/submissions/complete?cc=C1A2B3");
    EXPECT_EQ(done["completion"]["code"], "C1A2B3");
  }
  // the real runs are identified (their jobs queued), the practice runs are not
  EXPECT_EQ(admin(p, "GET", "/api/runs/" + runs[A][0]).body_json()["identification"].size(), 2u);
  EXPECT_EQ(admin(p, "GET", "/api/runs/" + practice_run[B]).body_json()["identification"].size(), 0u);
  const json ping = call(p, "GET", "/api/participant/ping", A).body_json();
  EXPECT_TRUE(ping["t"].is_number());

  // the experimenter's view: states, sources, and the monitor's counts
  const json plist = admin(p, "GET", "/api/experiments/" + id + "/participants").body_json()["participants"];
  ASSERT_EQ(plist.size(), 3u);
  EXPECT_EQ(plist[0]["state"], "completed");
  EXPECT_EQ(plist[0]["source"], "public");
  EXPECT_EQ(plist[0]["external_id"], "5f0a");
  EXPECT_EQ(plist[2]["state"], "screened_out");
  EXPECT_EQ(plist[2]["prechecks"]["reasons"], json({"fps"}));
  const json mon = admin(p, "GET", "/api/experiments/" + id + "/monitor").body_json();
  EXPECT_EQ(mon["counts"]["completed"], 2);
  EXPECT_EQ(mon["counts"]["screened_out"], 1);
  EXPECT_EQ(mon["counts"]["enrolled"], 0);
  ASSERT_EQ(mon["trials"].size(), 3u);
  EXPECT_EQ(mon["trials"][0]["practice"], true);
  EXPECT_EQ(mon["trials"][1]["started"], 2);
  EXPECT_EQ(mon["trials"][1]["completed"], 2);
  EXPECT_EQ(mon["trials"][2]["completed"], 2);
  EXPECT_EQ(mon["trials"][1]["dropped_out"], 0);
  EXPECT_EQ(mon["participants"].size(), 3u);

  // the report: two real runs each (not the practice one, not the invalid one) and the TLX
  const json rep = admin(p, "GET", "/api/experiments/" + id + "/report").body_json();
  ASSERT_EQ(rep["participants"].size(), 3u);
  EXPECT_EQ(rep["participants"][0]["runs_completed"], 2) << rep["participants"][0].dump().substr(0, 400);
  EXPECT_EQ(rep["participants"][1]["runs_completed"], 2);
  ASSERT_EQ(rep["tlx"].size(), 2u);  // external, inboard
  for (const auto& row : rep["tlx"]) {
    const bool inboard = row["camera"] == "inboard";
    EXPECT_EQ(row["participants"], 2);
    // per participant: raw = base + 10; over the two: the mean, sd and interval
    EXPECT_DOUBLE_EQ(row["raw_tlx"].get<double>(), inboard ? 55.0 : 35.0);
    EXPECT_NEAR(row["raw_tlx_sd"].get<double>(), std::sqrt(50.0), 1e-9);
    EXPECT_TRUE(row["raw_tlx_ci95"].is_array());
    EXPECT_DOUBLE_EQ(row["subscales"]["mental"].get<double>(), inboard ? 45.0 : 25.0);
    EXPECT_TRUE(row["weighted_tlx"].is_null());
  }
  EXPECT_DOUBLE_EQ(rep["participants"][1]["tlx"][1]["raw_tlx"].get<double>(), 60.0);  // B, inboard
  const std::string csv = admin(p, "GET", "/api/experiments/" + id + "/report?format=csv").body;
  EXPECT_NE(csv.find("\ntlx,overall,inboard,,,raw_tlx,55.0,"), std::string::npos) << csv.substr(0, 300);
  EXPECT_NE(csv.find("\ntlx,S0001,external,,,mental,20.0,"), std::string::npos);
}

TEST(ServeStudy, AnInactiveTrialIsInvalidAndRepeated) {
  TempDir dir;
  ServerProcess server(dir.path(), {"--workers", "0", "--admin-key", kKey});
  const unsigned short p = server.port();
  const double duration = 2.0;
  json doc = {{"name", "activity"},
              {"instructions", "Steer."},
              {"trials", {{{"scenario", "paper_marks_inboard"}, {"duration", duration}}}},
              {"study", {{"validity", {{"min_input_activity", 0.5}}}}}};
  const HttpResult made = admin(p, "POST", "/api/experiments", doc.dump());
  ASSERT_EQ(made.status, 201) << made.body;
  const std::string id = made.body_json()["id"];
  const HttpResult added = admin(p, "POST", "/api/experiments/" + id + "/participants", R"({"code":"P01"})");
  ASSERT_EQ(added.status, 201) << added.body;
  const std::string access = added.body_json()["access_code"];
  // no consent text: no consent needed; the stick is held still the whole trial
  const HttpResult r = call(p, "POST", "/api/participant/trials/0/session", access);
  ASSERT_EQ(r.status, 201) << r.body;
  {
    LiveDriver d(p, r.body_json());
    d.begin();
    const auto t0 = std::chrono::steady_clock::now();
    for (std::int64_t seq = 0; !d.end && std::chrono::steady_clock::now() - t0 < std::chrono::seconds(8); ++seq) {
      std::this_thread::sleep_for(33ms);
      d.drain();
      if (!d.ended && d.ws.is_open())
        d.ws.send({{"type", "input"}, {"seq", seq}, {"t_client", now_ms()}, {"axes", {0.0, 0.01, 0.0}}});
    }
    ASSERT_TRUE(d.wait_end(10s));
    EXPECT_EQ((*d.end)["status"], "completed");
  }
  json v = view(p, access);
  EXPECT_EQ(v["trials"][0]["status"], "invalid") << v.dump();
  EXPECT_EQ(v["trials"][0]["invalid_reason"], "inactive");
  EXPECT_EQ(v["next"], 0);
  EXPECT_EQ(v["state"], "in_progress");
  const json mon = admin(p, "GET", "/api/experiments/" + id + "/monitor").body_json();
  EXPECT_EQ(mon["trials"][0]["invalid"], 1);
  EXPECT_EQ(mon["counts"]["in_progress"], 1);
  // the report has no completed run of it yet
  EXPECT_EQ(admin(p, "GET", "/api/experiments/" + id + "/report").body_json()["participants"][0]["runs_completed"], 0);
  // repeated with the stick moving: valid, and done
  const json end = run_trial(p, access, 0, duration);
  ASSERT_TRUE(end.is_object());
  v = view(p, access);
  EXPECT_EQ(v["trials"][0]["status"], "completed");
  EXPECT_TRUE(v["trials"][0]["invalid_reason"].is_null());
  EXPECT_TRUE(v["next"].is_null());
  EXPECT_EQ(v["state"], "completed");
  EXPECT_TRUE(v["completion"]["url"].is_null());  // the study sets none
  const json rep = admin(p, "GET", "/api/experiments/" + id + "/report").body_json();
  EXPECT_EQ(rep["participants"][0]["runs_completed"], 1);
  EXPECT_EQ(rep["tlx"], json::array());  // no NASA-TLX in this study: no rows
  EXPECT_EQ(admin(p, "GET", "/api/experiments/" + id + "/report?format=csv").body.find("\ntlx,"), std::string::npos);
}

}  // namespace
}  // namespace rovlab::test

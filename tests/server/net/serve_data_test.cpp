// Integration: data rights and export on the real `rovlab serve` (issue 15; docs/EXPERIMENTS.md
// "Data rights and export"). Two participants run a trial each; their consent, questionnaire
// answers, comprehension attempts, pre-checks and trial validity are written into the database
// beside them (the rows of migration 0011, as the study endpoints write them). Then:
// - the export is a zip that Python's zipfile (an independent reader) opens, every CRC right,
//   every member deflated, every column of every file in the data dictionary;
// - the experimenter deletes one participant: their runs, samples, inputs, jobs, answers,
//   consent are gone, the other participant's are intact to the row, a free run that carries
//   the same code is untouched, the deletion is audited without the deleted data, and the
//   export holds exactly the rest;
// - a participant withdraws: the same, their access code stops working (403), their row stays a
//   tombstone whose external id cannot enrol again;
// - a deletion that fails midway changes nothing (a trigger makes its last write fail);
// - a live run cannot be deleted (409 run_live); runs and experiments are deleted and audited;
//   every bad request is refused naming the field.
#include <gtest/gtest.h>

#include <fstream>
#include <map>
#include <set>
#include <thread>

#include "../http_expect.hpp"
#include "../live_driver.hpp"
#include "rovlab/storage/storage.hpp"

namespace rovlab::test {
namespace {

const std::string kKey = "test-admin-key-data-rights-0123";

HttpResult admin(unsigned short port, const std::string& method, const std::string& target,
                 const std::string& body = {}) {
  return call(port, method, target, kKey, body);
}

json two_trials(double duration) {
  return {{"name", "data rights"},
          {"instructions", "Follow the marks."},
          {"consent", "I agree."},
          {"break_seconds", 0},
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

std::string add_participant(unsigned short port, const std::string& id, const std::string& code) {
  const HttpResult r = admin(port, "POST", "/api/experiments/" + id + "/participants", json({{"code", code}}).dump());
  EXPECT_EQ(r.status, 201) << r.body;
  return r.body_json().value("access_code", "");
}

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

// drives the sessions to their natural end; their run ids
std::vector<std::string> run_to_end(std::vector<LiveDriver*> drivers, double duration) {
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

// a free run (POST /api/sessions, the admin's) labelled with a participant's code: no experiment's
std::string free_run(unsigned short port, const std::string& code) {
  const HttpResult r = admin(port, "POST", "/api/sessions",
                             json({{"scenario", short_scenario(port, "paper_marks_inboard", 2)}, {"participant", code}}).dump());
  EXPECT_EQ(r.status, 201) << r.body;
  LiveDriver d(port, r.body_json());
  d.begin();
  const auto ids = run_to_end({&d}, 2);
  return ids.empty() ? std::string() : ids[0];
}

// direct access to the server's database (SQLite file or the PostgreSQL database of the test)
struct Database {
  std::unique_ptr<storage::Db> db;
  explicit Database(const std::filesystem::path& dir) : db(storage::open_db(database_target(dir))) {}
  std::int64_t count(const std::string& sql, const std::vector<std::string>& args = {}) {
    storage::Stmt& s = db->statement(sql.c_str(), sql.c_str());
    for (std::size_t i = 0; i < args.size(); ++i) s.bind(int(i + 1), args[i]);
    return storage::read_count(s);
  }
  std::string text(const std::string& sql, const std::vector<std::string>& args = {}) {
    storage::Stmt& s = db->statement(sql.c_str(), sql.c_str());
    for (std::size_t i = 0; i < args.size(); ++i) s.bind(int(i + 1), args[i]);
    storage::Released r(s);
    return s.step() && !s.is_null(0) ? s.text(0) : std::string("NULL");
  }
  void exec(const std::string& sql) { db->exec(sql, "test"); }
  std::int64_t participant_row(const std::string& experiment, const std::string& code) {
    return count("SELECT id FROM participants WHERE experiment_id = ?1 AND code = ?2", {experiment, code});
  }
  // what the study endpoints (migration 0011) record of a participant who came by the public
  // link, consented, passed the pre-checks, answered the comprehension question and a NASA-TLX
  void seed(const std::string& experiment, const std::string& code, const std::string& run_id) {
    const std::string pid = std::to_string(participant_row(experiment, code));
    const std::string c = "'" + code + "'";
    exec("UPDATE participants SET source = 'public', external_id = 'EXT_" + code +
         "', params_json = '{\"STUDY_ID\":\"st1\",\"SESSION_ID\":\"se_" + code + "\"}', state = 'in_progress',"
         " order_json = '[0,1]', prechecks_json = '{\"passed\":true,\"checks\":{\"webgl\":{\"ok\":true,\"value\":true},"
         "\"fps\":{\"ok\":true,\"value\":59.5},\"screen\":{\"ok\":true,\"value\":{\"w\":1280,\"h\":800}}},"
         "\"user_agent\":\"UA, of " + code + "\"}' WHERE id = " + pid);
    exec("INSERT INTO consent_records (participant_id, at, version, text_sha256) VALUES (" + pid +
         ", 1000, '1', 'sha_of_" + code + "')");
    exec("INSERT INTO questionnaire_answers (participant_id, questionnaire, trial_index, answers_json, scores_json, at)"
         " VALUES (" + pid + ", 'tlx', 0, '{\"mental\":55,\"effort\":40,\"note\":\"secret answer of " + code +
         "\"}', '{\"raw_tlx\":47.5,\"weighted_tlx\":null}', 2000)");
    exec("INSERT INTO comprehension_attempts (participant_id, answer, correct, at) VALUES (" + pid + ", 1, 1, 1500)");
    exec("INSERT INTO trial_validity (run_id, valid, reason, sim_seconds, input_activity) VALUES ('" + run_id +
         "', 1, NULL, 3.0, 0.8)");
    (void)c;
  }
  // rows of everything a participant has, by kind
  std::map<std::string, std::int64_t> holdings(const std::string& experiment, const std::string& code) {
    const std::string pid = std::to_string(participant_row(experiment, code));
    const std::vector<std::string> ec = {experiment, code};
    const std::string runs = "(SELECT id FROM runs WHERE experiment_id = ?1 AND participant = ?2)";
    return {{"runs", count("SELECT count(*) FROM runs WHERE experiment_id = ?1 AND participant = ?2", ec)},
            {"samples", count("SELECT CAST(coalesce(sum(count), 0) AS bigint) FROM run_samples WHERE run_id IN " + runs, ec)},
            {"inputs", count("SELECT count(*) FROM run_inputs WHERE run_id IN " + runs, ec)},
            {"jobs", count("SELECT count(*) FROM jobs WHERE run_id IN " + runs, ec)},
            {"validity", count("SELECT count(*) FROM trial_validity WHERE run_id IN " + runs, ec)},
            {"answers", count("SELECT count(*) FROM questionnaire_answers WHERE participant_id = " + pid)},
            {"consent", count("SELECT count(*) FROM consent_records WHERE participant_id = " + pid)},
            {"comprehension", count("SELECT count(*) FROM comprehension_attempts WHERE participant_id = " + pid)}};
  }
};

// the export read by Python's zipfile (tests/server/net/check_export.py)
json read_export(const std::filesystem::path& dir, const HttpResult& r) {
  EXPECT_EQ(r.status, 200) << r.body.substr(0, 300);
  EXPECT_EQ(r.content_type, "application/zip");
  const auto zip = dir / "export.zip";
  {
    std::ofstream out(zip, std::ios::binary);
    out << r.body;
  }
  const auto summary = dir / "export.json";
  const std::string cmd = "python3 " + std::string(ROVLAB_SOURCE_DIR) + "/tests/server/net/check_export.py " +
                          zip.string() + " > " + summary.string();
  EXPECT_EQ(std::system(cmd.c_str()), 0) << cmd;
  // and Info-ZIP's unzip, a second independent reader, tests every member's CRC (scripts/bootstrap
  // installs it: a missing reader fails the test rather than skipping the check)
  const std::string t = "unzip -tq " + zip.string() + " >/dev/null";
  EXPECT_EQ(std::system(t.c_str()), 0) << t << " (unzip is installed by scripts/bootstrap)";
  std::ifstream in(summary);
  std::stringstream ss;
  ss << in.rdbuf();
  json j = json::parse(ss.str(), nullptr, false);
  EXPECT_TRUE(j.is_object()) << ss.str();
  return j;
}

// the values of one column of an exported table
std::vector<std::string> column(const json& summary, const std::string& file, const std::string& name) {
  const json& t = summary["tables"][file];
  std::size_t at = 0;
  for (; at < t["header"].size(); ++at)
    if (t["header"][at] == name) break;
  std::vector<std::string> out;
  if (at == t["header"].size()) {
    ADD_FAILURE() << file << " has no column " << name;
    return out;
  }
  for (const auto& row : t["rows"]) out.push_back(row[at]);
  return out;
}
std::set<std::string> distinct(const std::vector<std::string>& v) { return {v.begin(), v.end()}; }

void expect_sound_zip(const json& s) {
  const std::vector<std::string> files = {"participants.csv", "trials.csv",         "runs.csv",
                                          "samples.csv",      "inputs.csv",         "identification.csv",
                                          "questionnaires.csv", "consent.csv",     "prechecks.csv",
                                          "comprehension.csv", "data_dictionary.csv"};
  EXPECT_EQ(s["files"], json(files));
  for (const auto& f : files) EXPECT_EQ(s["methods"][f], 8) << f << " is not deflated";
  EXPECT_EQ(s["undescribed"], json::array()) << "columns the dictionary does not describe";
  EXPECT_EQ(s["described_absent"], json::array()) << "the dictionary describes columns that are not there";
  EXPECT_EQ(s["ragged"], json::array()) << "rows not as long as their header";
}

// a run to the end for each of the participants, together; their run ids by code
std::map<std::string, std::string> one_trial_each(unsigned short p, const std::map<std::string, std::string>& access,
                                                  double duration) {
  std::vector<Trial> trials;
  std::vector<LiveDriver*> drivers;
  std::vector<std::string> codes;
  for (const auto& [code, a] : access) {
    trials.push_back(open_trial(p, a, 0));
    codes.push_back(code);
  }
  for (auto& t : trials) drivers.push_back(t.driver.get());
  const auto ids = run_to_end(drivers, duration);
  std::map<std::string, std::string> out;
  for (std::size_t i = 0; i < ids.size(); ++i) out[codes[i]] = ids[i];
  return out;
}

TEST(ServeData, DeletingOneParticipantLeavesTheOtherWholeAndTheExportHoldsExactlyTheRest) {
  TempDir dir;
  ServerProcess server(dir.path(), {"--workers", "1", "--admin-key", kKey});
  const unsigned short p = server.port();
  // 12 s trials: long enough for the automatic identification to give results (as in
  // serve_experiments_test), which the export's identification.csv then holds
  const std::string id = create_experiment(p, two_trials(12));
  ASSERT_FALSE(id.empty());
  std::map<std::string, std::string> access = {{"P01", add_participant(p, id, "P01")},
                                               {"P02", add_participant(p, id, "P02")}};
  auto runs = one_trial_each(p, access, 12);
  ASSERT_EQ(runs.size(), 2u);
  const json rep = poll_until(p, kKey, "/api/experiments/" + id + "/report",
                              [](const json& r) { return r["pending_jobs"] == 0; }, 120s);
  ASSERT_EQ(rep["pending_jobs"], 0);
  const std::string free = free_run(p, "P01");  // the same code, no experiment: not P01's trial
  ASSERT_FALSE(free.empty());
  Database db(dir.path());
  db.seed(id, "P01", runs["P01"]);
  db.seed(id, "P02", runs["P02"]);
  const auto p01 = db.holdings(id, "P01");
  const auto p02 = db.holdings(id, "P02");
  for (const auto& h : {p01, p02}) {
    EXPECT_EQ(h.at("runs"), 1);
    EXPECT_GT(h.at("samples"), 10);
    EXPECT_GT(h.at("inputs"), 10);
    EXPECT_EQ(h.at("answers"), 1);
    EXPECT_EQ(h.at("consent"), 1);
  }
  const std::int64_t free_samples = db.count("SELECT CAST(coalesce(sum(count), 0) AS bigint) FROM run_samples WHERE run_id = ?1", {free});
  EXPECT_GT(free_samples, 0);

  // the export, both participants
  {
    const HttpResult r = admin(p, "GET", "/api/experiments/" + id + "/export");
    EXPECT_EQ(r.disposition, "attachment; filename=\"data_rights-" + id + ".zip\"");
    const json s = read_export(dir.path(), r);
    expect_sound_zip(s);
    EXPECT_EQ(column(s, "participants.csv", "participant"), (std::vector<std::string>{"P01", "P02"}));
    EXPECT_EQ(column(s, "participants.csv", "external_id"), (std::vector<std::string>{"EXT_P01", "EXT_P02"}));
    EXPECT_EQ(column(s, "participants.csv", "param_SESSION_ID"), (std::vector<std::string>{"se_P01", "se_P02"}));
    EXPECT_EQ(column(s, "trials.csv", "participant"), (std::vector<std::string>{"P01", "P01", "P02", "P02"}));
    EXPECT_EQ(column(s, "trials.csv", "status"), (std::vector<std::string>{"completed", "pending", "completed", "pending"}));
    EXPECT_EQ(column(s, "trials.csv", "valid")[0], "true");
    EXPECT_EQ(distinct(column(s, "runs.csv", "run_id")), (std::set<std::string>{runs["P01"], runs["P02"]}));
    EXPECT_EQ(distinct(column(s, "samples.csv", "run_id")), (std::set<std::string>{runs["P01"], runs["P02"]}));
    EXPECT_EQ(std::int64_t(s["tables"]["samples.csv"]["rows"].size()), p01.at("samples") + p02.at("samples"));
    EXPECT_EQ(std::int64_t(s["tables"]["inputs.csv"]["rows"].size()), p01.at("inputs") + p02.at("inputs"));
    // the answers long: mental, effort, note and the score raw_tlx (weighted_tlx null: no row)
    EXPECT_EQ(column(s, "questionnaires.csv", "item"),
              (std::vector<std::string>{"effort", "mental", "note", "raw_tlx", "effort", "mental", "note", "raw_tlx"}));
    EXPECT_EQ(column(s, "consent.csv", "text_sha256"), (std::vector<std::string>{"sha_of_P01", "sha_of_P02"}));
    EXPECT_EQ(column(s, "prechecks.csv", "check"),
              (std::vector<std::string>{"fps", "screen", "webgl", "fps", "screen", "webgl"}));
    EXPECT_EQ(column(s, "prechecks.csv", "user_agent")[0], "UA, of P01");  // quoted, read back whole
    EXPECT_EQ(column(s, "comprehension.csv", "correct"), (std::vector<std::string>{"true", "true"}));
    EXPECT_EQ(s["tables"]["samples.csv"]["header"][0], "run_id");
    // the identification results, long: both runs, both domains, the gains and the fit metrics
    EXPECT_EQ(distinct(column(s, "identification.csv", "run_id")), (std::set<std::string>{runs["P01"], runs["P02"]}));
    EXPECT_EQ(distinct(column(s, "identification.csv", "domain")), (std::set<std::string>{"time", "frequency"}));
    const auto params = distinct(column(s, "identification.csv", "parameter"));
    for (const char* q : {"K_P", "K_I", "K_D", "mse_identified", "mse_run"}) EXPECT_TRUE(params.count(q)) << q;
    // (a mode the fit did not determine has no value and no row: never an empty value)
    for (const auto& m : distinct(column(s, "identification.csv", "mode")))
      EXPECT_TRUE(m.empty() || m == "x" || m == "y" || m == "psi") << m;
    for (const auto& v : column(s, "identification.csv", "value")) EXPECT_FALSE(v.empty());
  }

  // the experimenter deletes P01
  const HttpResult del = admin(p, "DELETE", "/api/experiments/" + id + "/participants/P01");
  ASSERT_EQ(del.status, 200) << del.body;
  const json deleted = del.body_json()["deleted"];
  EXPECT_EQ(deleted["runs"], 1);
  EXPECT_EQ(deleted["samples"], p01.at("samples"));
  EXPECT_EQ(deleted["inputs"], p01.at("inputs"));
  EXPECT_EQ(deleted["jobs"], p01.at("jobs"));
  EXPECT_EQ(deleted["answers"], 1);
  EXPECT_EQ(deleted["consent"], 1);
  EXPECT_EQ(deleted["comprehension"], 1);
  EXPECT_EQ(deleted["participants"], 1);

  // P01 is gone, everything of theirs
  EXPECT_EQ(db.count("SELECT count(*) FROM participants WHERE experiment_id = ?1 AND code = 'P01'", {id}), 0);
  EXPECT_EQ(db.count("SELECT count(*) FROM runs WHERE id = ?1", {runs["P01"]}), 0);
  EXPECT_EQ(db.count("SELECT count(*) FROM run_samples WHERE run_id = ?1", {runs["P01"]}), 0);
  EXPECT_EQ(db.count("SELECT count(*) FROM run_inputs WHERE run_id = ?1", {runs["P01"]}), 0);
  EXPECT_EQ(db.count("SELECT count(*) FROM jobs WHERE run_id = ?1", {runs["P01"]}), 0);
  EXPECT_EQ(db.count("SELECT count(*) FROM trial_validity WHERE run_id = ?1", {runs["P01"]}), 0);
  EXPECT_EQ(db.count("SELECT count(*) FROM questionnaire_answers"), 1);
  EXPECT_EQ(db.count("SELECT count(*) FROM consent_records"), 1);
  expect_error(admin(p, "GET", "/api/runs/" + runs["P01"]), 404, "not_found");
  expect_error(admin(p, "GET", "/api/experiments/" + id + "/participants/P01"), 404, "not_found");
  expect_error(call(p, "GET", "/api/participant", access["P01"]), 403, "forbidden");
  // P02 is whole, to the row
  EXPECT_EQ(db.holdings(id, "P02"), p02);
  EXPECT_EQ(call(p, "GET", "/api/participant", access["P02"]).status, 200);
  const HttpResult csv = admin(p, "GET", "/api/runs/" + runs["P02"] + "/samples.csv");
  ASSERT_EQ(csv.status, 200);
  EXPECT_EQ(std::int64_t(std::count(csv.body.begin(), csv.body.end(), '\n')), p02.at("samples") + 1);
  // the free run with the code P01 was not P01's trial: untouched
  EXPECT_EQ(admin(p, "GET", "/api/runs/" + free).status, 200);
  EXPECT_EQ(db.count("SELECT CAST(coalesce(sum(count), 0) AS bigint) FROM run_samples WHERE run_id = ?1", {free}),
            free_samples);
  EXPECT_EQ(admin(p, "GET", "/api/runs?experiment=" + id).body_json()["total"], 1);

  // audited, without the deleted data
  const HttpResult audit = admin(p, "GET", "/api/audit");
  ASSERT_EQ(audit.status, 200) << audit.body;
  const json a = audit.body_json();
  EXPECT_EQ(a["total"], 1);
  ASSERT_EQ(a["entries"].size(), 1u);
  const json& e = a["entries"][0];
  EXPECT_EQ(e["action"], "delete_participant");
  EXPECT_EQ(e["by"], "admin");
  EXPECT_EQ(e["experiment_id"], id);
  EXPECT_EQ(e["participant"], "P01");
  EXPECT_EQ(e["run_ids"], json::array({runs["P01"]}));
  EXPECT_EQ(e["counts"], deleted);
  EXPECT_TRUE(e["at"].is_number());
  for (const std::string& secret : {access["P01"], std::string("EXT_P01"), std::string("secret answer"),
                                   std::string("sha_of_P01"), std::string("se_P01"), std::string("UA, of")})
    EXPECT_EQ(audit.body.find(secret), std::string::npos) << secret;

  // the export: exactly the rest
  {
    const json s = read_export(dir.path(), admin(p, "GET", "/api/experiments/" + id + "/export"));
    expect_sound_zip(s);
    EXPECT_EQ(column(s, "participants.csv", "participant"), (std::vector<std::string>{"P02"}));
    EXPECT_EQ(distinct(column(s, "trials.csv", "participant")), (std::set<std::string>{"P02"}));
    EXPECT_EQ(column(s, "runs.csv", "run_id"), (std::vector<std::string>{runs["P02"]}));
    EXPECT_EQ(distinct(column(s, "samples.csv", "run_id")), (std::set<std::string>{runs["P02"]}));
    EXPECT_EQ(std::int64_t(s["tables"]["samples.csv"]["rows"].size()), p02.at("samples"));
    EXPECT_EQ(distinct(column(s, "inputs.csv", "run_id")), (std::set<std::string>{runs["P02"]}));
    EXPECT_EQ(distinct(column(s, "questionnaires.csv", "participant")), (std::set<std::string>{"P02"}));
    EXPECT_EQ(column(s, "consent.csv", "participant"), (std::vector<std::string>{"P02"}));
    EXPECT_EQ(distinct(column(s, "prechecks.csv", "participant")), (std::set<std::string>{"P02"}));
    EXPECT_EQ(column(s, "comprehension.csv", "participant"), (std::vector<std::string>{"P02"}));
    for (const auto& r : s["tables"]["identification.csv"]["rows"]) EXPECT_EQ(r[0], runs["P02"]);
  }
}

TEST(ServeData, AWithdrawnParticipantsDataAreGoneAndTheirCodeStopsWorking) {
  TempDir dir;
  ServerProcess server(dir.path(), {"--workers", "1", "--admin-key", kKey});
  const unsigned short p = server.port();
  const std::string id = create_experiment(p, two_trials(3));
  std::map<std::string, std::string> access = {{"P01", add_participant(p, id, "P01")},
                                               {"P02", add_participant(p, id, "P02")}};
  auto runs = one_trial_each(p, access, 3);
  ASSERT_EQ(runs.size(), 2u);
  Database db(dir.path());
  db.seed(id, "P01", runs["P01"]);
  db.seed(id, "P02", runs["P02"]);
  const auto p02 = db.holdings(id, "P02");
  const std::int64_t row = db.participant_row(id, "P01");

  // bad withdrawals
  const std::string w = "/api/participant/withdraw";
  expect_error(call(p, "POST", w, ""), 401, "unauthorized");
  expect_error(call(p, "POST", w, kKey), 403, "forbidden");
  expect_error(call(p, "POST", w, access["P01"], R"({"why": "bored"})"), 400, "invalid_document", "/why");
  expect_error(call(p, "POST", w, access["P01"], "[]"), 400, "invalid_document", "/");
  expect_error(call(p, "POST", w, access["P01"], "{nope"), 400, "invalid_json");
  expect_error(call(p, "GET", w, access["P01"]), 405, "method_not_allowed");
  EXPECT_EQ(db.holdings(id, "P01").at("runs"), 1);  // none of them touched anything

  // P01 has a session open for the next trial (not started): withdrawal ends it
  const HttpResult open = call(p, "POST", "/api/participant/trials/1/session", access["P01"]);
  ASSERT_EQ(open.status, 201) << open.body;
  EXPECT_EQ(http(p, "GET", "/api/sessions").body_json()["sessions"].size(), 1u);

  const HttpResult r = call(p, "POST", w, access["P01"], "{}");
  ASSERT_EQ(r.status, 200) << r.body;
  EXPECT_EQ(r.body_json()["withdrawn"], true);
  EXPECT_EQ(r.body_json()["deleted"]["runs"], 1);
  EXPECT_EQ(r.body_json()["deleted"]["answers"], 1);
  EXPECT_EQ(r.body_json()["deleted"]["consent"], 1);
  EXPECT_EQ(http(p, "GET", "/api/sessions").body_json()["sessions"].size(), 0u);

  // the code reaches nothing any more
  expect_error(call(p, "GET", "/api/participant", access["P01"]), 403, "forbidden");
  expect_error(call(p, "POST", w, access["P01"]), 403, "forbidden");
  expect_error(call(p, "POST", "/api/participant/trials/0/session", access["P01"]), 403, "forbidden");
  expect_error(call(p, "GET", "/api/runs/" + runs["P01"], access["P01"]), 404, "not_found");
  // their data are gone; the row is a tombstone: code, external id, state, time; a new secret
  const auto gone = db.holdings(id, "P01");
  for (const auto& [kind, n] : gone) EXPECT_EQ(n, 0) << kind;
  const std::string r_id = std::to_string(row);
  EXPECT_EQ(db.text("SELECT state FROM participants WHERE id = " + r_id), "withdrawn");
  EXPECT_NE(db.text("SELECT withdrawn_at FROM participants WHERE id = " + r_id), "NULL");
  EXPECT_EQ(db.text("SELECT external_id FROM participants WHERE id = " + r_id), "EXT_P01");
  EXPECT_EQ(db.text("SELECT params_json FROM participants WHERE id = " + r_id), "{}");
  EXPECT_EQ(db.text("SELECT prechecks_json FROM participants WHERE id = " + r_id), "NULL");
  const std::string fresh = db.text("SELECT access_code FROM participants WHERE id = " + r_id);
  EXPECT_EQ(fresh.size(), 64u);
  EXPECT_NE(fresh, access["P01"]);
  EXPECT_EQ(db.text("SELECT selector FROM participants WHERE id = " + r_id), fresh.substr(0, 16));
  // the external id cannot enrol again: the tombstone holds it (participants_by_external)
  EXPECT_THROW(db.exec("INSERT INTO participants (experiment_id, code, selector, access_code, created_at, source,"
                       " external_id) VALUES ('" + id + "', 'S0009', 'x', 'x', 0, 'public', 'EXT_P01')"),
               storage::Error);
  // the tombstone is not the experimenter's to remove (it keeps the id from enrolling again)
  expect_error(admin(p, "DELETE", "/api/experiments/" + id + "/participants/P01"), 409, "conflict");
  EXPECT_EQ(db.text("SELECT state FROM participants WHERE id = " + r_id), "withdrawn");
  // P02 whole
  EXPECT_EQ(db.holdings(id, "P02"), p02);
  EXPECT_EQ(call(p, "GET", "/api/participant", access["P02"]).status, 200);

  // audited as the participant's, without their data
  const HttpResult audit = admin(p, "GET", "/api/audit");
  const json e = audit.body_json()["entries"][0];
  EXPECT_EQ(e["action"], "withdraw");
  EXPECT_EQ(e["by"], "participant");
  EXPECT_EQ(e["participant"], "P01");
  EXPECT_EQ(e["run_ids"], json::array({runs["P01"]}));
  for (const std::string& secret : {access["P01"], fresh, std::string("EXT_P01"), std::string("secret answer")})
    EXPECT_EQ(audit.body.find(secret), std::string::npos) << secret;
  expect_error(call(p, "GET", "/api/audit", access["P02"]), 403, "forbidden");
  expect_error(call(p, "GET", "/api/audit", ""), 401, "unauthorized");

  // the export leaves the withdrawn participant out entirely
  const json s = read_export(dir.path(), admin(p, "GET", "/api/experiments/" + id + "/export"));
  expect_sound_zip(s);
  EXPECT_EQ(column(s, "participants.csv", "participant"), (std::vector<std::string>{"P02"}));
  EXPECT_EQ(distinct(column(s, "samples.csv", "run_id")), (std::set<std::string>{runs["P02"]}));
  EXPECT_EQ(distinct(column(s, "questionnaires.csv", "participant")), (std::set<std::string>{"P02"}));
}

// the same through the study endpoints themselves (docs/EXPERIMENTS.md "Online studies"): two
// people arrive by the public link, pass the pre-checks, consent, run the trial and answer the
// NASA-TLX; one withdraws, cannot enrol again with the same platform id, and the export holds
// exactly the other
TEST(ServeData, APublicParticipantWithdrawsAndTheirPlatformIdCannotEnrolAgain) {
  TempDir dir;
  ServerProcess server(dir.path(), {"--workers", "0", "--admin-key", kKey});
  const unsigned short p = server.port();
  json doc = two_trials(3);
  doc["trials"].erase(1);
  doc["study"] = {{"enrolment", json::object()},
                  {"questionnaires", {{{"id", "tlx"}, {"kind", "nasa_tlx"}, {"when", "after_each_trial"}}}}};
  const std::string id = create_experiment(p, doc);
  ASSERT_FALSE(id.empty());
  const std::string enrol = "/api/studies/" + id + "/enrol";
  auto join = [&](const std::string& pid) {
    return http(p, "POST", enrol, json({{"params", {{"PROLIFIC_PID", pid}, {"STUDY_ID", "st1"}, {"SESSION_ID", "se_" + pid}}}}).dump());
  };
  const json checks = {{"passed", true},
                       {"checks",
                        {{"webgl", {{"ok", true}, {"value", true}}},
                         {"fps", {{"ok", true}, {"value", 60}}},
                         {"screen", {{"ok", true}, {"value", {{"w", 1280}, {"h", 800}}}}},
                         {"input", {{"ok", true}, {"value", {"keyboard"}}}},
                         {"rtt_ms", {{"ok", true}, {"value", 12}}}}},
                       {"user_agent", "test browser"}};
  std::map<std::string, std::string> access;  // platform id -> access code
  std::map<std::string, std::string> codes;   // platform id -> participant code
  for (const std::string pid : {"5f00aaa", "5f00bbb"}) {
    const HttpResult r = join(pid);
    ASSERT_EQ(r.status, 201) << r.body;
    access[pid] = r.body_json()["access_code"];
    codes[pid] = r.body_json()["code"];
    const std::string& a = access[pid];
    ASSERT_EQ(call(p, "POST", "/api/participant/prechecks", a, checks.dump()).status, 200);
    const json v = call(p, "GET", "/api/participant", a).body_json();
    const HttpResult c = call(p, "POST", "/api/participant/consent", a,
                              json({{"version", v["experiment"]["consent_version"]},
                                    {"text_sha256", v["experiment"]["consent_sha256"]}}).dump());
    ASSERT_EQ(c.status, 201) << c.body;
  }
  std::map<std::string, std::string> by_code;
  for (const auto& [pid, a] : access) by_code[pid] = a;
  const auto runs = one_trial_each(p, by_code, 3);  // keyed by platform id here
  ASSERT_EQ(runs.size(), 2u);
  for (const auto& [pid, a] : access) {
    const HttpResult q = call(p, "POST", "/api/participant/questionnaires/tlx", a,
                              json({{"trial_index", 0},
                                    {"answers", {{"mental", 50}, {"physical", 10}, {"temporal", 20}, {"performance", 30},
                                                 {"effort", 40}, {"frustration", 5}}}}).dump());
    ASSERT_EQ(q.status, 201) << q.body;
  }
  Database db(dir.path());
  const auto a_before = db.holdings(id, codes["5f00aaa"]);
  const auto b_before = db.holdings(id, codes["5f00bbb"]);
  EXPECT_EQ(a_before.at("consent"), 1);
  EXPECT_EQ(a_before.at("answers"), 1);
  EXPECT_EQ(a_before.at("runs"), 1);

  const HttpResult w = call(p, "POST", "/api/participant/withdraw", access["5f00aaa"]);
  ASSERT_EQ(w.status, 200) << w.body;
  for (const auto& [kind, n] : db.holdings(id, codes["5f00aaa"])) EXPECT_EQ(n, 0) << kind;
  EXPECT_EQ(db.holdings(id, codes["5f00bbb"]), b_before);
  expect_error(call(p, "GET", "/api/participant", access["5f00aaa"]), 403, "forbidden");
  // the same platform id cannot come back; the other rejoins as before
  expect_error(join("5f00aaa"), 403, "forbidden");
  const HttpResult again = join("5f00bbb");
  EXPECT_EQ(again.status, 200) << again.body;
  EXPECT_EQ(again.body_json()["rejoined"], true);
  // the experimenter's list shows the withdrawn one without data
  const HttpResult list = admin(p, "GET", "/api/experiments/" + id + "/participants");
  EXPECT_EQ(list.body.find("5f00aaa"), std::string::npos) << list.body;

  const json s = read_export(dir.path(), admin(p, "GET", "/api/experiments/" + id + "/export"));
  expect_sound_zip(s);
  EXPECT_EQ(column(s, "participants.csv", "participant"), (std::vector<std::string>{codes["5f00bbb"]}));
  EXPECT_EQ(column(s, "participants.csv", "external_id"), (std::vector<std::string>{"5f00bbb"}));
  EXPECT_EQ(column(s, "participants.csv", "source"), (std::vector<std::string>{"public"}));
  EXPECT_EQ(column(s, "participants.csv", "param_STUDY_ID"), (std::vector<std::string>{"st1"}));
  EXPECT_EQ(column(s, "runs.csv", "run_id"), (std::vector<std::string>{runs.at("5f00bbb")}));
  EXPECT_EQ(column(s, "consent.csv", "participant"), (std::vector<std::string>{codes["5f00bbb"]}));
  const auto items = column(s, "questionnaires.csv", "item");
  EXPECT_EQ(items.size(), 7u);  // the six subscales and raw_tlx
  EXPECT_NE(std::find(items.begin(), items.end(), "raw_tlx"), items.end());
  EXPECT_EQ(distinct(column(s, "questionnaires.csv", "participant")), (std::set<std::string>{codes["5f00bbb"]}));
  EXPECT_EQ(distinct(column(s, "prechecks.csv", "participant")), (std::set<std::string>{codes["5f00bbb"]}));
  EXPECT_EQ(column(s, "prechecks.csv", "check").size(), 5u);
  EXPECT_EQ(column(s, "trials.csv", "status"), (std::vector<std::string>{"completed"}));
}

// a run the study's validity criteria find too short is invalid in the export even when nobody
// looked at the participant since (the export judges the runs not judged yet)
TEST(ServeData, TheExportJudgesTheValidityOfRunsNotJudgedYet) {
  TempDir dir;
  ServerProcess server(dir.path(), {"--workers", "0", "--admin-key", kKey});
  const unsigned short p = server.port();
  json doc = two_trials(3);
  doc["consent"] = "";
  doc["study"] = {{"validity", {{"min_seconds", 10}}}};
  const std::string id = create_experiment(p, doc);
  const std::map<std::string, std::string> access = {{"P01", add_participant(p, id, "P01")}};
  const auto runs = one_trial_each(p, access, 3);
  ASSERT_EQ(runs.size(), 1u);
  Database db(dir.path());
  EXPECT_EQ(db.count("SELECT count(*) FROM trial_validity"), 0);  // not judged yet
  const json s = read_export(dir.path(), admin(p, "GET", "/api/experiments/" + id + "/export"));
  expect_sound_zip(s);
  EXPECT_EQ(column(s, "trials.csv", "status"), (std::vector<std::string>{"invalid", "pending"}));
  EXPECT_EQ(column(s, "trials.csv", "valid"), (std::vector<std::string>{"false", ""}));
  EXPECT_EQ(column(s, "trials.csv", "invalid_reason"), (std::vector<std::string>{"too_short", ""}));
  EXPECT_EQ(column(s, "runs.csv", "valid"), (std::vector<std::string>{"false"}));
  EXPECT_EQ(db.count("SELECT count(*) FROM trial_validity"), 1);  // judged once, and kept
  // as the participant's page says
  const json v = call(p, "GET", "/api/participant", access.at("P01")).body_json();
  EXPECT_EQ(v["trials"][0]["status"], "invalid");
}

TEST(ServeData, ADeletionThatFailsMidwayChangesNothing) {
  TempDir dir;
  ServerProcess server(dir.path(), {"--workers", "0", "--admin-key", kKey});
  const unsigned short p = server.port();
  const std::string id = create_experiment(p, two_trials(3));
  const std::map<std::string, std::string> access = {{"P01", add_participant(p, id, "P01")}};
  auto runs = one_trial_each(p, access, 3);
  ASSERT_EQ(runs.size(), 1u);
  Database db(dir.path());
  db.seed(id, "P01", runs["P01"]);
  const auto before = db.holdings(id, "P01");
  // the audit entry, the last write of every deletion, fails
  if (db.db->dialect() == storage::Dialect::kPostgres)
    db.exec("CREATE FUNCTION test_refuse() RETURNS trigger LANGUAGE plpgsql AS $$ BEGIN RAISE EXCEPTION 'refused'; END $$;"
            " CREATE TRIGGER test_refuse BEFORE INSERT ON audit_log FOR EACH ROW EXECUTE FUNCTION test_refuse();");
  else
    db.exec("CREATE TRIGGER test_refuse BEFORE INSERT ON audit_log BEGIN SELECT RAISE(ABORT, 'refused'); END;");
  expect_error(admin(p, "DELETE", "/api/experiments/" + id + "/participants/P01"), 500, "internal");
  expect_error(call(p, "POST", "/api/participant/withdraw", access.at("P01")), 500, "internal");
  expect_error(admin(p, "DELETE", "/api/runs/" + runs["P01"]), 500, "internal");
  expect_error(admin(p, "DELETE", "/api/experiments/" + id), 500, "internal");
  // all or nothing: nothing
  EXPECT_EQ(db.holdings(id, "P01"), before);
  EXPECT_EQ(db.text("SELECT state FROM participants WHERE experiment_id = ?1 AND code = 'P01'", {id}), "in_progress");
  EXPECT_EQ(call(p, "GET", "/api/participant", access.at("P01")).status, 200);
  EXPECT_EQ(admin(p, "GET", "/api/experiments/" + id).status, 200);
  EXPECT_EQ(admin(p, "GET", "/api/audit").body_json()["total"], 0);
  // once the audit can be written, the deletion goes through
  db.exec(db.db->dialect() == storage::Dialect::kPostgres ? "DROP TRIGGER test_refuse ON audit_log"
                                                          : "DROP TRIGGER test_refuse");
  EXPECT_EQ(admin(p, "DELETE", "/api/experiments/" + id + "/participants/P01").status, 200);
  for (const auto& [kind, n] : db.holdings(id, "P01")) EXPECT_EQ(n, 0) << kind;
}

TEST(ServeData, RunsAndExperimentsAreDeletedAuditedAndALiveRunIsNot) {
  TempDir dir;
  ServerProcess server(dir.path(), {"--workers", "0", "--admin-key", kKey, "--checkpoint-interval", "0.5"});
  const unsigned short p = server.port();
  const std::string id = create_experiment(p, two_trials(4));
  const std::string access = add_participant(p, id, "P01");
  const std::string free = free_run(p, "P01");
  Database db(dir.path());

  // a live run (checkpointed, so its row is there): not deletable, nor is what holds it
  Trial t = open_trial(p, access, 0);
  const std::string live = t.created["id"];
  stream_together({t.driver.get()}, 1.5);
  t.driver->sync();
  ASSERT_EQ(admin(p, "GET", "/api/runs/" + live).body_json()["status"], "running");
  expect_error(admin(p, "DELETE", "/api/runs/" + live), 409, "run_live");
  expect_error(admin(p, "DELETE", "/api/experiments/" + id + "/participants/P01"), 409, "run_live");
  expect_error(admin(p, "DELETE", "/api/experiments/" + id), 409, "run_live");
  EXPECT_EQ(admin(p, "GET", "/api/audit").body_json()["total"], 0);
  stream_together({t.driver.get()}, 6);
  ASSERT_TRUE(t.driver->wait_end(10s));
  const std::string run = (*t.driver->end)["run_id"];
  ASSERT_EQ(run, live);

  // the admin's key only; the methods; the body
  expect_error(call(p, "DELETE", "/api/runs/" + run, ""), 401, "unauthorized");
  expect_error(call(p, "DELETE", "/api/runs/" + run, access), 403, "forbidden");
  expect_error(call(p, "DELETE", "/api/experiments/" + id, access), 403, "forbidden");
  expect_error(call(p, "DELETE", "/api/experiments/" + id + "/participants/P01", "wrong-key-0123456789"), 403,
               "forbidden");
  const HttpResult put = admin(p, "PUT", "/api/runs/" + run);
  expect_error(put, 405, "method_not_allowed");
  EXPECT_EQ(put.allow, "GET, DELETE");
  expect_error(admin(p, "DELETE", "/api/runs/" + run + "?force=1"), 400, "invalid_parameter", "force");
  expect_error(admin(p, "DELETE", "/api/runs/" + run, R"({"force": true})"), 400, "invalid_document", "/force");
  expect_error(admin(p, "DELETE", "/api/runs/nope"), 404, "not_found");
  expect_error(admin(p, "DELETE", "/api/experiments/nope"), 404, "not_found");
  expect_error(admin(p, "DELETE", "/api/experiments/" + id + "/participants/P99"), 404, "not_found");
  expect_error(admin(p, "GET", "/api/audit?limit=0"), 400, "invalid_parameter", "limit");
  expect_error(admin(p, "GET", "/api/audit?colour=red"), 400, "invalid_parameter", "colour");
  expect_error(admin(p, "POST", "/api/audit"), 405, "method_not_allowed");
  expect_error(call(p, "GET", "/api/experiments/" + id + "/export", ""), 401, "unauthorized");
  expect_error(call(p, "GET", "/api/experiments/" + id + "/export", access), 403, "forbidden");
  expect_error(admin(p, "GET", "/api/experiments/nope/export"), 404, "not_found");
  expect_error(admin(p, "GET", "/api/experiments/" + id + "/export?format=csv"), 400, "invalid_parameter", "format");
  expect_error(admin(p, "POST", "/api/experiments/" + id + "/export"), 405, "method_not_allowed");
  EXPECT_EQ(admin(p, "GET", "/api/runs/" + run).status, 200);  // none of them deleted it

  // the run, then its trial is pending again
  const std::int64_t samples =
      db.count("SELECT CAST(coalesce(sum(count), 0) AS bigint) FROM run_samples WHERE run_id = ?1", {run});
  const HttpResult d = admin(p, "DELETE", "/api/runs/" + run);
  ASSERT_EQ(d.status, 200) << d.body;
  EXPECT_EQ(d.body_json()["deleted"]["runs"], 1);
  EXPECT_EQ(d.body_json()["deleted"]["samples"], samples);
  EXPECT_GT(d.body_json()["deleted"]["inputs"].get<int>(), 0);
  expect_error(admin(p, "GET", "/api/runs/" + run), 404, "not_found");
  expect_error(admin(p, "DELETE", "/api/runs/" + run), 404, "not_found");
  EXPECT_EQ(db.count("SELECT count(*) FROM run_samples WHERE run_id = ?1", {run}), 0);
  EXPECT_EQ(db.count("SELECT count(*) FROM run_inputs WHERE run_id = ?1", {run}), 0);
  EXPECT_EQ(call(p, "GET", "/api/participant", access).body_json()["trials"][0]["status"], "pending");

  // a completed trial run, then the whole experiment
  Trial again = open_trial(p, access, 0);
  ASSERT_EQ(run_to_end({again.driver.get()}, 4).size(), 1u);
  const HttpResult de = admin(p, "DELETE", "/api/experiments/" + id);
  ASSERT_EQ(de.status, 200) << de.body;
  EXPECT_EQ(de.body_json()["deleted"]["experiments"], 1);
  EXPECT_EQ(de.body_json()["deleted"]["participants"], 1);
  EXPECT_EQ(de.body_json()["deleted"]["runs"], 1);
  expect_error(admin(p, "GET", "/api/experiments/" + id), 404, "not_found");
  expect_error(call(p, "GET", "/api/participant", access), 403, "forbidden");
  EXPECT_EQ(db.count("SELECT count(*) FROM runs WHERE experiment_id = ?1", {id}), 0);
  EXPECT_EQ(db.count("SELECT count(*) FROM participants WHERE experiment_id = ?1", {id}), 0);
  EXPECT_EQ(admin(p, "GET", "/api/runs/" + free).status, 200);  // a free run is no experiment's

  // the log, newest first, paged
  const json all = admin(p, "GET", "/api/audit").body_json();
  EXPECT_EQ(all["total"], 2);
  ASSERT_EQ(all["entries"].size(), 2u);
  EXPECT_EQ(all["entries"][0]["action"], "delete_experiment");
  EXPECT_EQ(all["entries"][0]["experiment_id"], id);
  EXPECT_TRUE(all["entries"][0]["participant"].is_null());
  EXPECT_EQ(all["entries"][1]["action"], "delete_run");
  EXPECT_EQ(all["entries"][1]["run_ids"], json::array({run}));
  EXPECT_EQ(all["entries"][1]["participant"], "P01");
  const json second = admin(p, "GET", "/api/audit?limit=1&offset=1").body_json();
  EXPECT_EQ(second["total"], 2);
  ASSERT_EQ(second["entries"].size(), 1u);
  EXPECT_EQ(second["entries"][0]["action"], "delete_run");
}

}  // namespace
}  // namespace rovlab::test

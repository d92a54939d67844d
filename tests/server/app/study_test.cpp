// The online study's rules (server/src/app/study.cpp) as plain functions: the balanced Latin
// square, the seeded order, NASA-TLX scoring, answers checked against items, pre-checks judged
// against thresholds, validity, the questionnaire flow, SHA-256, and the study block's errors
// naming their field.
#include <gtest/gtest.h>

#include <map>
#include <set>

#include "rovlab/app/errors.hpp"
#include "rovlab/app/study.hpp"

namespace rovlab::app {
namespace {

using nlohmann::json;

void expect_field(const std::function<void()>& f, const std::string& field) {
  try {
    f();
    ADD_FAILURE() << "no error, expected one at " << field;
  } catch (const ServiceError& e) {
    EXPECT_EQ(e.code(), "invalid_document");
    EXPECT_EQ(e.field(), field) << e.what();
  }
}

TEST(StudyWilliams, EachConditionOncePerRowAndColumnAndEachOrderedPairAdjacentEquallyOften) {
  for (int n = 1; n <= 9; ++n) {
    const auto sq = williams_square(n);
    const std::size_t rows = n % 2 == 0 ? std::size_t(n) : std::size_t(2 * n);
    ASSERT_EQ(sq.size(), rows) << n;
    for (const auto& row : sq) {
      ASSERT_EQ(row.size(), std::size_t(n));
      EXPECT_EQ(std::set<int>(row.begin(), row.end()).size(), std::size_t(n)) << "a row repeats a condition, n=" << n;
      for (int c : row) EXPECT_TRUE(c >= 0 && c < n);
    }
    // each block of n rows is a Latin square: every condition once per column
    for (std::size_t block = 0; block < rows; block += std::size_t(n))
      for (int col = 0; col < n; ++col) {
        std::set<int> seen;
        for (std::size_t r = block; r < block + std::size_t(n); ++r) seen.insert(sq[r][std::size_t(col)]);
        EXPECT_EQ(seen.size(), std::size_t(n)) << "n=" << n << " column " << col;
      }
    // carry-over balance: every ordered pair (a, b), a != b, follows directly equally often
    std::map<std::pair<int, int>, int> adjacent;
    for (const auto& row : sq)
      for (std::size_t k = 0; k + 1 < row.size(); ++k) ++adjacent[{row[k], row[k + 1]}];
    if (n >= 2) {
      EXPECT_EQ(adjacent.size(), std::size_t(n * (n - 1))) << n;
      for (const auto& [pair, times] : adjacent) EXPECT_EQ(times, n % 2 == 0 ? 1 : 2) << n << ": " << pair.first << "," << pair.second;
    }
  }
  // the first row of the classic construction
  EXPECT_EQ(williams_square(4)[0], (std::vector<int>{0, 1, 3, 2}));
}

TEST(StudyOrder, PracticeFirstThenFixedRandomOrLatinRows) {
  const std::vector<bool> practice = {true, false, false, false, false};
  EXPECT_EQ(make_order("fixed", practice, 1, 0).order, (std::vector<int>{0, 1, 2, 3, 4}));
  const auto r1 = make_order("random", practice, 12345, 0);
  const auto r2 = make_order("random", practice, 12345, 7);
  EXPECT_EQ(r1.order, r2.order);  // the recorded seed reproduces the order
  ASSERT_TRUE(r1.seed.has_value());
  EXPECT_EQ(r1.order[0], 0);
  EXPECT_EQ(std::set<int>(r1.order.begin(), r1.order.end()), (std::set<int>{0, 1, 2, 3, 4}));
  std::set<std::vector<int>> distinct;
  for (std::uint64_t s = 0; s < 50; ++s) distinct.insert(make_order("random", practice, s, 0).order);
  EXPECT_GT(distinct.size(), 10u);  // the seed matters
  // latin_square: row = participants assigned so far mod rows, over the non-practice trials
  const auto sq = williams_square(4);
  for (int assigned = 0; assigned < 9; ++assigned) {
    const auto o = make_order("latin_square", practice, 0, assigned);
    ASSERT_TRUE(o.latin_row.has_value());
    EXPECT_EQ(*o.latin_row, assigned % 4);
    ASSERT_EQ(o.order.size(), 5u);
    EXPECT_EQ(o.order[0], 0);
    for (std::size_t k = 0; k < 4; ++k) EXPECT_EQ(o.order[k + 1], 1 + sq[std::size_t(assigned % 4)][k]);
  }
  EXPECT_FALSE(make_order("fixed", practice, 0, 0).latin_row.has_value());
}

TEST(StudyTlx, RawIsTheMeanAndWeightedCountsTheChosenPairs) {
  const json answers = {{"mental", 80}, {"physical", 20}, {"temporal", 50},
                        {"performance", 30}, {"effort", 70}, {"frustration", 10}};
  EXPECT_DOUBLE_EQ(tlx_scores(answers, nullptr)["raw_tlx"].get<double>(), (80 + 20 + 50 + 30 + 70 + 10) / 6.0);
  EXPECT_FALSE(tlx_scores(answers, nullptr).contains("weighted_tlx"));
  // weights: mental chosen 5 times, effort 4, temporal 3, performance 2, frustration 1, physical 0
  json chosen = json::array();
  const std::map<std::string, int> rank = {{"mental", 5}, {"effort", 4}, {"temporal", 3},
                                           {"performance", 2}, {"frustration", 1}, {"physical", 0}};
  for (const auto& [a, b] : tlx_pairs()) chosen.push_back(rank.at(a) > rank.at(b) ? a : b);
  const json s = tlx_scores(answers, &chosen);
  EXPECT_DOUBLE_EQ(s["weighted_tlx"].get<double>(), (5 * 80 + 4 * 70 + 3 * 50 + 2 * 30 + 1 * 10 + 0 * 20) / 15.0);
  EXPECT_EQ(tlx_pairs().size(), 15u);

  // through the questionnaire: the items are checked, then scored
  const json q = parse_study({{"questionnaires", {{{"id", "tlx"}, {"kind", "nasa_tlx"}, {"weights", true},
                                                  {"when", "after_each_trial"}}}}},
                             {false, false})["questionnaires"][0];
  ASSERT_EQ(q["items"].size(), 7u);
  EXPECT_EQ(q["items"][3]["left"], "Perfect");
  EXPECT_EQ(q["items"][0]["right"], "Very high");
  json full = answers;
  full["weights"] = chosen;
  EXPECT_DOUBLE_EQ(check_answers(q, full)["weighted_tlx"].get<double>(), s["weighted_tlx"].get<double>());
  json off_grid = full;
  off_grid["mental"] = 82;
  expect_field([&] { check_answers(q, off_grid); }, "/answers/mental");
  json too_high = full;
  too_high["effort"] = 105;
  expect_field([&] { check_answers(q, too_high); }, "/answers/effort");
  json missing = full;
  missing.erase("frustration");
  expect_field([&] { check_answers(q, missing); }, "/answers/frustration");
  json bad_pair = full;
  bad_pair["weights"][3] = "frustration";  // pair 3 is mental/effort
  expect_field([&] { check_answers(q, bad_pair); }, "/answers/weights/3");
  json short_pairs = full;
  short_pairs["weights"].erase(0);
  expect_field([&] { check_answers(q, short_pairs); }, "/answers/weights");
  json extra = full;
  extra["mood"] = 3;
  expect_field([&] { check_answers(q, extra); }, "/answers/mood");
}

TEST(StudyAnswers, CustomItemsAndDemographics) {
  const json study = parse_study(
      {{"questionnaires",
        {{{"id", "demo"}, {"kind", "demographics"}, {"when", "before_trials"}},
         {{"id", "final"}, {"kind", "custom"}, {"when", "after_trials"},
          {"items",
           {{{"id", "enjoy"}, {"type", "likert"}, {"label", "I enjoyed it"}, {"points", 7}},
            {{"id", "hard"}, {"type", "slider"}, {"label", "How hard?"}, {"min", 0}, {"max", 100}, {"step", 5}},
            {{"id", "pref"}, {"type", "choice"}, {"label", "Preferred"}, {"choices", {"inboard", "external"}}},
            {{"id", "comments"}, {"type", "text"}, {"label", "Comments"}, {"max_length", 10}, {"optional", true}}}}}}}},
      {false});
  const json& demo = study["questionnaires"][0];
  EXPECT_EQ(demo["items"].size(), 5u);
  EXPECT_EQ(demo["items"][3]["id"], "gaming");
  EXPECT_EQ(demo["items"][3]["points"], 5);
  check_answers(demo, {{"age", "25-34"}, {"gender", "woman"}, {"handedness", "right"}, {"gaming", 3},
                       {"rov_experience", "none"}});
  expect_field([&] { check_answers(demo, {{"age", "30"}, {"gender", "woman"}, {"handedness", "right"}, {"gaming", 3},
                                          {"rov_experience", "none"}}); },
               "/answers/age");
  const json& fin = study["questionnaires"][1];
  EXPECT_EQ(check_answers(fin, {{"enjoy", 7}, {"hard", 35}, {"pref", "external"}}), json::object());
  expect_field([&] { check_answers(fin, {{"enjoy", 8}, {"hard", 35}, {"pref", "external"}}); }, "/answers/enjoy");
  expect_field([&] { check_answers(fin, {{"enjoy", 2.5}, {"hard", 35}, {"pref", "external"}}); }, "/answers/enjoy");
  expect_field([&] { check_answers(fin, {{"enjoy", 2}, {"hard", 33}, {"pref", "external"}}); }, "/answers/hard");
  expect_field([&] { check_answers(fin, {{"enjoy", 2}, {"hard", 30}, {"pref", "side"}}); }, "/answers/pref");
  expect_field([&] { check_answers(fin, {{"enjoy", 2}, {"hard", 30}, {"pref", "inboard"}, {"comments", "far too long"}}); },
               "/answers/comments");
  expect_field([&] { check_answers(fin, json::array()); }, "/answers");
}

TEST(StudyDocument, DefaultsAndErrorsNameTheField) {
  const json d = parse_study(json::object(), {false, false});
  EXPECT_EQ(d["order"], "fixed");
  EXPECT_TRUE(d["enrolment"].is_null());
  EXPECT_EQ(d["prechecks"]["webgl"], true);
  EXPECT_TRUE(d["prechecks"]["input"].is_null());  // no prechecks block: WebGL only
  EXPECT_EQ(parse_study({{"prechecks", {{"min_fps", 20}}}}, {false})["prechecks"]["input"], "any");
  const json e = parse_study({{"enrolment", json::object()}}, {false});
  EXPECT_EQ(e["enrolment"]["open"], true);
  EXPECT_EQ(e["enrolment"]["id_param"], "PROLIFIC_PID");
  EXPECT_EQ(e["enrolment"]["extra_params"], json({"STUDY_ID", "SESSION_ID"}));
  EXPECT_TRUE(e["enrolment"]["quota"].is_null());
  const json c = parse_study({{"comprehension", {{"question", "What?"}, {"choices", {"a", "b"}}, {"answer", 1}}}}, {false});
  EXPECT_EQ(c["comprehension"]["answer"], 1);
  EXPECT_FALSE(public_study(c)["comprehension"].contains("answer"));

  const std::vector<bool> two = {true, false};
  auto at = [&](const json& s, const std::string& field) { expect_field([&] { parse_study(s, two); }, field); };
  at(json::array(), "/study");
  at({{"order", "sorted"}}, "/study/order");
  at({{"colour", 1}}, "/study/colour");
  at({{"enrolment", {{"quota", 0}}}}, "/study/enrolment/quota");
  at({{"enrolment", {{"quota", 100001}}}}, "/study/enrolment/quota");
  at({{"enrolment", {{"quota", 2.5}}}}, "/study/enrolment/quota");
  at({{"enrolment", {{"id_param", "a b"}}}}, "/study/enrolment/id_param");
  at({{"enrolment", {{"extra_params", {"X", "X"}}}}}, "/study/enrolment/extra_params/1");
  at({{"enrolment", {{"open", "yes"}}}}, "/study/enrolment/open");
  at({{"completion_url", "javascript:alert(1)"}}, "/study/completion_url");
  at({{"screened_out_code", ""}}, "/study/screened_out_code");
  at({{"prechecks", {{"min_fps", 0}}}}, "/study/prechecks/min_fps");
  at({{"prechecks", {{"input", "mouse"}}}}, "/study/prechecks/input");
  at({{"prechecks", {{"min_width", "wide"}}}}, "/study/prechecks/min_width");
  at({{"comprehension", {{"question", "Q"}, {"choices", {"a", "b"}}, {"answer", 2}}}}, "/study/comprehension/answer");
  at({{"comprehension", {{"question", "Q"}, {"choices", {"a"}}, {"answer", 0}}}}, "/study/comprehension/choices");
  at({{"validity", {{"min_seconds", 0}}}}, "/study/validity/min_seconds");
  at({{"validity", {{"min_input_activity", 1.5}}}}, "/study/validity/min_input_activity");
  at({{"questionnaires", {{{"id", "a"}, {"kind", "poll"}, {"when", "after_trials"}}}}}, "/study/questionnaires/0/kind");
  at({{"questionnaires", {{{"id", "a b"}, {"kind", "nasa_tlx"}, {"when", "after_trials"}}}}}, "/study/questionnaires/0/id");
  at({{"questionnaires", {{{"id", "a"}, {"kind", "nasa_tlx"}, {"when", "later"}}}}}, "/study/questionnaires/0/when");
  at({{"questionnaires", {{{"id", "a"}, {"kind", "nasa_tlx"}, {"when", {{"after_trial", 2}}}}}}},
     "/study/questionnaires/0/when/after_trial");
  at({{"questionnaires", {{{"id", "a"}, {"kind", "nasa_tlx"}, {"when", "after_trials"}},
                          {{"id", "a"}, {"kind", "demographics"}, {"when", "before_trials"}}}}},
     "/study/questionnaires/1/id");
  at({{"questionnaires", {{{"id", "f"}, {"kind", "custom"}, {"when", "after_trials"}}}}}, "/study/questionnaires/0/items");
  at({{"questionnaires",
       {{{"id", "f"}, {"kind", "custom"}, {"when", "after_trials"},
         {"items", {{{"id", "x"}, {"type", "radio"}, {"label", "X"}}}}}}}},
     "/study/questionnaires/0/items/0/type");
  at({{"questionnaires",
       {{{"id", "f"}, {"kind", "custom"}, {"when", "after_trials"},
         {"items", {{{"id", "x"}, {"type", "slider"}, {"label", "X"}, {"min", 5}, {"max", 5}}}}}}}},
     "/study/questionnaires/0/items/0/max");
  at({{"questionnaires",
       {{{"id", "f"}, {"kind", "custom"}, {"when", "after_trials"},
         {"items", {{{"id", "x"}, {"type", "text"}, {"label", "X"}}, {{"id", "x"}, {"type", "text"}, {"label", "Y"}}}}}}}},
     "/study/questionnaires/0/items/1/id");
}

TEST(StudyPrechecks, TheServerJudgesTheMeasuredValues) {
  const json th = parse_study({{"prechecks", {{"min_fps", 30}, {"min_width", 360}, {"min_height", 560},
                                              {"input", "gamepad"}, {"max_rtt_ms", 500}}}},
                              {false})["prechecks"];
  const json good = {{"webgl", {{"ok", true}, {"value", true}}},
                     {"fps", {{"value", 59.8}}},
                     {"screen", {{"value", {{"w", 390}, {"h", 844}}}}},
                     {"input", {{"value", {"keyboard", "gamepad"}}}},
                     {"rtt_ms", {{"value", 42}}}};
  EXPECT_TRUE(judge_prechecks(th, good).empty());
  json slow = good;
  slow["fps"]["value"] = 20;
  slow["rtt_ms"]["value"] = 900;
  EXPECT_EQ(judge_prechecks(th, slow), (std::vector<std::string>{"fps", "rtt"}));
  json small = good;
  small["screen"]["value"]["w"] = 320;
  EXPECT_EQ(judge_prechecks(th, small), (std::vector<std::string>{"screen"}));
  json keys = good;
  keys["input"]["value"] = {"keyboard"};
  EXPECT_EQ(judge_prechecks(th, keys), (std::vector<std::string>{"input"}));
  json nogl = good;
  nogl["webgl"]["value"] = false;
  EXPECT_EQ(judge_prechecks(th, nogl), (std::vector<std::string>{"webgl"}));
  EXPECT_EQ(judge_prechecks(th, json::object()).size(), 5u);  // nothing measured: everything missing
  // the default thresholds (no prechecks block): WebGL only
  const json d = default_study()["prechecks"];
  EXPECT_TRUE(judge_prechecks(d, {{"webgl", {{"value", true}}}}).empty());
  EXPECT_EQ(judge_prechecks(d, {{"webgl", {{"value", false}}}}), (std::vector<std::string>{"webgl"}));
  // a block without "input" still wants some input device
  const json any = parse_study({{"prechecks", {{"webgl", false}}}}, {false})["prechecks"];
  EXPECT_EQ(judge_prechecks(any, {{"input", {{"value", json::array()}}}}), (std::vector<std::string>{"input"}));
  EXPECT_TRUE(judge_prechecks(any, {{"input", {{"value", {"pointer"}}}}}).empty());
}

TEST(StudyValidity, TooShortThenInactive) {
  const json v = {{"min_seconds", 30}, {"min_input_activity", 0.05}};
  EXPECT_TRUE(judge_validity(v, 30, 0.5).valid);
  EXPECT_EQ(judge_validity(v, 29.9, 0.5).reason, "too_short");
  EXPECT_EQ(judge_validity(v, 60, 0.01).reason, "inactive");
  EXPECT_TRUE(judge_validity(default_study()["validity"], 1, 0).valid);  // no criteria: every run is valid
  // activity: the share of applied inputs with some |axis| > 0.02
  const std::vector<std::array<double, 3>> axes = {{0, 0, 0}, {0.5, 0, 0}, {0, 0, -0.03}, {0.01, 0, 0}, {1, 1, 1}};
  EXPECT_DOUBLE_EQ(input_activity(axes, {true, true, true, true, false}), 2.0 / 4.0);
  EXPECT_DOUBLE_EQ(input_activity(axes, {false, false, false, false, false}), 3.0 / 5.0);  // none applied: all
  EXPECT_EQ(input_activity({}, {}), 0.0);
}

TEST(StudyFlow, QuestionnairesAreDueAlongTheOrder) {
  const std::vector<bool> practice = {true, false, false};
  const json study = parse_study({{"questionnaires", {{{"id", "demo"}, {"kind", "demographics"}, {"when", "before_trials"}},
                                                      {{"id", "tlx"}, {"kind", "nasa_tlx"}, {"when", "after_each_trial"}},
                                                      {{"id", "p"}, {"kind", "nasa_tlx"}, {"when", {{"after_trial", 0}}}},
                                                      {{"id", "end"}, {"kind", "demographics"}, {"when", "after_trials"}}}}},
                                 practice);
  const std::vector<int> order = {0, 2, 1};
  const auto all = occasions(study, order, practice);
  ASSERT_EQ(all.size(), 5u);  // demo, p@0, tlx@2, tlx@1, end
  EXPECT_EQ(all[1].id, "p");
  EXPECT_EQ(all[2].trial_index, 2);
  EXPECT_EQ(all[3].trial_index, 1);
  std::vector<TrialState> st(3);
  for (int i = 0; i < 3; ++i) st[std::size_t(i)].index = i;
  std::set<std::pair<std::string, int>> answered;
  EXPECT_EQ(pending_occasion(all, order, st, answered)->id, "demo");
  answered.insert({"demo", -1});
  EXPECT_FALSE(pending_occasion(all, order, st, answered).has_value());  // the practice trial first
  st[0].status = "completed";
  EXPECT_EQ(pending_occasion(all, order, st, answered)->id, "p");
  answered.insert({"p", 0});
  EXPECT_FALSE(pending_occasion(all, order, st, answered).has_value());
  EXPECT_FALSE(occasion_due(all[2], order, st));
  st[2].status = "completed";
  EXPECT_TRUE(occasion_due(all[2], order, st));
  EXPECT_EQ(pending_occasion(all, order, st, answered)->trial_index, 2);
  answered.insert({"tlx", 2});
  EXPECT_FALSE(occasion_due(all[4], order, st));
  st[1].status = "completed";
  EXPECT_EQ(pending_occasion(all, order, st, answered)->trial_index, 1);
  answered.insert({"tlx", 1});
  EXPECT_TRUE(occasion_due(all[4], order, st));
  EXPECT_EQ(pending_occasion(all, order, st, answered)->id, "end");
  answered.insert({"end", -1});
  EXPECT_FALSE(pending_occasion(all, order, st, answered).has_value());
}

TEST(StudyMonitor, DropOutIsTheLastStartedTrialOfSomeoneIdleForTenMinutes) {
  auto states = [](std::vector<std::string> st) {
    std::vector<TrialState> out;
    for (std::size_t i = 0; i < st.size(); ++i) {
      TrialState t;
      t.index = int(i);
      t.status = st[i];
      out.push_back(t);
    }
    return out;
  };
  const double t0 = 1e12, minute = 60e3;
  std::vector<MonitorPerson> people;
  // left during trial 1 (aborted) 11 minutes ago: dropped out on trial 1
  people.push_back({"in_progress", states({"completed", "aborted", "pending"}), {0, 1}, 1, t0});
  // finished trial 0 four minutes ago: not yet
  people.push_back({"in_progress", states({"completed", "pending", "pending"}), {0}, 0, t0 + 7 * minute});
  // still running trial 2 (a long one): not dropped out
  people.push_back({"in_progress", states({"completed", "completed", "running"}), {0, 1, 2}, 2, t0});
  // done: never dropped out
  people.push_back({"completed", states({"completed", "completed", "completed"}), {0, 1, 2}, 2, t0});
  // an invalid trial 2, then gone
  people.push_back({"in_progress", states({"completed", "completed", "invalid"}), {0, 1, 2}, 2, t0});
  // screened out, nothing started
  people.push_back({"screened_out", states({"pending", "pending", "pending"}), {}, std::nullopt, t0});
  const auto m = monitor_trials(3, people, t0 + 11 * minute);
  ASSERT_EQ(m.size(), 3u);
  EXPECT_EQ(m[0].started, 5);
  EXPECT_EQ(m[0].completed, 5);
  EXPECT_EQ(m[1].started, 4);
  EXPECT_EQ(m[1].completed, 3);
  EXPECT_EQ(m[1].aborted, 1);
  EXPECT_EQ(m[1].dropped_out, 1);
  EXPECT_EQ(m[0].dropped_out, 0);
  EXPECT_EQ(m[2].started, 3);
  EXPECT_EQ(m[2].invalid, 1);
  EXPECT_EQ(m[2].dropped_out, 1);  // the invalid one; not the runner, not the completed
  EXPECT_EQ(monitor_trials(3, people, t0 + 9 * minute)[1].dropped_out, 0);  // 9 minutes: not yet
  EXPECT_EQ(monitor_trials(3, people, t0 + 20 * minute)[0].dropped_out, 1);  // now the second too
}

TEST(StudySha256, KnownVectors) {
  EXPECT_EQ(sha256_hex(""), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  EXPECT_EQ(sha256_hex("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  EXPECT_EQ(sha256_hex("abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq"),
            "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1");
  EXPECT_EQ(sha256_hex(std::string(1000, 'a')).size(), 64u);
}

}  // namespace
}  // namespace rovlab::app

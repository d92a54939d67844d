// Online studies (issue 15; docs/EXPERIMENTS.md "Online studies"): the rules over an
// experiment's optional `study` block, as plain functions without SQL or HTTP
// (server/src/app/study.cpp):
// - parse_study: the block as POST /api/experiments takes it -> its normalised form (defaults
//   filled in, built-in questionnaires expanded into items), kept in experiments.study_json;
// - the participant's trial order (fixed, a seeded random shuffle, a balanced Latin square);
// - questionnaire answers checked against their items, and NASA-TLX scored;
// - pre-checks judged against the study's thresholds; a trial run's validity;
// - the participant's flow: which questionnaire is due, and their state;
// - SHA-256 (the consent text's hash the participant's page sends back).
// Every refusal is a ServiceError (invalid_document) naming the field as a JSON pointer.
#pragma once

#include <array>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "rovlab/app/trials.hpp"

namespace rovlab::app {

// the block's limits
inline constexpr std::size_t kMaxQuestionnaires = 20;
inline constexpr std::size_t kMaxItems = 50;
inline constexpr int kMaxQuota = 100000;
inline constexpr std::size_t kMaxExternalId = 128;

// POST /api/experiments' "study" (null or absent: none) -> the normalised block; `practice` says
// which protocol trials are practice trials. The normalised block: {"order", "enrolment" (null or
// {"open","quota","id_param","extra_params"}), "completion_url", "completion_code",
// "screened_out_url", "screened_out_code" (null when unset), "prechecks" {"webgl","min_fps",
// "min_width","min_height","input" (null without a prechecks block: not checked),"max_rtt_ms"}, "comprehension" (null or {"question",
// "choices","answer"}), "validity" {"min_seconds","min_input_activity"}, "questionnaires" [{"id",
// "kind","when","weights" (nasa_tlx),"items"}]}.
nlohmann::json parse_study(const nlohmann::json& study, const std::vector<bool>& practice);
// the block with defaults, for an experiment that has none (what GET shows for it)
nlohmann::json default_study();
// what the participant may see: everything but the comprehension question's answer
nlohmann::json public_study(const nlohmann::json& study);
// the built-in items of "nasa_tlx" (with the 15 pairs when weights) and "demographics"
nlohmann::json tlx_items(bool weights);
nlohmann::json demographics_items();
// the six NASA-TLX subscale ids, in order, and the 15 pairs of the weights item (i < j)
const std::vector<std::string>& tlx_scales();
std::vector<std::pair<std::string, std::string>> tlx_pairs();

// PATCH /api/experiments/{id}/study body {"open", "quota"} applied to the normalised block
nlohmann::json patch_enrolment(const nlohmann::json& study, const nlohmann::json& body);

// ---- the order ------------------------------------------------------------------------------
// the balanced Latin square (Williams design) over n conditions 0..n-1: n rows for even n, 2n for
// odd n (each row of the first n followed by its reverse); row r, column c: the condition at
// place c of the r-th order. n >= 1.
std::vector<std::vector<int>> williams_square(int n);
// a Fisher-Yates shuffle of v driven by splitmix64 from seed: for i from the end, j = next() %
// (i + 1) (reproducible from the recorded seed in any language)
std::vector<int> seeded_shuffle(std::vector<int> v, std::uint64_t seed);
struct TrialOrder {
  std::vector<int> order;            // protocol indices, practice first
  std::optional<std::int64_t> seed;  // random
  std::optional<int> latin_row;      // latin_square
};
// the order of a new participant: `kind` of the study ("fixed" | "random" | "latin_square"),
// `practice` per protocol trial, `seed` (for random, drawn by the caller from the CSPRNG) and
// `assigned` (for latin_square: how many participants of the experiment have a row already)
TrialOrder make_order(const std::string& kind, const std::vector<bool>& practice, std::uint64_t seed,
                      std::int64_t assigned);

// ---- questionnaires -------------------------------------------------------------------------
// checks the answers ({item_id: value}) against the questionnaire's items (400 invalid_document
// at /answers/<item>) and returns the scores: {"raw_tlx", "weighted_tlx" (with weights)} for
// nasa_tlx, {} otherwise
nlohmann::json check_answers(const nlohmann::json& questionnaire, const nlohmann::json& answers);
// raw TLX (the mean of the six) and, when `weights` is an array of the 15 chosen ids, the
// weighted TLX (sum of w_i r_i / 15, w_i the times scale i was chosen)
nlohmann::json tlx_scores(const nlohmann::json& answers, const nlohmann::json* weights);

// ---- pre-checks -----------------------------------------------------------------------------
// the reasons a participant fails the study's thresholds, judged from the values the page
// measured (body "checks"); empty: passed. Codes: webgl, fps, screen, input, rtt (with "_missing"
// when the value is absent or of the wrong type)
std::vector<std::string> judge_prechecks(const nlohmann::json& thresholds, const nlohmann::json& checks);

// ---- validity -------------------------------------------------------------------------------
struct Validity {
  bool valid = true;
  std::optional<std::string> reason;  // "too_short" | "inactive"
  double sim_seconds = 0;
  double input_activity = 0;
};
// a completed run of sim_seconds simulated seconds whose share of applied inputs with some
// |axis| > 0.02 is input_activity, against the study's validity block
Validity judge_validity(const nlohmann::json& validity, double sim_seconds, double input_activity);
// the input activity of a run: the share of its inputs applied to a control tick (all of them
// when none records its tick) with |any axis| > 0.02; 0 without inputs
double input_activity(const std::vector<std::array<double, 3>>& axes, const std::vector<bool>& applied);

// ---- the participant's flow -----------------------------------------------------------------
// one questionnaire occasion: {"id", "when", "trial_index" (null for before/after_trials)}
struct Occasion {
  std::string id;
  nlohmann::json when;
  std::optional<int> trial_index;
};
// every occasion of the study, in the order the participant meets them along `order`
std::vector<Occasion> occasions(const nlohmann::json& study, const std::vector<int>& order,
                                const std::vector<bool>& practice);
// the first occasion due now: unanswered, and all it follows done (before_trials first; a trial's
// after its valid completion; after_trials once every trial is); none when nothing is due
std::optional<Occasion> pending_occasion(const std::vector<Occasion>& all, const std::vector<int>& order,
                                         const std::vector<TrialState>& states,
                                         const std::set<std::pair<std::string, int>>& answered);
// whether a questionnaire (id, trial_index) may be answered now: its trial (or, for after_trials,
// every trial) valid-completed
bool occasion_due(const Occasion& o, const std::vector<int>& order, const std::vector<TrialState>& states);

// ---- the monitor ----------------------------------------------------------------------------
// one participant as the monitor counts them
struct MonitorPerson {
  std::string state;                  // their state (completed, in_progress, ...)
  std::vector<TrialState> states;     // their trials, judged
  std::set<int> started;              // the trials they have a run of
  std::optional<int> last_started;    // the trial of their latest run
  double last_activity = 0;           // [Unix ms]
};
struct MonitorTrial {
  std::int64_t started = 0, completed = 0, invalid = 0, aborted = 0, dropped_out = 0;
};
// per protocol trial: how many started it, have it completed, invalid, aborted (or interrupted,
// failed), and dropped out on it: not completed, not running it now, their latest run this
// trial's and nothing done for idle_ms before now
inline constexpr double kDropOutMs = 10 * 60 * 1000.0;
std::vector<MonitorTrial> monitor_trials(std::size_t n_trials, const std::vector<MonitorPerson>& people, double now,
                                         double idle_ms = kDropOutMs);

// SHA-256 of the bytes, lower-case hex
std::string sha256_hex(std::string_view bytes);

}  // namespace rovlab::app

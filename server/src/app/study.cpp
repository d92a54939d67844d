// Online studies: the study block, the order, questionnaires, pre-checks, validity and the
// participant's flow (rovlab/app/study.hpp).
#include "rovlab/app/study.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "rovlab/app/errors.hpp"

namespace rovlab::app {

using nlohmann::json;

namespace {

ServiceError bad(const std::string& message, const std::string& field) {
  return invalid("invalid_document", message, field);
}

void only_fields(const json& o, std::initializer_list<const char*> known, const std::string& at) {
  for (auto it = o.begin(); it != o.end(); ++it) {
    bool ok = false;
    for (const char* f : known) ok = ok || it.key() == f;
    if (!ok) throw bad("unknown field '" + it.key() + "'", at + "/" + it.key());
  }
}

const json& object_at(const json& v, const std::string& at) {
  if (!v.is_object()) throw bad(at + " is an object", at);
  return v;
}

std::string string_at(const json& v, const std::string& at, std::size_t lo, std::size_t hi) {
  if (!v.is_string()) throw bad(at + " is a string", at);
  const std::string& s = v.get_ref<const std::string&>();
  if (s.size() < lo || s.size() > hi || (lo > 0 && s.find_first_not_of(" \t\r\n") == std::string::npos))
    throw bad(at + " is " + std::to_string(lo) + " to " + std::to_string(hi) + " bytes long, not blank", at);
  return s;
}

bool bool_at(const json& v, const std::string& at) {
  if (!v.is_boolean()) throw bad(at + " is true or false", at);
  return v.get<bool>();
}

double number_at(const json& v, const std::string& at, double lo, double hi, bool lo_open = false) {
  if (!v.is_number()) throw bad(at + " is a number", at);
  const double x = v.get<double>();
  if (!std::isfinite(x) || (lo_open ? x <= lo : x < lo) || x > hi) {
    char range[96];
    std::snprintf(range, sizeof range, " must be in %s%g, %g]", lo_open ? "(" : "[", lo, hi);
    throw bad(at + range, at);
  }
  return x;
}

std::int64_t integer_at(const json& v, const std::string& at, std::int64_t lo, std::int64_t hi) {
  if (!v.is_number_integer() && !(v.is_number_float() && std::floor(v.get<double>()) == v.get<double>()))
    throw bad(at + " is an integer", at);
  const double x = v.get<double>();
  if (!(x >= double(lo) && x <= double(hi)))
    throw bad(at + " must be in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]", at);
  return std::int64_t(x);
}

bool name_char(char c) {
  return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-';
}
bool valid_id(const std::string& s, std::size_t max, bool dots) {
  if (s.empty() || s.size() > max) return false;
  for (char c : s)
    if (!(name_char(c) || (dots && c == '.'))) return false;
  return true;
}

std::string url_at(const json& v, const std::string& at) {
  const std::string s = string_at(v, at, 1, 2000);
  if (!(s.rfind("https://", 0) == 0 || s.rfind("http://", 0) == 0) ||
      s.find_first_of(" \t\r\n\"<>") != std::string::npos)
    throw bad(at + " is an http(s) URL", at);
  return s;
}

json item(const std::string& id, const std::string& type, const std::string& label) {
  return {{"id", id}, {"type", type}, {"label", label}, {"optional", false}};
}
json choice_item(const std::string& id, const std::string& label, std::vector<std::string> choices) {
  json j = item(id, "choice", label);
  j["choices"] = std::move(choices);
  return j;
}

// one custom item -> its normalised form
json parse_item(const json& v, const std::string& at) {
  object_at(v, at);
  if (!v.contains("type")) throw bad("type is required", at + "/type");
  const json& tv = v["type"];
  if (!tv.is_string() || (tv != "likert" && tv != "slider" && tv != "choice" && tv != "text"))
    throw bad("type is \"likert\", \"slider\", \"choice\" or \"text\"", at + "/type");
  const std::string type = tv.get<std::string>();
  if (type == "likert") only_fields(v, {"id", "type", "label", "optional", "points", "left", "right"}, at);
  else if (type == "slider") only_fields(v, {"id", "type", "label", "optional", "min", "max", "step", "left", "right"}, at);
  else if (type == "choice") only_fields(v, {"id", "type", "label", "optional", "choices"}, at);
  else only_fields(v, {"id", "type", "label", "optional", "max_length"}, at);
  if (!v.contains("id")) throw bad("id is required", at + "/id");
  if (!v["id"].is_string() || !valid_id(v["id"].get<std::string>(), 32, false))
    throw bad("id is 1 to 32 letters, digits, '_' or '-'", at + "/id");
  if (!v.contains("label")) throw bad("label is required", at + "/label");
  json out = item(v["id"], type, string_at(v["label"], at + "/label", 1, 2000));
  if (v.contains("optional")) out["optional"] = bool_at(v["optional"], at + "/optional");
  for (const char* side : {"left", "right"})
    if (v.contains(side)) out[side] = string_at(v[side], at + "/" + side, 0, 200);
  if (type == "likert") {
    out["points"] = v.contains("points") ? integer_at(v["points"], at + "/points", 2, 11) : 7;
  } else if (type == "slider") {
    const double lo = v.contains("min") ? number_at(v["min"], at + "/min", -1e9, 1e9) : 0.0;
    const double hi = v.contains("max") ? number_at(v["max"], at + "/max", -1e9, 1e9) : 100.0;
    if (!(hi > lo)) throw bad("max must be greater than min", at + "/max");
    const double step = v.contains("step") ? number_at(v["step"], at + "/step", 0, hi - lo, true) : 1.0;
    out["min"] = lo;
    out["max"] = hi;
    out["step"] = step;
  } else if (type == "choice") {
    if (!v.contains("choices")) throw bad("choices are required", at + "/choices");
    const json& c = v["choices"];
    if (!c.is_array() || c.size() < 2 || c.size() > 50) throw bad("choices is an array of 2 to 50 strings", at + "/choices");
    std::vector<std::string> cs;
    for (std::size_t i = 0; i < c.size(); ++i) {
      const std::string s = string_at(c[i], at + "/choices/" + std::to_string(i), 1, 500);
      if (std::find(cs.begin(), cs.end(), s) != cs.end())
        throw bad("the choice '" + s + "' is there twice", at + "/choices/" + std::to_string(i));
      cs.push_back(s);
    }
    out["choices"] = cs;
  } else {
    out["max_length"] = v.contains("max_length") ? integer_at(v["max_length"], at + "/max_length", 1, 20000) : 2000;
  }
  return out;
}

json parse_when(const json& v, const std::string& at, const std::vector<bool>& practice) {
  if (v.is_string() && (v == "before_trials" || v == "after_each_trial" || v == "after_trials")) return v;
  if (v.is_object() && v.size() == 1 && v.contains("after_trial")) {
    const auto i = integer_at(v["after_trial"], at + "/after_trial", 0, std::int64_t(practice.size()) - 1);
    return {{"after_trial", i}};
  }
  throw bad("when is \"before_trials\", \"after_each_trial\", \"after_trials\" or {\"after_trial\": <index>}", at);
}

json parse_questionnaire(const json& v, const std::string& at, const std::vector<bool>& practice) {
  object_at(v, at);
  if (!v.contains("kind")) throw bad("kind is required", at + "/kind");
  const json& kv = v["kind"];
  if (!kv.is_string() || (kv != "nasa_tlx" && kv != "demographics" && kv != "custom"))
    throw bad("kind is \"nasa_tlx\", \"demographics\" or \"custom\"", at + "/kind");
  const std::string kind = kv.get<std::string>();
  if (kind == "nasa_tlx") only_fields(v, {"id", "kind", "when", "weights", "title"}, at);
  else if (kind == "demographics") only_fields(v, {"id", "kind", "when", "title"}, at);
  else only_fields(v, {"id", "kind", "when", "items", "title"}, at);
  if (!v.contains("id")) throw bad("id is required", at + "/id");
  if (!v["id"].is_string() || !valid_id(v["id"].get<std::string>(), 32, false))
    throw bad("id is 1 to 32 letters, digits, '_' or '-'", at + "/id");
  if (!v.contains("when")) throw bad("when is required", at + "/when");
  json out = {{"id", v["id"]}, {"kind", kind}, {"when", parse_when(v["when"], at + "/when", practice)}};
  out["title"] = v.contains("title") ? json(string_at(v["title"], at + "/title", 1, 200)) : json(nullptr);
  if (kind == "nasa_tlx") {
    const bool w = v.contains("weights") && bool_at(v["weights"], at + "/weights");
    out["weights"] = w;
    out["items"] = tlx_items(w);
  } else if (kind == "demographics") {
    out["items"] = demographics_items();
  } else {
    if (!v.contains("items")) throw bad("a custom questionnaire has items (1 to 50)", at + "/items");
    const json& items = v["items"];
    if (!items.is_array() || items.empty() || items.size() > kMaxItems)
      throw bad("items is an array of 1 to " + std::to_string(kMaxItems) + " items", at + "/items");
    json list = json::array();
    std::set<std::string> ids;
    for (std::size_t i = 0; i < items.size(); ++i) {
      const std::string ia = at + "/items/" + std::to_string(i);
      json it = parse_item(items[i], ia);
      if (!ids.insert(it["id"].get<std::string>()).second)
        throw bad("the item id '" + it["id"].get<std::string>() + "' is used twice", ia + "/id");
      list.push_back(std::move(it));
    }
    out["items"] = std::move(list);
  }
  return out;
}

std::uint64_t splitmix64(std::uint64_t& x) {
  std::uint64_t z = (x += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

}  // namespace

const std::vector<std::string>& tlx_scales() {
  static const std::vector<std::string> s = {"mental", "physical", "temporal", "performance", "effort", "frustration"};
  return s;
}

std::vector<std::pair<std::string, std::string>> tlx_pairs() {
  std::vector<std::pair<std::string, std::string>> out;
  const auto& s = tlx_scales();
  for (std::size_t i = 0; i < s.size(); ++i)
    for (std::size_t j = i + 1; j < s.size(); ++j) out.emplace_back(s[i], s[j]);
  return out;
}

json tlx_items(bool weights) {
  struct Scale {
    const char *id, *label, *description;
  };
  static const Scale scales[] = {
      {"mental", "Mental demand", "How mentally demanding was the task?"},
      {"physical", "Physical demand", "How physically demanding was the task?"},
      {"temporal", "Temporal demand", "How hurried or rushed was the pace of the task?"},
      {"performance", "Performance",
       "How successful were you in accomplishing what you were asked to do?"},
      {"effort", "Effort", "How hard did you have to work to accomplish your level of performance?"},
      {"frustration", "Frustration", "How insecure, discouraged, irritated, stressed and annoyed were you?"},
  };
  json items = json::array();
  for (const Scale& s : scales) {
    json it = item(s.id, "slider", s.label);
    it["description"] = s.description;
    it["min"] = 0;
    it["max"] = 100;
    it["step"] = 5;
    const bool perf = std::string(s.id) == "performance";
    it["left"] = perf ? "Perfect" : "Very low";
    it["right"] = perf ? "Failure" : "Very high";
    items.push_back(std::move(it));
  }
  if (weights) {
    json it = item("weights", "pairs", "Which of the two contributed more to the workload of the task?");
    json pairs = json::array();
    for (const auto& [a, b] : tlx_pairs()) pairs.push_back({a, b});
    it["pairs"] = std::move(pairs);
    items.push_back(std::move(it));
  }
  return items;
}

json demographics_items() {
  json items = json::array();
  items.push_back(choice_item("age", "Age", {"18-24", "25-34", "35-44", "45-54", "55-64", "65+", "prefer not to say"}));
  items.push_back(choice_item("gender", "Gender",
                              {"woman", "man", "non-binary", "prefer to self-describe", "prefer not to say"}));
  items.push_back(choice_item("handedness", "Handedness", {"left", "right", "both"}));
  json gaming = item("gaming", "likert", "How often do you play video games?");
  gaming["points"] = 5;
  gaming["left"] = "never";
  gaming["right"] = "daily";
  items.push_back(std::move(gaming));
  items.push_back(choice_item("rov_experience", "Experience with remotely operated vehicles", {"none", "some", "a lot"}));
  return items;
}

json default_study() {
  return {{"order", "fixed"},
          {"enrolment", nullptr},
          {"completion_url", nullptr},
          {"completion_code", nullptr},
          {"screened_out_url", nullptr},
          {"screened_out_code", nullptr},
          {"prechecks",
           {{"webgl", true},
            {"min_fps", nullptr},
            {"min_width", nullptr},
            {"min_height", nullptr},
            {"input", nullptr},  // absent block: WebGL only; a prechecks block defaults it to "any"
            {"max_rtt_ms", nullptr}}},
          {"comprehension", nullptr},
          {"validity", {{"min_seconds", nullptr}, {"min_input_activity", nullptr}}},
          {"questionnaires", json::array()}};
}

json parse_study(const json& study, const std::vector<bool>& practice) {
  const std::string at = "/study";
  object_at(study, at);
  only_fields(study,
              {"order", "enrolment", "completion_url", "completion_code", "screened_out_url", "screened_out_code",
               "prechecks", "comprehension", "validity", "questionnaires"},
              at);
  json out = default_study();
  if (study.contains("order")) {
    const json& o = study["order"];
    if (!o.is_string() || (o != "fixed" && o != "random" && o != "latin_square"))
      throw bad("order is \"fixed\", \"random\" or \"latin_square\"", at + "/order");
    out["order"] = o;
  }
  if (study.contains("enrolment") && !study["enrolment"].is_null()) {
    const std::string ea = at + "/enrolment";
    const json& e = object_at(study["enrolment"], ea);
    only_fields(e, {"open", "quota", "id_param", "extra_params"}, ea);
    json en = {{"open", true}, {"quota", nullptr}, {"id_param", "PROLIFIC_PID"},
               {"extra_params", {"STUDY_ID", "SESSION_ID"}}};
    if (e.contains("open")) en["open"] = bool_at(e["open"], ea + "/open");
    if (e.contains("quota") && !e["quota"].is_null()) en["quota"] = integer_at(e["quota"], ea + "/quota", 1, kMaxQuota);
    if (e.contains("id_param")) {
      const json& p = e["id_param"];
      if (!p.is_string() || !valid_id(p.get<std::string>(), 64, true))
        throw bad("id_param is 1 to 64 letters, digits, '_', '-' or '.'", ea + "/id_param");
      en["id_param"] = p;
    }
    if (e.contains("extra_params")) {
      const json& x = e["extra_params"];
      if (!x.is_array() || x.size() > 20) throw bad("extra_params is an array of at most 20 names", ea + "/extra_params");
      std::vector<std::string> names;
      for (std::size_t i = 0; i < x.size(); ++i) {
        const std::string xa = ea + "/extra_params/" + std::to_string(i);
        if (!x[i].is_string() || !valid_id(x[i].get<std::string>(), 64, true))
          throw bad("a parameter name is 1 to 64 letters, digits, '_', '-' or '.'", xa);
        const std::string s = x[i].get<std::string>();
        if (s == en["id_param"] || std::find(names.begin(), names.end(), s) != names.end())
          throw bad("the parameter '" + s + "' is named twice", xa);
        names.push_back(s);
      }
      en["extra_params"] = names;
    }
    out["enrolment"] = std::move(en);
  }
  for (const char* u : {"completion_url", "screened_out_url"})
    if (study.contains(u) && !study[u].is_null()) out[u] = url_at(study[u], at + "/" + u);
  for (const char* c : {"completion_code", "screened_out_code"})
    if (study.contains(c) && !study[c].is_null()) out[c] = string_at(study[c], at + "/" + c, 1, 64);
  if (study.contains("prechecks")) {
    const std::string pa = at + "/prechecks";
    const json& p = object_at(study["prechecks"], pa);
    only_fields(p, {"webgl", "min_fps", "min_width", "min_height", "input", "max_rtt_ms"}, pa);
    json& pc = out["prechecks"];
    pc["input"] = "any";
    if (p.contains("webgl")) pc["webgl"] = bool_at(p["webgl"], pa + "/webgl");
    if (p.contains("min_fps") && !p["min_fps"].is_null()) pc["min_fps"] = number_at(p["min_fps"], pa + "/min_fps", 1, 240);
    if (p.contains("min_width") && !p["min_width"].is_null())
      pc["min_width"] = integer_at(p["min_width"], pa + "/min_width", 1, 10000);
    if (p.contains("min_height") && !p["min_height"].is_null())
      pc["min_height"] = integer_at(p["min_height"], pa + "/min_height", 1, 10000);
    if (p.contains("input")) {
      const json& i = p["input"];
      if (!i.is_string() || (i != "any" && i != "gamepad" && i != "keyboard" && i != "pointer"))
        throw bad("input is \"any\", \"gamepad\", \"keyboard\" or \"pointer\"", pa + "/input");
      pc["input"] = i;
    }
    if (p.contains("max_rtt_ms") && !p["max_rtt_ms"].is_null())
      pc["max_rtt_ms"] = number_at(p["max_rtt_ms"], pa + "/max_rtt_ms", 1, 60000);
  }
  if (study.contains("comprehension") && !study["comprehension"].is_null()) {
    const std::string ca = at + "/comprehension";
    const json& c = object_at(study["comprehension"], ca);
    only_fields(c, {"question", "choices", "answer"}, ca);
    if (!c.contains("question")) throw bad("question is required", ca + "/question");
    if (!c.contains("choices")) throw bad("choices are required", ca + "/choices");
    if (!c.contains("answer")) throw bad("answer (the index of the right choice) is required", ca + "/answer");
    const json& ch = c["choices"];
    if (!ch.is_array() || ch.size() < 2 || ch.size() > 10)
      throw bad("choices is an array of 2 to 10 strings", ca + "/choices");
    std::vector<std::string> cs;
    for (std::size_t i = 0; i < ch.size(); ++i)
      cs.push_back(string_at(ch[i], ca + "/choices/" + std::to_string(i), 1, 500));
    out["comprehension"] = {{"question", string_at(c["question"], ca + "/question", 1, 2000)},
                            {"choices", cs},
                            {"answer", integer_at(c["answer"], ca + "/answer", 0, std::int64_t(cs.size()) - 1)}};
  }
  if (study.contains("validity")) {
    const std::string va = at + "/validity";
    const json& v = object_at(study["validity"], va);
    only_fields(v, {"min_seconds", "min_input_activity"}, va);
    if (v.contains("min_seconds") && !v["min_seconds"].is_null())
      out["validity"]["min_seconds"] = number_at(v["min_seconds"], va + "/min_seconds", 0, 3600, true);
    if (v.contains("min_input_activity") && !v["min_input_activity"].is_null())
      out["validity"]["min_input_activity"] = number_at(v["min_input_activity"], va + "/min_input_activity", 0, 1);
  }
  if (study.contains("questionnaires")) {
    const std::string qa = at + "/questionnaires";
    const json& qs = study["questionnaires"];
    if (!qs.is_array() || qs.size() > kMaxQuestionnaires)
      throw bad("questionnaires is an array of at most " + std::to_string(kMaxQuestionnaires), qa);
    std::set<std::string> ids;
    for (std::size_t i = 0; i < qs.size(); ++i) {
      const std::string ia = qa + "/" + std::to_string(i);
      json q = parse_questionnaire(qs[i], ia, practice);
      if (!ids.insert(q["id"].get<std::string>()).second)
        throw bad("the questionnaire id '" + q["id"].get<std::string>() + "' is used twice", ia + "/id");
      out["questionnaires"].push_back(std::move(q));
    }
  }
  return out;
}

json public_study(const json& study) {
  json out = study;
  if (out.contains("comprehension") && out["comprehension"].is_object()) out["comprehension"].erase("answer");
  return out;
}

json patch_enrolment(const json& study, const json& body) {
  if (!study.is_object() || !study.contains("enrolment") || !study["enrolment"].is_object())
    throw ServiceError(ServiceError::Kind::kConflict, "conflict",
                       "this experiment has no enrolment (no public link): there is nothing to open or close");
  object_at(body, "/");
  only_fields(body, {"open", "quota"}, "");
  json out = study;
  if (body.contains("open")) out["enrolment"]["open"] = bool_at(body["open"], "/open");
  if (body.contains("quota"))
    out["enrolment"]["quota"] = body["quota"].is_null() ? json(nullptr) : json(integer_at(body["quota"], "/quota", 1, kMaxQuota));
  return out;
}

// ---- the order ------------------------------------------------------------------------------

std::vector<std::vector<int>> williams_square(int n) {
  std::vector<std::vector<int>> rows;
  if (n < 1) return rows;
  // the first row 0, 1, n-1, 2, n-2, ...; row r adds r to each (mod n)
  std::vector<int> first;
  for (int lo = 0, hi = n - 1, k = 0; k < n; ++k) first.push_back(k % 2 == 0 ? lo++ : hi--);
  // (with lo starting at 0 and hi at n-1 the sequence is 0, n-1, 1, n-2, ...; shift it to start
  // 0, 1, n-1, 2, ... which is the same design read with the conditions relabelled c -> -c)
  for (int& c : first) c = (n - c) % n;
  for (int r = 0; r < n; ++r) {
    std::vector<int> row;
    for (int c : first) row.push_back((c + r) % n);
    rows.push_back(std::move(row));
  }
  if (n % 2 == 1)
    for (int r = 0; r < n; ++r) rows.emplace_back(rows[std::size_t(r)].rbegin(), rows[std::size_t(r)].rend());
  return rows;
}

std::vector<int> seeded_shuffle(std::vector<int> v, std::uint64_t seed) {
  std::uint64_t state = seed;
  for (std::size_t i = v.size(); i > 1; --i) {
    const std::size_t j = std::size_t(splitmix64(state) % i);
    std::swap(v[i - 1], v[j]);
  }
  return v;
}

TrialOrder make_order(const std::string& kind, const std::vector<bool>& practice, std::uint64_t seed,
                      std::int64_t assigned) {
  TrialOrder out;
  std::vector<int> real;
  for (std::size_t i = 0; i < practice.size(); ++i) {
    if (practice[i]) out.order.push_back(int(i));
    else real.push_back(int(i));
  }
  if (kind == "random") {
    out.seed = std::int64_t(seed & ((std::uint64_t(1) << 53) - 1));  // exact in a JSON number
    real = seeded_shuffle(real, std::uint64_t(*out.seed));
  } else if (kind == "latin_square" && !real.empty()) {
    const auto square = williams_square(int(real.size()));
    const int row = int(assigned % std::int64_t(square.size()));
    out.latin_row = row;
    std::vector<int> ordered;
    for (int c : square[std::size_t(row)]) ordered.push_back(real[std::size_t(c)]);
    real = std::move(ordered);
  }
  out.order.insert(out.order.end(), real.begin(), real.end());
  return out;
}

// ---- questionnaires -------------------------------------------------------------------------

json tlx_scores(const json& answers, const json* weights) {
  double sum = 0;
  for (const auto& s : tlx_scales()) sum += answers.at(s).get<double>();
  json out = {{"raw_tlx", sum / 6.0}};
  if (weights && weights->is_array()) {
    double w = 0;
    for (const auto& s : tlx_scales()) {
      const double times = double(std::count(weights->begin(), weights->end(), json(s)));
      w += times * answers.at(s).get<double>();
    }
    out["weighted_tlx"] = w / 15.0;
  }
  return out;
}

json check_answers(const json& questionnaire, const json& answers) {
  if (!answers.is_object()) throw bad("answers is an object {item id: value}", "/answers");
  const json& items = questionnaire.at("items");
  for (auto it = answers.begin(); it != answers.end(); ++it) {
    bool known = false;
    for (const auto& i : items) known = known || i["id"] == it.key();
    if (!known) throw bad("this questionnaire has no item '" + it.key() + "'", "/answers/" + it.key());
  }
  for (const auto& i : items) {
    const std::string id = i["id"];
    const std::string at = "/answers/" + id;
    if (!answers.contains(id) || answers[id].is_null()) {
      if (i.value("optional", false)) continue;
      throw bad(id + " is required", at);
    }
    const json& v = answers[id];
    const std::string type = i["type"];
    if (type == "likert") {
      integer_at(v, at, 1, i["points"].get<std::int64_t>());
    } else if (type == "slider") {
      const double lo = i["min"].get<double>(), hi = i["max"].get<double>(), step = i["step"].get<double>();
      const double x = number_at(v, at, lo, hi);
      const double k = (x - lo) / step;
      if (std::fabs(k - std::round(k)) > 1e-9 * std::max(1.0, std::fabs(k)))
        throw bad(id + " is on the grid of step " + json(step).dump() + " from " + json(lo).dump(), at);
    } else if (type == "choice") {
      const json& cs = i["choices"];
      if (!v.is_string() || std::find(cs.begin(), cs.end(), v) == cs.end())
        throw bad(id + " is one of the item's choices", at);
    } else if (type == "text") {
      if (!v.is_string()) throw bad(id + " is a string", at);
      if (v.get_ref<const std::string&>().size() > i["max_length"].get<std::size_t>())
        throw bad(id + " is at most " + i["max_length"].dump() + " bytes long", at);
    } else if (type == "pairs") {
      const json& ps = i["pairs"];
      if (!v.is_array() || v.size() != ps.size())
        throw bad(id + " is an array of " + std::to_string(ps.size()) + " chosen ids, one per pair", at);
      for (std::size_t k = 0; k < ps.size(); ++k)
        if (!(v[k] == ps[k][0] || v[k] == ps[k][1]))
          throw bad("pair " + std::to_string(k) + " is " + ps[k][0].get<std::string>() + " or " +
                        ps[k][1].get<std::string>(),
                    at + "/" + std::to_string(k));
    }
  }
  if (questionnaire.value("kind", "") == "nasa_tlx")
    return tlx_scores(answers, answers.contains("weights") ? &answers["weights"] : nullptr);
  return json::object();
}

// ---- pre-checks -----------------------------------------------------------------------------

std::vector<std::string> judge_prechecks(const json& th, const json& checks) {
  std::vector<std::string> out;
  auto value = [&checks](const char* name) -> const json* {
    if (!checks.is_object() || !checks.contains(name) || !checks[name].is_object() || !checks[name].contains("value"))
      return nullptr;
    return &checks[name]["value"];
  };
  if (th.value("webgl", true)) {
    const json* v = value("webgl");
    if (!v || !v->is_boolean()) out.push_back("webgl_missing");
    else if (!v->get<bool>()) out.push_back("webgl");
  }
  if (th.contains("min_fps") && th["min_fps"].is_number()) {
    const json* v = value("fps");
    if (!v || !v->is_number()) out.push_back("fps_missing");
    else if (!(v->get<double>() >= th["min_fps"].get<double>())) out.push_back("fps");
  }
  const bool need_w = th.contains("min_width") && th["min_width"].is_number();
  const bool need_h = th.contains("min_height") && th["min_height"].is_number();
  if (need_w || need_h) {
    const json* v = value("screen");
    if (!v || !v->is_object() || !(*v).contains("w") || !(*v).contains("h") || !(*v)["w"].is_number() ||
        !(*v)["h"].is_number())
      out.push_back("screen_missing");
    else if ((need_w && !((*v)["w"].get<double>() >= th["min_width"].get<double>())) ||
             (need_h && !((*v)["h"].get<double>() >= th["min_height"].get<double>())))
      out.push_back("screen");
  }
  if (th.contains("input") && th["input"].is_string()) {
    const std::string need = th["input"].get<std::string>();
    const json* v = value("input");
    if (!v || !v->is_array()) {
      out.push_back("input_missing");
    } else {
      bool ok = false;
      for (const auto& d : *v)
        if (d.is_string() && (d == "gamepad" || d == "keyboard" || d == "pointer") && (need == "any" || d == need))
          ok = true;
      if (!ok) out.push_back("input");
    }
  }
  if (th.contains("max_rtt_ms") && th["max_rtt_ms"].is_number()) {
    const json* v = value("rtt_ms");
    if (!v || !v->is_number()) out.push_back("rtt_missing");
    else if (!(v->get<double>() <= th["max_rtt_ms"].get<double>())) out.push_back("rtt");
  }
  return out;
}

// ---- validity -------------------------------------------------------------------------------

Validity judge_validity(const json& validity, double sim_seconds, double activity) {
  Validity v;
  v.sim_seconds = sim_seconds;
  v.input_activity = activity;
  if (validity.is_object() && validity.contains("min_seconds") && validity["min_seconds"].is_number() &&
      sim_seconds < validity["min_seconds"].get<double>()) {
    v.valid = false;
    v.reason = "too_short";
  } else if (validity.is_object() && validity.contains("min_input_activity") &&
             validity["min_input_activity"].is_number() && activity < validity["min_input_activity"].get<double>()) {
    v.valid = false;
    v.reason = "inactive";
  }
  return v;
}

double input_activity(const std::vector<std::array<double, 3>>& axes, const std::vector<bool>& applied) {
  const bool any_applied = std::find(applied.begin(), applied.end(), true) != applied.end();
  std::size_t n = 0, active = 0;
  for (std::size_t i = 0; i < axes.size(); ++i) {
    if (any_applied && !(i < applied.size() && applied[i])) continue;
    ++n;
    bool moved = false;
    for (double a : axes[i]) moved = moved || std::fabs(a) > 0.02;
    if (moved) ++active;
  }
  return n == 0 ? 0.0 : double(active) / double(n);
}

// ---- the participant's flow -----------------------------------------------------------------

std::vector<Occasion> occasions(const json& study, const std::vector<int>& order, const std::vector<bool>& practice) {
  std::vector<Occasion> out;
  if (!study.is_object() || !study.contains("questionnaires")) return out;
  const json& qs = study["questionnaires"];
  for (const auto& q : qs)
    if (q["when"] == "before_trials") out.push_back({q["id"], q["when"], std::nullopt});
  for (int t : order)
    for (const auto& q : qs) {
      const json& w = q["when"];
      const bool each = w == "after_each_trial" && !practice[std::size_t(t)];
      const bool this_one = w.is_object() && w["after_trial"] == t;
      if (each || this_one) out.push_back({q["id"], w, t});
    }
  for (const auto& q : qs)
    if (q["when"] == "after_trials") out.push_back({q["id"], q["when"], std::nullopt});
  return out;
}

namespace {
bool completed(const std::vector<TrialState>& states, int t) {
  return t >= 0 && std::size_t(t) < states.size() && states[std::size_t(t)].status == "completed";
}
bool all_completed(const std::vector<int>& order, const std::vector<TrialState>& states) {
  for (int t : order)
    if (!completed(states, t)) return false;
  return true;
}
}  // namespace

bool occasion_due(const Occasion& o, const std::vector<int>& order, const std::vector<TrialState>& states) {
  if (o.trial_index) return completed(states, *o.trial_index);
  if (o.when == "after_trials") return all_completed(order, states);
  return true;  // before_trials
}

std::optional<Occasion> pending_occasion(const std::vector<Occasion>& all, const std::vector<int>& order,
                                         const std::vector<TrialState>& states,
                                         const std::set<std::pair<std::string, int>>& answered) {
  // along the participant's way: an occasion is pending once everything before it is done
  std::size_t k = 0;
  auto open = [&answered](const Occasion& o) { return !answered.count({o.id, o.trial_index.value_or(-1)}); };
  for (; k < all.size() && all[k].when == "before_trials"; ++k)
    if (open(all[k])) return all[k];
  for (int t : order) {
    if (!completed(states, t)) return std::nullopt;
    for (; k < all.size() && all[k].trial_index && *all[k].trial_index == t; ++k)
      if (open(all[k])) return all[k];
  }
  for (; k < all.size(); ++k)
    if (open(all[k])) return all[k];
  return std::nullopt;
}

// ---- the monitor ----------------------------------------------------------------------------

std::vector<MonitorTrial> monitor_trials(std::size_t n_trials, const std::vector<MonitorPerson>& people, double now,
                                         double idle_ms) {
  std::vector<MonitorTrial> out(n_trials);
  for (const auto& m : people) {
    for (int t : m.started)
      if (t >= 0 && std::size_t(t) < n_trials) ++out[std::size_t(t)].started;
    for (const auto& st : m.states) {
      if (st.index < 0 || std::size_t(st.index) >= n_trials) continue;
      MonitorTrial& mt = out[std::size_t(st.index)];
      if (st.status == "completed") ++mt.completed;
      else if (st.status == "invalid") ++mt.invalid;
      else if (st.status == "aborted" || st.status == "interrupted" || st.status == "failed") ++mt.aborted;
    }
    if (!m.last_started || *m.last_started < 0 || std::size_t(*m.last_started) >= n_trials) continue;
    const std::size_t t = std::size_t(*m.last_started);
    const bool running = t < m.states.size() && m.states[t].status == "running";
    if (m.state != "completed" && m.state != "withdrawn" && m.state != "screened_out" && !running &&
        now - m.last_activity > idle_ms)
      ++out[t].dropped_out;
  }
  return out;
}

// ---- SHA-256 (FIPS 180-4) -------------------------------------------------------------------

std::string sha256_hex(std::string_view bytes) {
  static const std::uint32_t k[64] = {
      0x428a2f98, 0x71374491, 0xb5c0fbcf, 0xe9b5dba5, 0x3956c25b, 0x59f111f1, 0x923f82a4, 0xab1c5ed5,
      0xd807aa98, 0x12835b01, 0x243185be, 0x550c7dc3, 0x72be5d74, 0x80deb1fe, 0x9bdc06a7, 0xc19bf174,
      0xe49b69c1, 0xefbe4786, 0x0fc19dc6, 0x240ca1cc, 0x2de92c6f, 0x4a7484aa, 0x5cb0a9dc, 0x76f988da,
      0x983e5152, 0xa831c66d, 0xb00327c8, 0xbf597fc7, 0xc6e00bf3, 0xd5a79147, 0x06ca6351, 0x14292967,
      0x27b70a85, 0x2e1b2138, 0x4d2c6dfc, 0x53380d13, 0x650a7354, 0x766a0abb, 0x81c2c92e, 0x92722c85,
      0xa2bfe8a1, 0xa81a664b, 0xc24b8b70, 0xc76c51a3, 0xd192e819, 0xd6990624, 0xf40e3585, 0x106aa070,
      0x19a4c116, 0x1e376c08, 0x2748774c, 0x34b0bcb5, 0x391c0cb3, 0x4ed8aa4a, 0x5b9cca4f, 0x682e6ff3,
      0x748f82ee, 0x78a5636f, 0x84c87814, 0x8cc70208, 0x90befffa, 0xa4506ceb, 0xbef9a3f7, 0xc67178f2};
  std::uint32_t h[8] = {0x6a09e667, 0xbb67ae85, 0x3c6ef372, 0xa54ff53a,
                        0x510e527f, 0x9b05688c, 0x1f83d9ab, 0x5be0cd19};
  std::string msg(bytes);
  const std::uint64_t bits = std::uint64_t(bytes.size()) * 8;
  msg += char(0x80);
  while (msg.size() % 64 != 56) msg += char(0);
  for (int i = 7; i >= 0; --i) msg += char((bits >> (8 * i)) & 0xff);
  auto rotr = [](std::uint32_t x, int n) { return (x >> n) | (x << (32 - n)); };
  for (std::size_t off = 0; off < msg.size(); off += 64) {
    std::uint32_t w[64];
    for (int i = 0; i < 16; ++i)
      w[i] = std::uint32_t(static_cast<unsigned char>(msg[off + 4 * std::size_t(i)])) << 24 |
             std::uint32_t(static_cast<unsigned char>(msg[off + 4 * std::size_t(i) + 1])) << 16 |
             std::uint32_t(static_cast<unsigned char>(msg[off + 4 * std::size_t(i) + 2])) << 8 |
             std::uint32_t(static_cast<unsigned char>(msg[off + 4 * std::size_t(i) + 3]));
    for (int i = 16; i < 64; ++i) {
      const std::uint32_t s0 = rotr(w[i - 15], 7) ^ rotr(w[i - 15], 18) ^ (w[i - 15] >> 3);
      const std::uint32_t s1 = rotr(w[i - 2], 17) ^ rotr(w[i - 2], 19) ^ (w[i - 2] >> 10);
      w[i] = w[i - 16] + s0 + w[i - 7] + s1;
    }
    std::uint32_t a = h[0], b = h[1], c = h[2], d = h[3], e = h[4], f = h[5], g = h[6], hh = h[7];
    for (int i = 0; i < 64; ++i) {
      const std::uint32_t s1 = rotr(e, 6) ^ rotr(e, 11) ^ rotr(e, 25);
      const std::uint32_t ch = (e & f) ^ (~e & g);
      const std::uint32_t t1 = hh + s1 + ch + k[i] + w[i];
      const std::uint32_t s0 = rotr(a, 2) ^ rotr(a, 13) ^ rotr(a, 22);
      const std::uint32_t maj = (a & b) ^ (a & c) ^ (b & c);
      const std::uint32_t t2 = s0 + maj;
      hh = g;
      g = f;
      f = e;
      e = d + t1;
      d = c;
      c = b;
      b = a;
      a = t1 + t2;
    }
    h[0] += a; h[1] += b; h[2] += c; h[3] += d; h[4] += e; h[5] += f; h[6] += g; h[7] += hh;
  }
  static const char* hex = "0123456789abcdef";
  std::string out;
  for (std::uint32_t x : h)
    for (int i = 7; i >= 0; --i) out += hex[(x >> (4 * i)) & 0xf];
  return out;
}

}  // namespace rovlab::app

// libFuzzer target: deep nesting, which the other targets cannot reach within -max_len (a
// 58,000-level body inside a field once crashed the server). A small input is expanded into a
// document nested up to 200,000 levels deep, and the result goes through every parser of JSON
// text: io::parse_json (the shared depth limit), io::parse_json_text + io::parse_scenario / io::parse_vehicle
// (scenario and vehicle files, inline documents), io::run_from_text (run import, its JSON path), parse_client_message
// (WebSocket) and parse_json_body (HTTP bodies).
//
// Input: byte 0 the kind of nesting (0 {"k": ...} with k from the input, 1 [...], 2 both in turn,
// 3 [1, ...] with a sibling before each level); bytes 1-3 the depth (big-endian v, 0 to 2^24 - 1,
// mapped log-uniformly onto 0 to 200,000 levels: floor(exp(v / (2^24 - 1) * ln 200,001)) - 1);
// then "prefix|inner|suffix": prefix + N openings + inner + N closings + suffix.
// Findings besides a sanitizer report: an exception but the documented one; an accepted value
// deeper than io::kMaxJsonDepth; a valid deep nesting that is not refused as too deep.
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <set>
#include <string>
#include <string_view>
#include <vector>

#include "rovlab/io/documents.hpp"
#include "rovlab/io/json_parse.hpp"
#include "rovlab/live/live.hpp"
#include "rovlab/live/messages.hpp"
#include "rovlab/net/errors.hpp"
#include "rovlab/io/run_io.hpp"

namespace {

void check(bool ok) {
  if (!ok) __builtin_trap();
}

// levels of objects and arrays, counted without recursion
std::size_t depth_of(const nlohmann::json& j) {
  std::size_t deepest = 0;
  std::vector<std::pair<const nlohmann::json*, std::size_t>> stack{{&j, 1}};  // (value, its level) still to visit
  while (!stack.empty()) {
    const auto [v, d] = stack.back();
    stack.pop_back();
    if (!v->is_structured()) continue;
    deepest = std::max(deepest, d);
    for (const auto& child : *v) stack.push_back({&child, d + 1});
  }
  return deepest;
}

// The depth that bytes 1-3 name: log-uniform from 0 to kDeepest levels, so shallow (near the limit),
// middling and very deep documents are equally likely. A uniform choice made nearly every input
// 100,000 levels deep, and each such input costs milliseconds under ASan, which put 10^6 executions
// a day away; this way the mean depth is about 16,000 and every scale is still reached.
constexpr double kDeepest = 200000;
std::size_t levels_of(std::uint32_t v) {
  const double u = double(v & 0xffffff) / double(0xffffff);
  return std::size_t(std::floor(std::exp(u * std::log(kDeepest + 1)))) - 1;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 4) return 0;
  const int kind = data[0] & 3;
  const std::size_t levels = levels_of((std::uint32_t(data[1]) << 16) | (std::uint32_t(data[2]) << 8) | data[3]);
  const std::string_view rest(reinterpret_cast<const char*>(data + 4), size - 4);
  const auto bar1 = rest.find('|');
  const std::string_view prefix = bar1 == std::string_view::npos ? std::string_view() : rest.substr(0, bar1);
  std::string_view tail = bar1 == std::string_view::npos ? rest : rest.substr(bar1 + 1);
  const auto bar2 = tail.find('|');
  const std::string_view inner = tail.substr(0, bar2);
  const std::string_view suffix = bar2 == std::string_view::npos ? std::string_view() : tail.substr(bar2 + 1);
  // the key of kind 0: the inner text's first few letters, as a JSON string
  std::string key = "\"a\":";
  if (kind == 0 && !inner.empty()) key = nlohmann::json(std::string(inner.substr(0, 3))).dump(-1, ' ', false,
                                                       nlohmann::json::error_handler_t::replace) + ":";

  // the openings and closings repeat with a period of two levels; they are written by doubling
  // (a few large copies) rather than level by level, so a 200,000-level document costs little
  // more than a shallow one and the target runs its 10^6 executions in minutes, not a day
  const auto opening = [&](std::size_t i) -> std::string {
    if (kind == 0 || (kind == 2 && i % 2 == 0)) return "{" + key;
    return kind == 3 ? "[1," : "[";
  };
  const auto closing = [&](std::size_t i) -> char { return (kind == 0 || (kind == 2 && i % 2 == 0)) ? '}' : ']'; };
  const std::string open_period = opening(0) + opening(1);
  const std::string close_period = {closing(1), closing(0)};  // closings run from the deepest level out
  const auto repeat = [](std::string& out, const std::string& period, std::size_t copies) {
    const std::size_t start = out.size(), want = period.size() * copies;
    if (want == 0) return;
    out += period;
    while (out.size() - start < want) out.append(out, start, std::min(out.size() - start, want - (out.size() - start)));
  };

  // one buffer for every execution: a fresh 1.4 MB string each time is a fresh mapping under ASan,
  // and its page faults were a fifth of the target's time
  static std::string text;
  text.clear();
  text.reserve(prefix.size() + levels * (key.size() + 3) + inner.size() + suffix.size());
  text += prefix;
  repeat(text, open_period, levels / 2);
  if (levels % 2) text += opening(levels - 1);
  text += inner.empty() ? std::string_view("1") : inner;
  if (levels % 2) text += closing(levels - 1);
  repeat(text, close_period, levels / 2);
  text += suffix;

  // the shared parser: what it takes is within the limit; a nesting that is valid JSON as far as
  // the limit (nothing before it) is refused as too deep
  bool accepted = false;
  try {
    const nlohmann::json v = rovlab::io::parse_json(text);
    accepted = true;
    check(depth_of(v) <= rovlab::io::kMaxJsonDepth);
    // what the routes do with a value: copy it, serialise it, walk it
    const nlohmann::json copy = v;
    (void)copy.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
  } catch (const rovlab::io::JsonParseError& e) {
    if (prefix.empty() && levels > rovlab::io::kMaxJsonDepth) check(e.too_deep());
  }
  if (prefix.empty() && levels > rovlab::io::kMaxJsonDepth) check(!accepted);

  // scenario and vehicle documents (files, inline documents of POST /api/sessions)
  try {
    const nlohmann::json doc = rovlab::io::parse_json_text(text);
    try {
      (void)rovlab::io::parse_scenario(doc);
    } catch (const rovlab::io::DocumentError&) {
    }
    try {
      (void)rovlab::io::parse_vehicle(doc);
    } catch (const rovlab::io::DocumentError&) {
    }
  } catch (const rovlab::io::DocumentError&) {
  }
  // run import (rovlab identify), where it reads JSON: a text that does not open with '{' is read
  // as CSV, which fuzz_run_import covers; here a 200,000-level '[1,' nesting would only be a
  // header of 200,000 cells, 0.4 s an execution under ASan and nothing about nesting
  const auto first = text.find_first_not_of(" \t\r\n");
  if (first != std::string::npos && text[first] == '{') {
    try {
      (void)rovlab::io::run_from_text(text);
    } catch (const rovlab::io::DocumentError&) {
    }
  }
  // a WebSocket message, with no size limit in the way
  const rovlab::live::ParsedMessage m = rovlab::live::parse_client_message(text, false, text.size() + 1);
  if (!m.ok()) {
    static const std::set<std::string> codes = {"invalid_message", "invalid_json", "unknown_type"};
    check(codes.count(m.error().code) == 1);
    check(!rovlab::live::error_message(m.error().code, m.error().message, m.error().field).empty());
  }
  // an HTTP body
  try {
    (void)rovlab::net::parse_json_body(text);
    check(accepted);
  } catch (const rovlab::net::HttpError& e) {
    check(e.status() == 400 && e.code() == "invalid_json" && !accepted);
  }
  return 0;
}

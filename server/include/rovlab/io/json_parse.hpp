// Every JSON text the server and the commands read (HTTP bodies, WebSocket messages, scenario,
// vehicle and run files, stored documents) is parsed here, with a nesting limit enforced while
// parsing: nlohmann's parser is iterative, but copying, serialising and walking a value recurse
// once per level, so a body of 58,000 nested objects inside a field once overflowed the stack.
// The parser callback sees the depth of every object and array as it opens and stops the parse
// at the first one past the limit, before anything deeper is read or built.
#pragma once

#include <cstddef>
#include <nlohmann/json.hpp>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>

namespace rovlab::io {

// The deepest nesting of objects and arrays accepted [levels]. The deepest real document, a
// batch or experiment request with inline vehicles (/trials/0/scenario/vehicle/thrusters/0/position),
// has 7 levels.
inline constexpr std::size_t kMaxJsonDepth = 64;

// Why a text was not taken: a syntax error (nlohmann's message, with its byte position) or a
// nesting deeper than the limit (too_deep). what() is a sentence fit for an error message.
class JsonParseError : public std::runtime_error {
 public:
  JsonParseError(const std::string& message, bool too_deep) : std::runtime_error(message), too_deep_(too_deep) {}
  bool too_deep() const { return too_deep_; }

 private:
  bool too_deep_;
};

// the message of a refusal for nesting past max_depth levels
inline std::string json_too_deep_message(std::size_t max_depth = kMaxJsonDepth) {
  return "it nests objects and arrays deeper than " + std::to_string(max_depth) + " levels (the limit)";
}

// Parses text as one JSON value with at most max_depth levels of objects and arrays; throws
// JsonParseError otherwise. The top-level value is level 1.
inline nlohmann::json parse_json(std::string_view text, std::size_t max_depth = kMaxJsonDepth) {
  struct TooDeep {};
  // depth: the number of containers around the one that opens (0 for the top level)
  const nlohmann::json::parser_callback_t limit = [max_depth](int depth, nlohmann::json::parse_event_t event,
                                                              nlohmann::json&) {
    if ((event == nlohmann::json::parse_event_t::object_start ||
         event == nlohmann::json::parse_event_t::array_start) &&
        std::size_t(depth) >= max_depth)
      throw TooDeep{};
    return true;
  };
  try {
    return nlohmann::json::parse(text, limit, /*allow_exceptions=*/true);
  } catch (const TooDeep&) {
    throw JsonParseError(json_too_deep_message(max_depth), true);
  } catch (const nlohmann::json::exception& e) {
    throw JsonParseError(std::string("it is not valid JSON (") + e.what() + ")", false);
  }
}

// The same without exceptions: the value, or a discarded one (is_discarded()) with the reason in
// *why when given. For stored documents and options the server wrote itself.
inline nlohmann::json parse_json_or_discarded(std::string_view text, std::string* why = nullptr) {
  try {
    return parse_json(text);
  } catch (const JsonParseError& e) {
    if (why) *why = e.what();
    return nlohmann::json(nlohmann::json::value_t::discarded);
  }
}

// A stored JSON text (a summary, options, a result the server wrote) as a value: null when there
// is none or it cannot be read.
inline nlohmann::json parsed_or_null(const std::optional<std::string>& text) {
  if (!text) return nullptr;
  nlohmann::json j = parse_json_or_discarded(*text);
  return j.is_discarded() ? nlohmann::json(nullptr) : j;
}

}  // namespace rovlab::io

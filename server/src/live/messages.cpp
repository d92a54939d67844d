// Parsing and validation of client WebSocket messages; the field errors name the JSON pointer
// of the field, as the HTTP errors do (PROTOCOL.md, "Errors").
#include <cmath>
#include <limits>
#include <optional>
#include <nlohmann/json.hpp>

#include "rovlab/io/json_parse.hpp"
#include "rovlab/live/messages.hpp"

namespace rovlab::live {

namespace {

ParsedMessage refuse(std::string code, std::string message, std::string field = {},
                     bool close = false) {
  return {MessageError{std::move(code), std::move(message), std::move(field), close}};
}

bool finite_number(const nlohmann::json& v) { return v.is_number() && std::isfinite(v.get<double>()); }

// a non-negative integer that fits std::int64_t (a JSON unsigned above it is refused, not wrapped)
bool count(const nlohmann::json& v) {
  if (v.is_number_unsigned())
    return v.get<std::uint64_t>() <= std::uint64_t(std::numeric_limits<std::int64_t>::max());
  return v.is_number_integer() && v.get<std::int64_t>() >= 0;
}

// m[key], an integer >= 0 (a sequence or frame number), into n; else the refusal naming it
std::optional<ParsedMessage> read_count(const nlohmann::json& m, const char* key, const char* what, std::int64_t& n) {
  const auto it = m.find(key);
  if (it == m.end() || !count(*it))
    return refuse("invalid_message", "\"" + std::string(key) + "\" is required and is " + what, std::string("/") + key);
  n = it->get<std::int64_t>();
  return std::nullopt;
}

// the client's display clock of an input or a frame_ack into t, or the refusal naming it
std::optional<ParsedMessage> read_t_client(const nlohmann::json& m, double& t) {
  const auto tc = m.find("t_client");
  if (tc == m.end() || !finite_number(*tc))
    return refuse("invalid_message", "\"t_client\" is required and is a finite number", "/t_client");
  t = tc->get<double>();
  return std::nullopt;
}

ParsedMessage parse_input(const nlohmann::json& m) {
  InputMessage in;
  if (auto bad = read_count(m, "seq", "an integer >= 0", in.seq)) return *bad;
  if (auto bad = read_t_client(m, in.t_client)) return *bad;
  const auto axes = m.find("axes");
  if (axes == m.end() || !axes->is_array() || axes->size() != 3)
    return refuse("invalid_message", "\"axes\" is required: [surge, sway, yaw]", "/axes");
  for (std::size_t i = 0; i < 3; ++i) {
    const auto& a = (*axes)[i];
    const std::string field = "/axes/" + std::to_string(i);
    if (!finite_number(a)) return refuse("invalid_message", "each axis is a finite number", field);
    const double v = a.get<double>();
    if (v < -1.0 || v > 1.0) return refuse("invalid_message", "each axis is in [-1, 1]", field);
    in.axes[i] = v;
  }
  return {ClientMessage{in}};
}

ParsedMessage parse_frame_ack(const nlohmann::json& m) {
  FrameAckMessage ack;
  if (auto bad = read_count(m, "k", "a frame number", ack.k)) return *bad;
  if (auto bad = read_t_client(m, ack.t_client)) return *bad;
  return {ClientMessage{ack}};
}

// at most n bytes of s, cut at a code point boundary: the parser let only valid UTF-8 through,
// and a cut inside a sequence would make the error message itself fail to serialise
std::string utf8_prefix(const std::string& s, std::size_t n) {
  if (s.size() <= n) return s;
  while (n > 0 && (static_cast<unsigned char>(s[n]) & 0xC0) == 0x80) --n;
  return s.substr(0, n);
}

}  // namespace

ParsedMessage parse_client_message(std::string_view text, bool binary, std::size_t max_bytes) {
  if (text.size() > max_bytes)
    return refuse("message_too_large",
                  "a message may have at most " + std::to_string(max_bytes) + " bytes", {}, true);
  if (binary) return refuse("invalid_message", "binary messages are not accepted: send JSON text", "/");
  std::string why;
  const nlohmann::json m = io::parse_json_or_discarded(text, &why);
  if (m.is_discarded())
    return refuse("invalid_json", why.starts_with("it nests") ? "the message " + why.substr(3)
                                                              : std::string("the message is not valid JSON"));
  if (!m.is_object()) return refuse("invalid_message", "a message is a JSON object", "/");
  const auto type_it = m.find("type");
  if (type_it == m.end() || !type_it->is_string())
    return refuse("invalid_message", "\"type\" is required and is a string", "/type");
  const std::string& type = type_it->get_ref<const std::string&>();
  if (type == "input") return parse_input(m);
  if (type == "frame_ack") return parse_frame_ack(m);
  if (type == "start") return {ClientMessage{StartMessage{}}};
  if (type == "stop") return {ClientMessage{StopMessage{}}};
  if (type == "ping") {
    const auto t = m.find("t_client");
    if (t == m.end() || !finite_number(*t))
      return refuse("invalid_message", "\"t_client\" is required and is a finite number", "/t_client");
    PingMessage ping{t->get<double>(), std::nullopt};
    if (const auto tp = m.find("t_pong"); tp != m.end()) {
      if (!finite_number(*tp))
        return refuse("invalid_message", "\"t_pong\" must be a finite number (the client's clock when the last pong came) [Unix ms]", "/t_pong");
      ping.t_pong = tp->get<double>();
    }
    return {ClientMessage{ping}};
  }
  return refuse("unknown_type", "unknown message type \"" + utf8_prefix(type, 64) + "\"");
}

}  // namespace rovlab::live

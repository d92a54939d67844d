// Parsing and validation of client WebSocket messages; the field errors name the JSON pointer
// of the field, as the HTTP errors do (PROTOCOL.md, "Errors").
#include <charconv>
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

// ---- the fast path: input and frame_ack without a DOM ----------------------------------------
//
// 60 of a live session's ~60 client messages a second are inputs and frame_acks, in the plain
// shape the clients write. scan_client_message reads exactly those: an object of the known keys
// (each once), no escapes, no non-ASCII, numbers in JSON's grammar. It accepts only a message the
// DOM path would accept, with the same values, and gives up (nullopt) on anything else, which the
// DOM path then reads: every refusal and every unusual shape keeps its one implementation.
namespace {

struct Number {
  double value = 0;
  bool integer = false;  // no fraction and no exponent, at most 18 digits
  bool negative = false;
  std::uint64_t magnitude = 0;  // when integer
};

class Scanner {
 public:
  explicit Scanner(std::string_view s) : p_(s.data()), e_(s.data() + s.size()) {}

  void ws() {
    while (p_ < e_ && (*p_ == ' ' || *p_ == '\t' || *p_ == '\n' || *p_ == '\r')) ++p_;
  }
  bool at_end() {
    ws();
    return p_ == e_;
  }
  bool eat(char c) {
    ws();
    if (p_ < e_ && *p_ == c) {
      ++p_;
      return true;
    }
    return false;
  }
  // a string of printable ASCII without escapes
  bool string(std::string_view& out) {
    ws();
    if (p_ >= e_ || *p_ != '"') return false;
    const char* s = ++p_;
    while (p_ < e_ && *p_ != '"') {
      const auto c = static_cast<unsigned char>(*p_);
      if (c == '\\' || c < 0x20 || c >= 0x7f) return false;
      ++p_;
    }
    if (p_ >= e_) return false;
    out = std::string_view(s, std::size_t(p_ - s));
    ++p_;
    return true;
  }
  // a number in JSON's grammar, read as nlohmann reads it: an integer (to 18 digits) exactly and
  // then converted, anything else correctly rounded (strtod there, from_chars here); false for
  // an overflow, an underflow, more digits, or no number
  bool number(Number& n) {
    ws();
    const char* s = p_;
    n.negative = p_ < e_ && *p_ == '-';
    if (n.negative) ++p_;
    const char* d0 = p_;
    if (p_ >= e_) return false;
    if (*p_ == '0') {
      ++p_;
    } else if (*p_ >= '1' && *p_ <= '9') {
      while (p_ < e_ && digit(*p_)) ++p_;
    } else {
      return false;
    }
    const char* int_end = p_;
    bool real = false;
    if (p_ < e_ && *p_ == '.') {
      const char* f = ++p_;
      while (p_ < e_ && digit(*p_)) ++p_;
      if (p_ == f) return false;
      real = true;
    }
    if (p_ < e_ && (*p_ == 'e' || *p_ == 'E')) {
      ++p_;
      if (p_ < e_ && (*p_ == '+' || *p_ == '-')) ++p_;
      const char* x = p_;
      while (p_ < e_ && digit(*p_)) ++p_;
      if (p_ == x) return false;
      real = true;
    }
    n.integer = !real;
    if (n.integer) {
      if (int_end - d0 > 18) return false;
      std::uint64_t u = 0;
      for (const char* q = d0; q < int_end; ++q) u = 10 * u + std::uint64_t(*q - '0');
      n.magnitude = u;
      n.value = n.negative ? double(-std::int64_t(u)) : double(u);  // "-0" is the integer 0, as there
      return true;
    }
    const auto r = std::from_chars(s, p_, n.value);
    return r.ec == std::errc() && r.ptr == p_ && std::isfinite(n.value);
  }

 private:
  static bool digit(char c) { return c >= '0' && c <= '9'; }
  const char* p_;
  const char* e_;
};

}  // namespace

namespace detail {

std::optional<ClientMessage> scan_client_message(std::string_view text) {
  Scanner sc(text);
  if (!sc.eat('{')) return std::nullopt;
  enum : unsigned { kType = 1, kSeq = 2, kK = 4, kTClient = 8, kAxes = 16 };
  unsigned seen = 0;
  std::string_view type;
  Number seq, k, t_client;
  std::array<Number, 3> axes;
  if (!sc.eat('}')) {
    do {
      std::string_view key;
      if (!sc.string(key) || !sc.eat(':')) return std::nullopt;
      unsigned bit = 0;
      bool ok = false;
      if (key == "type") {
        bit = kType;
        ok = sc.string(type);
      } else if (key == "seq") {
        bit = kSeq;
        ok = sc.number(seq);
      } else if (key == "k") {
        bit = kK;
        ok = sc.number(k);
      } else if (key == "t_client") {
        bit = kTClient;
        ok = sc.number(t_client);
      } else if (key == "axes") {
        bit = kAxes;
        ok = sc.eat('[') && sc.number(axes[0]) && sc.eat(',') && sc.number(axes[1]) && sc.eat(',') &&
             sc.number(axes[2]) && sc.eat(']');
      }
      if (!ok || (seen & bit)) return std::nullopt;  // another key, another shape, or a key twice
      seen |= bit;
    } while (sc.eat(','));
    if (!sc.eat('}')) return std::nullopt;
  }
  if (!sc.at_end()) return std::nullopt;
  // a count: a non-negative integer (a "-0" goes the long way)
  auto count = [](const Number& n) { return n.integer && !n.negative; };
  if (type == "input" && seen == (kType | kSeq | kTClient | kAxes) && count(seq)) {
    InputMessage in;
    in.seq = std::int64_t(seq.magnitude);
    in.t_client = t_client.value;
    for (std::size_t i = 0; i < 3; ++i) {
      const double v = axes[i].value;
      if (!(v >= -1.0 && v <= 1.0)) return std::nullopt;
      in.axes[i] = v;
    }
    return ClientMessage{in};
  }
  if (type == "frame_ack" && seen == (kType | kK | kTClient) && count(k)) {
    FrameAckMessage ack;
    ack.k = std::int64_t(k.magnitude);
    ack.t_client = t_client.value;
    return ClientMessage{ack};
  }
  return std::nullopt;
}

// the DOM path: every message the scanner does not take, and every refusal
ParsedMessage parse_client_message_dom(std::string_view text, bool binary, std::size_t max_bytes) {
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

}  // namespace detail

ParsedMessage parse_client_message(std::string_view text, bool binary, std::size_t max_bytes) {
  if (text.size() <= max_bytes && !binary)
    if (auto m = detail::scan_client_message(text)) return {std::move(*m)};
  return detail::parse_client_message_dom(text, binary, max_bytes);
}

}  // namespace rovlab::live

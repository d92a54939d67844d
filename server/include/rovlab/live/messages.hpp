// Client -> server WebSocket messages (api/ws/{start,input,frame_ack,stop,ping}.schema.json):
// parsing and validation as a pure function of the text, so that the session keeps only what
// needs its state (rate limits, the seq order, the session's phase) and the parser can be fuzzed
// on its own (tests/fuzz/fuzz_ws_messages.cpp).
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <variant>

namespace rovlab::live {

struct StartMessage {};
struct StopMessage {};
struct PingMessage {
  double t_client = 0;  // echoed in the pong [Unix ms]
  // the client's clock when the previous pong arrived [Unix ms], optional: with it the server
  // completes an NTP exchange for the clock offset (live_clock.hpp)
  std::optional<double> t_pong;
};
struct InputMessage {
  std::int64_t seq = 0;        // >= 0; its order against earlier inputs is the session's to check
  double t_client = 0;         // [Unix ms], finite
  std::array<double, 3> axes{};  // [surge, sway, yaw], each finite and in [-1, 1]
};
struct FrameAckMessage {
  std::int64_t k = 0;   // frame number, >= 0
  double t_client = 0;  // [Unix ms], finite
};

// a refused message: the stable code and text of the error message sent back, the JSON pointer
// of the offending field (empty: none), and whether the connection is closed for it
struct MessageError {
  std::string code;
  std::string message;
  std::string field;
  bool close = false;  // true for message_too_large (then close 1009)
};

using ClientMessage =
    std::variant<StartMessage, StopMessage, PingMessage, InputMessage, FrameAckMessage>;

struct ParsedMessage {
  std::variant<ClientMessage, MessageError> value;
  bool ok() const { return value.index() == 0; }
  const ClientMessage& message() const { return std::get<0>(value); }
  const MessageError& error() const { return std::get<1>(value); }
};

// Parses one WebSocket message of at most max_bytes. Never throws except std::bad_alloc; every
// refusal is a MessageError with one of: message_too_large, invalid_message, invalid_json,
// unknown_type. Unknown extra fields are ignored (the schemas allow them).
ParsedMessage parse_client_message(std::string_view text, bool binary, std::size_t max_bytes);

namespace detail {
// The two halves of parse_client_message, for the test that holds them together
// (live_messages_fast_test.cpp). scan_client_message reads input and frame_ack messages in their
// plain shapes without a DOM and only those it would accept with the DOM path's values (nullopt:
// anything else); parse_client_message_dom is the nlohmann path, which everything else and
// every refusal takes.
std::optional<ClientMessage> scan_client_message(std::string_view text);
ParsedMessage parse_client_message_dom(std::string_view text, bool binary, std::size_t max_bytes);
}  // namespace detail

}  // namespace rovlab::live

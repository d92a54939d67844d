// libFuzzer target: client WebSocket message parsing and validation (parse_client_message), and
// the error message the session sends back for a refusal. Any input must give either a message
// whose fields keep the schemas' promises or a refusal with a stable code; never a throw.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <set>
#include <string>
#include <string_view>
#include <variant>

#include "rovlab/live/live.hpp"
#include "rovlab/live/messages.hpp"

namespace {

constexpr std::size_t kMax = 8 * 1024;  // the default Limits::max_message

void check(bool ok) {
  if (!ok) __builtin_trap();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace rovlab::live;
  // the first byte picks text or binary, as the WebSocket frame's opcode would
  const bool binary = size > 0 && (data[0] & 0x80) != 0 && (data[0] & 0x01) != 0;
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  const ParsedMessage p = parse_client_message(text, binary, kMax);
  if (!p.ok()) {
    static const std::set<std::string> codes = {"message_too_large", "invalid_message",
                                                "invalid_json", "unknown_type"};
    const MessageError& e = p.error();
    check(codes.count(e.code) == 1);
    check(e.close == (e.code == "message_too_large"));
    check(e.field.empty() || e.field[0] == '/');
    // what the session sends: must serialise whatever the input held
    const std::string sent = error_message(e.code, e.message, e.field);
    check(!sent.empty());
    return 0;
  }
  check(!binary && size <= kMax);
  const ClientMessage& m = p.message();
  if (const auto* in = std::get_if<InputMessage>(&m)) {
    check(in->seq >= 0 && std::isfinite(in->t_client));
    for (double a : in->axes) check(a >= -1.0 && a <= 1.0);
  } else if (const auto* ack = std::get_if<FrameAckMessage>(&m)) {
    check(ack->k >= 0 && std::isfinite(ack->t_client));
  } else if (const auto* ping = std::get_if<PingMessage>(&m)) {
    check(std::isfinite(ping->t_client));
  }
  return 0;
}

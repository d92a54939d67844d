// Client WebSocket messages: each type parses to its fields, each refusal has its stable code
// and names the offending field (api/ws/*.schema.json, PROTOCOL.md "Errors").
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <string>

#include "rovlab/live/live.hpp"
#include "rovlab/live/messages.hpp"

namespace rovlab::live {
namespace {

constexpr std::size_t kMax = 8192;

ParsedMessage parse(const std::string& text, bool binary = false) {
  return parse_client_message(text, binary, kMax);
}

void expect_error(const std::string& text, const std::string& code, const std::string& field = {}) {
  const ParsedMessage p = parse(text);
  ASSERT_FALSE(p.ok()) << text;
  EXPECT_EQ(p.error().code, code) << text;
  EXPECT_EQ(p.error().field, field) << text;
  EXPECT_FALSE(p.error().message.empty());
  EXPECT_FALSE(p.error().close);
}

TEST(LiveMessages, EachClientTypeParsesToItsFields) {
  EXPECT_TRUE(std::holds_alternative<StartMessage>(parse(R"({"type":"start"})").message()));
  EXPECT_TRUE(std::holds_alternative<StopMessage>(parse(R"({"type":"stop","extra":1})").message()));
  const auto ping = parse(R"({"type":"ping","t_client":12.5})");
  ASSERT_TRUE(ping.ok());
  EXPECT_EQ(std::get<PingMessage>(ping.message()).t_client, 12.5);
  EXPECT_FALSE(std::get<PingMessage>(ping.message()).t_pong.has_value());
  const auto ntp = parse(R"({"type":"ping","t_client":12.5,"t_pong":10.25})");
  ASSERT_TRUE(ntp.ok());
  EXPECT_EQ(std::get<PingMessage>(ntp.message()).t_pong, std::optional<double>(10.25));
  const auto in = parse(R"({"type":"input","seq":7,"t_client":1000,"axes":[0.5,-1,1]})");
  ASSERT_TRUE(in.ok());
  const auto& i = std::get<InputMessage>(in.message());
  EXPECT_EQ(i.seq, 7);
  EXPECT_EQ(i.t_client, 1000.0);
  EXPECT_EQ(i.axes[0], 0.5);
  EXPECT_EQ(i.axes[1], -1.0);
  EXPECT_EQ(i.axes[2], 1.0);
  const auto ack = parse(R"({"type":"frame_ack","k":42,"t_client":3.25})");
  ASSERT_TRUE(ack.ok());
  EXPECT_EQ(std::get<FrameAckMessage>(ack.message()).k, 42);
  EXPECT_EQ(std::get<FrameAckMessage>(ack.message()).t_client, 3.25);
}

TEST(LiveMessages, EnvelopeErrors) {
  expect_error("{not json", "invalid_json");
  expect_error("", "invalid_json");
  expect_error("[1,2]", "invalid_message", "/");
  expect_error(R"("start")", "invalid_message", "/");
  expect_error(R"({"seq":1})", "invalid_message", "/type");
  expect_error(R"({"type":3})", "invalid_message", "/type");
  expect_error(R"({"type":"hello"})", "unknown_type");  // server -> client only
  const auto bin = parse(R"({"type":"start"})", /*binary=*/true);
  ASSERT_FALSE(bin.ok());
  EXPECT_EQ(bin.error().code, "invalid_message");
  EXPECT_EQ(bin.error().field, "/");
}

TEST(LiveMessages, TooLargeIsRefusedAndClosesTheConnection) {
  const std::string big = R"({"type":"ping","t_client":1,"pad":")" + std::string(kMax, 'x') + "\"}";
  const auto p = parse(big);
  ASSERT_FALSE(p.ok());
  EXPECT_EQ(p.error().code, "message_too_large");
  EXPECT_TRUE(p.error().close);
  // exactly the limit is accepted
  std::string at = R"({"type":"ping","t_client":1,"pad":"")";
  at.insert(at.size() - 1, std::string(kMax - at.size() - 1, 'y'));
  at += "}";
  ASSERT_EQ(at.size(), kMax);
  EXPECT_TRUE(parse(at).ok());
}

TEST(LiveMessages, InputFieldErrorsNameTheField) {
  expect_error(R"({"type":"input","t_client":1,"axes":[0,0,0]})", "invalid_message", "/seq");
  expect_error(R"({"type":"input","seq":-1,"t_client":1,"axes":[0,0,0]})", "invalid_message", "/seq");
  expect_error(R"({"type":"input","seq":1.5,"t_client":1,"axes":[0,0,0]})", "invalid_message", "/seq");
  expect_error(R"({"type":"input","seq":"1","t_client":1,"axes":[0,0,0]})", "invalid_message", "/seq");
  // above INT64_MAX: refused, not wrapped to a negative number
  expect_error(R"({"type":"input","seq":9223372036854775808,"t_client":1,"axes":[0,0,0]})",
               "invalid_message", "/seq");
  expect_error(R"({"type":"input","seq":1,"axes":[0,0,0]})", "invalid_message", "/t_client");
  expect_error(R"({"type":"input","seq":1,"t_client":1e999,"axes":[0,0,0]})", "invalid_json");
  expect_error(R"({"type":"input","seq":1,"t_client":null,"axes":[0,0,0]})", "invalid_message", "/t_client");
  expect_error(R"({"type":"input","seq":1,"t_client":1,"axes":[0,0]})", "invalid_message", "/axes");
  expect_error(R"({"type":"input","seq":1,"t_client":1,"axes":{"0":1}})", "invalid_message", "/axes");
  expect_error(R"({"type":"input","seq":1,"t_client":1,"axes":[0,"x",0]})", "invalid_message", "/axes/1");
  expect_error(R"({"type":"input","seq":1,"t_client":1,"axes":[0,0,1.0001]})", "invalid_message", "/axes/2");
  expect_error(R"({"type":"input","seq":1,"t_client":1,"axes":[-2,0,0]})", "invalid_message", "/axes/0");
  const auto max = parse(R"({"type":"input","seq":9223372036854775807,"t_client":1,"axes":[0,0,0]})");
  ASSERT_TRUE(max.ok());
  EXPECT_EQ(std::get<InputMessage>(max.message()).seq, 9223372036854775807LL);
}

TEST(LiveMessages, FrameAckAndPingFieldErrors) {
  expect_error(R"({"type":"frame_ack","t_client":1})", "invalid_message", "/k");
  expect_error(R"({"type":"frame_ack","k":-3,"t_client":1})", "invalid_message", "/k");
  expect_error(R"({"type":"frame_ack","k":18446744073709551615,"t_client":1})", "invalid_message", "/k");
  expect_error(R"({"type":"frame_ack","k":1})", "invalid_message", "/t_client");
  expect_error(R"({"type":"ping"})", "invalid_message", "/t_client");
  expect_error(R"({"type":"ping","t_client":"now"})", "invalid_message", "/t_client");
  expect_error(R"({"type":"ping","t_client":1,"t_pong":"later"})", "invalid_message", "/t_pong");
}

// found by reading (fuzz_ws_messages serialises every refusal too): an unknown type is echoed cut to 64 bytes; a cut
// inside a UTF-8 sequence made the error message itself throw when serialised
TEST(LiveMessages, UnknownTypeEchoCutsAtACodePointBoundary) {
  std::string type = "a";
  for (int i = 0; i < 40; ++i) type += "\xc3\xa9";  // é
  const std::string text = nlohmann::json({{"type", type}}).dump();
  const auto p = parse(text);
  ASSERT_FALSE(p.ok());
  EXPECT_EQ(p.error().code, "unknown_type");
  std::string sent;
  ASSERT_NO_THROW(sent = error_message(p.error().code, p.error().message, p.error().field));
  const auto j = nlohmann::json::parse(sent);
  EXPECT_EQ(j["code"], "unknown_type");
  // "a" and 31 whole é: 63 bytes of the type
  EXPECT_NE(j["message"].get<std::string>().find("\"a" + type.substr(1, 62) + "\""), std::string::npos);
}

}  // namespace
}  // namespace rovlab::live

// The fast path of the client messages (detail::scan_client_message) against the DOM path
// (detail::parse_client_message_dom) on many messages: the plain shapes the clients send, and
// odd ones (escapes, whitespace, key orders, duplicate and extra keys, large, small and
// non-finite numbers, missing fields, wrong types). Whatever the scanner takes must be what the
// DOM path takes, with the same values bit for bit; parse_client_message must equal the DOM path
// on every one, errors included.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include "rovlab/live/messages.hpp"

namespace rovlab::live {
namespace {

constexpr std::size_t kMax = 8192;

bool same_double(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

// the two results are the same message or the same refusal
void expect_same(const ParsedMessage& a, const ParsedMessage& b, const std::string& text) {
  ASSERT_EQ(a.ok(), b.ok()) << text;
  if (!a.ok()) {
    EXPECT_EQ(a.error().code, b.error().code) << text;
    EXPECT_EQ(a.error().message, b.error().message) << text;
    EXPECT_EQ(a.error().field, b.error().field) << text;
    EXPECT_EQ(a.error().close, b.error().close) << text;
    return;
  }
  const ClientMessage& x = a.message();
  const ClientMessage& y = b.message();
  ASSERT_EQ(x.index(), y.index()) << text;
  if (const auto* i = std::get_if<InputMessage>(&x)) {
    const auto& j = std::get<InputMessage>(y);
    EXPECT_EQ(i->seq, j.seq) << text;
    EXPECT_TRUE(same_double(i->t_client, j.t_client)) << text << ": " << i->t_client << " " << j.t_client;
    for (std::size_t n = 0; n < 3; ++n) EXPECT_TRUE(same_double(i->axes[n], j.axes[n])) << text;
  } else if (const auto* f = std::get_if<FrameAckMessage>(&x)) {
    const auto& g = std::get<FrameAckMessage>(y);
    EXPECT_EQ(f->k, g.k) << text;
    EXPECT_TRUE(same_double(f->t_client, g.t_client)) << text;
  } else if (const auto* p = std::get_if<PingMessage>(&x)) {
    const auto& q = std::get<PingMessage>(y);
    EXPECT_TRUE(same_double(p->t_client, q.t_client)) << text;
    EXPECT_EQ(p->t_pong.has_value(), q.t_pong.has_value()) << text;
  }
}

// the scanner accepts only what the DOM path accepts, with the same values; the whole parser
// equals the DOM path. Returns whether the scanner took it.
bool check(const std::string& text) {
  const ParsedMessage dom = detail::parse_client_message_dom(text, false, kMax);
  const ParsedMessage all = parse_client_message(text, false, kMax);
  expect_same(all, dom, text);
  const auto fast = detail::scan_client_message(text);
  if (fast) {
    EXPECT_TRUE(dom.ok()) << "the scanner took what the DOM path refuses: " << text;
    if (dom.ok()) expect_same(ParsedMessage{*fast}, dom, text);
  }
  return fast.has_value();
}

TEST(LiveMessagesFast, TheClientsShapesTakeTheFastPath) {
  // what tests/server/ws_session.hpp and web/js/teleop.js send
  EXPECT_TRUE(check(R"({"type":"input","seq":12,"t_client":1766548800123.456,"axes":[0.600,0.200,-0.300]})"));
  EXPECT_TRUE(check(R"({"type":"frame_ack","k":33,"t_client":1766548800123.456})"));
  EXPECT_TRUE(check(R"({"type":"input","seq":1,"t_client":1766548800123,"axes":[0.1234,-0.5,0]})"));
  EXPECT_TRUE(check(R"({"type":"frame_ack","k":0,"t_client":1766548800123})"));
  // another order, whitespace everywhere JSON allows it
  EXPECT_TRUE(check(" \t\r\n{ \"axes\" : [ 1 , -1 , 0.0 ] , \"t_client\" : 5 , \"seq\" : 0 , \"type\" : \"input\" } \n"));
  EXPECT_TRUE(check(R"({"t_client":-12.5e3,"k":9223372036854775,"type":"frame_ack"})"));
  check(R"({"type":"input","seq":3,"t_client":1E-300,"axes":[1e-320,-0.0,1.0e0]})");  // either way, the same
}

TEST(LiveMessagesFast, OddMessagesMatchTheDomPath) {
  const std::vector<std::string> odd = {
      // escapes and non-ASCII: the long way, same result
      R"({"type":"inp\u0075t","seq":1,"t_client":1,"axes":[0,0,0]})",
      R"({"ty\u0070e":"frame_ack","k":1,"t_client":1})",
      R"({"type":"frame_ack","k":1,"t_client":1,"note":"é"})",
      R"({"type":"frame_ack","k":1,"t_client":1,"x\"":1})",
      // extra, duplicate and missing keys
      R"({"type":"frame_ack","k":1,"t_client":1,"extra":[1,{"a":null}]})",
      R"({"type":"input","seq":1,"t_client":1,"axes":[0,0,0],"k":4})",
      R"({"type":"frame_ack","k":1,"k":2,"t_client":1})",
      R"({"type":"frame_ack","type":"input","k":1,"t_client":1})",
      R"({"type":"input","seq":1,"t_client":1,"axes":[0,0,0],"seq":0})",
      R"({"type":"frame_ack","t_client":1})",
      R"({"type":"frame_ack","k":1})",
      R"({"type":"input","t_client":1,"axes":[0,0,0]})",
      R"({"type":"input","seq":1,"axes":[0,0,0]})",
      R"({"type":"input","seq":1,"t_client":1})",
      R"({"k":1,"t_client":1})",
      R"({})",
      R"({ })",
      // wrong types
      R"({"type":1,"k":1,"t_client":1})",
      R"({"type":"frame_ack","k":"1","t_client":1})",
      R"({"type":"frame_ack","k":1,"t_client":"1"})",
      R"({"type":"frame_ack","k":true,"t_client":1})",
      R"({"type":"frame_ack","k":null,"t_client":1})",
      R"({"type":"frame_ack","k":1,"t_client":null})",
      R"({"type":"input","seq":1,"t_client":1,"axes":"0,0,0"})",
      R"({"type":"input","seq":1,"t_client":1,"axes":[0,0]})",
      R"({"type":"input","seq":1,"t_client":1,"axes":[0,0,0,0]})",
      R"({"type":"input","seq":1,"t_client":1,"axes":[0,0,null]})",
      R"({"type":"input","seq":1,"t_client":1,"axes":[0,0,"0"]})",
      R"({"type":"input","seq":1,"t_client":1,"axes":[0,[0],0]})",
      R"({"type":"input","seq":1,"t_client":1,"axes":{}})",
      // counts: negative, fractional, huge, "-0"
      R"({"type":"frame_ack","k":-1,"t_client":1})",
      R"({"type":"frame_ack","k":-0,"t_client":1})",
      R"({"type":"frame_ack","k":1.0,"t_client":1})",
      R"({"type":"frame_ack","k":1e2,"t_client":1})",
      R"({"type":"frame_ack","k":9223372036854775807,"t_client":1})",
      R"({"type":"frame_ack","k":9223372036854775808,"t_client":1})",
      R"({"type":"frame_ack","k":18446744073709551616,"t_client":1})",
      R"({"type":"frame_ack","k":123456789012345678,"t_client":1})",
      R"({"type":"frame_ack","k":1234567890123456789,"t_client":1})",
      R"({"type":"input","seq":-5,"t_client":1,"axes":[0,0,0]})",
      // numbers: out of range, non-finite, not JSON
      R"({"type":"input","seq":1,"t_client":1,"axes":[1.0000001,0,0]})",
      R"({"type":"input","seq":1,"t_client":1,"axes":[0,-1.5,0]})",
      R"({"type":"input","seq":1,"t_client":1,"axes":[0,0,1e400]})",
      R"({"type":"input","seq":1,"t_client":1e400,"axes":[0,0,0]})",
      R"({"type":"input","seq":1,"t_client":-1e400,"axes":[0,0,0]})",
      R"({"type":"input","seq":1,"t_client":NaN,"axes":[0,0,0]})",
      R"({"type":"input","seq":1,"t_client":nan,"axes":[0,0,0]})",
      R"({"type":"input","seq":1,"t_client":Infinity,"axes":[0,0,0]})",
      R"({"type":"input","seq":1,"t_client":1e-400,"axes":[0,0,0]})",
      R"({"type":"input","seq":1,"t_client":4.9e-324,"axes":[2.2250738585072011e-308,0,0]})",
      R"({"type":"input","seq":1,"t_client":1.7976931348623157e308,"axes":[0,0,0]})",
      R"({"type":"input","seq":1,"t_client":1.7976931348623159e308,"axes":[0,0,0]})",
      R"({"type":"input","seq":1,"t_client":-0,"axes":[-0,-0.0,0e0]})",
      R"({"type":"input","seq":1,"t_client":01,"axes":[0,0,0]})",
      R"({"type":"input","seq":01,"t_client":1,"axes":[0,0,0]})",
      R"({"type":"input","seq":1,"t_client":+1,"axes":[0,0,0]})",
      R"({"type":"input","seq":1,"t_client":.5,"axes":[0,0,0]})",
      R"({"type":"input","seq":1,"t_client":5.,"axes":[0,0,0]})",
      R"({"type":"input","seq":1,"t_client":1e,"axes":[0,0,0]})",
      R"({"type":"input","seq":1,"t_client":1e+,"axes":[0,0,0]})",
      R"({"type":"input","seq":1,"t_client":0x10,"axes":[0,0,0]})",
      R"({"type":"input","seq":1,"t_client":1_0,"axes":[0,0,0]})",
      R"({"type":"input","seq":1,"t_client":12345678901234567890123,"axes":[0,0,0]})",
      R"({"type":"input","seq":1,"t_client":-9223372036854775809,"axes":[0,0,0]})",
      R"({"type":"input","seq":1,"t_client":9007199254740993,"axes":[0,0,0]})",
      R"({"type":"input","seq":1,"t_client":0.1e1,"axes":[0.30000000000000004,1E0,-1E-0]})",
      // syntax
      R"({"type":"frame_ack","k":1,"t_client":1)",
      R"({"type":"frame_ack","k":1,"t_client":1}})",
      R"({"type":"frame_ack","k":1,"t_client":1} x)",
      R"({"type":"frame_ack","k":1,"t_client":1,})",
      R"({"type":"frame_ack",,"k":1,"t_client":1})",
      R"({"type":"frame_ack" "k":1,"t_client":1})",
      R"({"type":"frame_ack","k":1 "t_client":1})",
      R"({type:"frame_ack","k":1,"t_client":1})",
      R"({'type':'frame_ack','k':1,'t_client':1})",
      R"({"type":"frame_ack","k":1,"t_client":1}\u0000)",
      "{\"type\":\"frame_ack\",\"k\":1,\"t_client\":1}\x01",
      "\xEF\xBB\xBF{\"type\":\"frame_ack\",\"k\":1,\"t_client\":1}",
      "{\"type\":\"frame_ack\",\"k\":1,\"t_client\":1}\f",
      "{\"type\":\"frame\tack\",\"k\":1,\"t_client\":1}",
      R"([{"type":"frame_ack","k":1,"t_client":1}])",
      R"("frame_ack")",
      R"(17)",
      R"(null)",
      "",
      " ",
      "{",
      "}",
      // the other types
      R"({"type":"start"})",
      R"({"type":"stop"})",
      R"({"type":"ping","t_client":1.5})",
      R"({"type":"ping","t_client":1.5,"t_pong":null})",
      R"({"type":"ping"})",
      R"({"type":"Input","seq":1,"t_client":1,"axes":[0,0,0]})",
      R"({"type":"frame","k":1,"t_client":1})",
      R"({"type":"","k":1,"t_client":1})",
  };
  for (const std::string& m : odd) check(m);
}

// the scanner cut short at every byte, and one byte changed at every position: the same answers
TEST(LiveMessagesFast, CutAndMutatedMessagesMatchTheDomPath) {
  const std::vector<std::string> base = {
      R"({"type":"input","seq":12,"t_client":1766548800123.456,"axes":[0.600,0.200,-0.300]})",
      R"({"type":"frame_ack","k":33,"t_client":1766548800123.456})",
  };
  const std::string alphabet = "{}[]:,\" \t-+.0159eE\\xatnul";
  for (const std::string& b : base) {
    for (std::size_t n = 0; n <= b.size(); ++n) check(b.substr(0, n));
    for (std::size_t i = 0; i < b.size(); ++i)
      for (char c : alphabet) {
        std::string m = b;
        m[i] = c;
        check(m);
        check(b.substr(0, i) + c + b.substr(i));  // and inserted
      }
  }
}

// many random messages in the clients' shapes, numbers of every size and form
TEST(LiveMessagesFast, RandomMessagesMatchTheDomPath) {
  std::mt19937_64 rng(17);
  auto pick = [&](int n) { return int(rng() % std::uint64_t(n)); };
  auto number = [&]() -> std::string {
    char buf[64];
    std::uniform_real_distribution<double> u(-1.2, 1.2);
    switch (pick(8)) {
      case 0: std::snprintf(buf, sizeof buf, "%.3f", u(rng)); break;
      case 1: std::snprintf(buf, sizeof buf, "%.17g", u(rng)); break;
      case 2: std::snprintf(buf, sizeof buf, "%d", pick(3) - 1); break;
      case 3: std::snprintf(buf, sizeof buf, "%.4e", u(rng)); break;
      case 4: std::snprintf(buf, sizeof buf, "%.3f", 1.7665488e12 + 1e3 * u(rng)); break;
      case 5: std::snprintf(buf, sizeof buf, "%lld", static_cast<long long>(rng() >> pick(64))); break;
      case 6: std::snprintf(buf, sizeof buf, "%.17g", std::ldexp(u(rng), pick(2100) - 1075)); break;
      default: std::snprintf(buf, sizeof buf, "-%llu", static_cast<unsigned long long>(rng() >> pick(64))); break;
    }
    return buf;
  };
  int fast = 0;
  for (int i = 0; i < 20000; ++i) {
    std::string m;
    if (pick(2) == 0) {
      m = "{\"type\":\"input\",\"seq\":" + number() + ",\"t_client\":" + number() + ",\"axes\":[" + number() + "," +
          number() + "," + number() + "]}";
    } else {
      m = "{\"type\":\"frame_ack\",\"k\":" + number() + ",\"t_client\":" + number() + "}";
    }
    fast += check(m) ? 1 : 0;
  }
  EXPECT_GT(fast, 1000);  // the scanner took a good share of them
}

}  // namespace
}  // namespace rovlab::live

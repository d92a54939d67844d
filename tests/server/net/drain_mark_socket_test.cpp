// DrainMarkSocket (issue 17): a read shorter than its buffer tells Asio's reactor that the socket
// is drained, so the next read is queued for readiness without a speculative recvmsg. These
// tests check that no data is ever missed that way, whatever the order of the peer's writes and
// the reads (data that arrives before the next read starts, while it waits, a read that fills
// its buffer, the end of the stream, a read cancelled by a close), over real loopback sockets,
// and that a WebSocket over it carries every message of a burst.
#include "rovlab/net/drain_mark_socket.hpp"

#include <gtest/gtest.h>

#include <array>
#include <boost/asio/io_context.hpp>
#include <boost/asio/post.hpp>
#include <boost/asio/read.hpp>
#include <boost/asio/write.hpp>
#include <boost/beast/core/buffers_to_string.hpp>
#include <boost/beast/core/flat_buffer.hpp>
#include <boost/beast/websocket.hpp>
#include <chrono>
#include <functional>
#include <optional>
#include <string>
#include <thread>

namespace rovlab::net {
namespace {

namespace asio = boost::asio;
using tcp = asio::ip::tcp;
using boost::system::error_code;

// a connected pair on 127.0.0.1: the server's end as a DrainMarkSocket, the peer's a plain socket
struct Pair {
  asio::io_context io{1};
  tcp::socket peer{io};
  std::optional<DrainMarkSocket> sock;
  Pair() {
    tcp::acceptor acc(io, tcp::endpoint(asio::ip::address_v4::loopback(), 0));
    peer.connect(acc.local_endpoint());
    sock.emplace(acc.accept(io));
  }
  void write(const std::string& s) { asio::write(peer, asio::buffer(s)); }
};

TEST(DrainMarkSocket, TheReadsMarkADrainedSocketWithTheAsioTheyWereWrittenFor) {
  // Debian 12's Boost 1.74 is Asio 1.18: the marking is on, so the tests below exercise it
  EXPECT_TRUE(kReadsMarkDrained) << "Asio " << BOOST_ASIO_VERSION << ": reads are plain, the syscall saving is off";
}

// the peer writes after a short read and before the next read is started: the reactor was told
// the socket was drained, and the event of the new data must still reach the next read
TEST(DrainMarkSocket, DataArrivingBeforeTheNextReadStartsIsRead) {
  Pair p;
  std::array<char, 64> buf{};
  std::string got;
  int reads = 0;
  std::function<void(error_code, std::size_t)> on_read = [&](error_code ec, std::size_t n) {
    ASSERT_FALSE(ec) << ec.message();
    got.append(buf.data(), n);
    ++reads;
    if (got.size() >= 9) return;
    // more arrives now, between this (short) read and the next
    p.write(reads == 1 ? "def" : "ghi");
    std::this_thread::sleep_for(std::chrono::milliseconds(5));  // well inside the kernel by then
    p.sock->async_read_some(asio::buffer(buf), on_read);
  };
  p.write("abc");
  std::this_thread::sleep_for(std::chrono::milliseconds(5));
  p.sock->async_read_some(asio::buffer(buf), on_read);
  p.io.run_for(std::chrono::seconds(5));
  EXPECT_EQ(got, "abcdefghi");
  EXPECT_EQ(reads, 3);
}

// the next read queued first, the data after: it waits for readiness and reads it
TEST(DrainMarkSocket, AReadQueuedOnADrainedSocketCompletesWhenDataComes) {
  Pair p;
  std::array<char, 64> buf{};
  std::string got;
  std::thread writer;
  std::function<void(error_code, std::size_t)> on_read = [&](error_code ec, std::size_t n) {
    ASSERT_FALSE(ec) << ec.message();
    got.append(buf.data(), n);
    if (got.size() >= 12) return;
    p.sock->async_read_some(asio::buffer(buf), on_read);
    writer = std::thread([&] {
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
      p.write("second");
    });
  };
  p.write("first!");
  p.sock->async_read_some(asio::buffer(buf), on_read);
  p.io.run_for(std::chrono::seconds(5));
  if (writer.joinable()) writer.join();
  EXPECT_EQ(got, "first!second");
}

// a read that fills its buffer did not drain the socket: the rest is read at once, in pieces
TEST(DrainMarkSocket, AReadThatFillsItsBufferLeavesTheRestForTheNext) {
  Pair p;
  std::string sent;
  for (int i = 0; i < 1000; ++i) sent += char('a' + i % 26);
  p.write(sent);
  std::array<char, 7> buf{};
  std::string got;
  std::function<void(error_code, std::size_t)> on_read = [&](error_code ec, std::size_t n) {
    ASSERT_FALSE(ec) << ec.message();
    got.append(buf.data(), n);
    if (got.size() < sent.size()) p.sock->async_read_some(asio::buffer(buf), on_read);
  };
  std::this_thread::sleep_for(std::chrono::milliseconds(5));
  p.sock->async_read_some(asio::buffer(buf), on_read);
  p.io.run_for(std::chrono::seconds(5));
  EXPECT_EQ(got, sent);
}

// one short read, then `then` and the next read: how that read ends (it must end, not wait)
error_code end_after_a_short_read(Pair& p, const std::function<void()>& then) {
  std::array<char, 64> buf{};
  error_code last;
  int reads = 0;
  std::function<void(error_code, std::size_t)> on_read = [&](error_code ec, std::size_t) {
    ++reads;
    last = ec;
    if (ec) return;
    p.sock->async_read_some(asio::buffer(buf), on_read);
    then();
  };
  p.write("x");
  p.sock->async_read_some(asio::buffer(buf), on_read);
  p.io.run_for(std::chrono::seconds(5));
  EXPECT_EQ(reads, 2);
  return last;
}

// after a short read the peer closes: the next read ends with eof, it does not wait forever
TEST(DrainMarkSocket, TheEndOfTheStreamAfterAShortReadIsSeen) {
  Pair p;
  EXPECT_EQ(end_after_a_short_read(p, [&] { p.peer.close(); }), asio::error::eof);
}

// a read queued on a drained socket ends when the socket is closed (a connection dropped)
TEST(DrainMarkSocket, AQueuedReadEndsWhenTheSocketIsClosed) {
  Pair p;
  EXPECT_EQ(end_after_a_short_read(p, [&] { asio::post(p.io, [&] { p.sock->close(); }); }),
            asio::error::operation_aborted);
}

// a WebSocket over it (as a live session's): a client on its own thread that sends bursts of
// small messages and pauses gets every one echoed, in order
TEST(DrainMarkSocket, AWebSocketOverItCarriesEveryMessageOfBurstsAndPauses) {
  namespace websocket = boost::beast::websocket;
  asio::io_context io{1};
  tcp::acceptor acc(io, tcp::endpoint(asio::ip::address_v4::loopback(), 0));
  const auto ep = acc.local_endpoint();
  constexpr int kMessages = 600;
  std::thread client([ep] {
    asio::io_context cio;
    websocket::stream<tcp::socket> ws(cio);
    ws.next_layer().connect(ep);
    ws.handshake("127.0.0.1", "/");
    // every message sent first (the echoes wait in the kernel), in bursts of 7 and pauses
    for (int i = 0; i < kMessages; ++i) {
      ws.write(asio::buffer("m" + std::to_string(i)));
      if (i % 7 == 6) std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    boost::beast::flat_buffer b;
    for (int i = 0; i < kMessages; ++i) {
      ws.read(b);
      EXPECT_EQ(boost::beast::buffers_to_string(b.data()), "m" + std::to_string(i));
      b.consume(b.size());
    }
    error_code ec;
    ws.close(websocket::close_code::normal, ec);
  });
  websocket::stream<DrainMarkSocket> ws(acc.accept(io));
  ws.accept();
  boost::beast::flat_buffer buf;
  int echoed = 0;
  error_code end;
  std::function<void(error_code, std::size_t)> on_read = [&](error_code ec, std::size_t) {
    if (ec) {
      end = ec;
      return;
    }
    ws.text(true);
    ws.write(buf.data());  // synchronous, on the server's thread: the echo
    buf.consume(buf.size());
    ++echoed;
    ws.async_read(buf, on_read);
  };
  ws.async_read(buf, on_read);
  io.run_for(std::chrono::seconds(20));
  client.join();
  EXPECT_EQ(echoed, kMessages);
  EXPECT_EQ(end, websocket::error::closed);
}

}  // namespace
}  // namespace rovlab::net

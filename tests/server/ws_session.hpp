// An asynchronous WebSocket client on an io_context the caller runs, for programs that keep many
// sessions open at once on one thread (the soak, the load benchmark): connect and handshake to
// 127.0.0.1:port, a read loop, and writes sent in order. Derived (CRTP, made a friend) gives
//   void on_open();                                   after the handshake, the read loop started
//   void on_message(const std::string& text);         each message read
//   void on_failure(const char* what, const error_code& ec);  the first error only (boost::beast's)
// A read that fails once finish() was called is the session's end, not a failure.
// (test_client.hpp's WsClient is the synchronous client of the tests; this one never blocks.)
// input_message and frame_ack_message: what both programs send.
#pragma once

#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/websocket.hpp>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <deque>
#include <memory>
#include <string>
#include <utility>

#include "test_client.hpp"

namespace rovlab::test {

// the input message number `seq`, stamped now: every axis swept slowly (x and psi) or held (y)
inline std::string input_message(std::int64_t seq) {
  const double t = double(seq);
  char msg[160];
  std::snprintf(msg, sizeof msg, R"({"type":"input","seq":%lld,"t_client":%.3f,"axes":[%.3f,%.3f,%.3f]})",
                static_cast<long long>(seq), now_ms(), 0.6 * std::sin(0.05 * t), 0.2, -0.3 * std::cos(0.03 * t));
  return msg;
}

// the acknowledgement of frame k, received at t_client [Unix ms]
inline std::string frame_ack_message(long long k, double t_client = now_ms()) {
  char ack[96];
  std::snprintf(ack, sizeof ack, R"({"type":"frame_ack","k":%lld,"t_client":%.3f})", k, t_client);
  return ack;
}

template <class Derived>
class AsyncWsSession : public std::enable_shared_from_this<Derived> {
 public:
  using error_code = boost::beast::error_code;
  AsyncWsSession(boost::asio::io_context& ioc, unsigned short port, std::string url)
      : ws_(ioc), port_(port), url_(std::move(url)) {}

  // connects and hands shake, then reads and calls on_open(); no_delay: TCP_NODELAY (latency)
  void open(bool no_delay = false) {
    using boost::asio::ip::tcp;
    auto self = this->shared_from_this();
    boost::beast::get_lowest_layer(ws_).async_connect(
        tcp::endpoint(boost::asio::ip::make_address("127.0.0.1"), port_),
        [self, no_delay](boost::beast::error_code ec) {
          if (ec) return self->failure("connect", ec);
          if (no_delay) boost::beast::get_lowest_layer(self->ws_).socket().set_option(tcp::no_delay(true));
          self->ws_.async_handshake("127.0.0.1", self->url_, [self](boost::beast::error_code ec2) {
            if (ec2) return self->failure("handshake", ec2);
            self->read();
            self->on_open();
          });
        });
  }
  // queued behind the writes not yet sent
  void write(std::string text) {
    out_.push_back(std::move(text));
    if (out_.size() == 1) send_front();
  }

 protected:
  void finish() { finished_ = true; }  // the session has ended: reads that fail now are its close

 private:
  void read() {
    ws_.async_read(buf_, [self = this->shared_from_this()](boost::beast::error_code ec, std::size_t) {
      if (ec) {
        if (!self->finished_) self->failure("read", ec);
        return;
      }
      const std::string text = boost::beast::buffers_to_string(self->buf_.data());
      self->buf_.consume(self->buf_.size());
      self->on_message(text);
      self->read();
    });
  }
  void send_front() {
    ws_.async_write(boost::asio::buffer(out_.front()),
                    [self = this->shared_from_this()](boost::beast::error_code ec, std::size_t) {
                      if (ec) return self->failure("write", ec);
                      self->out_.pop_front();
                      if (!self->out_.empty()) self->send_front();
                    });
  }
  void failure(const char* what, const boost::beast::error_code& ec) {
    if (failed_) return;
    failed_ = true;
    static_cast<Derived&>(*this).on_failure(what, ec);
  }

  boost::beast::websocket::stream<boost::beast::tcp_stream> ws_;
  boost::beast::flat_buffer buf_;
  unsigned short port_;
  std::string url_;
  std::deque<std::string> out_;
  bool finished_ = false, failed_ = false;
};

}  // namespace rovlab::test

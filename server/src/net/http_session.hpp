// One HTTP connection (Beast's advanced server http_session): waits for the first bytes of a
// request (--first-byte-timeout for the first, --http-timeout between keep-alive requests; idle
// meanwhile, so a new connection may take its place at --max-connections), reads the request
// with a body limit and a read timeout, answers it through the Router, one response in flight;
// an upgrade to /ws/sessions/{id} is checked (Origin, session, token) and handed to
// websocket_session.
#pragma once

#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <atomic>
#include <memory>
#include <optional>

#include "server_state.hpp"

namespace rovlab::net {

class http_session : public Closable, public std::enable_shared_from_this<http_session> {
 public:
  // slot: this connection's place among --max-connections (handed on to a WebSocket)
  http_session(boost::asio::ip::tcp::socket&& socket, ServerState& state, std::shared_ptr<ConnectionSlot> slot);
  void run();
  void close_for_shutdown(bool force) override;
  std::int64_t idle_since() const override { return idle_since_.load(); }
  bool close_if_idle() override;

 private:
  using request = boost::beast::http::request<boost::beast::http::string_body>;
  void do_read();
  void on_first_bytes(boost::beast::error_code ec, std::size_t n);
  void read_request();
  void on_read(boost::beast::error_code ec, std::size_t);
  void upgrade(request&& req);
  void write(HttpResponse r, bool keep_alive);
  void on_write(bool close, boost::beast::error_code ec, std::size_t);
  void do_close();

  boost::beast::tcp_stream stream_;
  boost::beast::flat_buffer buffer_;
  std::optional<boost::beast::http::request_parser<boost::beast::http::string_body>> parser_;
  ServerState& state_;
  std::shared_ptr<ConnectionSlot> slot_;
  std::atomic<std::int64_t> idle_since_{0};  // steady ns while waiting for a request; 0 otherwise
  std::size_t requests_ = 0;                 // requests read on this connection
  unsigned version_ = 11;
  bool head_ = false;
  std::shared_ptr<boost::beast::http::response<boost::beast::http::string_body>> res_;
};

}  // namespace rovlab::net

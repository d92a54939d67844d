// One WebSocket connection of a live session (Beast's chat-multi websocket_session): reads
// messages and posts them to the session; writes one message at a time from a bounded queue that
// drops the oldest frames when the client does not keep up, never the other messages.
#pragma once

#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>
#include <deque>
#include <memory>
#include <optional>

#include "rovlab/net/drain_mark_socket.hpp"
#include "server_state.hpp"

namespace rovlab::net {

class websocket_session : public live::Peer,
                          public Closable,
                          public std::enable_shared_from_this<websocket_session> {
 public:
  websocket_session(boost::asio::ip::tcp::socket&& socket, ServerState& state,
                    std::shared_ptr<live::LiveSession> session);
  ~websocket_session() override;
  void run(boost::beast::http::request<boost::beast::http::string_body> req);
  // keeps the connection's place among --max-connections until this session is gone
  void hold(std::shared_ptr<ConnectionSlot> slot) { slot_ = std::move(slot); }

  // live::Peer
  void send(std::shared_ptr<const std::string> text, bool droppable) override;
  void close(std::uint16_t code, std::string reason) override;
  void drop() override;
  // Closable
  void close_for_shutdown(bool force) override;

 private:
  struct Item {
    std::shared_ptr<const std::string> text;
    bool droppable;
  };
  void on_accept(boost::beast::error_code ec);
  void do_read();
  void on_read(boost::beast::error_code ec, std::size_t n);
  void on_send(Item item);
  void do_write();
  void on_write(boost::beast::error_code ec, std::size_t);
  void do_close();
  void gone();
  void arm_write_timer(std::chrono::steady_clock::time_point at);
  void watch_idle(std::chrono::steady_clock::time_point at);
  std::chrono::steady_clock::duration first_write_check() const;

  // over the socket itself, not a beast::tcp_stream: its timeouts are unused here, and its
  // shared state and timer checks cost per read and write
  boost::beast::websocket::stream<DrainMarkSocket> ws_;
  boost::beast::flat_buffer buffer_;
  ServerState& state_;
  std::shared_ptr<live::LiveSession> session_;
  std::shared_ptr<ConnectionSlot> slot_;
  live::SteadyTimer write_timer_;  // a write stalled this long closes the connection
  live::SteadyTimer idle_timer_;   // nothing read this long: a ping, then the close
  std::chrono::steady_clock::duration idle_half_{};
  bool idle_pings_ = false, idle_pinged_ = false;
  std::chrono::steady_clock::time_point write_started_, last_read_;
  std::deque<Item> queue_;
  bool writing_ = false;
  bool write_timer_armed_ = false;  // a wait of write_timer_ is pending
  bool accepted_ = false;
  bool closing_ = false;
  bool gone_ = false;
  std::optional<boost::beast::websocket::close_reason> close_pending_;
};

}  // namespace rovlab::net

// Accepts connections, each on its own strand, and hands them to http_session (Beast's
// chat-multi listener).
#pragma once

#include <boost/asio/ip/tcp.hpp>
#include <memory>

#include "server_state.hpp"

namespace rovlab::net {

class listener : public std::enable_shared_from_this<listener> {
 public:
  // binds and listens; throws boost::system::system_error naming what failed
  listener(boost::asio::io_context& ioc, boost::asio::ip::tcp::endpoint endpoint, ServerState& state);
  void run();
  void stop();  // stops accepting (posted)
  unsigned short port() const { return port_; }

 private:
  void do_accept();
  void on_accept(boost::system::error_code ec, boost::asio::ip::tcp::socket socket);

  boost::asio::io_context& ioc_;
  boost::asio::ip::tcp::acceptor acceptor_;
  ServerState& state_;
  unsigned short port_ = 0;
};

}  // namespace rovlab::net

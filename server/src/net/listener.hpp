// Accepts connections, each on its own strand, and hands them to http_session (Beast's
// chat-multi listener). It holds the server to --max-connections (the longest-idle connection
// makes room for a new one; if none is idle the new one gets 503 too_many_connections) and
// survives running out of file descriptors: on EMFILE/ENFILE it closes an idle connection or,
// if there is none, spends a reserve descriptor to accept the next connection and answer it 503
// server_busy, then takes the reserve again; it backs off instead of retrying at once, and logs
// such errors at most once a second with a count of the ones it left out.
#pragma once

#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/steady_timer.hpp>
#include <chrono>
#include <memory>
#include <string>

#include "rovlab/live/io_pool.hpp"
#include "server_state.hpp"

namespace rovlab::net {

// A log line at most once per period; the lines in between are counted and the count is said
// with the next one ("... (41 more like it in the last 1 s)"). Not thread-safe: one strand.
class RateLimitedLog {
 public:
  explicit RateLimitedLog(std::chrono::milliseconds period = std::chrono::seconds(1)) : period_(period) {}
  void line(const std::string& text);
  std::size_t suppressed() const { return suppressed_; }  // left out since the last line written

 private:
  std::chrono::milliseconds period_;
  std::chrono::steady_clock::time_point last_{};
  bool any_ = false;
  std::size_t suppressed_ = 0;
};

class listener : public std::enable_shared_from_this<listener> {
 public:
  // binds and listens; throws boost::system::system_error naming what failed
  // the acceptor on io.main(); each connection accepted onto a strand of io.next()
  listener(live::IoPool& io, boost::asio::ip::tcp::endpoint endpoint, ServerState& state);
  ~listener();
  void run();
  void stop();  // stops accepting (posted)
  unsigned short port() const { return port_; }

 private:
  void do_accept();
  void on_accept(boost::system::error_code ec, boost::asio::ip::tcp::socket socket);
  // accepts again after `delay` (the back-off after an accept error)
  void accept_after(std::chrono::milliseconds delay);
  // out of descriptors with no idle connection to close: the reserve descriptor is closed, the
  // next pending connection accepted and answered 503 server_busy, and the reserve taken again
  void shed_with_reserve();

  live::IoPool& io_;
  boost::asio::ip::tcp::acceptor acceptor_;
  boost::asio::steady_timer backoff_;
  ServerState& state_;
  unsigned short port_ = 0;
  int reserve_fd_ = -1;  // /dev/null, held to be given up when the process is out of descriptors
  std::chrono::milliseconds delay_{0};  // the current back-off (doubles while errors go on)
  RateLimitedLog log_accept_;  // accept errors
  RateLimitedLog log_limit_;   // idle connections closed, or new ones refused, at --max-connections
};

// The one answer written to a connection that is refused at accept (too_many_connections,
// server_busy): what the client sent so far is read and dropped (so the close is not a reset),
// the 503 written without waiting, the socket closed. fd is a connected socket; it is closed.
void refuse_connection(int fd, const std::string& code, const std::string& message);

}  // namespace rovlab::net

#include "listener.hpp"

#include <fcntl.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <boost/asio/strand.hpp>
#include <boost/beast/core/bind_handler.hpp>
#include <cerrno>
#include <iostream>

#include "http_session.hpp"
#include "rovlab/net/errors.hpp"

namespace rovlab::net {

namespace asio = boost::asio;
using tcp = asio::ip::tcp;

void RateLimitedLog::line(const std::string& text) {
  const auto now = std::chrono::steady_clock::now();
  if (any_ && now - last_ < period_) {
    ++suppressed_;
    return;
  }
  std::cerr << "rovlab: " << text;
  if (suppressed_ > 0)
    std::cerr << " (" << suppressed_ << " more like it in the last "
              << std::chrono::duration<double>(now - last_).count() << " s)";
  std::cerr << std::endl;
  any_ = true;
  last_ = now;
  suppressed_ = 0;
}

void refuse_connection(int fd, const std::string& code, const std::string& message) {
  // drop what has arrived: closing with unread bytes would send a reset, and the client could
  // lose the answer
  char scratch[4096];
  for (int i = 0; i < 8 && ::recv(fd, scratch, sizeof scratch, MSG_DONTWAIT) > 0; ++i) {
  }
  const std::string body = error_body(code, message);
  const std::string answer = "HTTP/1.1 503 Service Unavailable\r\nServer: rovlab\r\n"
                             "Content-Type: application/json\r\nCache-Control: no-store\r\n"
                             "X-Content-Type-Options: nosniff\r\nRetry-After: 1\r\nConnection: close\r\n"
                             "Content-Length: " +
                             std::to_string(body.size()) + "\r\n\r\n" + body;
  // a fresh socket's send buffer takes these few hundred bytes at once; if not, the client misses it
  (void)::send(fd, answer.data(), answer.size(), MSG_DONTWAIT | MSG_NOSIGNAL);
  ::shutdown(fd, SHUT_WR);
  ::close(fd);
}

listener::listener(live::IoPool& io, tcp::endpoint endpoint, ServerState& state)
    : io_(io), acceptor_(asio::make_strand(io.main())), backoff_(acceptor_.get_executor()), state_(state) {
  // each step throws system_error with its own message: the caller prints it
  acceptor_.open(endpoint.protocol());
  acceptor_.set_option(asio::socket_base::reuse_address(true));
  acceptor_.bind(endpoint);
  acceptor_.listen(asio::socket_base::max_listen_connections);
  port_ = acceptor_.local_endpoint().port();
  reserve_fd_ = ::open("/dev/null", O_RDONLY | O_CLOEXEC);
}

listener::~listener() {
  if (reserve_fd_ >= 0) ::close(reserve_fd_);
}

void listener::run() {
  asio::dispatch(acceptor_.get_executor(),
                 boost::beast::bind_front_handler(&listener::do_accept, shared_from_this()));
}

void listener::stop() {
  asio::post(acceptor_.get_executor(), [self = shared_from_this()] {
    boost::system::error_code ec;
    self->acceptor_.close(ec);  // the pending accept completes with operation_aborted
    self->backoff_.cancel();
  });
}

void listener::do_accept() {
  if (!acceptor_.is_open()) return;
  // the new connection gets its own strand, on the I/O threads' contexts in turn
  acceptor_.async_accept(asio::make_strand(io_.next()),
                         boost::beast::bind_front_handler(&listener::on_accept, shared_from_this()));
}

void listener::accept_after(std::chrono::milliseconds delay) {
  backoff_.expires_after(delay);
  backoff_.async_wait([self = shared_from_this()](boost::system::error_code ec) {
    if (!ec) self->do_accept();
  });
}

void listener::shed_with_reserve() {
  if (reserve_fd_ < 0) reserve_fd_ = ::open("/dev/null", O_RDONLY | O_CLOEXEC);
  if (reserve_fd_ < 0) return;  // others hold every descriptor: only the back-off is left
  ::close(reserve_fd_);
  reserve_fd_ = -1;
  // the freed descriptor answers up to 16 waiting connections, one after the other (the
  // acceptor is non-blocking: an empty backlog ends the loop)
  for (int i = 0; i < 16; ++i) {
    const int fd = ::accept4(acceptor_.native_handle(), nullptr, nullptr, SOCK_CLOEXEC | SOCK_NONBLOCK);
    if (fd < 0) break;
    refuse_connection(fd, "server_busy", "the server has run out of file descriptors; try again later");
  }
  reserve_fd_ = ::open("/dev/null", O_RDONLY | O_CLOEXEC);  // -1 while others hold every descriptor
}

void listener::on_accept(boost::system::error_code ec, tcp::socket socket) {
  if (ec == asio::error::operation_aborted || !acceptor_.is_open()) return;
  if (ec) {
    // out of descriptors (EMFILE, ENFILE) or another failure: the pending connection stays in the
    // backlog, so accepting again at once would fail again at once (a spinning core, a log
    // flood). Make room if possible, then wait before the next try: 10 ms, doubling to 1 s.
    log_accept_.line("accept: " + ec.message());
    const bool out_of_fds = ec.value() == EMFILE || ec.value() == ENFILE;
    bool room = false;
    if (out_of_fds) {
      // a little headroom at once (up to 16 idle connections), so the backlog drains quickly
      for (int i = 0; i < 16 && state_.connections.close_longest_idle(); ++i) room = true;
      if (!room) shed_with_reserve();
    }
    delay_ = room ? std::chrono::milliseconds(10)
                  : std::min(std::chrono::milliseconds(1000), std::max(std::chrono::milliseconds(10), 2 * delay_));
    return accept_after(delay_);
  }
  delay_ = std::chrono::milliseconds(0);
  if (state_.shutting_down.load()) return do_accept();  // the socket closes here
  if (state_.open_connections.load() >= state_.max_connections) {
    // at the limit: the connection idle longest makes room; if every one is busy with a request
    // or a WebSocket, the new one is refused, not queued
    const bool room = state_.connections.close_longest_idle();
    log_limit_.line(std::to_string(state_.max_connections) + " connections open (--max-connections): " +
                    (room ? "closed the longest-idle one for a new one" : "refused a new one (503)"));
    if (!room) {
      boost::system::error_code ignored;
      refuse_connection(socket.release(ignored), "too_many_connections",
                        "the server has its maximum of " + std::to_string(state_.max_connections) +
                            " connections open; try again later");
      return do_accept();
    }
  }
  auto s = std::make_shared<http_session>(std::move(socket), state_,
                                          std::make_shared<ConnectionSlot>(state_.open_connections));
  state_.connections.add(s);
  s->run();
  do_accept();
}

}  // namespace rovlab::net

#include "websocket_session.hpp"

#include <unistd.h>

#include <boost/asio/dispatch.hpp>
#include <iostream>

namespace rovlab::net {

namespace beast = boost::beast;
namespace websocket = beast::websocket;
namespace asio = boost::asio;

namespace {

// the accepted socket moved onto the session's context, so that the connection and its session
// run on one thread: their messages to each other are calls, not posts (with two I/O threads
// each post could wake the other). A socket that cannot be moved (its peer already gone) is
// closed, and the one returned stays closed: the accept fails and the connection ends.
DrainMarkSocket::base onto(asio::ip::tcp::socket&& socket, const live::LiveSession& session) {
  DrainMarkSocket::base moved(session.executor());
  beast::error_code ec;
  const auto protocol = socket.local_endpoint(ec).protocol();
  const auto fd = ec ? -1 : socket.release(ec);
  if (ec) {
    socket.close(ec);
    return moved;
  }
  moved.assign(protocol, fd, ec);
  if (ec) ::close(fd);
  return moved;
}

}  // namespace

websocket_session::websocket_session(asio::ip::tcp::socket&& socket, ServerState& state,
                                     std::shared_ptr<live::LiveSession> session)
    : ws_(onto(std::move(socket), *session)), state_(state), session_(std::move(session)),
      write_timer_(ws_.get_executor()), idle_timer_(ws_.get_executor()) {}

websocket_session::~websocket_session() {
  if (!accepted_) session_->release_peer();
}

void websocket_session::run(beast::http::request<beast::http::string_body> req) {
  // a small kernel send buffer: a client that falls behind backs up into our queue, where old
  // frames are dropped, instead of into seconds of stale video in the kernel
  if (state_.config.socket_send_buffer > 0) {
    beast::error_code ec;
    beast::get_lowest_layer(ws_).set_option(
        asio::socket_base::send_buffer_size(state_.config.socket_send_buffer), ec);
  }
  {
    beast::error_code ec;  // (a socket that onto() could not move is closed: the accept fails)
    beast::get_lowest_layer(ws_).set_option(asio::ip::tcp::no_delay(true), ec);
  }
  // Beast's suggested server timeouts, its idle timeout kept here instead (watch_idle): Beast
  // re-arms its timer at the start of every read, a cancelled wait and a new one per message
  auto timeouts = websocket::stream_base::timeout::suggested(beast::role_type::server);
  idle_half_ = std::chrono::duration_cast<std::chrono::steady_clock::duration>(
      timeouts.keep_alive_pings ? timeouts.idle_timeout / 2 : timeouts.idle_timeout);
  idle_pings_ = timeouts.keep_alive_pings;
  timeouts.idle_timeout = websocket::stream_base::none();
  ws_.set_option(timeouts);
  ws_.set_option(websocket::stream_base::decorator(
      [](websocket::response_type& res) { res.set(beast::http::field::server, "rovlab"); }));
  // messages up to twice the limit are read, so the session can answer message_too_large
  // before closing with 1009; past that Beast closes with 1009 by itself
  ws_.read_message_max(2 * state_.config.live.limits.max_message + 64);
  ws_.async_accept(req, beast::bind_front_handler(&websocket_session::on_accept, shared_from_this()));
}

void websocket_session::on_accept(beast::error_code ec) {
  if (ec) return;  // the destructor releases the session's connection slot
  accepted_ = true;
  last_read_ = std::chrono::steady_clock::now();
  session_->attach(shared_from_this());
  do_read();
  watch_idle(last_read_ + idle_half_);
}

// Beast's idle timeout with keep-alive pings (timeout::suggested for a server), lazily: a timer
// idle_half_ after the last read started; if a read started since, it waits for idle_half_ after
// that one (and the ping count starts again); else, the first time a ping, the second the
// connection closed, as Beast's timeout did (it closed the socket). While the close handshake is
// under way Beast's own handshake timeout is in charge.
void websocket_session::watch_idle(std::chrono::steady_clock::time_point at) {
  idle_timer_.expires_at(at);
  idle_timer_.async_wait([self = shared_from_this()](beast::error_code ec) {
    if (ec || self->gone_ || self->closing_) return;
    const auto now = std::chrono::steady_clock::now();
    const auto due = self->last_read_ + self->idle_half_;
    if (now < due) {  // read since: a new idle period
      self->idle_pinged_ = false;
      return self->watch_idle(due);
    }
    if (self->idle_pings_ && !self->idle_pinged_) {
      self->idle_pinged_ = true;
      self->ws_.async_ping({}, [](beast::error_code) {});
      return self->watch_idle(now + self->idle_half_);
    }
    self->gone();  // timed out
  });
}

void websocket_session::do_read() {
  ws_.async_read(buffer_, beast::bind_front_handler(&websocket_session::on_read, shared_from_this()));
}

void websocket_session::on_read(beast::error_code ec, std::size_t n) {
  if (ec) return gone();
  last_read_ = std::chrono::steady_clock::now();
  session_->receive(beast::buffers_to_string(buffer_.data()), !ws_.got_text());
  buffer_.consume(n);
  do_read();
}

void websocket_session::gone() {
  if (gone_) return;
  gone_ = true;
  beast::error_code ec;
  write_timer_.cancel();
  idle_timer_.cancel();
  beast::get_lowest_layer(ws_).close(ec);
  if (accepted_) session_->detach(this);
}

// send, close and drop come from the session, on the strand this connection shares with it
// (onto): dispatched, they run at once, in the order the session made them, as the posts did
void websocket_session::send(std::shared_ptr<const std::string> text, bool droppable) {
  asio::dispatch(ws_.get_executor(), [self = shared_from_this(), item = Item{std::move(text), droppable}]() mutable {
    self->on_send(std::move(item));
  });
}

void websocket_session::on_send(Item item) {
  if (closing_ || gone_ || close_pending_) return;
  const std::size_t limit = state_.config.live.limits.send_queue;
  if (queue_.size() >= limit) {
    // the client is behind: drop the oldest frame that is not being written
    auto it = queue_.begin() + (writing_ ? 1 : 0);
    while (it != queue_.end() && !it->droppable) ++it;
    if (it != queue_.end()) {
      queue_.erase(it);
      session_->note_dropped();
    } else if (item.droppable) {
      session_->note_dropped();
      return;
    } else if (queue_.size() >= 4 * limit) {
      // only control messages, and still no progress: a client that does not read
      return gone();
    }
  }
  queue_.push_back(std::move(item));
  if (!writing_) do_write();
}

// The write watchdog is lazy: armed by the first write for that write's start + first, and not
// cancelled when a write completes (a cancel and a re-arm per frame was a timer operation and a
// handler more per message). When it fires it looks at the write in progress now: none, and it
// lapses until the next write arms it; a later write than the one it was armed for, and it waits
// for that write's own start + first. A write stalled past first is therefore checked at exactly
// its start + first, as before, and from then on as before.
void websocket_session::arm_write_timer(std::chrono::steady_clock::time_point at) {
  write_timer_armed_ = true;
  write_timer_.expires_at(at);
  write_timer_.async_wait([self = shared_from_this()](beast::error_code ec) {
    self->write_timer_armed_ = false;
    if (ec || self->gone_ || !self->writing_) return;
    // a write stalled: past --write-timeout the client is gone; past --stall-timeout too, if it
    // has sent nothing meanwhile either (it neither reads nor writes: frozen)
    const auto now = std::chrono::steady_clock::now();
    if (now < self->write_started_ + self->first_write_check()) {
      self->arm_write_timer(self->write_started_ + self->first_write_check());  // a newer write
      return;
    }
    using sec = std::chrono::duration<double>;
    const double writing = sec(now - self->write_started_).count();
    const double silent = sec(now - self->last_read_).count();
    const double stall = self->state_.config.live.limits.stall_timeout;
    const double limit = self->state_.config.write_timeout;
    if (writing >= limit || (writing >= stall && silent >= stall)) return self->gone();
    const double next = std::max(0.01, std::min(limit - writing, stall - std::min(writing, silent)));
    self->arm_write_timer(now + std::chrono::duration_cast<std::chrono::steady_clock::duration>(sec(next)));
  });
}

std::chrono::steady_clock::duration websocket_session::first_write_check() const {
  const double first = std::min(state_.config.write_timeout, state_.config.live.limits.stall_timeout);
  return std::chrono::milliseconds(std::int64_t(first * 1000));
}

void websocket_session::do_write() {
  writing_ = true;
  ws_.text(true);
  write_started_ = std::chrono::steady_clock::now();
  if (!write_timer_armed_) arm_write_timer(write_started_ + first_write_check());
  ws_.async_write(asio::buffer(*queue_.front().text),
                  beast::bind_front_handler(&websocket_session::on_write, shared_from_this()));
}

void websocket_session::on_write(beast::error_code ec, std::size_t) {
  writing_ = false;  // the watchdog stays armed (see arm_write_timer)
  if (ec) return gone();
  queue_.pop_front();
  if (!queue_.empty()) return do_write();
  if (close_pending_) do_close();
}

void websocket_session::close(std::uint16_t code, std::string reason) {
  asio::dispatch(ws_.get_executor(), [self = shared_from_this(), code, reason = std::move(reason)] {
    if (self->closing_ || self->gone_ || self->close_pending_) return;
    self->close_pending_ = websocket::close_reason(static_cast<websocket::close_code>(code), reason);
    if (!self->writing_ && self->queue_.empty()) self->do_close();
  });
}

void websocket_session::drop() {
  asio::dispatch(ws_.get_executor(), [self = shared_from_this()] { self->gone(); });
}

void websocket_session::do_close() {
  closing_ = true;
  ws_.async_close(*close_pending_, [self = shared_from_this()](beast::error_code) {
    // the read loop ends with `closed` once the peer answers; if it errs, close the socket
  });
}

void websocket_session::close_for_shutdown(bool force) {
  asio::post(ws_.get_executor(), [self = shared_from_this(), force] {
    if (self->gone_) return;
    if (force || !self->accepted_) return self->gone();
    if (self->closing_ || self->close_pending_) return;  // already closing
    // keep only the message being written (its buffer is in use)
    self->queue_.erase(self->queue_.begin() + (self->writing_ ? 1 : 0), self->queue_.end());
    self->close_pending_.reset();
    self->close(live::kCloseRestart, "service restart");
  });
}

}  // namespace rovlab::net

// The TCP socket under a live session's WebSocket (issue 17): a tcp::socket whose reads tell
// Asio's reactor when they have drained the socket, so that the next read does not try a
// recvmsg that is bound to say EAGAIN.
//
// Asio's epoll reactor starts a read with a speculative recvmsg unless the descriptor's
// "try speculative" flag is off; a read that returns done_and_exhausted turns it off, and every
// readiness event from epoll turns it on again (epoll_reactor.ipp). Asio 1.18 (Boost 1.74,
// Debian 12) reports a stream read exhausted only at 0 bytes, the end of the stream. A live
// connection's messages are small and each arrives whole, so every message cost two recvmsg:
// the one that read it and the next read's speculative one, which said EAGAIN. At 1,000
// sessions that was half of the server's recvmsg calls.
//
// Here a read that comes back shorter than its buffer is reported exhausted: the socket had no
// more when it was read. The next read is then queued for the next readiness event without a
// syscall. Nothing can be missed: data that arrives after that read raises an edge of the
// edge-triggered epoll set, and its event turns the flag on again (before the next read is
// started, which then reads at once, or after, which then finds the read queued), under the
// descriptor's lock. Only the outcome the reactor is told changes; the read itself is Asio's.
//
// It is done by a partial specialization of Asio's recv operation for the buffer type
// DrainMark<B>, which this socket's async_read_some wraps around the caller's buffers. That is
// Asio's internal interface, so it is used only with the Asio version it was written against
// (1.18, checked below); any other version reads as a plain tcp::socket.
#pragma once

#include <boost/asio/buffer.hpp>
#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/version.hpp>
#include <boost/beast/websocket/teardown.hpp>
#include <utility>

namespace rovlab::net {

// the buffers of one read, marked so that the reactor is told when the read drained the socket
template <class Buffers>
struct DrainMark {
  Buffers buffers;
  auto begin() const { return boost::asio::buffer_sequence_begin(buffers); }
  auto end() const { return boost::asio::buffer_sequence_end(buffers); }
};

#if BOOST_ASIO_VERSION == 101800
inline constexpr bool kReadsMarkDrained = true;
#else
inline constexpr bool kReadsMarkDrained = false;
#endif

// on its io_context's own executor type, not tcp::socket's type-erased any_io_executor: Beast's
// operations over it then copy a pointer where they would copy, prefer and destroy a wrapped
// executor for each read and write
class DrainMarkSocket
    : public boost::asio::basic_stream_socket<boost::asio::ip::tcp, boost::asio::io_context::executor_type> {
 public:
  using base = boost::asio::basic_stream_socket<boost::asio::ip::tcp, boost::asio::io_context::executor_type>;
  explicit DrainMarkSocket(base&& s) : base(std::move(s)) {}

  // the lowest layer, for beast::get_lowest_layer
  base& next_layer() { return *this; }

  template <class MutableBuffers, class Handler>
  void async_read_some(const MutableBuffers& buffers, Handler&& handler) {
    if constexpr (kReadsMarkDrained)
      base::async_read_some(DrainMark<MutableBuffers>{buffers}, std::forward<Handler>(handler));
    else
      base::async_read_some(buffers, std::forward<Handler>(handler));
  }
};

// Beast's teardown of a WebSocket over it is the TCP socket's
inline void teardown(boost::beast::role_type role, DrainMarkSocket& s, boost::system::error_code& ec) {
  boost::beast::websocket::teardown(role, static_cast<DrainMarkSocket::base&>(s), ec);
}
template <class Handler>
void async_teardown(boost::beast::role_type role, DrainMarkSocket& s, Handler&& handler) {
  boost::beast::websocket::async_teardown(role, static_cast<DrainMarkSocket::base&>(s),
                                          std::forward<Handler>(handler));
}

}  // namespace rovlab::net

#if BOOST_ASIO_VERSION == 101800
#include <boost/asio/detail/reactive_socket_recv_op.hpp>

namespace boost::asio::detail {

// Asio 1.18's reactive_socket_recv_op_base (detail/reactive_socket_recv_op.hpp) for marked
// buffers: the same read, reported done_and_exhausted also when it read less than it could take
template <typename Buffers>
class reactive_socket_recv_op_base<rovlab::net::DrainMark<Buffers>> : public reactor_op {
 public:
  reactive_socket_recv_op_base(const boost::system::error_code& success_ec, socket_type socket,
                               socket_ops::state_type state, const rovlab::net::DrainMark<Buffers>& buffers,
                               socket_base::message_flags flags, func_type complete_func)
      : reactor_op(success_ec, &reactive_socket_recv_op_base::do_perform, complete_func),
        socket_(socket),
        state_(state),
        buffers_(buffers.buffers),
        flags_(flags) {}

  static status do_perform(reactor_op* base) {
    auto* o = static_cast<reactive_socket_recv_op_base*>(base);
    using bufs_type = buffer_sequence_adapter<boost::asio::mutable_buffer, Buffers>;
    const bool stream = (o->state_ & socket_ops::stream_oriented) != 0;
    std::size_t room = 0;
    status result;
    if (bufs_type::is_single_buffer) {
      const boost::asio::mutable_buffer b = bufs_type::first(o->buffers_);
      room = b.size();
      result = socket_ops::non_blocking_recv1(o->socket_, b.data(), b.size(), o->flags_, stream, o->ec_,
                                              o->bytes_transferred_)
                   ? done
                   : not_done;
    } else {
      bufs_type bufs(o->buffers_);
      room = bufs.total_size();
      result = socket_ops::non_blocking_recv(o->socket_, bufs.buffers(), bufs.count(), o->flags_, stream, o->ec_,
                                             o->bytes_transferred_)
                   ? done
                   : not_done;
    }
    // the change: a short read drained the socket, as the end of the stream does
    if (result == done && stream && (o->bytes_transferred_ == 0 || (!o->ec_ && o->bytes_transferred_ < room)))
      result = done_and_exhausted;
    return result;
  }

 private:
  socket_type socket_;
  socket_ops::state_type state_;
  Buffers buffers_;
  socket_base::message_flags flags_;
};

}  // namespace boost::asio::detail
#endif

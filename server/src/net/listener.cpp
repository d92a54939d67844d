#include "listener.hpp"

#include <boost/asio/strand.hpp>
#include <boost/beast/core/bind_handler.hpp>
#include <iostream>

#include "http_session.hpp"

namespace rovlab::net {

namespace asio = boost::asio;
using tcp = asio::ip::tcp;

listener::listener(asio::io_context& ioc, tcp::endpoint endpoint, ServerState& state)
    : ioc_(ioc), acceptor_(asio::make_strand(ioc)), state_(state) {
  // each step throws system_error with its own message: the caller prints it
  acceptor_.open(endpoint.protocol());
  acceptor_.set_option(asio::socket_base::reuse_address(true));
  acceptor_.bind(endpoint);
  acceptor_.listen(asio::socket_base::max_listen_connections);
  port_ = acceptor_.local_endpoint().port();
}

void listener::run() {
  asio::dispatch(acceptor_.get_executor(),
                 boost::beast::bind_front_handler(&listener::do_accept, shared_from_this()));
}

void listener::stop() {
  asio::post(acceptor_.get_executor(), [self = shared_from_this()] {
    boost::system::error_code ec;
    self->acceptor_.close(ec);  // the pending accept completes with operation_aborted
  });
}

void listener::do_accept() {
  // the new connection gets its own strand
  acceptor_.async_accept(asio::make_strand(ioc_),
                         boost::beast::bind_front_handler(&listener::on_accept, shared_from_this()));
}

void listener::on_accept(boost::system::error_code ec, tcp::socket socket) {
  if (ec == asio::error::operation_aborted || !acceptor_.is_open()) return;
  if (ec) {
    std::cerr << "rovlab: accept: " << ec.message() << std::endl;
  } else if (!state_.shutting_down.load()) {
    auto s = std::make_shared<http_session>(std::move(socket), state_);
    state_.connections.add(s);
    s->run();
  }
  do_accept();
}

}  // namespace rovlab::net

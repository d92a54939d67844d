#include "http_session.hpp"

#include <algorithm>

#include <boost/asio/dispatch.hpp>
#include <boost/asio/post.hpp>
#include <boost/beast/websocket/rfc6455.hpp>
#include <chrono>
#include <nlohmann/json.hpp>

#include "rovlab/net/errors.hpp"
#include "websocket_session.hpp"

namespace rovlab::net {

namespace beast = boost::beast;
namespace http = beast::http;
namespace asio = boost::asio;

namespace {

std::string_view sv(boost::beast::string_view s) { return {s.data(), s.size()}; }

std::chrono::milliseconds ms(double seconds) {
  return std::chrono::milliseconds(std::int64_t(seconds * 1000.0));
}

// Origin allowed: none sent (not a browser), the same host, or one of --allowed-origin
bool origin_allowed(const ServerConfig& cfg, std::string_view origin, std::string_view host) {
  if (origin.empty()) return true;
  if (origin == "http://" + std::string(host) || origin == "https://" + std::string(host)) return true;
  for (const auto& o : cfg.allowed_origins)
    if (o == "*" || o == origin) return true;
  return false;
}

// Text that reaches a JSON answer (a decoded path or query, an Origin) must be valid UTF-8: the
// serialisation of an error document that echoes it would throw otherwise, out of the handler
bool json_safe(std::string_view s) {
  if (std::all_of(s.begin(), s.end(), [](char c) { return static_cast<unsigned char>(c) < 0x80; })) return true;
  try {
    (void)nlohmann::json(std::string(s)).dump();
    return true;
  } catch (const nlohmann::json::type_error&) {
    return false;
  }
}

// the request target once %-decoded is valid UTF-8 (a malformed escape is the router's to answer)
bool target_json_safe(std::string_view target) {
  Target t;
  try {
    t = parse_target(target);
  } catch (const HttpError&) {
    return true;
  }
  if (!json_safe(t.path)) return false;
  for (const auto& [k, v] : t.query)
    if (!json_safe(k) || !json_safe(v)) return false;
  return true;
}

}  // namespace

http_session::http_session(asio::ip::tcp::socket&& socket, ServerState& state, std::shared_ptr<ConnectionSlot> slot)
    : stream_(std::move(socket)), state_(state), slot_(std::move(slot)) {}

void http_session::run() {
  asio::dispatch(stream_.get_executor(),
                 beast::bind_front_handler(&http_session::do_read, shared_from_this()));
}

void http_session::close_for_shutdown(bool) {
  asio::post(stream_.get_executor(), [self = shared_from_this()] { self->do_close(); });
}

bool http_session::close_if_idle() {
  // claimed here or by on_first_bytes, whichever comes first
  if (idle_since_.exchange(0) == 0) return false;
  asio::post(stream_.get_executor(), [self = shared_from_this()] { self->do_close(); });
  return true;
}

void http_session::do_read() {
  if (state_.shutting_down.load()) return do_close();
  if (buffer_.size() > 0) return read_request();  // the next request has begun (pipelined)
  // nothing of the next request yet: the connection is idle until its first bytes arrive
  idle_since_.store(steady_ns());
  stream_.expires_after(ms(requests_ == 0 ? state_.config.first_byte_timeout : state_.config.http_timeout));
  stream_.async_read_some(buffer_.prepare(4096),
                          beast::bind_front_handler(&http_session::on_first_bytes, shared_from_this()));
}

void http_session::on_first_bytes(beast::error_code ec, std::size_t n) {
  // 0: close_if_idle took the connection for a new one, and its close is on the way
  const bool taken = idle_since_.exchange(0) == 0;
  if (ec || taken) return do_close();  // silent past the timeout, closed by the peer, or taken
  buffer_.commit(n);
  read_request();
}

void http_session::read_request() {
  ++requests_;
  parser_.emplace();
  parser_->body_limit(state_.config.max_body);
  parser_->header_limit(16 * 1024);
  stream_.expires_after(ms(state_.config.http_timeout));
  http::async_read(stream_, buffer_, *parser_,
                   beast::bind_front_handler(&http_session::on_read, shared_from_this()));
}

void http_session::on_read(beast::error_code ec, std::size_t) {
  if (ec == http::error::end_of_stream) return do_close();
  if (ec == http::error::body_limit) {
    version_ = 11;
    return write(error_response(413, "payload_too_large",
                                "the body is larger than " + std::to_string(state_.config.max_body) +
                                    " bytes"),
                 false);
  }
  if (ec == beast::error::timeout || ec == asio::error::operation_aborted) return do_close();
  if (ec) {
    // a malformed request (bad method, target, header): answer once, then close
    if (ec.category() == http::make_error_code(http::error::bad_target).category())
      return write(error_response(400, "invalid_parameter", "malformed HTTP request: " + ec.message()),
                   false);
    return do_close();
  }
  request req = parser_->release();
  version_ = req.version();
  head_ = req.method() == http::verb::head;
  if (!target_json_safe(sv(req.target())))
    return write(error_response(400, "invalid_parameter", "the request target is not valid UTF-8 once %-decoded"),
                 false);
  if (beast::websocket::is_upgrade(req)) return upgrade(std::move(req));

  HttpRequest r;
  r.method = std::string(req.method_string());
  r.target = std::string(req.target());
  r.body = std::move(req.body());
  r.authorization = std::string(req[http::field::authorization]);
  r.if_none_match = std::string(req[http::field::if_none_match]);
  r.accept_encoding = std::string(req[http::field::accept_encoding]);
  const bool keep_alive = req.keep_alive();
  // the router may answer later, from another thread: back onto this connection's strand
  state_.router.handle(std::move(r), [self = shared_from_this(), keep_alive](HttpResponse resp) {
    asio::post(self->stream_.get_executor(), [self, keep_alive, resp = std::move(resp)]() mutable {
      self->write(std::move(resp), keep_alive);
    });
  });
}

void http_session::upgrade(request&& req) {
  auto refuse = [&](int status, const char* code, const std::string& message) {
    write(error_response(status, code, message), false);
  };
  Target t;
  try {
    t = parse_target(sv(req.target()));
  } catch (const HttpError& e) {
    return refuse(400, "invalid_parameter", e.what());
  }
  constexpr std::string_view kPrefix = "/ws/sessions/";
  if (!t.path.starts_with(kPrefix) || t.path.size() == kPrefix.size() ||
      t.path.find('/', kPrefix.size()) != std::string::npos)
    return refuse(404, "not_found", "WebSocket URLs are /ws/sessions/{id}?token=...");
  if (state_.shutting_down.load()) return refuse(503, "shutting_down", "the server is shutting down");
  if (!origin_allowed(state_.config, sv(req[http::field::origin]), sv(req[http::field::host])))
    return refuse(403, "forbidden", json_safe(sv(req[http::field::origin]))
                                        ? "Origin " + std::string(req[http::field::origin]) +
                                              " is not allowed (see --allowed-origin)"
                                        : std::string("the Origin is not allowed (see --allowed-origin)"));
  const std::string id = t.path.substr(kPrefix.size());
  auto session = state_.registry.find(id);
  if (!session) return refuse(404, "not_found", "no live session '" + id + "'");
  std::string token;
  for (const auto& [k, v] : t.query)
    if (k == "token") token = v;
  if (token.empty()) return refuse(401, "unauthorized", "the token query parameter is required");
  if (!live::token_equal(token, session->token()))
    return refuse(401, "unauthorized", "the token does not match this session");
  if (!session->reserve_peer())
    return refuse(409, "conflict", "the session already has a connection, or has ended");
  stream_.expires_never();  // the websocket has its own timeouts
  auto ws = std::make_shared<websocket_session>(stream_.release_socket(), state_, std::move(session));
  ws->hold(std::move(slot_));
  state_.connections.add(ws);
  ws->run(std::move(req));
}

void http_session::write(HttpResponse r, bool keep_alive) {
  res_ = std::make_shared<http::response<http::string_body>>(http::status(r.status), version_);
  res_->set(http::field::server, "rovlab");
  res_->set(http::field::content_type, r.content_type);
  res_->set(http::field::cache_control, "no-store");
  // the browser takes the Content-Type as given (no sniffing a JSON error or a run's CSV as HTML)
  res_->set("X-Content-Type-Options", "nosniff");
  for (const auto& [k, v] : r.headers) res_->set(k, v);
  res_->keep_alive(keep_alive && !state_.shutting_down.load());
  res_->body() = std::move(r.body);
  res_->prepare_payload();
  if (head_) {  // Content-Length stays that of the GET, the body goes
    const auto size = res_->body().size();
    res_->body().clear();
    res_->content_length(size);
  }
  stream_.expires_after(ms(state_.config.http_timeout));
  const bool close = !res_->keep_alive();
  http::async_write(stream_, *res_,
                    beast::bind_front_handler(&http_session::on_write, shared_from_this(), close));
}

void http_session::on_write(bool close, beast::error_code ec, std::size_t) {
  res_.reset();
  if (ec) return do_close();
  if (close) return do_close();
  do_read();
}

void http_session::do_close() {
  beast::error_code ec;
  stream_.socket().shutdown(asio::ip::tcp::socket::shutdown_send, ec);
  stream_.socket().close(ec);
}

}  // namespace rovlab::net

#include "test_client.hpp"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <boost/asio/connect.hpp>
#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>
#include <algorithm>
#include <fstream>
#include <random>
#include <sstream>
#include <stdexcept>
#include <thread>

#include "test_pg.hpp"

namespace rovlab::test {

namespace fs = std::filesystem;
namespace asio = boost::asio;
namespace beast = boost::beast;
namespace http_ = beast::http;
namespace websocket = beast::websocket;
using tcp = asio::ip::tcp;

double now_ms() {
  using namespace std::chrono;
  return double(duration_cast<microseconds>(system_clock::now().time_since_epoch()).count()) / 1000.0;
}

// ---- TempDir -----------------------------------------------------------------------------------

TempDir::TempDir() {
  std::random_device rd;
  for (int i = 0; i < 100; ++i) {
    fs::path p = fs::temp_directory_path() / ("rovlab-test-" + std::to_string(rd()));
    if (fs::create_directory(p)) {
      path_ = p;
      return;
    }
  }
  throw std::runtime_error("cannot create a temporary folder");
}

namespace {
// postgres mode: the database a data folder's servers share, made at the first start in it (its
// URI kept in the folder, so a restarted server finds the same data)
constexpr const char* kPostgresFile = "postgres_uri";

std::string postgres_database_of(const fs::path& data_dir) {
  fs::create_directories(data_dir);
  const fs::path f = data_dir / kPostgresFile;
  std::ifstream in(f);
  std::string uri;
  if (in && std::getline(in, uri) && !uri.empty()) return uri;
  if (postgres_base().empty()) throw std::runtime_error("ROVLAB_TEST_BACKEND=postgres but ROVLAB_TEST_POSTGRES is not set");
  uri = create_postgres_database(random_database_name("rovlab_s"));
  std::ofstream(f) << uri << "\n";
  return uri;
}
}  // namespace

std::string database_target(const fs::path& data_dir) {
  return postgres_mode() ? postgres_database_of(data_dir) : "sqlite:" + (data_dir / "rovlab.db").string();
}

TempDir::~TempDir() {
  {
    std::ifstream in(path_ / kPostgresFile);
    std::string uri;
    if (in && std::getline(in, uri) && !uri.empty()) drop_postgres_database(uri.substr(uri.rfind('/') + 1));
  }
  std::error_code ec;
  fs::remove_all(path_, ec);
}

// ---- ServerProcess -----------------------------------------------------------------------------

// ---- ChildProcess ------------------------------------------------------------------------------

ChildProcess::ChildProcess(std::vector<std::string> argv_s, const fs::path& log, const std::string& marker)
    : log_(log) {
  int out[2];
  if (pipe(out) != 0) throw std::runtime_error("pipe failed");
  pid_ = fork();
  if (pid_ < 0) throw std::runtime_error("fork failed");
  if (pid_ == 0) {
    dup2(out[1], 1);
    const int err = open(log_.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (err >= 0) dup2(err, 2);
    close(out[0]);
    close(out[1]);
    std::vector<char*> argv;
    for (auto& a : argv_s) argv.push_back(a.data());
    argv.push_back(nullptr);
    execv(argv_s[0].c_str(), argv.data());
    _exit(127);
  }
  close(out[1]);
  // read stdout until the marker's line, at most 30 s
  std::string buf;
  const auto deadline = std::chrono::steady_clock::now() + 30s;
  bool found = false;
  while (true) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now());
    if (left.count() <= 0) break;
    pollfd p{out[0], POLLIN, 0};
    if (::poll(&p, 1, int(left.count())) <= 0) break;
    char tmp[512];
    const ssize_t n = read(out[0], tmp, sizeof tmp);
    if (n <= 0) break;
    buf.append(tmp, std::size_t(n));
    const auto at = buf.find(marker);
    const auto eol = at == std::string::npos ? std::string::npos : buf.find('\n', at);
    if (eol != std::string::npos) {
      line_ = buf.substr(at + marker.size(), eol - at - marker.size());
      found = true;
      break;
    }
  }
  close(out[0]);
  if (!found) {
    kill();
    throw std::runtime_error(argv_s[0] + " " + (argv_s.size() > 1 ? argv_s[1] : "") + " did not print '" + marker +
                             "'; stderr:\n" + log_text());
  }
}

ChildProcess::~ChildProcess() {
  if (pid_ > 0) stop();
}

int ChildProcess::stop(std::chrono::milliseconds timeout) {
  if (pid_ <= 0) return -1;
  ::kill(pid_, SIGTERM);
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  int status = 0;
  while (std::chrono::steady_clock::now() < deadline) {
    const pid_t r = waitpid(pid_, &status, WNOHANG);
    if (r == pid_) {
      pid_ = -1;
      return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    }
    std::this_thread::sleep_for(20ms);
  }
  kill();
  return -1;
}

void ChildProcess::kill() {
  if (pid_ <= 0) return;
  ::kill(pid_, SIGKILL);
  int status = 0;
  waitpid(pid_, &status, 0);
  pid_ = -1;
}

std::string ChildProcess::log_text() const {
  std::ifstream in(log_);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// ---- ServerProcess -----------------------------------------------------------------------------

namespace {
std::string stamp() { return std::to_string(std::chrono::steady_clock::now().time_since_epoch().count()); }
std::string exe_or_build(std::string exe) {
  return exe.empty() ? std::string(ROVLAB_BINARY_DIR) + "/server/rovlab" : exe;
}

// whether the arguments set that flag (as --flag VALUE or --flag=VALUE)
bool names_flag(const std::vector<std::string>& args, const std::string& flag) {
  return std::any_of(args.begin(), args.end(), [&](const std::string& a) { return a.starts_with(flag); });
}

std::vector<std::string> serve_argv(const fs::path& data_dir, const std::vector<std::string>& args, const std::string& exe) {
  std::vector<std::string> argv_s = {exe_or_build(exe), "serve", "--host", "127.0.0.1", "--port", "0",
                                     "--data-dir", data_dir.string()};
  argv_s.insert(argv_s.end(), args.begin(), args.end());
  if (postgres_mode() && !names_flag(args, "--database")) {
    argv_s.push_back("--database");
    argv_s.push_back(postgres_database_of(data_dir));
    // a named server: its restart takes over the runs its crash left running at once, as a
    // lone SQLite server's does (without a name they wait for its heartbeat to go stale)
    if (!names_flag(args, "--instance")) {
      argv_s.push_back("--instance");
      argv_s.push_back("t");
    }
  }
  return argv_s;
}
}  // namespace

ServerProcess::ServerProcess(const fs::path& data_dir, std::vector<std::string> args, std::string exe)
    : child_(serve_argv(data_dir, args, exe), data_dir / ("server-" + stamp() + ".log"), "rovlab: listening on ") {
  url_ = child_.line();
  port_ = static_cast<unsigned short>(std::stoi(url_.substr(url_.rfind(':') + 1)));
}

int ServerProcess::stop(std::chrono::milliseconds timeout) { return child_.stop(timeout); }
void ServerProcess::kill() { child_.kill(); }

// ---- WorkerProcess -----------------------------------------------------------------------------

WorkerProcess::WorkerProcess(const fs::path& data_dir, std::vector<std::string> args, std::string exe)
    : child_(
          [&] {
            std::vector<std::string> argv_s = {exe_or_build(exe), "worker"};
            if (!names_flag(args, "--database"))
              argv_s.insert(argv_s.end(), {"--database", database_target(data_dir)});
            argv_s.insert(argv_s.end(), args.begin(), args.end());
            return argv_s;
          }(),
          data_dir / ("worker-" + stamp() + ".log"), "rovlab worker: running ") {}

std::string ServerProcess::log() const { return child_.log_text(); }

// ---- HTTP --------------------------------------------------------------------------------------

HttpResult http(unsigned short port, const std::string& method, const std::string& target,
                const std::string& body, const std::vector<std::pair<std::string, std::string>>& headers,
                std::chrono::milliseconds timeout) {
  asio::io_context ioc;
  beast::tcp_stream stream(ioc);
  stream.expires_after(timeout);
  HttpResult result;
  http_::request<http_::string_body> req(http_::string_to_verb(method), target, 11);
  if (req.method() == http_::verb::unknown) req.method_string(method);
  req.set(http_::field::host, "127.0.0.1:" + std::to_string(port));
  for (const auto& [k, v] : headers) req.set(k, v);
  if (!body.empty() || method == "POST") {
    req.body() = body;
    if (!req.count(http_::field::content_type)) req.set(http_::field::content_type, "application/json");
  }
  req.prepare_payload();
  beast::flat_buffer buffer;
  http_::response_parser<http_::string_body> parser;
  parser.body_limit(512u << 20);
  beast::error_code failed;
  stream.async_connect(tcp::endpoint(asio::ip::make_address("127.0.0.1"), port), [&](beast::error_code ec) {
    if (ec) return void(failed = ec);
    http_::async_write(stream, req, [&](beast::error_code ec2, std::size_t) {
      if (ec2) return void(failed = ec2);
      http_::async_read(stream, buffer, parser, [&](beast::error_code ec3, std::size_t) {
        if (ec3) failed = ec3;
      });
    });
  });
  ioc.run();
  if (failed) throw std::runtime_error(method + " " + target + ": " + failed.message());
  auto res = parser.release();
  result.status = int(res.result_int());
  result.body = std::move(res.body());
  result.content_type = std::string(res[http_::field::content_type]);
  result.allow = std::string(res[http_::field::allow]);
  result.disposition = std::string(res[http_::field::content_disposition]);
  return result;
}

// ---- WebSocket ---------------------------------------------------------------------------------

struct WsClient::Impl {
  asio::io_context ioc;
  websocket::stream<beast::tcp_stream> ws{ioc};
  beast::flat_buffer buffer;
  websocket::response_type response;
  int upgrade_status = 0;
  std::string refusal;
  bool reading = false, closed = false, open = false;
  std::deque<json> inbox;
  std::vector<json> skipped;

  // runs handlers until done() or timeout
  template <class Pred>
  bool pump(std::chrono::milliseconds timeout, Pred done) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    while (!done()) {
      const auto now = std::chrono::steady_clock::now();
      if (now >= deadline) return false;
      if (ioc.stopped()) ioc.restart();
      if (ioc.run_one_for(deadline - now) == 0 && ioc.stopped() && !done()) {
        // no pending work at all: nothing can make done() true
        return done();
      }
    }
    return true;
  }
  void arm_read() {
    if (reading || closed || !open) return;
    reading = true;
    ws.async_read(buffer, [this](beast::error_code ec, std::size_t) {
      reading = false;
      if (ec) {
        closed = true;
        return;
      }
      const std::string text = beast::buffers_to_string(buffer.data());
      buffer.consume(buffer.size());
      json j = json::parse(text, nullptr, false);
      inbox.push_back(j.is_discarded() ? json({{"type", "<not json>"}, {"text", text}}) : j);
      arm_read();
    });
  }
  void write(const std::string& data, bool text, std::chrono::milliseconds timeout) {
    if (!open || closed) throw std::runtime_error("websocket is not open");
    ws.text(text);
    bool done = false;
    beast::error_code err;
    ws.async_write(asio::buffer(data), [&](beast::error_code ec, std::size_t) {
      done = true;
      err = ec;
    });
    if (!pump(timeout, [&] { return done; })) {
      beast::get_lowest_layer(ws).socket().close();
      pump(2s, [&] { return done; });
      throw std::runtime_error("websocket write timed out");
    }
    if (err) closed = true;
  }
};

WsClient::WsClient(unsigned short port, const std::string& target) : WsClient(port, target, Options{}) {}

WsClient::WsClient(unsigned short port, const std::string& target, const Options& opt)
    : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  auto& sock = beast::get_lowest_layer(m.ws).socket();
  sock.open(tcp::v4());
  if (opt.receive_buffer > 0) sock.set_option(asio::socket_base::receive_buffer_size(opt.receive_buffer));
  sock.connect(tcp::endpoint(asio::ip::make_address("127.0.0.1"), port));
  if (opt.no_delay) sock.set_option(tcp::no_delay(true));
  m.ws.set_option(websocket::stream_base::decorator([origin = opt.origin](websocket::request_type& req) {
    if (!origin.empty()) req.set(beast::http::field::origin, origin);
  }));
  m.ws.read_message_max(64 << 20);
  bool done = false;
  beast::error_code err;
  beast::get_lowest_layer(m.ws).expires_after(10s);
  m.ws.async_handshake(m.response, "127.0.0.1:" + std::to_string(port), target, [&](beast::error_code ec) {
    done = true;
    err = ec;
  });
  m.pump(15s, [&] { return done; });
  beast::get_lowest_layer(m.ws).expires_never();
  m.upgrade_status = int(m.response.result_int());
  if (!err && done) {
    m.open = true;
  } else {
    m.refusal = m.response.body();
    m.closed = true;
  }
}

WsClient::~WsClient() {
  if (impl_ && impl_->open && !impl_->closed) drop();
}

int WsClient::upgrade_status() const { return impl_->upgrade_status; }
const std::string& WsClient::refusal_body() const { return impl_->refusal; }
bool WsClient::is_open() const { return impl_->open && !impl_->closed; }
const std::vector<json>& WsClient::skipped() const { return impl_->skipped; }

void WsClient::send_text(const std::string& text, std::chrono::milliseconds timeout) {
  impl_->write(text, true, timeout);
}
void WsClient::send_binary(const std::string& data, std::chrono::milliseconds timeout) {
  impl_->write(data, false, timeout);
}

std::optional<json> WsClient::next(std::chrono::milliseconds timeout) {
  Impl& m = *impl_;
  m.arm_read();
  m.pump(timeout, [&] { return !m.inbox.empty() || m.closed; });
  if (m.inbox.empty()) return std::nullopt;
  json j = std::move(m.inbox.front());
  m.inbox.pop_front();
  return j;
}

std::optional<json> WsClient::next_of_type(const std::string& type, std::chrono::milliseconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  for (;;) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now());
    if (left.count() <= 0) return std::nullopt;
    auto j = next(left);
    if (!j) return std::nullopt;
    if (j->value("type", "") == type) return j;
    impl_->skipped.push_back(std::move(*j));
  }
}

std::vector<json> WsClient::poll() {
  Impl& m = *impl_;
  m.arm_read();
  if (m.ioc.stopped()) m.ioc.restart();
  m.ioc.poll();
  std::vector<json> out(std::make_move_iterator(m.inbox.begin()), std::make_move_iterator(m.inbox.end()));
  m.inbox.clear();
  return out;
}

int WsClient::wait_closed(std::chrono::milliseconds timeout) {
  Impl& m = *impl_;
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (!m.closed) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now());
    if (left.count() <= 0) return 0;
    if (auto j = next(left)) m.skipped.push_back(std::move(*j));
  }
  return close_code();
}

int WsClient::close_code() const { return impl_->closed ? int(impl_->ws.reason().code) : 0; }

void WsClient::close() {
  Impl& m = *impl_;
  if (!m.open || m.closed) return;
  bool done = false;
  m.ws.async_close(websocket::close_code::normal, [&](beast::error_code) { done = true; });
  m.pump(5s, [&] { return done; });
  m.closed = true;
}

void WsClient::drop() {
  beast::error_code ec;
  beast::get_lowest_layer(impl_->ws).socket().close(ec);
  impl_->closed = true;
}

// ---- helpers -----------------------------------------------------------------------------------

json short_scenario(unsigned short port, const std::string& name, double duration) {
  const HttpResult r = http(port, "GET", "/api/scenarios/" + name);
  if (r.status != 200) throw std::runtime_error("GET /api/scenarios/" + name + ": " + std::to_string(r.status));
  json doc = r.body_json();
  doc["duration"] = duration;
  return doc;
}

json create_session(unsigned short port, const json& scenario) {
  const HttpResult r = http(port, "POST", "/api/sessions", json({{"scenario", scenario}}).dump());
  if (r.status != 201) throw std::runtime_error("POST /api/sessions: " + std::to_string(r.status) + " " + r.body);
  return r.body_json();
}

}  // namespace rovlab::test

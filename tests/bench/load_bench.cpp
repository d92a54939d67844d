// Load benchmark of live sessions: starts `rovlab serve` on 127.0.0.1 (port 0, a temporary data
// folder), opens N sessions over loopback, streams joystick input at 30 Hz on each and reads every
// frame, then reports frame lateness against the schedule (p50/p99/max), lost inputs and CPU.
//
//   load_bench [--sessions N] [--seconds S] [--warmup S] [--io-threads N] [--server PATH]
//              [--workers N] [--worker-sched idle|nice] [--busy-jobs M]
//              [--io-priority N] [--client-priority N] [--client raw|beast]
//
// --io-priority N runs the server's I/O threads SCHED_RR at N (rovlab serve --io-priority);
// --client-priority N runs this client SCHED_RR at N, so that on a machine shared with other
// work the client's own wake-ups do not dominate what it measures (both need CAP_SYS_NICE).
//
// --client raw (the default) drives every session from one thread on raw sockets and one epoll set
// (raw_ws.hpp: RFC 6455 framing by hand), so that the client costs a fraction of the server it
// measures on the same two cores; --client beast drives them with Beast's asynchronous client
// (ws_session.hpp), as the bench did before. Both send and measure the same things.
//
// With --workers N (issue 5) the server also runs N job workers, kept busy for the whole
// measurement by M slow identifications (both domains, nonlinear plant, delays estimated) of a
// 300 s model-operator run that a batch stored first: the lateness is then that of live sessions
// beside workers using every core. The machine's wake-up floor is measured the same way (a 3 ms
// sleep loop) idle before the run and again with the workers busy, so the ratio means something.
//
// Lateness of frame k of a session = when it was sent (t_server) or received minus when it was
// due: t_start + t_sim + video_delay (t_start from the session's status message, moved by a
// re-sync). Lost inputs = inputs sent minus inputs stored in the run (GET /api/runs/{id}/inputs).
// Loopback only; bounded in count and time; ends by itself.
#include <fcntl.h>
#include <poll.h>
#include <sched.h>
#include <signal.h>
#include <sys/epoll.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/websocket.hpp>
#include <charconv>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <deque>
#include <fstream>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <thread>
#include <string>
#include <vector>

#include "../server/test_client.hpp"
#include "../server/ws_session.hpp"
#include "raw_ws.hpp"

namespace {

namespace asio = boost::asio;
using rovlab::test::now_ms;
using json = nlohmann::json;
using Clock = std::chrono::steady_clock;
using namespace std::chrono_literals;

// ---- the server process ------------------------------------------------------------------------

// the runs need the admin key (PROTOCOL.md, "Authorisation"); every request carries it
const std::string kAdminKey = "load-bench-admin-key-0123456789";


// user+system CPU seconds of a process
double process_cpu(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/stat");
  std::string stat((std::istreambuf_iterator<char>(in)), {});
  const auto rp = stat.rfind(')');
  std::istringstream ss(stat.substr(rp + 2));
  std::string field;
  long utime = 0, stime = 0;
  for (int i = 3; i <= 15 && ss >> field; ++i) {
    if (i == 14) utime = std::stol(field);
    if (i == 15) stime = std::stol(field);
  }
  return double(utime + stime) / double(sysconf(_SC_CLK_TCK));
}

double self_cpu() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return double(u.ru_utime.tv_sec + u.ru_stime.tv_sec) + 1e-6 * double(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

// resident memory of a process [MiB]
double process_rss_mib(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/status");
  std::string line;
  while (std::getline(in, line))
    if (line.rfind("VmRSS:", 0) == 0) return std::stod(line.substr(6)) / 1024.0;  // the kB figure
  return NAN;
}

// what the measured window [warm, until) cost: CPU of the server and of this client [s], and the
// server's resident memory at its start and at its end [MiB]
struct Window {
  double server_cpu = 0, client_cpu = 0;
  double server_rss0 = NAN, server_rss1 = NAN;
  void begin(pid_t server) {
    server_cpu = process_cpu(server);
    client_cpu = self_cpu();
    server_rss0 = process_rss_mib(server);
  }
  void end(pid_t server) {
    server_cpu = process_cpu(server) - server_cpu;
    client_cpu = self_cpu() - client_cpu;
    server_rss1 = process_rss_mib(server);
  }
};

// ---- HTTP (setup and checks, synchronous) ------------------------------------------------------

// a request with the admin key; the body's JSON (discarded if it is none) and the status
json api(unsigned short port, const std::string& method, const std::string& target, int& status,
         const std::string& body = {}) {
  const rovlab::test::HttpResult r =
      rovlab::test::http(port, method, target, body, {{"Authorization", "Bearer " + kAdminKey}}, 30s);
  status = r.status;
  return r.body_json();
}

// ---- one session's client ----------------------------------------------------------------------

// a number after "key": in a frame, without building a DOM (the client must stay cheap)
double field(std::string_view msg, std::string_view key) {
  const auto at = msg.find(key);
  if (at == std::string_view::npos) return NAN;
  const char* p = msg.data() + at + key.size();
  double v = NAN;
  std::from_chars(p, msg.data() + msg.size(), v);
  return v;
}

struct Stats {
  std::vector<float> late_send, late_recv;  // [ms], frames after the warm-up
  std::int64_t frames = 0, gaps = 0, resyncs = 0, errors = 0;
};

// what a session's client ends with, whichever client ran it
struct Outcome {
  std::int64_t sent = 0;
  bool ended = false;
  std::string run_id;
};

// one session's view of the server's messages, the same under either client
struct ClientState {
  std::string id;
  Outcome out;
  double t_start = 0, last_k = -1;
};

// a server message: the statistics, the schedule's t_start, the end; for a frame, the k to
// acknowledge (received at *recv_ms); lateness is counted only while `measuring`
std::optional<long long> on_server_message(ClientState& c, std::string_view msg, bool measuring, double T_d,
                                           Stats& st, double& recv_ms) {
  recv_ms = now_ms();
  if (msg.starts_with(R"({"type":"frame")")) {
    const double k = field(msg, "\"k\":"), t_sim = field(msg, "\"t_sim\":"), t_server = field(msg, "\"t_server\":");
    ++st.frames;
    if (c.last_k >= 0 && k != c.last_k + 1) st.gaps += std::int64_t(k - c.last_k - 1);
    c.last_k = k;
    const double due = c.t_start + t_sim * 1000.0 + T_d * 1000.0;
    if (measuring && c.t_start > 0) {
      st.late_send.push_back(float(t_server - due));
      st.late_recv.push_back(float(recv_ms - due));
    }
    return static_cast<long long>(k);
  }
  const json j = json::parse(msg, nullptr, false);
  const std::string type = j.value("type", "");
  if (type == "status" && j.contains("t_start")) {
    if (c.t_start > 0 && j["t_start"].get<double>() != c.t_start) ++st.resyncs;
    c.t_start = j["t_start"].get<double>();
  } else if (type == "end") {
    c.out.ended = true;
    c.out.run_id = j.value("run_id", "");
  } else if (type == "error") {
    ++st.errors;
    if (st.errors < 5) std::cerr << "session " << c.id << ": " << msg << "\n";
  }
  return std::nullopt;
}

class Session : public rovlab::test::AsyncWsSession<Session> {
 public:
  Session(asio::io_context& ioc, unsigned short port, std::string id, std::string url, double T_d, Stats& st)
      : AsyncWsSession(ioc, port, std::move(url)), timer_(ioc), T_d_(T_d), st_(st) {
    c.id = std::move(id);
  }

  ClientState c;

  // opens the session (TCP_NODELAY: frames are timed) and starts it; on_open once it is
  void connect(std::function<void()> on_open) {
    on_open_ = std::move(on_open);
    open(true);
  }
  // inputs at 30 Hz from a phase of the session's own
  void stream(Clock::time_point first, Clock::time_point warm, Clock::time_point until) {
    warm_ = warm;
    until_ = until;
    next_ = first;
    arm();
  }
  void stop() {
    stopping_ = true;
    timer_.cancel();
    write(R"({"type":"stop"})");
  }

 private:
  friend class rovlab::test::AsyncWsSession<Session>;
  void on_open() {
    write(R"({"type":"start"})");
    on_open_();
  }
  void arm() {
    timer_.expires_at(next_);
    timer_.async_wait([self = shared_from_this()](error_code ec) {
      if (ec || self->stopping_ || self->c.out.ended) return;
      self->write(rovlab::test::input_message(self->c.out.sent++));
      self->next_ += std::chrono::microseconds(33333);
      if (self->next_ < self->until_) self->arm();
    });
  }
  void on_message(const std::string& msg) {
    double recv = 0;
    if (const auto k = on_server_message(c, msg, Clock::now() >= warm_, T_d_, st_, recv))
      write(rovlab::test::frame_ack_message(*k, recv));
    if (c.out.ended) finish();
  }
  void on_failure(const char* what, const error_code& ec) {
    ++st_.errors;
    if (st_.errors < 5) std::cerr << "session " << c.id << ": " << what << ": " << ec.message() << "\n";
  }

  asio::steady_timer timer_;
  double T_d_;
  Stats& st_;
  std::function<void()> on_open_;
  Clock::time_point warm_, until_, next_;
  bool stopping_ = false;
};

// ---- the same client on raw sockets (--client raw, the default) -------------------------------

struct RawSession {
  rovlab::bench::RawWs ws;
  std::string url;
  ClientState c;
  bool writable_watched = false;  // EPOLLOUT in its interest set
};

// the Beast session's behaviour (start, inputs at 30 Hz from a phase of the session's own, an ack
// per frame, stop, the end) for every session on one thread and one epoll set; the CPU of the
// server and of this client over [warm, until) into window
void run_raw(unsigned short port, pid_t server_pid, std::vector<RawSession>& all, double T_d, double warmup,
             double seconds, Stats& st, Window& window) {
  const int ep = ::epoll_create1(EPOLL_CLOEXEC);
  // readable always; writable while bytes wait for the socket
  auto watch = [ep](RawSession& s, std::uint32_t i, int op = EPOLL_CTL_MOD) {
    epoll_event ev{};
    ev.events = EPOLLIN | (s.ws.wants_write() ? std::uint32_t(EPOLLOUT) : 0u);
    ev.data.u32 = i;
    ::epoll_ctl(ep, op, s.ws.fd(), &ev);
    s.writable_watched = s.ws.wants_write();
  };
  auto failure = [&st](RawSession& s, const std::string& what) {
    ++st.errors;
    if (st.errors < 5) std::cerr << "session " << s.c.id << ": " << what << "\n";
    s.ws.close_fd();
  };
  for (std::uint32_t i = 0; i < all.size(); ++i) {
    RawSession& s = all[i];
    std::string error;
    if (!s.ws.open(port, s.url, error)) {
      failure(s, error);
      continue;
    }
    s.ws.send_text(R"({"type":"start"})");
    watch(s, i, EPOLL_CTL_ADD);
  }
  bool measuring = false;
  auto on_message = [&st, T_d, &measuring](RawSession& s, std::string_view msg) {
    double recv = 0;
    if (const auto k = on_server_message(s.c, msg, measuring, T_d, st, recv))
      s.ws.send_text(rovlab::test::frame_ack_message(*k, recv));
  };
  std::array<epoll_event, 512> evs{};
  // one pass: wait up to `until` for sockets, then serve them
  auto poll_once = [&](Clock::time_point until) {
    const auto now = Clock::now();
    const int timeout = until <= now ? 0
                                     : int(std::min<std::int64_t>(
                                           100, std::chrono::ceil<std::chrono::milliseconds>(until - now).count()));
    const int n = ::epoll_wait(ep, evs.data(), int(evs.size()), timeout);
    for (int e = 0; e < n; ++e) {
      RawSession& s = all[evs[std::size_t(e)].data.u32];
      if (!s.ws.is_open()) continue;
      if ((evs[std::size_t(e)].events & EPOLLOUT) && !s.ws.flush()) {
        if (!s.c.out.ended) failure(s, "write failed");
        s.ws.close_fd();
        continue;
      }
      if (evs[std::size_t(e)].events & (EPOLLIN | EPOLLERR | EPOLLHUP)) {
        if (!s.ws.read([&](std::string_view m) { on_message(s, m); })) {
          if (!s.c.out.ended) failure(s, "connection closed before the end");
          s.ws.close_fd();
          continue;
        }
      }
      if (s.ws.wants_write() != s.writable_watched) watch(s, evs[std::size_t(e)].data.u32);
    }
  };
  const auto t0 = Clock::now();
  const auto warm = t0 + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(warmup));
  const auto until = warm + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(seconds));
  // session r's c-th input at t0 + (c + r / N) / 30 s: every session's phase of its own
  const std::size_t N = all.size();
  std::size_t r = 0;
  std::int64_t c = 0;
  auto due = [&] { return t0 + std::chrono::microseconds(33333 * c + std::int64_t(33333 * r / N)); };
  for (;;) {
    const auto now = Clock::now();
    if (!measuring && now >= warm) {
      measuring = true;
      window.begin(server_pid);
    }
    if (now >= until) break;
    while (N > 0 && due() <= now) {
      RawSession& s = all[r];
      if (s.ws.is_open() && !s.c.out.ended) {
        s.ws.send_text(rovlab::test::input_message(s.c.out.sent++));
        if (s.ws.wants_write() != s.writable_watched) watch(s, std::uint32_t(r));
      }
      if (++r == N) {
        r = 0;
        ++c;
      }
    }
    poll_once(std::min({due(), until, measuring ? until : warm}));
  }
  window.end(server_pid);
  measuring = false;
  for (std::uint32_t i = 0; i < N; ++i)
    if (all[i].ws.is_open()) {
      all[i].ws.send_text(R"({"type":"stop"})");
      if (all[i].ws.wants_write() != all[i].writable_watched) watch(all[i], i);
    }
  const auto end_deadline = Clock::now() + 30s;
  while (Clock::now() < end_deadline &&
         std::any_of(all.begin(), all.end(), [](const RawSession& s) { return s.ws.is_open() && !s.c.out.ended; }))
    poll_once(Clock::now() + 100ms);
  ::close(ep);
}

// the machine's own wake-up jitter: a thread sleeping to a 3 ms schedule for `seconds`; what no
// server on this machine can do better than [ms] (p50, p99, max)
std::array<double, 3> wake_jitter(double seconds) {
  std::vector<double> d;
  auto next = Clock::now();
  const auto end = next + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(seconds));
  while (next < end) {
    next += 3ms;
    std::this_thread::sleep_until(next);
    d.push_back(std::chrono::duration<double, std::milli>(Clock::now() - next).count());
  }
  std::sort(d.begin(), d.end());
  return {d[d.size() / 2], d[std::size_t(0.99 * double(d.size()))], d.back()};
}

double quantile(std::vector<float> v, double q) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, std::size_t(q * double(v.size())))];
}

}  // namespace

// a 300 s model-operator run stored by a batch (no identification), then `jobs` slow
// identifications of it queued; false if the server refused
bool keep_workers_busy(unsigned short port, int jobs) {
  int status = 0;
  const json b = api(port, "POST", "/api/batches", status,
                    json({{"scenarios", {"paper_marks_inboard"}}, {"duration", 300}, {"identify", false}}).dump());
  if (status != 201) {
    std::cerr << "POST /api/batches: " << status << " " << b.dump() << "\n";
    return false;
  }
  const std::string target = "/api/batches/" + b["id"].dump();
  json done;
  for (int i = 0; i < 300; ++i) {
    done = api(port, "GET", target, status);
    if (done.value("status", "") == "done") break;
    std::this_thread::sleep_for(100ms);
  }
  if (done.value("status", "") != "done" || !done["summary"][0]["run_id"].is_string()) {
    std::cerr << "the batch did not store its run: " << done.dump().substr(0, 300) << "\n";
    return false;
  }
  const std::string run = done["summary"][0]["run_id"];
  const std::string job = json({{"run_id", run}, {"method", "both"}, {"plant", "nonlinear"}, {"estimate_delays", true}}).dump();
  for (int i = 0; i < jobs; ++i) {
    const json r = api(port, "POST", "/api/jobs", status, job);
    if (status != 201) {
      std::cerr << "POST /api/jobs: " << status << " " << r.dump() << "\n";
      return false;
    }
  }
  return true;
}

int jobs_with_status(unsigned short port, const std::string& s) {
  int status = 0;
  const json j = api(port, "GET", "/api/jobs?limit=1&status=" + s, status);
  return j.value("total", -1);
}

int main(int argc, char** argv) {
  int sessions = 100, io_threads = 2, workers = 0, busy_jobs = 400, io_priority = 0, client_priority = 0;
  std::string sched = "idle", client = "raw";
  double seconds = 20, warmup = 3;
  std::string exe = std::string(ROVLAB_BINARY_DIR) + "/server/rovlab";
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string a = argv[i], v = argv[i + 1];
    if (a == "--sessions") sessions = std::clamp(std::stoi(v), 1, 5000);
    else if (a == "--seconds") seconds = std::clamp(std::stod(v), 2.0, 600.0);
    else if (a == "--warmup") warmup = std::clamp(std::stod(v), 0.0, 60.0);
    else if (a == "--io-threads") io_threads = std::clamp(std::stoi(v), 1, 64);
    else if (a == "--server") exe = v;
    else if (a == "--workers") workers = std::clamp(std::stoi(v), 0, 64);
    else if (a == "--busy-jobs") busy_jobs = std::clamp(std::stoi(v), 1, 100000);
    else if (a == "--io-priority") io_priority = std::clamp(std::stoi(v), 0, 99);
    else if (a == "--client-priority") client_priority = std::clamp(std::stoi(v), 0, 99);
    else if (a == "--worker-sched" && (v == "idle" || v == "nice")) sched = v;
    else if (a == "--client" && (v == "raw" || v == "beast")) client = v;
    else {
      std::cerr << "usage: load_bench [--sessions N] [--seconds S] [--warmup S] [--io-threads N] [--server PATH]\n"
                   "                  [--workers N] [--worker-sched idle|nice] [--busy-jobs M]\n"
                   "                  [--io-priority N] [--client-priority N] [--client raw|beast]\n";
      return 2;
    }
  }
  if (client_priority > 0) {
    sched_param sp{};
    sp.sched_priority = client_priority;
    // not inherited by the server it forks (which sets its own threads' scheduling)
    if (sched_setscheduler(0, SCHED_RR | SCHED_RESET_ON_FORK, &sp) != 0)
      std::cerr << "load_bench: SCHED_RR refused for the client\n";
  }
  const auto jitter = wake_jitter(3.0);
  const rovlab::test::TempDir data;
  rovlab::test::ServerProcess server(
      data.path(),
      {"--max-sessions", std::to_string(sessions + 10), "--io-threads", std::to_string(io_threads), "--idle-timeout",
       "600", "--workers", std::to_string(workers), "--worker-sched", sched, "--admin-key", kAdminKey,
       "--io-priority", std::to_string(io_priority)},
      exe);
  std::cout << "rovlab load: " << sessions << " sessions, " << seconds << " s (" << warmup
            << " s warm-up), server io threads " << io_threads << ", " << std::thread::hardware_concurrency()
            << " cores";
  if (workers > 0) std::cout << ", " << workers << " job workers (" << sched << ") kept busy";
  if (io_priority > 0) std::cout << ", server I/O SCHED_RR " << io_priority;
  if (client_priority > 0) std::cout << ", client SCHED_RR " << client_priority;
  std::cout << "\n";
  std::array<double, 3> busy_jitter{NAN, NAN, NAN};
  if (workers > 0) {
    if (!keep_workers_busy(server.port(), busy_jobs)) {
      return 1;  // the server stops with `server`
    }
    std::this_thread::sleep_for(1s);  // the workers have claimed their first jobs
    busy_jitter = wake_jitter(3.0);
  }

  // the sessions: a marks scenario long enough not to end by itself
  int status = 0;
  json scenario = api(server.port(), "GET", "/api/scenarios/paper_marks_inboard", status);
  scenario["duration"] = seconds + warmup + 30;
  const double T_d = scenario.value("video_delay", 0.5);
  const std::string body = json({{"scenario", scenario}}).dump();
  Stats st;
  std::vector<Outcome> outcomes;
  Window window;  // the server and this client over the measured window
  std::vector<std::pair<std::string, std::string>> opened;  // id, ws_url
  for (int i = 0; i < sessions; ++i) {
    const json c = api(server.port(), "POST", "/api/sessions", status, body);
    if (status != 201) {
      std::cerr << "POST /api/sessions #" << i << ": " << status << " " << c.dump() << "\n";
      break;
    }
    opened.emplace_back(c["id"], c["ws_url"]);
  }
  if (client == "raw") {
    std::vector<RawSession> all(opened.size());
    for (std::size_t i = 0; i < opened.size(); ++i) std::tie(all[i].c.id, all[i].url) = opened[i];
    run_raw(server.port(), server.pid(), all, T_d, warmup, seconds, st, window);
    for (const RawSession& s : all) outcomes.push_back(s.c.out);
  } else {
    asio::io_context ioc;
    std::vector<std::shared_ptr<Session>> all;
    for (const auto& [id, url] : opened) all.push_back(std::make_shared<Session>(ioc, server.port(), id, url, T_d, st));
    int open = 0;
    for (auto& s : all) s->connect([&open] { ++open; });
    while (open < int(all.size()) && ioc.run_one_for(10s) > 0) {
    }
    const auto t0 = Clock::now();
    const auto warm = t0 + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(warmup));
    const auto until = warm + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(seconds));
    for (std::size_t i = 0; i < all.size(); ++i)
      all[i]->stream(t0 + std::chrono::microseconds(33333 * i / all.size()), warm, until);

    // measure CPU over the window after the warm-up
    ioc.run_until(warm);
    window.begin(server.pid());
    ioc.run_until(until);
    window.end(server.pid());
    for (auto& s : all) s->stop();
    const auto end_deadline = Clock::now() + 30s;
    while (Clock::now() < end_deadline &&
           std::any_of(all.begin(), all.end(), [](const auto& s) { return !s->c.out.ended; }))
      ioc.run_one_for(100ms);
    for (const auto& s : all) outcomes.push_back(s->c.out);
  }

  const int jobs_running = workers > 0 ? jobs_with_status(server.port(), "running") : 0;
  const int jobs_done = workers > 0 ? jobs_with_status(server.port(), "done") : 0;
  // every input sent must be stored
  std::int64_t sent = 0, stored = 0, not_ended = 0;
  for (const Outcome& o : outcomes) {
    sent += o.sent;
    if (!o.ended) {
      ++not_ended;
      continue;
    }
    const json in = api(server.port(), "GET", "/api/runs/" + o.run_id + "/inputs", status);
    stored += std::int64_t(in.value("inputs", json::array()).size());
  }
  server.stop(30s);

  std::printf("machine wake-up jitter [ms]  p50 %.2f  p99 %.2f  max %.2f  (a 3 ms sleep loop, before the run)\n",
              jitter[0], jitter[1], jitter[2]);
  if (workers > 0) {
    std::printf("wake-up jitter, workers busy p50 %.2f  p99 %.2f  max %.2f  (the same loop, %d workers running jobs)\n",
                busy_jitter[0], busy_jitter[1], busy_jitter[2], workers);
    std::printf("jobs at the end             %d running, %d identifications done (of %d queued)\n", jobs_running,
                jobs_done - 1, busy_jobs);  // less the batch's simulate job
  }
  std::printf("sessions connected          %zu of %d (client: %s)\n", outcomes.size(), sessions, client.c_str());
  std::printf("frames received             %lld (%lld missing in sequence), %lld re-syncs, %lld errors\n",
              static_cast<long long>(st.frames), static_cast<long long>(st.gaps), static_cast<long long>(st.resyncs),
              static_cast<long long>(st.errors));
  std::printf("lateness at send   [ms]     p50 %.2f  p99 %.2f  max %.2f\n", quantile(st.late_send, 0.5),
              quantile(st.late_send, 0.99), quantile(st.late_send, 1.0));
  std::printf("lateness at client [ms]     p50 %.2f  p99 %.2f  max %.2f\n", quantile(st.late_recv, 0.5),
              quantile(st.late_recv, 0.99), quantile(st.late_recv, 1.0));
  std::printf("inputs sent / stored / lost %lld / %lld / %lld%s\n", static_cast<long long>(sent),
              static_cast<long long>(stored), static_cast<long long>(sent - stored),
              not_ended ? "  (sessions without end: counted lost)" : "");
  // per session and second of session: the server's CPU [ms] over the sessions that connected
  std::printf("CPU, server                 %.0f %% of one core, %.2f ms per session-second (goal <= 1)\n",
              100.0 * window.server_cpu / seconds,
              outcomes.empty() ? NAN : 1000.0 * window.server_cpu / seconds / double(outcomes.size()));
  std::printf("CPU, this client            %.0f %% of one core\n", 100.0 * window.client_cpu / seconds);
  // what a session adds to the server's memory as its run goes on (its record, buffers)
  std::printf("memory, server              %.0f MiB resident, %+.0f MiB over the window (%+.2f KiB per session-second)\n",
              window.server_rss1, window.server_rss1 - window.server_rss0,
              outcomes.empty() ? NAN : 1024.0 * (window.server_rss1 - window.server_rss0) / seconds / double(outcomes.size()));
  const bool ok = st.gaps == 0 && sent == stored && quantile(st.late_recv, 0.99) <= 5.0 && not_ended == 0;
  std::printf("goal (p99 <= 5 ms at the client, no lost input, no dropped frame): %s\n", ok ? "met" : "NOT met");
  return 0;
}

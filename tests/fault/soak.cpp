// Soak test of live sessions: starts `rovlab serve` on 127.0.0.1 (port 0, a temporary data
// folder), keeps N sessions live for S seconds (each a short run driven at 30 Hz that completes
// and is replaced by a new one, so sessions are created, run, stored and freed all the time) and
// prints the server's resident memory over time. With --check it exits 1 unless memory is flat:
// after a warm-up of two session lifetimes, the peak of the last third of the samples exceeds
// the peak of the first third by at most 10 % + 4 MiB.
//
//   rovlab_soak [--sessions N] [--seconds S] [--session-seconds D] [--every S] [--check] [--server PATH]
//
// Loopback only; bounded in count and time; ends by itself (scripts/soak runs it).
#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/websocket.hpp>
#include <chrono>
#include <cstdio>
#include <deque>
#include <fstream>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "../server/test_client.hpp"
#include "../server/ws_session.hpp"

namespace {

namespace asio = boost::asio;
using json = nlohmann::json;
using Clock = std::chrono::steady_clock;
using namespace std::chrono_literals;

long rss_kib(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/status");
  std::string line;
  while (std::getline(in, line))
    if (line.rfind("VmRSS:", 0) == 0) return std::stol(line.substr(6));
  return -1;
}

struct Counters {
  long started = 0, completed = 0, errors = 0, frames = 0;
};

// one session's client: start, input at 30 Hz, ack every frame, until the end message
class Session : public rovlab::test::AsyncWsSession<Session> {
 public:
  Session(asio::io_context& ioc, unsigned short port, std::string url, Counters& c)
      : AsyncWsSession(ioc, port, std::move(url)), timer_(ioc), c_(c) {}
  bool done = false;

 private:
  friend class rovlab::test::AsyncWsSession<Session>;
  void on_open() {
    ++c_.started;
    write(R"({"type":"start"})");
    next_ = Clock::now();
    arm();
  }
  void arm() {
    // 30 Hz like a browser: after a stall of this client, go on from now instead of sending the
    // missed inputs in a burst (which the server rightly cuts off as a flood)
    next_ = std::max(next_ + 33333us, Clock::now());
    timer_.expires_at(next_);
    timer_.async_wait([self = shared_from_this()](error_code ec) {
      if (ec || self->done || self->ending_) return;
      self->write(rovlab::test::input_message(self->seq_++));
      self->arm();
    });
  }
  void on_message(const std::string& msg) {
    if (msg.starts_with(R"({"type":"frame")")) {
      ++c_.frames;
      const auto at = msg.find("\"k\":");
      if (at != std::string::npos) write(rovlab::test::frame_ack_message(std::atoll(msg.c_str() + at + 4)));
      return;
    }
    if (msg.find(R"("state":"ended")") != std::string::npos) ending_ = true;
    if (msg.starts_with(R"({"type":"end")")) {
      done = true;
      finish();
      timer_.cancel();
      if (msg.find(R"("status":"completed")") != std::string::npos) {
        ++c_.completed;
      } else if (++c_.errors < 5) {
        std::cerr << "soak: " << msg.substr(0, 200) << "\n";
      }
    } else if (msg.starts_with(R"({"type":"error")")) {
      ++c_.errors;
      if (c_.errors < 5) std::cerr << "soak: " << msg << "\n";
    }
  }
  void on_failure(const char* what, const error_code& ec) {
    if (done) return;
    done = true;
    timer_.cancel();
    ++c_.errors;
    if (c_.errors < 5) std::cerr << "soak: " << what << ": " << ec.message() << "\n";
  }

  asio::steady_timer timer_;
  Counters& c_;
  Clock::time_point next_;
  std::int64_t seq_ = 0;
  bool ending_ = false;
};

}  // namespace

int main(int argc, char** argv) {
  int sessions = 100;
  double seconds = 300, session_seconds = 30, every = 5;
  bool check = false;
  std::string exe = std::string(ROVLAB_BINARY_DIR) + "/server/rovlab";
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    const bool has_value = i + 1 < argc;
    if (a == "--check") check = true;
    else if (a == "--sessions" && has_value) sessions = std::clamp(std::stoi(argv[++i]), 1, 2000);
    else if (a == "--seconds" && has_value) seconds = std::clamp(std::stod(argv[++i]), 5.0, 86400.0);
    else if (a == "--session-seconds" && has_value) session_seconds = std::clamp(std::stod(argv[++i]), 2.0, 3600.0);
    else if (a == "--every" && has_value) every = std::clamp(std::stod(argv[++i]), 0.5, 600.0);
    else if (a == "--server" && has_value) exe = argv[++i];
    else {
      std::cerr << "usage: rovlab_soak [--sessions N] [--seconds S] [--session-seconds D] [--every S] [--check] "
                   "[--server PATH]\n";
      return 2;
    }
  }
  const rovlab::test::TempDir data;
  // no job workers: each completed run queues its identification jobs, which would measure
  // the identification's memory, not the sessions'
  rovlab::test::ServerProcess server(data.path(), {"--max-sessions", std::to_string(sessions + 10), "--workers", "0"}, exe);
  std::printf("rovlab soak: %d sessions of %.0f s each, replaced as they end, for %.0f s; RSS every %.1f s\n",
              sessions, session_seconds, seconds, every);
  json scenario = rovlab::test::http(server.port(), "GET", "/api/scenarios/paper_marks_inboard").body_json();
  scenario["duration"] = session_seconds;
  const std::string body = json({{"scenario", scenario}}).dump();

  asio::io_context ioc;
  Counters c;
  std::vector<std::shared_ptr<Session>> live;
  long refused = 0;
  // a few creations per round (each a blocking HTTP request), so the live sessions' I/O goes on
  auto top_up = [&] {
    live.erase(std::remove_if(live.begin(), live.end(), [](const auto& s) { return s->done; }), live.end());
    for (int n = 0; n < 8 && int(live.size()) < sessions; ++n) {
      const rovlab::test::HttpResult created = rovlab::test::http(server.port(), "POST", "/api/sessions", body);
      if (created.status != 201) {  // the ended session's slot is not free yet: next round
        ++refused;
        break;
      }
      live.push_back(std::make_shared<Session>(ioc, server.port(), created.body_json()["ws_url"], c));
      live.back()->open();
      ioc.poll();
    }
  };
  // the first sessions all at once (the clock of the samples starts after them)
  while (int(live.size()) < sessions) {
    const std::size_t before = live.size();
    top_up();
    if (live.size() == before) break;
  }
  std::vector<std::pair<double, long>> samples;
  const auto t0 = Clock::now();
  auto next_sample = t0;
  std::printf("%8s %9s %10s %9s %7s %10s\n", "t [s]", "sessions", "RSS [KiB]", "completed", "errors", "frames");
  while (true) {
    const double t = std::chrono::duration<double>(Clock::now() - t0).count();
    if (t >= seconds) break;
    top_up();
    ioc.run_for(100ms);
    if (Clock::now() >= next_sample) {
      const long rss = rss_kib(server.pid());
      samples.emplace_back(t, rss);
      std::printf("%8.1f %9zu %10ld %9ld %7ld %10ld\n", t, live.size(), rss, c.completed, c.errors, c.frames);
      std::fflush(stdout);
      next_sample += std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(every));
    }
  }
  // the sessions still live end as the server stops (stored as interrupted)
  server.stop(30s);

  // flat: after two session lifetimes, the last third's peak against the first third's
  std::vector<long> steady;
  for (const auto& [t, rss] : samples)
    if (t >= 2 * session_seconds) steady.push_back(rss);
  bool flat = false;
  if (steady.size() >= 3) {
    const std::size_t third = steady.size() / 3;
    const long first = *std::max_element(steady.begin(), steady.begin() + std::ptrdiff_t(third));
    const long last = *std::max_element(steady.end() - std::ptrdiff_t(third), steady.end());
    const long bound = first + first / 10 + 4096;
    flat = last <= bound;
    std::printf("steady state (t >= %.0f s): RSS peak %ld KiB in the first third, %ld KiB in the last (bound %ld): %s\n",
                2 * session_seconds, first, last, bound, flat ? "flat" : "GROWING");
  } else {
    std::printf("too short for a steady state: run longer than %.0f s\n", 2 * session_seconds);
  }
  std::printf("sessions started %ld, completed %ld, errors %ld, creations deferred %ld\n", c.started, c.completed,
              c.errors, refused);
  if (!check) return 0;
  return flat && c.errors == 0 && c.completed > 0 ? 0 : 1;
}

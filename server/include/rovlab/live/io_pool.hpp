// The I/O threads' event loops: one io_context per thread (issue 17), each told it has one thread
// (concurrency hint 1), instead of one io_context shared by every I/O thread.
//
// With one shared io_context a post from one thread (a handler onto a strand, a timer's handler,
// a storage completion) could wake another thread that sat in epoll_wait or on the scheduler's
// condition variable, and both threads took the scheduler's one mutex: on the 2-core machine a
// fifth of the server's CPU was context switches. Here a session and its WebSocket connection
// live on one context for their whole life (the connection's socket is moved onto the session's
// context), so their timers, reads, writes and posts stay on one thread; a post from outside (the
// blocking pool, the storage writer, a REST request on another context) wakes only that thread.
// A new session goes to the first context holding fewer than `pack` sessions, else to the one
// with the fewest (IoPool::Lease); a new HTTP connection to the next context in turn (a
// WebSocket's then moves to its session's). Packing: sessions on one thread share its wake-ups
// (their deadlines on the timer grid, the messages that arrive while it is awake), so up to a few
// hundred cost less on one thread than spread over two: at 100 and 300 sessions on the 2-core VM
// 16 % and 36 % of a core spread, 11 % and 28 % on one (docs/PERFORMANCE.md, issue 17).
#pragma once

#include <atomic>
#include <boost/asio/basic_waitable_timer.hpp>
#include <boost/asio/executor_work_guard.hpp>
#include <boost/asio/io_context.hpp>
#include <chrono>
#include <memory>
#include <thread>
#include <vector>

namespace rovlab::live {

// A context's own executor type, for what runs on one context for life (a session, its timers, its
// connection's socket and timers): with it Asio's and Beast's operations copy and compare a
// pointer, where a type-erased any_io_executor copies, prefers and destroys a wrapped executor
// for each operation (1.9 % of the server's samples at 1,000 sessions, issue 17).
using Executor = boost::asio::io_context::executor_type;
using SteadyTimer = boost::asio::basic_waitable_timer<std::chrono::steady_clock,
                                                      boost::asio::wait_traits<std::chrono::steady_clock>, Executor>;

class IoPool {
 public:
  // pack: sessions a context takes before the next one is used (0: always the one with the fewest)
  explicit IoPool(int threads, int pack = 0) : pack_(pack < 0 ? 0 : pack) {
    const int n = threads < 1 ? 1 : threads;
    for (int i = 0; i < n; ++i) {
      contexts_.push_back(std::make_unique<boost::asio::io_context>(1));
      sessions_.push_back(std::make_unique<std::atomic<int>>(0));
    }
    // every context but the first is kept running until release(): with no session or connection
    // yet it has no work, and its thread would end at once. The first runs dry by itself, as the
    // one shared context did (the server's shutdown ends by letting it).
    for (int i = 1; i < n; ++i) guards_.emplace_back(contexts_[std::size_t(i)]->get_executor());
  }
  IoPool(const IoPool&) = delete;
  IoPool& operator=(const IoPool&) = delete;

  // the server's own work (the listener, signals, timers of the shutdown, the heartbeat)
  boost::asio::io_context& main() { return *contexts_.front(); }
  // a new connection's context, in turn
  boost::asio::io_context& next() {
    return *contexts_[next_.fetch_add(1, std::memory_order_relaxed) % contexts_.size()];
  }
  // a session's hold on a context: the first holding fewer than pack sessions when it was made,
  // else the one with the fewest; the count goes down when the lease ends (with the session). Not
  // in turn with the connections: a client that makes each session over a connection of its own
  // (POST, then the WebSocket) would have put every session on the same context. (Two sessions
  // made at once may both see room for one: a context then holds one more than pack.)
  class Lease {
   public:
    explicit Lease(IoPool& pool) : pool_(pool) {
      auto count = [&pool](std::size_t j) { return pool.sessions_[j]->load(std::memory_order_relaxed); };
      const std::size_t n = pool.contexts_.size();
      i_ = n;
      for (std::size_t j = 0; j < n && pool.pack_ > 0; ++j)
        if (count(j) < pool.pack_) {
          i_ = j;
          break;
        }
      if (i_ == n) {
        i_ = 0;
        for (std::size_t j = 1; j < n; ++j)
          if (count(j) < count(i_)) i_ = j;
      }
      pool.sessions_[i_]->fetch_add(1, std::memory_order_relaxed);
    }
    ~Lease() { pool_.sessions_[i_]->fetch_sub(1, std::memory_order_relaxed); }
    Lease(const Lease&) = delete;
    Lease& operator=(const Lease&) = delete;
    boost::asio::io_context& context() const { return *pool_.contexts_[i_]; }

   private:
    IoPool& pool_;
    std::size_t i_ = 0;
  };

  // runs every context, the first on this thread and the others on threads of their own (each
  // first calling on_thread, e.g. to set its scheduling), until every one has run out of work or
  // stop(); on_thread runs on this thread too, before the first context
  template <class OnThread>
  void run(OnThread on_thread) {
    std::vector<std::thread> threads;
    for (std::size_t i = 1; i < contexts_.size(); ++i)
      threads.emplace_back([this, i, on_thread] {
        on_thread(false);
        contexts_[i]->run();
      });
    on_thread(true);
    contexts_.front()->run();
    for (auto& t : threads) t.join();
  }
  // every context stops at once (a forced shutdown)
  void stop() {
    for (auto& c : contexts_) c->stop();
  }
  // the end of the shutdown: the other contexts end once their work does
  void release() {
    for (auto& g : guards_) g.reset();
  }

 private:
  int pack_ = 0;
  std::vector<std::unique_ptr<boost::asio::io_context>> contexts_;
  std::vector<std::unique_ptr<std::atomic<int>>> sessions_;  // live sessions per context (Lease)
  std::vector<boost::asio::executor_work_guard<boost::asio::io_context::executor_type>> guards_;
  std::atomic<std::size_t> next_{0};
};

}  // namespace rovlab::live

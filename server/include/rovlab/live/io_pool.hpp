// The I/O threads' event loops: one io_context per thread (issue 17), each told it has one thread
// (concurrency hint 1), instead of one io_context shared by every I/O thread.
//
// With one shared io_context a post from one thread (a handler onto a strand, a timer's handler,
// a storage completion) could wake another thread that sat in epoll_wait or on the scheduler's
// condition variable, and both threads took the scheduler's one mutex: on the 2-core machine a
// fifth of the server's CPU was context switches. Here a session and its WebSocket connection
// live on one context for their whole life (the connection's socket is moved onto the session's
// strand), so their timers, reads, writes and posts stay on one thread; a post from outside (the
// blocking pool, the storage writer, a REST request on another context) wakes only that thread.
// New sessions and connections are spread over the contexts in turn.
#pragma once

#include <atomic>
#include <boost/asio/executor_work_guard.hpp>
#include <boost/asio/io_context.hpp>
#include <memory>
#include <thread>
#include <vector>

namespace rovlab::live {

class IoPool {
 public:
  explicit IoPool(int threads) {
    const int n = threads < 1 ? 1 : threads;
    for (int i = 0; i < n; ++i) contexts_.push_back(std::make_unique<boost::asio::io_context>(1));
    // every context but the first is kept running until release(): with no session or connection
    // yet it has no work, and its thread would end at once. The first runs dry by itself, as the
    // one shared context did (the server's shutdown ends by letting it).
    for (int i = 1; i < n; ++i) guards_.emplace_back(contexts_[std::size_t(i)]->get_executor());
  }
  IoPool(const IoPool&) = delete;
  IoPool& operator=(const IoPool&) = delete;

  // the server's own work (the listener, signals, timers of the shutdown, the heartbeat)
  boost::asio::io_context& main() { return *contexts_.front(); }
  // a new session's or connection's context, in turn
  boost::asio::io_context& next() {
    return *contexts_[next_.fetch_add(1, std::memory_order_relaxed) % contexts_.size()];
  }
  std::size_t size() const { return contexts_.size(); }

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
  std::vector<std::unique_ptr<boost::asio::io_context>> contexts_;
  std::vector<boost::asio::executor_work_guard<boost::asio::io_context::executor_type>> guards_;
  std::atomic<std::size_t> next_{0};
};

}  // namespace rovlab::live

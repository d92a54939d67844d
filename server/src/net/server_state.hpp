// What the connections of one server share (Beast chat-multi's shared_state): configuration,
// the router, the live registry, the set of open connections to close at shutdown, and their
// count against --max-connections.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <memory>
#include <mutex>
#include <vector>

#include "rovlab/net/router.hpp"
#include "rovlab/net/server.hpp"

namespace rovlab::net {

// a connection that can be told to close (posted onto its strand)
class Closable {
 public:
  virtual ~Closable() = default;
  // graceful (a close handshake, 1012) or forced (the socket closed at once)
  virtual void close_for_shutdown(bool force) = 0;
  // since when the connection has waited for the first byte of a request [steady clock, ns];
  // 0 while a request is in progress or for a WebSocket (never idle in this sense)
  virtual std::int64_t idle_since() const { return 0; }
  // closes the connection if it is still idle; false if it was not (thread-safe, posted)
  virtual bool close_if_idle() { return false; }
};

// steady-clock now [ns], as idle_since() counts it
inline std::int64_t steady_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

class ConnectionSet {
 public:
  void add(std::weak_ptr<Closable> c) {
    std::lock_guard lock(mutex_);
    // purge the dead now and then, so the list stays the size of the live connections
    if (items_.size() >= 2 * last_live_ + 64) {
      std::erase_if(items_, [](const auto& w) { return w.expired(); });
      last_live_ = items_.size();
    }
    items_.push_back(std::move(c));
  }
  void close_all(bool force) {
    std::vector<std::weak_ptr<Closable>> items;
    {
      std::lock_guard lock(mutex_);
      std::erase_if(items_, [](const auto& w) { return w.expired(); });
      items = items_;
    }
    for (auto& w : items)
      if (auto c = w.lock()) c->close_for_shutdown(force);
  }
  // closes the connection that has been idle longest (waiting for the first byte of a request);
  // false if none is idle. At --max-connections a new connection takes its place.
  bool close_longest_idle() {
    for (int attempt = 0; attempt < 4; ++attempt) {
      std::shared_ptr<Closable> oldest;
      {
        std::lock_guard lock(mutex_);
        std::int64_t since = 0;
        for (const auto& w : items_) {
          auto c = w.lock();
          const std::int64_t s = c ? c->idle_since() : 0;
          if (s != 0 && (since == 0 || s < since)) {
            since = s;
            oldest = std::move(c);
          }
        }
      }
      if (!oldest) return false;
      if (oldest->close_if_idle()) return true;  // else it has just begun a request: the next
    }
    return false;
  }

 private:
  std::mutex mutex_;
  std::vector<std::weak_ptr<Closable>> items_;
  std::size_t last_live_ = 0;
};

// One open connection counted against --max-connections, from its accept until its socket is
// closed (an HTTP connection hands it on to its WebSocket).
class ConnectionSlot {
 public:
  explicit ConnectionSlot(std::atomic<std::size_t>& open) : open_(open) { ++open_; }
  ~ConnectionSlot() { --open_; }
  ConnectionSlot(const ConnectionSlot&) = delete;
  ConnectionSlot& operator=(const ConnectionSlot&) = delete;

 private:
  std::atomic<std::size_t>& open_;
};

struct ServerState {
  ServerState(const ServerConfig& c, live::Registry& reg, Router& r)
      : config(c), registry(reg), router(r) {}
  const ServerConfig& config;
  live::Registry& registry;
  Router& router;
  ConnectionSet connections;
  std::atomic<bool> shutting_down{false};
  std::atomic<std::size_t> open_connections{0};  // HTTP and WebSocket connections open now
  std::size_t max_connections = 0;               // the limit in force (config, or derived at start)
};

}  // namespace rovlab::net

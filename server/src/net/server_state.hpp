// What the connections of one server share (Beast chat-multi's shared_state): configuration,
// the router, the live registry, and the set of open connections to close at shutdown.
#pragma once

#include <atomic>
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
};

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

 private:
  std::mutex mutex_;
  std::vector<std::weak_ptr<Closable>> items_;
  std::size_t last_live_ = 0;
};

struct ServerState {
  ServerState(const ServerConfig& c, live::Registry& reg, Router& r)
      : config(c), registry(reg), router(r) {}
  const ServerConfig& config;
  live::Registry& registry;
  Router& router;
  ConnectionSet connections;
  std::atomic<bool> shutting_down{false};
};

}  // namespace rovlab::net

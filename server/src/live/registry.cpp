// The registry of live sessions (Beast chat-multi's shared_state): the mutex guards only the map.
#include "rovlab/live/live.hpp"

namespace rovlab::live {

bool Registry::insert(std::shared_ptr<LiveSession> s) {
  std::lock_guard lock(mutex_);
  if (closed_ || sessions_.size() >= max_) return false;
  const std::string id = s->id();
  return sessions_.emplace(id, std::move(s)).second;
}

std::shared_ptr<LiveSession> Registry::find(const std::string& id) const {
  std::lock_guard lock(mutex_);
  const auto it = sessions_.find(id);
  return it == sessions_.end() ? nullptr : it->second;
}

void Registry::remove(const std::string& id) {
  std::shared_ptr<LiveSession> last;  // destroyed outside the lock
  std::lock_guard lock(mutex_);
  const auto it = sessions_.find(id);
  if (it == sessions_.end()) return;
  last = std::move(it->second);
  sessions_.erase(it);
}

std::vector<std::shared_ptr<LiveSession>> Registry::all() const {
  std::lock_guard lock(mutex_);
  std::vector<std::shared_ptr<LiveSession>> out;
  out.reserve(sessions_.size());
  for (const auto& [id, s] : sessions_) out.push_back(s);
  return out;
}

std::size_t Registry::size() const {
  std::lock_guard lock(mutex_);
  return sessions_.size();
}

void Registry::close() {
  std::lock_guard lock(mutex_);
  closed_ = true;
}

bool Registry::closed() const {
  std::lock_guard lock(mutex_);
  return closed_;
}

}  // namespace rovlab::live

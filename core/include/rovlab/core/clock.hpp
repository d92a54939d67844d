// The wall clock as the stored records carry it (created_at, claimed_at, a health report's
// last failure ...): whole milliseconds since the Unix epoch. The live session's clock keeps
// microseconds (live::unix_ms) because the session clock steps from it.
#pragma once

#include <chrono>

namespace rovlab {

inline double wall_clock_ms() {
  return double(std::chrono::duration_cast<std::chrono::milliseconds>(
                    std::chrono::system_clock::now().time_since_epoch())
                    .count());
}

}  // namespace rovlab

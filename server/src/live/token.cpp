// Session tokens and ids from the kernel's CSPRNG, compared in constant time; the rate limiter.
#include <sys/random.h>

#include <cerrno>
#include <cstring>
#include <stdexcept>

#include "rovlab/live/live.hpp"

namespace rovlab::live {

std::string random_hex(std::size_t n_bytes) {
  std::vector<unsigned char> buf(n_bytes);
  std::size_t got = 0;
  while (got < n_bytes) {
    // getrandom(2) from the urandom pool; blocks only before the pool is first initialised
    const ssize_t r = getrandom(buf.data() + got, n_bytes - got, 0);
    if (r < 0) {
      if (errno == EINTR) continue;
      throw std::runtime_error(std::string("getrandom failed: ") + std::strerror(errno));
    }
    got += std::size_t(r);
  }
  static constexpr char kHex[] = "0123456789abcdef";
  std::string out(2 * n_bytes, '0');
  for (std::size_t i = 0; i < n_bytes; ++i) {
    out[2 * i] = kHex[buf[i] >> 4];
    out[2 * i + 1] = kHex[buf[i] & 15];
  }
  return out;
}

bool token_equal(std::string_view given, std::string_view secret) {
  // accumulate every difference over the whole secret, whatever was given: the time taken
  // depends neither on where they differ nor on how long the given one is (only the secret's
  // length, which is public: 64 hex digits, or the admin key's)
  volatile unsigned char diff = given.size() == secret.size() ? 0 : 1;
  for (std::size_t i = 0; i < secret.size(); ++i) {
    const unsigned char g = i < given.size() ? static_cast<unsigned char>(given[i]) : 0;
    diff = static_cast<unsigned char>(diff | (g ^ static_cast<unsigned char>(secret[i])));
  }
  return diff == 0;
}

double unix_ms() {
  using namespace std::chrono;
  return double(duration_cast<microseconds>(system_clock::now().time_since_epoch()).count()) /
         1000.0;
}

bool RateLimiter::allow(Clock::time_point now) {
  if (last_) {
    const double dt = std::chrono::duration<double>(now - *last_).count();
    tokens_ = std::min(burst_, tokens_ + dt * rate_);
  }
  last_ = now;
  if (tokens_ < 1.0) return false;
  tokens_ -= 1.0;
  return true;
}

}  // namespace rovlab::live

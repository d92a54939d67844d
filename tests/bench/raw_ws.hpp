// A WebSocket client for the load benchmark, cheap enough that the client is not the limit of what
// it measures on the server's own machine (issue 17): plain non-blocking sockets on one epoll set,
// RFC 6455 framing by hand (client frames masked, server frames unmasked), no Asio, no Beast, no
// allocation per message once the buffers have grown. One read drains what the socket holds and
// hands every whole message to the caller; one write per message, or the bytes queued until the
// socket is writable. It speaks only what the benchmark needs: text messages, continuation
// frames, ping (answered with pong), close (answered with close). The handshake is blocking (the
// set-up is not measured). load_bench --client beast keeps Beast's client, to compare the two.
#pragma once

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <sys/epoll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstdint>
#include <cstring>
#include <string>
#include <string_view>

namespace rovlab::bench {

class RawWs {
 public:
  RawWs() = default;
  RawWs(const RawWs&) = delete;
  RawWs& operator=(const RawWs&) = delete;
  ~RawWs() { close_fd(); }

  int fd() const { return fd_; }
  bool is_open() const { return fd_ >= 0; }
  bool wants_write() const { return out_off_ < out_.size(); }

  // connects to 127.0.0.1:port, upgrades `target` (path and query) and leaves the socket
  // non-blocking with TCP_NODELAY; false with `error` set on any failure
  bool open(unsigned short port, const std::string& target, std::string& error) {
    fd_ = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
    if (fd_ < 0) return fail(error, "socket");
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(port);
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    if (::connect(fd_, reinterpret_cast<const sockaddr*>(&a), sizeof a) != 0) return fail(error, "connect");
    const int one = 1;
    ::setsockopt(fd_, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
    const std::string req = "GET " + target + " HTTP/1.1\r\nHost: 127.0.0.1:" + std::to_string(port) +
                            "\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
                            "Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n\r\n";
    if (!write_all(req)) return fail(error, "handshake write");
    // the response up to its blank line; what follows it is the first frames
    std::string head;
    char buf[4096];
    for (;;) {
      const ssize_t n = ::recv(fd_, buf, sizeof buf, 0);
      if (n <= 0) return fail(error, "handshake read");
      head.append(buf, std::size_t(n));
      const auto end = head.find("\r\n\r\n");
      if (end != std::string::npos) {
        if (head.compare(0, 12, "HTTP/1.1 101") != 0) {
          error = "handshake refused: " + head.substr(0, head.find("\r\n"));
          close_fd();
          return false;
        }
        in_.assign(head, end + 4);
        break;
      }
      if (head.size() > 65536) return fail(error, "handshake response too long");
    }
    ::fcntl(fd_, F_SETFL, ::fcntl(fd_, F_GETFL) | O_NONBLOCK);
    mask_state_ = 0x9e3779b9u ^ std::uint32_t(fd_);
    return true;
  }

  // one text message, masked; false if the connection failed
  bool send_text(std::string_view text) { return send_frame(0x1, text); }

  // writes what is queued (the socket became writable); false if the connection failed
  bool flush() {
    while (out_off_ < out_.size()) {
      const ssize_t n = ::send(fd_, out_.data() + out_off_, out_.size() - out_off_, MSG_NOSIGNAL);
      if (n < 0) {
        if (errno == EAGAIN || errno == EWOULDBLOCK) return true;
        if (errno == EINTR) continue;
        return false;
      }
      out_off_ += std::size_t(n);
    }
    out_.clear();
    out_off_ = 0;
    return true;
  }

  // reads what the socket holds and calls on_message(std::string_view) for every whole text
  // message; false once the connection is closed (by either side) or failed
  template <class OnMessage>
  bool read(OnMessage&& on_message) {
    char buf[16384];
    for (;;) {
      const ssize_t n = ::recv(fd_, buf, sizeof buf, 0);
      if (n == 0) return false;
      if (n < 0) {
        if (errno == EINTR) continue;
        if (errno != EAGAIN && errno != EWOULDBLOCK) return false;
        break;
      }
      in_.append(buf, std::size_t(n));
      if (std::size_t(n) < sizeof buf) break;  // drained: the next recv would say EAGAIN
    }
    return parse(on_message);
  }

  void close_fd() {
    if (fd_ >= 0) ::close(fd_);
    fd_ = -1;
  }

 private:
  template <class OnMessage>
  bool parse(OnMessage& on_message) {
    std::size_t p = 0;
    bool open = true;
    while (open) {
      const std::size_t avail = in_.size() - p;
      if (avail < 2) break;
      const auto* b = reinterpret_cast<const unsigned char*>(in_.data() + p);
      const bool fin = (b[0] & 0x80) != 0;
      const int opcode = b[0] & 0x0f;
      std::uint64_t len = b[1] & 0x7f;
      std::size_t head = 2;
      if (len == 126) {
        if (avail < 4) break;
        len = (std::uint64_t(b[2]) << 8) | b[3];
        head = 4;
      } else if (len == 127) {
        if (avail < 10) break;
        len = 0;
        for (int i = 0; i < 8; ++i) len = (len << 8) | b[2 + i];
        head = 10;
      }
      if ((b[1] & 0x80) != 0 || len > (std::uint64_t(1) << 26)) return false;  // a server never masks
      if (avail < head + len) break;
      const std::string_view payload(in_.data() + p + head, std::size_t(len));
      p += head + std::size_t(len);
      switch (opcode) {
        case 0x0:  // continuation
        case 0x1:  // text
          if (opcode == 0x1 && fin && partial_.empty()) {
            on_message(payload);
          } else {
            partial_.append(payload);
            if (fin) {
              on_message(std::string_view(partial_));
              partial_.clear();
            }
          }
          break;
        case 0x8:  // close: answered with its code, then the socket is closed
          send_frame(0x8, payload.substr(0, std::min<std::size_t>(2, payload.size())));
          open = false;
          break;
        case 0x9:  // ping
          send_frame(0xA, payload);
          break;
        default:  // pong, binary: not used here
          break;
      }
    }
    in_.erase(0, p);
    return open;
  }

  bool send_frame(int opcode, std::string_view payload) {
    if (fd_ < 0) return false;
    const bool queued_before = wants_write();
    const std::size_t n = payload.size();
    out_.push_back(char(0x80 | opcode));
    if (n < 126) {
      out_.push_back(char(0x80 | n));
    } else if (n < 65536) {
      out_.push_back(char(0x80 | 126));
      out_.push_back(char(n >> 8));
      out_.push_back(char(n & 0xff));
    } else {
      out_.push_back(char(0x80 | 127));
      for (int i = 7; i >= 0; --i) out_.push_back(char((std::uint64_t(n) >> (8 * i)) & 0xff));
    }
    // a new mask per frame (xorshift: the server checks only that there is one)
    mask_state_ ^= mask_state_ << 13;
    mask_state_ ^= mask_state_ >> 17;
    mask_state_ ^= mask_state_ << 5;
    unsigned char key[4];
    std::memcpy(key, &mask_state_, 4);
    out_.append(reinterpret_cast<const char*>(key), 4);
    const std::size_t at = out_.size();
    out_.append(payload);
    for (std::size_t i = 0; i < n; ++i) out_[at + i] = char(out_[at + i] ^ key[i & 3]);
    if (queued_before) return true;  // behind what waits for the socket
    return flush();
  }

  bool write_all(std::string_view s) {
    while (!s.empty()) {
      const ssize_t n = ::send(fd_, s.data(), s.size(), MSG_NOSIGNAL);
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0) return false;
      s.remove_prefix(std::size_t(n));
    }
    return true;
  }

  bool fail(std::string& error, const char* what) {
    error = std::string(what) + ": " + std::strerror(errno);
    close_fd();
    return false;
  }

  int fd_ = -1;
  std::string in_, partial_, out_;
  std::size_t out_off_ = 0;
  std::uint32_t mask_state_ = 1;
};

}  // namespace rovlab::bench

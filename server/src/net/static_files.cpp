// Static files of web/ and percent-decoding. No target reaches outside the root: the decoded path
// is checked segment by segment and then, after resolving symlinks, against the root itself.
#include <zlib.h>

#include <algorithm>
#include <cctype>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <system_error>

#include "rovlab/net/static_files.hpp"

namespace rovlab::net {

namespace fs = std::filesystem;

std::optional<std::string> url_decode(std::string_view s, bool plus_is_space) {
  auto hex = [](char c) -> int {
    if (c >= '0' && c <= '9') return c - '0';
    if (c >= 'a' && c <= 'f') return c - 'a' + 10;
    if (c >= 'A' && c <= 'F') return c - 'A' + 10;
    return -1;
  };
  std::string out;
  out.reserve(s.size());
  for (std::size_t i = 0; i < s.size(); ++i) {
    char c = s[i];
    if (c == '%') {
      if (i + 2 >= s.size()) return std::nullopt;
      const int hi = hex(s[i + 1]), lo = hex(s[i + 2]);
      if (hi < 0 || lo < 0) return std::nullopt;
      c = char(hi * 16 + lo);
      i += 2;
    } else if (c == '+' && plus_is_space) {
      c = ' ';
    }
    if (c == '\0') return std::nullopt;
    out += c;
  }
  return out;
}

std::optional<fs::path> resolve_static(const fs::path& root, std::string_view target) {
  if (root.empty()) return std::nullopt;
  const auto q = target.find_first_of("?#");
  const auto decoded = url_decode(target.substr(0, q));
  if (!decoded || decoded->empty() || (*decoded)[0] != '/') return std::nullopt;
  // every segment must be a plain name
  fs::path rel;
  std::size_t pos = 1;
  while (pos <= decoded->size()) {
    const std::size_t next = std::min(decoded->find('/', pos), decoded->size());
    const std::string seg = decoded->substr(pos, next - pos);
    pos = next + 1;
    if (seg.empty()) continue;
    if (seg == "." || seg == ".." || seg.find('\\') != std::string::npos) return std::nullopt;
    rel /= seg;
  }
  std::error_code ec;
  const fs::path canon_root = fs::canonical(root, ec);
  if (ec) return std::nullopt;
  fs::path p = canon_root / rel;
  if (fs::is_directory(p, ec)) p /= "index.html";
  const fs::path canon = fs::canonical(p, ec);
  if (ec || !fs::is_regular_file(canon, ec)) return std::nullopt;
  // a symlink inside the root must not lead out of it
  const auto [root_end, _] = std::mismatch(canon_root.begin(), canon_root.end(), canon.begin(), canon.end());
  if (root_end != canon_root.end()) return std::nullopt;
  return canon;
}

std::string_view mime_type(const fs::path& p) {
  const std::string ext = p.extension().string();
  if (ext == ".html" || ext == ".htm") return "text/html; charset=utf-8";
  if (ext == ".js" || ext == ".mjs") return "text/javascript; charset=utf-8";
  if (ext == ".css") return "text/css; charset=utf-8";
  if (ext == ".json" || ext == ".map") return "application/json";
  if (ext == ".svg") return "image/svg+xml";
  if (ext == ".png") return "image/png";
  if (ext == ".jpg" || ext == ".jpeg") return "image/jpeg";
  if (ext == ".ico") return "image/x-icon";
  if (ext == ".woff2") return "font/woff2";
  if (ext == ".woff") return "font/woff";
  if (ext == ".wasm") return "application/wasm";
  if (ext == ".yaml" || ext == ".yml") return "application/yaml";
  if (ext == ".txt" || ext == ".md") return "text/plain; charset=utf-8";
  if (ext == ".csv") return "text/csv; charset=utf-8";
  return "application/octet-stream";
}

namespace {

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t')) s.remove_suffix(1);
  return s;
}

bool iequals(std::string_view a, std::string_view b) {
  return a.size() == b.size() && std::equal(a.begin(), a.end(), b.begin(), [](char x, char y) {
           return std::tolower(static_cast<unsigned char>(x)) == std::tolower(static_cast<unsigned char>(y));
         });
}

// calls fn(item) for each comma-separated item of a header value, trimmed, empty ones skipped
template <class Fn>
void each_item(std::string_view list, Fn fn) {
  while (!list.empty()) {
    const auto comma = list.find(',');
    const auto item = trim(list.substr(0, comma));
    if (!item.empty()) fn(item);
    if (comma == std::string_view::npos) break;
    list.remove_prefix(comma + 1);
  }
}

std::string content_etag(std::string_view data) {
  std::uint64_t h = 1469598103934665603ull;  // FNV-1a, 64 bit
  for (const unsigned char c : data) {
    h ^= c;
    h *= 1099511628211ull;
  }
  uLong crc = crc32(0L, Z_NULL, 0);
  for (std::size_t off = 0; off < data.size();) {
    const auto n = static_cast<uInt>(std::min<std::size_t>(data.size() - off, 1u << 30));
    crc = crc32(crc, reinterpret_cast<const Bytef*>(data.data() + off), n);
    off += n;
  }
  char buf[80];
  std::snprintf(buf, sizeof buf, "\"%016llx-%08lx-%llx\"", static_cast<unsigned long long>(h),
                static_cast<unsigned long>(crc), static_cast<unsigned long long>(data.size()));
  return buf;
}

}  // namespace

std::string_view static_cache_control(std::string_view url_path) {
  constexpr std::string_view kImmutable = "public, max-age=31536000, immutable";
  constexpr std::string_view kRevalidate = "no-cache";
  constexpr std::string_view prefix = "/vendor/";
  if (url_path.substr(0, prefix.size()) != prefix) return kRevalidate;
  const std::string_view rest = url_path.substr(prefix.size());
  const auto slash = rest.find('/');
  if (slash == std::string_view::npos) return kRevalidate;
  // "<name>-<version>" with the version starting with a digit, and a file below it
  const std::string_view folder = rest.substr(0, slash);
  const auto dash = folder.rfind('-');
  if (dash == std::string_view::npos || dash == 0 || dash + 1 >= folder.size() ||
      !std::isdigit(static_cast<unsigned char>(folder[dash + 1])) || slash + 1 >= rest.size())
    return kRevalidate;
  return kImmutable;
}

bool accepts_gzip(std::string_view accept_encoding) {
  bool gzip = false, star = false, gzip_named = false;
  each_item(accept_encoding, [&](std::string_view item) {
    const auto semi = item.find(';');
    const auto coding = trim(item.substr(0, semi));
    bool refused = false;
    if (semi != std::string_view::npos) {
      auto params = item.substr(semi + 1);
      const auto q = params.find_first_of("qQ");
      if (q != std::string_view::npos) {
        auto v = trim(params.substr(q + 1));
        if (!v.empty() && v.front() == '=') {
          v = trim(v.substr(1));
          // q=0, q=0.0, q=0.000: refused
          refused = !v.empty() && v.front() == '0' &&
                    v.find_first_not_of("0.", 0) == std::string_view::npos;
        }
      }
    }
    if (iequals(coding, "gzip") || iequals(coding, "x-gzip")) {
      gzip_named = true;
      gzip = !refused;
    } else if (coding == "*") {
      star = !refused;
    }
  });
  return gzip_named ? gzip : star;
}

bool etag_matches(std::string_view if_none_match, std::string_view etag) {
  auto opaque = [](std::string_view t) {
    if (t.size() >= 2 && (t[0] == 'W' || t[0] == 'w') && t[1] == '/') t.remove_prefix(2);
    return t;
  };
  bool match = false;
  each_item(if_none_match, [&](std::string_view item) {
    if (item == "*" || opaque(item) == opaque(etag)) match = true;
  });
  return match;
}

std::string gzip_compress(std::string_view data) {
  z_stream zs{};
  // windowBits 15 + 16: a gzip wrapper, not zlib's
  if (deflateInit2(&zs, 6, Z_DEFLATED, 15 + 16, 8, Z_DEFAULT_STRATEGY) != Z_OK)
    throw std::runtime_error("zlib: deflateInit2 failed");
  std::string out(deflateBound(&zs, static_cast<uLong>(data.size())), '\0');
  zs.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(data.data()));
  zs.avail_in = static_cast<uInt>(data.size());
  zs.next_out = reinterpret_cast<Bytef*>(out.data());
  zs.avail_out = static_cast<uInt>(out.size());
  const int rc = deflate(&zs, Z_FINISH);
  const auto n = zs.total_out;
  deflateEnd(&zs);
  if (rc != Z_STREAM_END) throw std::runtime_error("zlib: deflate did not finish");
  out.resize(n);
  return out;
}

bool compressible(std::string_view ct) {
  return ct.substr(0, 5) == "text/" || ct.find("json") != std::string_view::npos ||
         ct.find("javascript") != std::string_view::npos || ct.find("svg") != std::string_view::npos ||
         ct.find("yaml") != std::string_view::npos || ct.find("wasm") != std::string_view::npos;
}

std::shared_ptr<const StaticEntry> StaticCache::get(const fs::path& file) {
  std::error_code ec;
  const auto mtime = fs::last_write_time(file, ec);
  if (ec) return nullptr;
  const auto size = fs::file_size(file, ec);
  if (ec) return nullptr;
  {
    std::lock_guard lock(mu_);
    if (const auto it = slots_.find(file); it != slots_.end() && it->second.mtime == mtime && it->second.size == size)
      return it->second.entry;
  }
  // read and compress outside the lock; two first requests of one file may both do it
  std::ifstream in(file, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  if (!in) return nullptr;
  auto e = std::make_shared<StaticEntry>();
  e->content_type = std::string(mime_type(file));
  e->body = std::move(ss).str();
  e->etag = content_etag(e->body);
  if (compressible(e->content_type) && e->body.size() >= 256) {
    std::string gz = gzip_compress(e->body);
    if (gz.size() < e->body.size()) e->gzipped = std::move(gz);
  }
  // a file that changed while it was read is served, but kept only under what was stat'ed when
  // the read matched it
  const bool consistent = e->body.size() == size;
  std::shared_ptr<const StaticEntry> entry = std::move(e);
  if (consistent) {
    std::lock_guard lock(mu_);
    ++reads_;
    const std::size_t cost = entry->body.size() + entry->gzipped.size();
    if (auto it = slots_.find(file); it != slots_.end()) {
      bytes_ -= it->second.entry->body.size() + it->second.entry->gzipped.size();
      slots_.erase(it);
    }
    if (cost <= max_bytes_) {
      if (bytes_ + cost > max_bytes_) {  // rare (web/ is a few MB): start afresh
        slots_.clear();
        bytes_ = 0;
      }
      slots_[file] = Slot{mtime, size, entry};
      bytes_ += cost;
    }
  } else {
    std::lock_guard lock(mu_);
    ++reads_;
  }
  return entry;
}

std::size_t StaticCache::reads() const {
  std::lock_guard lock(mu_);
  return reads_;
}

StaticAnswer static_answer(const StaticEntry& e, std::string_view url_path, std::string_view if_none_match,
                           std::string_view accept_encoding) {
  StaticAnswer a;
  a.content_type = e.content_type;
  const bool gz = !e.gzipped.empty() && accepts_gzip(accept_encoding);
  // each representation its own strong tag: the gzipped bytes are not the identity's
  const std::string etag = gz ? e.etag.substr(0, e.etag.size() - 1) + "-gz\"" : e.etag;
  a.headers = {{"ETag", etag}, {"Cache-Control", std::string(static_cache_control(url_path))}};
  if (!e.gzipped.empty()) a.headers.emplace_back("Vary", "Accept-Encoding");
  if (!if_none_match.empty() && etag_matches(if_none_match, etag)) {
    a.status = 304;
    return a;
  }
  if (gz) {
    a.body = e.gzipped;
    a.headers.emplace_back("Content-Encoding", "gzip");
  } else {
    a.body = e.body;
  }
  return a;
}

}  // namespace rovlab::net

// Static files of web/ and percent-decoding. No target reaches outside the root: the decoded path
// is checked segment by segment and then, after resolving symlinks, against the root itself.
#include <algorithm>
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

}  // namespace rovlab::net

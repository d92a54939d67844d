// Static files of web/: a request target mapped to a file that cannot be outside the root, and
// the file served with a strong ETag, its caching rule and gzip (compressed once, kept in memory).
#pragma once

#include <cstdint>
#include <filesystem>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace rovlab::net {

// percent-decodes a URL component; nullopt if malformed (bad escape) or it decodes to a NUL
std::optional<std::string> url_decode(std::string_view s, bool plus_is_space = false);

// The file under root that target (path part of a request target, still encoded) names, or
// nullopt when it is not a regular file under root: ".." segments, backslashes, NUL, symlinks
// that lead out, and missing files are all refused. "/" and folders mean their index.html.
std::optional<std::filesystem::path> resolve_static(const std::filesystem::path& root,
                                                    std::string_view target);

// Content-Type by extension
std::string_view mime_type(const std::filesystem::path& p);

}  // namespace rovlab::net

namespace rovlab::net {

// Cache-Control for a static URL path: files under a versioned vendor folder
// (/vendor/<name>-<version>/..., a new version is a new URL) are `public, max-age=31536000,
// immutable`; everything else (pages, the pages' own modules, styles) is `no-cache`: kept, but
// revalidated with its ETag on every use.
std::string_view static_cache_control(std::string_view url_path);

// true when an Accept-Encoding header accepts gzip (a q=0 refuses it; "*" accepts it)
bool accepts_gzip(std::string_view accept_encoding);

// true when an If-None-Match header (a list of entity tags, or "*") matches etag (weak
// comparison, as RFC 9110 prescribes for If-None-Match)
bool etag_matches(std::string_view if_none_match, std::string_view etag);

// gzip (RFC 1952) of data, zlib level 6
std::string gzip_compress(std::string_view data);

// worth compressing: text, scripts, styles, JSON, SVG (not images or fonts, already compressed)
bool compressible(std::string_view content_type);

// One file as served: read, hashed and (when compressible and it pays) gzipped once, then kept in
// memory keyed by its path, modification time and size, so a request costs a stat and a copy.
struct StaticEntry {
  std::string content_type;
  std::string etag;  // strong: "<64-bit FNV-1a>-<CRC-32>-<size>" of the content, quoted
  std::string body;
  std::string gzipped;  // empty: not compressed (not compressible, or no smaller)
};

class StaticCache {
 public:
  explicit StaticCache(std::size_t max_bytes = 64u << 20) : max_bytes_(max_bytes) {}
  // the entry for a file resolve_static returned; nullptr when it cannot be read
  std::shared_ptr<const StaticEntry> get(const std::filesystem::path& file);
  std::size_t reads() const;  // files read from disk so far (for tests)

 private:
  struct Slot {
    std::filesystem::file_time_type mtime;
    std::uintmax_t size = 0;
    std::shared_ptr<const StaticEntry> entry;
  };
  mutable std::mutex mu_;
  std::map<std::filesystem::path, Slot> slots_;
  std::size_t bytes_ = 0, max_bytes_, reads_ = 0;
};

// The answer to GET (or HEAD) of a static file: 200 with the body (gzipped when accepted), or
// 304 without one when If-None-Match matches; with ETag (the gzipped representation's ends in
// "-gz"), Cache-Control and, for a compressed file, Vary: Accept-Encoding
struct StaticAnswer {
  int status = 200;
  std::string content_type;
  std::string body;
  std::vector<std::pair<std::string, std::string>> headers;
};
StaticAnswer static_answer(const StaticEntry& e, std::string_view url_path, std::string_view if_none_match,
                           std::string_view accept_encoding);

}  // namespace rovlab::net

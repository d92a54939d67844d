// Static files as served (issue 15): a strong ETag from the content, If-None-Match -> 304,
// `no-cache` for pages and their modules, one-year `immutable` for versioned vendor folders only,
// gzip when accepted (and only when it pays), each file read and compressed once per version
// (path, mtime, size). The path-safety of resolve_static is tested in live_test.cpp and, through
// the real server, in security_test.cpp.
#include <gtest/gtest.h>
#include <zlib.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>

#include "rovlab/net/static_files.hpp"

namespace fs = std::filesystem;
using namespace rovlab;

namespace {

struct Root {
  fs::path dir;
  Root() {
    std::random_device rd;
    dir = fs::temp_directory_path() / ("rovlab-static-cache-" + std::to_string(rd()));
    fs::create_directories(dir / "vendor" / "three-0.187.0");
  }
  ~Root() {
    std::error_code ec;
    fs::remove_all(dir, ec);
  }
  fs::path write(const std::string& rel, const std::string& text) const {
    const fs::path p = dir / rel;
    fs::create_directories(p.parent_path());
    std::ofstream(p, std::ios::binary) << text;
    return p;
  }
};

std::string gunzip(const std::string& gz) {
  z_stream zs{};
  EXPECT_EQ(inflateInit2(&zs, 15 + 16), Z_OK);
  std::string out(1 << 20, '\0');
  zs.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(gz.data()));
  zs.avail_in = static_cast<uInt>(gz.size());
  zs.next_out = reinterpret_cast<Bytef*>(out.data());
  zs.avail_out = static_cast<uInt>(out.size());
  EXPECT_EQ(inflate(&zs, Z_FINISH), Z_STREAM_END);
  out.resize(zs.total_out);
  inflateEnd(&zs);
  return out;
}

std::string header(const net::StaticAnswer& a, const std::string& name) {
  for (const auto& [k, v] : a.headers)
    if (k == name) return v;
  return {};
}

std::string script(int n) {
  std::string s;
  for (int i = 0; i < n; ++i) s += "export const value" + std::to_string(i) + " = " + std::to_string(i) + ";\n";
  return s;
}

}  // namespace

TEST(StaticCacheControl, VersionedVendorFoldersAreImmutableTheRestRevalidates) {
  const std::string immutable = "public, max-age=31536000, immutable";
  EXPECT_EQ(net::static_cache_control("/vendor/three-0.187.0/three.core.min.js"), immutable);
  EXPECT_EQ(net::static_cache_control("/vendor/uplot-1.6.32/uPlot.min.css"), immutable);
  for (const char* p : {"/", "/index.html", "/teleop.html", "/js/teleop.js", "/css/app.css",
                        "/vendor/three/three.module.js",  // no version: may change under the same URL
                        "/vendor/three-/x.js", "/vendor/-1.0/x.js", "/vendor/three-beta/x.js",
                        "/vendor/three-1.0/", "/vendor/three-1.0", "/vendors/three-1.0/x.js"})
    EXPECT_EQ(net::static_cache_control(p), "no-cache") << p;
}

TEST(StaticAcceptEncoding, GzipNegotiated) {
  EXPECT_TRUE(net::accepts_gzip("gzip, deflate, br, zstd"));  // Chromium's
  EXPECT_TRUE(net::accepts_gzip("GZIP"));
  EXPECT_TRUE(net::accepts_gzip("br;q=1.0, gzip;q=0.5"));
  EXPECT_TRUE(net::accepts_gzip("*"));
  EXPECT_TRUE(net::accepts_gzip("x-gzip"));
  EXPECT_FALSE(net::accepts_gzip(""));
  EXPECT_FALSE(net::accepts_gzip("identity"));
  EXPECT_FALSE(net::accepts_gzip("br, deflate"));
  EXPECT_FALSE(net::accepts_gzip("gzip;q=0"));
  EXPECT_FALSE(net::accepts_gzip("gzip; q=0.000, deflate"));
  EXPECT_FALSE(net::accepts_gzip("*, gzip;q=0"));  // named beats the wildcard
  EXPECT_FALSE(net::accepts_gzip("*;q=0"));
  EXPECT_TRUE(net::accepts_gzip("gzip;q=0.001"));
}

TEST(StaticEtag, IfNoneMatchLists) {
  const std::string tag = "\"abc-1\"";
  EXPECT_TRUE(net::etag_matches("\"abc-1\"", tag));
  EXPECT_TRUE(net::etag_matches("\"x\", \"abc-1\"", tag));
  EXPECT_TRUE(net::etag_matches("W/\"abc-1\"", tag));  // weak comparison for If-None-Match
  EXPECT_TRUE(net::etag_matches("*", tag));
  EXPECT_FALSE(net::etag_matches("\"abc-2\"", tag));
  EXPECT_FALSE(net::etag_matches("abc-1", tag));  // unquoted is another tag
  EXPECT_FALSE(net::etag_matches("", tag));
}

TEST(StaticGzip, RoundTrips) {
  const std::string text = script(500);
  const std::string gz = net::gzip_compress(text);
  ASSERT_GE(gz.size(), 2u);
  EXPECT_EQ(static_cast<unsigned char>(gz[0]), 0x1f);  // the gzip magic, not zlib's header
  EXPECT_EQ(static_cast<unsigned char>(gz[1]), 0x8b);
  EXPECT_LT(gz.size(), text.size() / 3);
  EXPECT_EQ(gunzip(gz), text);
  EXPECT_EQ(gunzip(net::gzip_compress("")), "");
}

TEST(StaticCache, StrongEtagFromTheContentAnd304) {
  Root r;
  const auto a = r.write("js/a.js", script(100));
  const auto b = r.write("js/b.js", script(100));  // same bytes, another file
  const auto c = r.write("js/c.js", script(101));
  net::StaticCache cache;
  const auto ea = cache.get(a), eb = cache.get(b), ec = cache.get(c);
  ASSERT_TRUE(ea && eb && ec);
  EXPECT_EQ(ea->etag, eb->etag) << "the tag is the content's, not the file's";
  EXPECT_NE(ea->etag, ec->etag);
  EXPECT_EQ(ea->etag.front(), '"');
  EXPECT_EQ(ea->etag.back(), '"');
  EXPECT_NE(ea->etag.substr(0, 2), "W/");
  EXPECT_EQ(ea->content_type, "text/javascript; charset=utf-8");

  // identity: the tag as is; a match answers 304 without a body but with the headers
  auto full = net::static_answer(*ea, "/js/a.js", "", "");
  EXPECT_EQ(full.status, 200);
  EXPECT_EQ(full.body, script(100));
  EXPECT_EQ(header(full, "ETag"), ea->etag);
  EXPECT_EQ(header(full, "Cache-Control"), "no-cache");
  EXPECT_EQ(header(full, "Vary"), "Accept-Encoding");
  EXPECT_EQ(header(full, "Content-Encoding"), "");
  auto revalidated = net::static_answer(*ea, "/js/a.js", header(full, "ETag"), "");
  EXPECT_EQ(revalidated.status, 304);
  EXPECT_TRUE(revalidated.body.empty());
  EXPECT_EQ(header(revalidated, "ETag"), ea->etag);
  EXPECT_EQ(header(revalidated, "Cache-Control"), "no-cache");
  EXPECT_EQ(net::static_answer(*ea, "/js/a.js", ec->etag, "").status, 200);

  // gzip: its own tag (other bytes), which revalidates the gzipped copy only
  auto gz = net::static_answer(*ea, "/js/a.js", "", "gzip, deflate, br");
  EXPECT_EQ(gz.status, 200);
  EXPECT_EQ(header(gz, "Content-Encoding"), "gzip");
  EXPECT_EQ(gunzip(gz.body), script(100));
  EXPECT_NE(header(gz, "ETag"), ea->etag);
  EXPECT_EQ(net::static_answer(*ea, "/js/a.js", header(gz, "ETag"), "gzip").status, 304);
  EXPECT_EQ(net::static_answer(*ea, "/js/a.js", header(gz, "ETag"), "").status, 200);

  const auto v = r.write("vendor/three-0.187.0/three.core.min.js", script(100));
  const auto ev = cache.get(v);
  ASSERT_TRUE(ev);
  EXPECT_EQ(header(net::static_answer(*ev, "/vendor/three-0.187.0/three.core.min.js", "", "gzip"), "Cache-Control"),
            "public, max-age=31536000, immutable");
}

TEST(StaticCache, SmallAndBinaryFilesAreNotCompressed) {
  Root r;
  const auto small = r.write("tiny.js", "1;");
  const auto png = r.write("img.png", std::string(4096, '\0'));
  net::StaticCache cache;
  for (const auto& p : {small, png}) {
    const auto e = cache.get(p);
    ASSERT_TRUE(e);
    EXPECT_TRUE(e->gzipped.empty()) << p;
    const auto a = net::static_answer(*e, "/x", "", "gzip");
    EXPECT_EQ(header(a, "Content-Encoding"), "") << p;
    EXPECT_EQ(header(a, "Vary"), "") << p;  // the answer does not vary
  }
  EXPECT_FALSE(net::compressible("image/png"));
  EXPECT_TRUE(net::compressible("text/html; charset=utf-8"));
  EXPECT_TRUE(net::compressible("application/json"));
}

TEST(StaticCache, ReadOncePerVersionAndRereadWhenTheFileChanges) {
  Root r;
  const auto p = r.write("teleop.html", "<!doctype html>" + std::string(1000, 'x'));
  net::StaticCache cache;
  const auto first = cache.get(p);
  ASSERT_TRUE(first);
  for (int i = 0; i < 20; ++i) EXPECT_EQ(cache.get(p), first);  // the same entry: no re-read, no re-gzip
  EXPECT_EQ(cache.reads(), 1u);

  // a new version (other size, and a later mtime): read again, a new tag
  r.write("teleop.html", "<!doctype html>" + std::string(2000, 'y'));
  fs::last_write_time(p, fs::last_write_time(p) + std::chrono::seconds(2));
  const auto second = cache.get(p);
  ASSERT_TRUE(second);
  EXPECT_EQ(cache.reads(), 2u);
  EXPECT_NE(second->etag, first->etag);
  EXPECT_EQ(second->body.size(), 2015u);
  // the same size but another mtime: read again too
  r.write("teleop.html", "<!doctype html>" + std::string(2000, 'z'));
  fs::last_write_time(p, fs::last_write_time(p) + std::chrono::seconds(4));
  const auto third = cache.get(p);
  EXPECT_EQ(cache.reads(), 3u);
  EXPECT_NE(third->etag, second->etag);

  fs::remove(p);
  EXPECT_EQ(cache.get(p), nullptr);
}

TEST(StaticCache, BoundedMemory) {
  Root r;
  net::StaticCache cache(10000);  // bytes of bodies and their gzipped copies
  const auto big = r.write("big.txt", std::string(20000, 'a'));
  ASSERT_TRUE(cache.get(big));
  ASSERT_TRUE(cache.get(big));
  EXPECT_EQ(cache.reads(), 2u) << "a file larger than the bound is served but not kept";
  const auto a = r.write("a.txt", script(80));
  const auto b = r.write("b.txt", script(80));
  cache.get(a);
  cache.get(b);
  cache.get(a);
  cache.get(b);
  EXPECT_EQ(cache.reads(), 4u) << "two small files fit and stay";
}

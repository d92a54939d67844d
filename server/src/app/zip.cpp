// The ZIP writer (rovlab/app/zip.hpp). Field layouts from PKWARE's APPNOTE.TXT: 4.3.7 local
// file header, 4.3.12 central directory header, 4.3.16 end of central directory record; all
// little-endian.
#include "rovlab/app/zip.hpp"

#include <zlib.h>

#include <ctime>
#include <limits>
#include <stdexcept>

namespace rovlab::app {

struct ZipWriter::Z {
  z_stream s{};
};

namespace {

constexpr std::uint64_t kMax32 = 0xFFFFFFFFu;
constexpr std::uint16_t kVersion = 20;       // 2.0: deflate
constexpr std::uint16_t kUtf8Names = 1u << 11;
constexpr std::uint16_t kDeflate = 8;

void put16(std::string& s, std::uint16_t v) {
  s += char(v & 0xFF);
  s += char((v >> 8) & 0xFF);
}
void put32(std::string& s, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) s += char((v >> (8 * i)) & 0xFF);
}
void patch32(std::string& s, std::size_t at, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) s[at + std::size_t(i)] = char((v >> (8 * i)) & 0xFF);
}
std::uint32_t to32(std::uint64_t v, const char* what) {
  if (v >= kMax32) throw std::length_error(std::string("the zip would need ZIP64: ") + what + " exceeds 4 GiB");
  return std::uint32_t(v);
}

}  // namespace

ZipWriter::ZipWriter(std::int64_t unix_seconds) : z_(std::make_unique<Z>()) {
  const std::time_t t = std::time_t(unix_seconds);
  std::tm tm{};
  gmtime_r(&t, &tm);
  const int year = std::max(1980, tm.tm_year + 1900);
  dos_date_ = std::uint16_t(((year - 1980) << 9) | ((tm.tm_mon + 1) << 5) | tm.tm_mday);
  dos_time_ = std::uint16_t((tm.tm_hour << 11) | (tm.tm_min << 5) | (tm.tm_sec / 2));
  // raw deflate (windowBits -15), default level and memory
  if (deflateInit2(&z_->s, Z_DEFAULT_COMPRESSION, Z_DEFLATED, -15, 8, Z_DEFAULT_STRATEGY) != Z_OK)
    throw std::runtime_error("zlib: deflateInit2 failed");
}

ZipWriter::~ZipWriter() { deflateEnd(&z_->s); }

void ZipWriter::begin(const std::string& name) {
  if (open_) throw std::logic_error("ZipWriter::begin: the previous file is not ended");
  if (entries_.size() >= 0xFFFF) throw std::length_error("the zip would need ZIP64: more than 65535 files");
  if (name.size() > 0xFFFF) throw std::length_error("a zip entry's name is at most 65535 bytes");
  Entry e;
  e.name = name;
  e.offset = out_.size();
  to32(e.offset, "the archive");
  put32(out_, 0x04034b50);  // local file header signature
  put16(out_, kVersion);    // version needed to extract
  put16(out_, kUtf8Names);  // general purpose bit flag
  put16(out_, kDeflate);    // compression method
  put16(out_, dos_time_);
  put16(out_, dos_date_);
  put32(out_, 0);  // crc-32, patched by end()
  put32(out_, 0);  // compressed size, patched
  put32(out_, 0);  // uncompressed size, patched
  put16(out_, std::uint16_t(name.size()));
  put16(out_, 0);  // extra field length
  out_ += name;
  entries_.push_back(std::move(e));
  deflateReset(&z_->s);
  open_ = true;
}

void ZipWriter::deflate_some(const unsigned char* data, std::size_t n, int flush) {
  z_stream& s = z_->s;
  s.next_in = const_cast<unsigned char*>(data);
  s.avail_in = uInt(n);
  unsigned char buf[1 << 16];
  do {
    s.next_out = buf;
    s.avail_out = sizeof buf;
    const int rc = deflate(&s, flush);
    if (rc == Z_STREAM_ERROR) throw std::runtime_error("zlib: deflate failed");
    const std::size_t produced = sizeof buf - s.avail_out;
    out_.append(reinterpret_cast<const char*>(buf), produced);
    entries_.back().compressed += produced;
    if (flush == Z_FINISH && rc == Z_STREAM_END) break;
  } while (s.avail_out == 0 || (flush == Z_FINISH));
}

void ZipWriter::write(std::string_view data) {
  if (!open_) throw std::logic_error("ZipWriter::write: no file begun");
  Entry& e = entries_.back();
  // zlib takes uInt lengths: pieces of at most 1 GiB
  constexpr std::size_t kPiece = std::size_t(1) << 30;
  for (std::size_t at = 0; at < data.size(); at += kPiece) {
    const std::size_t n = std::min(kPiece, data.size() - at);
    const auto* p = reinterpret_cast<const unsigned char*>(data.data() + at);
    e.crc = std::uint32_t(crc32(e.crc, p, uInt(n)));
    e.size += n;
    deflate_some(p, n, Z_NO_FLUSH);
  }
}

void ZipWriter::end() {
  if (!open_) throw std::logic_error("ZipWriter::end: no file begun");
  deflate_some(nullptr, 0, Z_FINISH);
  Entry& e = entries_.back();
  const std::size_t at = std::size_t(e.offset);
  patch32(out_, at + 14, e.crc);
  patch32(out_, at + 18, to32(e.compressed, e.name.c_str()));
  patch32(out_, at + 22, to32(e.size, e.name.c_str()));
  open_ = false;
}

std::string ZipWriter::finish() {
  if (open_) end();
  const std::uint64_t cd_offset = out_.size();
  for (const Entry& e : entries_) {
    put32(out_, 0x02014b50);              // central file header signature
    put16(out_, (3u << 8) | kVersion);    // version made by: UNIX, 2.0 (so the mode below counts)
    put16(out_, kVersion);                // version needed to extract
    put16(out_, kUtf8Names);
    put16(out_, kDeflate);
    put16(out_, dos_time_);
    put16(out_, dos_date_);
    put32(out_, e.crc);
    put32(out_, std::uint32_t(e.compressed));
    put32(out_, std::uint32_t(e.size));
    put16(out_, std::uint16_t(e.name.size()));
    put16(out_, 0);                       // extra field length
    put16(out_, 0);                       // file comment length
    put16(out_, 0);                       // disk number start
    put16(out_, 0);                       // internal file attributes
    put32(out_, 0100644u << 16);          // external: a regular file, rw-r--r--
    put32(out_, std::uint32_t(e.offset));
    out_ += e.name;
  }
  const std::uint64_t cd_size = out_.size() - cd_offset;
  put32(out_, 0x06054b50);  // end of central directory signature
  put16(out_, 0);           // number of this disk
  put16(out_, 0);           // disk where the central directory starts
  put16(out_, std::uint16_t(entries_.size()));
  put16(out_, std::uint16_t(entries_.size()));
  put32(out_, to32(cd_size, "the central directory"));
  put32(out_, to32(cd_offset, "the archive"));
  put16(out_, 0);  // comment length
  to32(out_.size(), "the archive");
  return std::move(out_);
}

}  // namespace rovlab::app

// A ZIP archive written in memory (PKWARE APPNOTE.TXT 6.3.x, the subset every reader takes):
// each file a local header, its data raw-deflated by zlib (deflateInit2 with windowBits -15:
// no zlib header, as method 8 wants) and its CRC-32 (zlib's crc32), patched into the local
// header once the file is done; then the central directory and the end-of-central-directory
// record. Names are flagged UTF-8 (general purpose bit 11). No ZIP64: a file or the archive
// past 4 GiB - 1, or more than 65535 files, is refused (std::length_error) rather than written
// wrongly. Files are written one at a time, in pieces, so a large file (an experiment's
// samples) is never held uncompressed whole.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

namespace rovlab::app {

class ZipWriter {
 public:
  // dos_time: the files' modification time, as Unix seconds (UTC)
  explicit ZipWriter(std::int64_t unix_seconds);
  ~ZipWriter();
  ZipWriter(const ZipWriter&) = delete;
  ZipWriter& operator=(const ZipWriter&) = delete;

  void begin(const std::string& name);  // a new file (the previous one must be ended)
  void write(std::string_view data);    // more of its bytes
  void end();                           // its data flushed, its header completed
  // the central directory and its end record after the files; the archive (the writer is done)
  std::string finish();

 private:
  struct Entry {
    std::string name;
    std::uint32_t crc = 0;
    std::uint64_t compressed = 0, size = 0, offset = 0;
  };
  void deflate_some(const unsigned char* data, std::size_t n, int flush);

  std::string out_;
  std::vector<Entry> entries_;
  std::uint16_t dos_time_ = 0, dos_date_ = 0;
  bool open_ = false;
  struct Z;
  std::unique_ptr<Z> z_;
};

}  // namespace rovlab::app

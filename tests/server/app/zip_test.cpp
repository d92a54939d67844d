// The export's ZIP writer (server/src/app/zip.cpp) read back by independent readers: Python's
// zipfile (every member's CRC, its bytes compared by SHA-256) and Info-ZIP's unzip -t when it is
// installed. Members that fill many 64 KiB deflate buffers (incompressible bytes), one written in
// many small pieces, an empty one, a UTF-8 name; and the layout of the records themselves.
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>

#include "rovlab/app/zip.hpp"

namespace rovlab::app {
namespace {

namespace fs = std::filesystem;

std::uint32_t le32(const std::string& s, std::size_t at) {
  std::uint32_t v = 0;
  for (int i = 3; i >= 0; --i) v = (v << 8) | static_cast<unsigned char>(s[at + std::size_t(i)]);
  return v;
}
std::uint16_t le16(const std::string& s, std::size_t at) {
  return std::uint16_t(static_cast<unsigned char>(s[at]) | (static_cast<unsigned char>(s[at + 1]) << 8));
}

std::string run(const std::string& cmd) {
  std::string out;
  FILE* p = popen(cmd.c_str(), "r");
  if (!p) return out;
  char buf[4096];
  std::size_t n = 0;
  while ((n = std::fread(buf, 1, sizeof buf, p)) > 0) out.append(buf, n);
  EXPECT_EQ(pclose(p), 0) << cmd << "\n" << out;
  return out;
}

TEST(Zip, PythonsZipfileAndUnzipReadWhatItWrites) {
  const fs::path dir = fs::temp_directory_path() / ("rovlab_zip_test_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  std::mt19937_64 rng(7);
  std::string noise(3 << 20, '\0');  // 3 MiB that do not compress: ~48 output buffers
  for (auto& c : noise) c = char(rng() & 0xFF);
  std::string text;
  for (int i = 0; i < 200000; ++i) text += "run_a1," + std::to_string(i) + ",0.1,-2.5e-07,\"quoted, field\"\n";

  ZipWriter z(1766572800);  // 2025-12-24 10:40:00 UTC
  z.begin("noise.bin");
  z.write(noise);
  z.end();
  z.begin("text.csv");
  for (std::size_t at = 0; at < text.size(); at += 1000) z.write(std::string_view(text).substr(at, 1000));
  z.end();
  z.begin("empty.csv");
  z.end();
  z.begin("données.csv");
  z.write("a,b\n1,2\n");
  z.end();
  const std::string zip = z.finish();
  const fs::path file = dir / "t.zip";
  {
    std::ofstream out(file, std::ios::binary);
    out << zip;
  }
  // the first local header and the end record, byte for byte where they are fixed
  EXPECT_EQ(le32(zip, 0), 0x04034b50u);
  EXPECT_EQ(le16(zip, 4), 20);       // version needed: 2.0
  EXPECT_EQ(le16(zip, 6), 1 << 11);  // UTF-8 names
  EXPECT_EQ(le16(zip, 8), 8);        // deflate
  EXPECT_EQ(le16(zip, 26), 9);       // "noise.bin"
  const std::size_t eocd = zip.size() - 22;
  EXPECT_EQ(le32(zip, eocd), 0x06054b50u);
  EXPECT_EQ(le16(zip, eocd + 8), 4);
  EXPECT_EQ(le16(zip, eocd + 10), 4);
  EXPECT_EQ(le32(zip, le32(zip, eocd + 16)), 0x02014b50u);  // the central directory where it says
  EXPECT_LT(zip.size(), noise.size() + text.size() / 5);    // the text did compress

  const std::string py =
      "python3 -c \"import hashlib,json,sys,zipfile\n"
      "z=zipfile.ZipFile(sys.argv[1])\n"
      "assert z.testzip() is None\n"
      "print(json.dumps({i.filename: [i.compress_type, i.file_size, hashlib.sha256(z.read(i)).hexdigest(),"
      " list(i.date_time)] for i in z.infolist()}))\" " +
      file.string();
  const std::string got = run(py);
  auto sha = [&](const std::string& data) {
    const fs::path f = dir / "x";
    {
      std::ofstream o(f, std::ios::binary);
      o << data;
    }
    std::string h = run("sha256sum " + f.string());
    return h.substr(0, 64);
  };
  std::ostringstream want;
  want << "{\"noise.bin\": [8, " << noise.size() << ", \"" << sha(noise) << "\", [2025, 12, 24, 10, 40, 0]], "
       << "\"text.csv\": [8, " << text.size() << ", \"" << sha(text) << "\", [2025, 12, 24, 10, 40, 0]], "
       << "\"empty.csv\": [8, 0, \"" << sha("") << "\", [2025, 12, 24, 10, 40, 0]], "
       << "\"donn\\u00e9es.csv\": [8, 8, \"" << sha("a,b\n1,2\n") << "\", [2025, 12, 24, 10, 40, 0]]}\n";
  EXPECT_EQ(got, want.str());
  if (std::system("command -v unzip >/dev/null 2>&1") == 0) run("unzip -tq " + file.string());
  fs::remove_all(dir);
}

TEST(Zip, RefusesMisuse) {
  ZipWriter z(0);
  EXPECT_THROW(z.write("x"), std::logic_error);
  EXPECT_THROW(z.end(), std::logic_error);
  z.begin("a");
  EXPECT_THROW(z.begin("b"), std::logic_error);
  z.end();
  const std::string zip = z.finish();  // dated 1980-01-01 (the earliest a zip can say)
  EXPECT_EQ(le16(zip, 12), (0 << 9) | (1 << 5) | 1);
}

}  // namespace
}  // namespace rovlab::app

// A temporary folder holding one database file, removed with everything in it at scope end:
// the fixture the storage-layer tests share.
#pragma once

#include <filesystem>
#include <random>
#include <string>
#include <system_error>

namespace rovlab::test {

struct TempDb {
  std::filesystem::path dir;
  explicit TempDb(const std::string& prefix = "rovlab-test-") {
    std::random_device rd;
    dir = std::filesystem::temp_directory_path() / (prefix + std::to_string(rd()));
    std::filesystem::create_directories(dir);
  }
  ~TempDb() {
    std::error_code ec;
    std::filesystem::remove_all(dir, ec);
  }
  TempDb(const TempDb&) = delete;
  TempDb& operator=(const TempDb&) = delete;
  std::string path() const { return (dir / "rovlab.db").string(); }
};

}  // namespace rovlab::test

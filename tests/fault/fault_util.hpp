// Helpers of the fault tests: the server child's pid and resident memory (from /proc), and the
// jobs read straight from a stopped server's database (seed_run.hpp stores a completed run).
#pragma once

#include <dirent.h>
#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <map>
#include <sstream>
#include <string>

#include "rovlab/core/operator.hpp"
#include "rovlab/core/simulation.hpp"
#include "rovlab/io/documents.hpp"
#include "rovlab/io/run_io.hpp"
#include "rovlab/storage/storage.hpp"
#include "../server/test_client.hpp"
#include "rovlab/storage/storage.hpp"
#include "../server/test_client.hpp"
#include "seed_run.hpp"
#include "test_client.hpp"

namespace rovlab::test {

// the pid of this process's child named `rovlab` (the one ServerProcess started), or -1
inline int child_server_pid() {
  DIR* d = opendir("/proc");
  if (!d) return -1;
  int found = -1;
  while (dirent* e = readdir(d)) {
    const std::string name = e->d_name;
    if (name.find_first_not_of("0123456789") != std::string::npos) continue;
    std::ifstream in("/proc/" + name + "/stat");
    std::string stat((std::istreambuf_iterator<char>(in)), {});
    const auto lp = stat.find('('), rp = stat.rfind(')');
    if (lp == std::string::npos || rp == std::string::npos) continue;
    std::istringstream rest(stat.substr(rp + 2));
    char state = 0;
    int ppid = 0;
    rest >> state >> ppid;
    if (ppid == getpid() && stat.substr(lp + 1, rp - lp - 1) == "rovlab" && state != 'Z') {
      found = std::stoi(name);
      break;
    }
  }
  closedir(d);
  return found;
}

// resident set size of a process [KiB] (VmRSS), or -1
inline long rss_kib(int pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/status");
  std::string line;
  while (std::getline(in, line))
    if (line.rfind("VmRSS:", 0) == 0) return std::stol(line.substr(6));
  return -1;
}

// CPU time a process has used, user + system [s] (utime + stime of /proc/PID/stat), or -1
inline double cpu_seconds(int pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/stat");
  std::string stat((std::istreambuf_iterator<char>(in)), {});
  const auto rp = stat.rfind(')');
  if (rp == std::string::npos) return -1;
  std::istringstream rest(stat.substr(rp + 2));
  std::string field;
  double ticks = 0;
  // fields 3.. of proc(5): state ppid pgrp session tty_nr tpgid flags minflt cminflt majflt
  // cmajflt utime stime
  for (int i = 0; i < 13 && rest >> field; ++i)
    if (i == 11 || i == 12) ticks += std::stod(field);
  return ticks / double(sysconf(_SC_CLK_TCK));
}

// Lowers this process's soft RLIMIT_NOFILE while it lives, so that a server started meanwhile
// inherits it (as under `prlimit --nofile=N`); the old limit is restored at once afterwards.
// Only while the test is single-threaded.
class ScopedFdLimit {
 public:
  explicit ScopedFdLimit(rlim_t soft) {
    getrlimit(RLIMIT_NOFILE, &saved_);
    rlimit l = saved_;
    l.rlim_cur = std::min(soft, saved_.rlim_max);
    setrlimit(RLIMIT_NOFILE, &l);
  }
  ~ScopedFdLimit() { setrlimit(RLIMIT_NOFILE, &saved_); }
  ScopedFdLimit(const ScopedFdLimit&) = delete;
  ScopedFdLimit& operator=(const ScopedFdLimit&) = delete;

 private:
  rlimit saved_{};
};

// the soft RLIMIT_NOFILE of a process (from /proc/PID/limits), or -1
inline long fd_limit_of(int pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/limits");
  std::string line;
  while (std::getline(in, line))
    if (line.rfind("Max open files", 0) == 0) {
      std::istringstream s(line.substr(14));
      long soft = -1;
      s >> soft;
      return soft;
    }
  return -1;
}

// id -> (status, attempts) of every job, read straight from the data folder's database (its
// SQLite file, or in postgres mode its PostgreSQL database: database_target)
inline std::map<std::int64_t, std::pair<std::string, int>> jobs_in_db(const std::filesystem::path& dir) {
  std::map<std::int64_t, std::pair<std::string, int>> out;
  auto db = storage::open_db(database_target(dir), /*read_only=*/true);
  storage::Stmt& st = db->statement("jobs", "SELECT id, status, attempts FROM jobs");
  for (auto& [id, row] : storage::read_rows(st, [](const storage::Stmt& r) {
         return std::pair<std::int64_t, std::pair<std::string, int>>(r.int64(0), {r.text(1), int(r.int64(2))});
       }))
    out[id] = row;
  return out;
}

}  // namespace rovlab::test

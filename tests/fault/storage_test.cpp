// Fault tests of issue 11, storage: a data folder on a small tmpfs filled during a live run and
// during a batch (clear errors, nothing reported completed that is not whole, session creation
// refused 503), and a truncated database file refused at start with its exit code.
//
// The tmpfs needs root (mount(8)); where mounting is refused the tests say so and are skipped.
#include <fcntl.h>
#include <sys/mount.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <thread>

#include "../server/http_expect.hpp"
#include "../server/live_driver.hpp"
#include "fault_util.hpp"

namespace rovlab::test {
namespace {

namespace fs = std::filesystem;

const std::string kKey = "fault-admin-key-0123456789abcdef";
const AdminApi api{kKey};

// a tmpfs of `bytes` at DIR/fs, unmounted on destruction
struct SmallDisk {
  fs::path at;
  bool mounted = false;
  std::string why;
  SmallDisk(const fs::path& dir, std::size_t bytes) : at(dir / "fs") {
    fs::create_directories(at);
    const std::string opts = "size=" + std::to_string(bytes);
    if (::mount("tmpfs", at.c_str(), "tmpfs", 0, opts.c_str()) == 0) mounted = true;
    else why = std::strerror(errno);
  }
  ~SmallDisk() {
    if (mounted) ::umount2(at.c_str(), MNT_DETACH);
  }
  // fills the disk with files of `block` bytes until ENOSPC; returns the files
  std::vector<fs::path> fill(std::size_t block = 16 * 1024) {
    std::vector<fs::path> files;
    const std::string buf(block, 'x');
    for (int i = 0;; ++i) {
      const fs::path f = at / ("filler-" + std::to_string(i));
      const int fd = ::open(f.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0600);
      if (fd < 0) break;
      const ssize_t n = ::write(fd, buf.data(), buf.size());
      ::close(fd);
      files.push_back(f);
      if (n != ssize_t(buf.size())) break;
    }
    return files;
  }
};

// drives d at 30 Hz for `seconds` or until it ended
void drive(LiveDriver& d, double seconds) { stream_together({&d}, seconds); }

bool has_error(const LiveDriver& d, const std::string& code) {
  for (const auto& e : d.errors)
    if (e.value("code", "") == code) return true;
  return false;
}

TEST(FaultStorage, ADiskFilledDuringALiveRunEndsItFailedAndRefusesNewSessions) {
  TempDir dir;
  SmallDisk disk(dir.path(), 4 << 20);
  if (!disk.mounted) GTEST_SKIP() << "cannot mount a tmpfs here (" << disk.why << ")";
  // the log stays outside the small disk (ServerProcess writes it into its folder)
  ServerProcess server(dir.path(), {"--data-dir", disk.at.string(), "--admin-key", kKey, "--workers", "0",
                                    "--checkpoint-interval", "0.5"});
  const unsigned short p = server.port();
  const json created = create_session(p, short_scenario(p, "paper_marks_inboard", 60));
  const std::string id = created["id"];
  LiveDriver d(p, created);
  d.begin();
  drive(d, 2.0);  // four checkpoints stored
  ASSERT_FALSE(d.end.has_value());

  const auto filler = disk.fill();
  ASSERT_FALSE(filler.empty());
  // the next checkpoints fail, are retried, then the client is told
  drive(d, 8.0);
  d.wait_end(5s);
  EXPECT_TRUE(has_error(d, "storage_failed")) << server.log();
  ASSERT_TRUE(d.end.has_value()) << "no end message; log:\n" << server.log();
  EXPECT_EQ((*d.end)["status"], "failed");
  EXPECT_EQ((*d.end)["run_id"], id);
  EXPECT_EQ(d.ws.wait_closed(5s), 1011);

  // no session can be created while the database cannot take writes
  const HttpResult refused = http(p, "POST", "/api/sessions", json({{"scenario", "paper_marks_inboard"}}).dump());
  EXPECT_EQ(refused.status, 503) << refused.body;
  EXPECT_EQ(refused.body_json()["error"]["code"], "storage_unavailable") << refused.body;
  json health = http(p, "GET", "/api/health").body_json();
  EXPECT_EQ(health["status"], "degraded") << health.dump();
  EXPECT_EQ(health["database"]["status"], "failing") << health.dump();
  EXPECT_EQ(health["database"]["last_failure"], "full") << health.dump();
  EXPECT_GE(health["database"]["failed_writes"].get<int>(), 3);

  // space again: health turns ok with its next probe, sessions are accepted again
  for (const auto& f : filler) fs::remove(f);
  health = http(p, "GET", "/api/health").body_json();
  EXPECT_EQ(health["database"]["status"], "ok") << health.dump();
  EXPECT_EQ(http(p, "POST", "/api/sessions", json({{"scenario", "paper_marks_inboard"}}).dump()).status, 201);

  // the run is not completed; what is stored joins up (no hole), up to a stored checkpoint
  HttpResult run = api(p, "GET", "/api/runs/" + id);
  ASSERT_EQ(run.status, 200) << run.body;
  json doc = run.body_json();
  EXPECT_NE(doc["status"], "completed");
  const std::string status_then = doc["status"];
  EXPECT_TRUE(status_then == "failed" || status_then == "running") << status_then;
  const std::size_t stored = doc["samples"]["t"].size();
  EXPECT_GE(stored, 15u);  // the checkpoints before the disk filled
  std::printf("full disk, live run %s: %zu samples stored, status %s\n", id.c_str(), stored, status_then.c_str());
  EXPECT_NE(server.log().find("storage"), std::string::npos);

  // a run the server could not even mark failed becomes interrupted at the next start
  ASSERT_EQ(server.stop(), 0) << server.log();
  ServerProcess again(dir.path(), {"--data-dir", disk.at.string(), "--admin-key", kKey, "--workers", "0"});
  doc = api(again.port(), "GET", "/api/runs/" + id).body_json();
  EXPECT_EQ(doc["status"], status_then == "running" ? "interrupted" : "failed") << doc.dump().substr(0, 300);
  EXPECT_EQ(doc["samples"]["t"].size(), stored);
  again.stop();
}

TEST(FaultStorage, ABatchOnAFullDiskEndsFailedWithTheReasonAndNoPartialRunCompleted) {
  TempDir dir;
  SmallDisk disk(dir.path(), 4 << 20);
  if (!disk.mounted) GTEST_SKIP() << "cannot mount a tmpfs here (" << disk.why << ")";
  ServerProcess server(dir.path(), {"--data-dir", disk.at.string(), "--admin-key", kKey, "--workers", "1"});
  const unsigned short p = server.port();
  // a first batch stores whole: the disk works
  HttpResult b = api(p, "POST", "/api/batches",
                     json({{"scenarios", {"paper_marks_inboard"}}, {"duration", 20}, {"identify", false}}).dump());
  ASSERT_EQ(b.status, 201) << b.body;
  auto poll_batch = [&](const std::string& target) {
    json last;
    for (int i = 0; i < 600; ++i) {
      last = api(p, "GET", target).body_json();
      const std::string s = last.value("status", "");
      if (s == "done" || s == "failed" || s == "cancelled") break;
      std::this_thread::sleep_for(100ms);
    }
    return last;
  };
  json first = poll_batch("/api/batches/" + b.body_json()["id"].dump());
  ASSERT_EQ(first["status"], "done") << first.dump().substr(0, 500);

  // then the disk fills, but for ~200 kB: small writes (a claim, an outcome) still fit, a 300 s
  // run's samples (~2 MB) do not
  auto filler = disk.fill();
  ASSERT_GE(filler.size(), 13u);
  for (int i = 0; i < 12; ++i) {
    fs::remove(filler.back());
    filler.pop_back();
  }
  b = api(p, "POST", "/api/batches",
          json({{"scenarios", {"paper_marks_inboard"}}, {"duration", 300}, {"identify", false},
                {"sweep", {{"K_P", {1.0, 2.0}}}}})
              .dump());
  if (b.status != 201) {
    // the batch itself could not be stored: refused with a storage code, not 500 internal
    EXPECT_EQ(b.status, 503) << b.body;
    EXPECT_TRUE(b.body_json()["error"]["code"] == "storage_full" ||
                b.body_json()["error"]["code"] == "storage_unavailable")
        << b.body;
    GTEST_SKIP() << "the batch request did not fit on the disk: " << b.body;
  }
  const std::string target = "/api/batches/" + b.body_json()["id"].dump();
  // the first job fails on the disk; while it stays full, outcomes that cannot be written wait
  // in the worker (the job shows running); with space again they are written and the batch ends
  json during;
  for (int i = 0; i < 300; ++i) {
    during = api(p, "GET", target).body_json();
    if (during["counts"]["simulate"]["failed"].get<int>() >= 1) break;
    std::this_thread::sleep_for(100ms);
  }
  ASSERT_GE(during["counts"]["simulate"]["failed"].get<int>(), 1) << during.dump().substr(0, 600);
  std::this_thread::sleep_for(2s);
  for (const auto& f : filler) fs::remove(f);
  filler.clear();
  const json over = poll_batch(target);
  ASSERT_EQ(over["status"], "failed") << over.dump().substr(0, 800) << "\n" << server.log();
  ASSERT_TRUE(over["error"].is_string());
  const std::string reason = over["error"];
  // the first job that failed: its run could not be stored
  EXPECT_NE(reason.find(": storage: the run could not be stored (the disk is full)"), std::string::npos) << reason;
  std::printf("full disk, batch: status %s, error \"%s\"\n", over["status"].get<std::string>().c_str(),
              reason.c_str());
  // every job ended (none stuck running); every run listed completed is whole
  EXPECT_EQ(over["counts"]["simulate"]["running"], 0);
  EXPECT_EQ(over["counts"]["simulate"]["queued"], 0);
  for (const auto& f : filler) fs::remove(f);
  const json runs = api(p, "GET", "/api/runs?limit=100").body_json();
  for (const auto& r : runs["runs"]) {
    const HttpResult full = api(p, "GET", "/api/runs/" + r["id"].get<std::string>());
    ASSERT_EQ(full.status, 200) << full.body;
    const json doc = full.body_json();
    if (doc["status"] == "completed")
      EXPECT_EQ(double(doc["samples"]["t"].size()), std::round(doc["duration"].get<double>() / 0.1)) << r["id"];
    else  // failed; or still running where even marking it failed did not fit (interrupted at the next start)
      EXPECT_TRUE(doc["status"] == "failed" || doc["status"] == "running") << doc.dump().substr(0, 300);
  }
  // the worker said it once per trouble, not several times a second
  const std::string log = server.log();
  std::size_t claims = 0;
  for (std::size_t at = log.find("cannot claim"); at != std::string::npos; at = log.find("cannot claim", at + 1)) ++claims;
  EXPECT_LE(claims, 5u) << log;
}

// `rovlab serve` on DIR, waited for its exit (at most timeout); its status and stderr
std::pair<int, std::string> serve_exit(const fs::path& dir, std::vector<std::string> extra = {},
                                       std::chrono::seconds timeout = 30s) {
  const fs::path err = dir.parent_path() / "serve-stderr.txt";
  const std::string exe = std::string(ROVLAB_BINARY_DIR) + "/server/rovlab";
  std::vector<std::string> args = {exe, "serve", "--port", "0", "--data-dir", dir.string(), "--admin-key", kKey};
  args.insert(args.end(), extra.begin(), extra.end());
  const pid_t pid = fork();
  if (pid == 0) {
    const int fd = ::open(err.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0600);
    dup2(fd, 2);
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    execv(exe.c_str(), argv.data());
    _exit(127);
  }
  int status = 0;
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (waitpid(pid, &status, WNOHANG) == 0) {
    if (std::chrono::steady_clock::now() > deadline) {
      ::kill(pid, SIGKILL);
      waitpid(pid, &status, 0);
      return {-1, "still running"};
    }
    std::this_thread::sleep_for(20ms);
  }
  std::ifstream in(err);
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, std::string((std::istreambuf_iterator<char>(in)), {})};
}

TEST(FaultStorage, ATruncatedDatabaseIsRefusedAtStartWithItsExitCode) {
  TempDir dir;
  const fs::path data = dir.path() / "data";
  fs::create_directories(data);
  seed_completed_run(data, "seeded-300", 300.0);
  {
    // the healthy file passes the quick and the full check
    ServerProcess ok(data, {"--admin-key", kKey, "--workers", "0", "--check-db"});
    EXPECT_EQ(http(ok.port(), "GET", "/api/health").body_json()["database"]["status"], "ok");
    ASSERT_EQ(ok.stop(), 0);
  }
  const fs::path db = data / "rovlab.db";
  fs::remove(data / "rovlab.db-wal");
  fs::remove(data / "rovlab.db-shm");
  const auto size = fs::file_size(db);
  ASSERT_GT(size, 200000u);
  fs::resize_file(db, size / 2);
  for (const auto& extra : {std::vector<std::string>{}, std::vector<std::string>{"--check-db"}}) {
    const auto [code, err] = serve_exit(data, extra);
    EXPECT_EQ(code, 3) << err;
    EXPECT_NE(err.find("the database is damaged"), std::string::npos) << err;
    EXPECT_NE(err.find(db.string()), std::string::npos) << err;
    EXPECT_NE(err.find("backup"), std::string::npos) << err;
    std::printf("truncated database (%s): exit %d, %s", extra.empty() ? "quick_check" : "--check-db", code,
                err.c_str());
  }
}

}  // namespace
}  // namespace rovlab::test

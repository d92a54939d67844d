// Tests of live::IoPool (server/include/rovlab/live/io_pool.hpp): sessions placed on the I/O
// threads' contexts by the number each holds (packed up to a limit, then the fewest), whatever the
// connections do; every context runs on a thread of its own until released.
#include <gtest/gtest.h>

#include <atomic>
#include <boost/asio/executor_work_guard.hpp>
#include <chrono>
#include <mutex>
#include <boost/asio/post.hpp>
#include <memory>
#include <set>
#include <thread>
#include <vector>

#include "rovlab/live/io_pool.hpp"

namespace rovlab::live {
namespace {

TEST(IoPool, ASessionGoesToTheContextWithTheFewestSessionsWhateverTheConnectionsTook) {
  IoPool pool(2);
  std::vector<std::unique_ptr<IoPool::Lease>> leases;
  std::vector<boost::asio::io_context*> of;
  for (int i = 0; i < 6; ++i) {
    (void)pool.next();  // a connection in turn before each session, as a client POSTing on a new one
    leases.push_back(std::make_unique<IoPool::Lease>(pool));
    of.push_back(&leases.back()->context());
  }
  // 3 and 3, alternating
  for (int i = 0; i < 6; ++i) EXPECT_EQ(of[std::size_t(i)], of[std::size_t(i % 2)]) << i;
  EXPECT_NE(of[0], of[1]);
  // two sessions of the first context end: the next two go there
  leases[0].reset();
  leases[2].reset();
  IoPool::Lease a(pool), b(pool);
  EXPECT_EQ(&a.context(), of[0]);
  EXPECT_EQ(&b.context(), of[0]);
  IoPool::Lease c(pool);  // 3 and 3 again: the first with the fewest, in order
  EXPECT_EQ(&c.context(), of[0]);
}

// packing (the server's --pack-sessions): the first context with room, in order, then the fewest
TEST(IoPool, SessionsFillAContextUpToThePackBeforeTheNextThenGoToTheFewest) {
  IoPool pool(3, 2);
  std::vector<std::unique_ptr<IoPool::Lease>> leases;
  std::vector<boost::asio::io_context*> of;
  auto lease = [&] {
    (void)pool.next();  // the connections' turns do not matter
    leases.push_back(std::make_unique<IoPool::Lease>(pool));
    of.push_back(&leases.back()->context());
  };
  for (int i = 0; i < 6; ++i) lease();
  // two each, context by context
  EXPECT_EQ(of[1], of[0]);
  EXPECT_EQ(of[3], of[2]);
  EXPECT_EQ(of[5], of[4]);
  EXPECT_EQ(std::set<boost::asio::io_context*>(of.begin(), of.end()).size(), 3u);
  EXPECT_EQ(of[0], &pool.main());  // the first context is the first filled
  // every context full: the one with the fewest, the first of them in order
  for (int i = 0; i < 3; ++i) lease();
  EXPECT_EQ(of[6], of[0]);
  EXPECT_EQ(of[7], of[2]);
  EXPECT_EQ(of[8], of[4]);
  // room again on the second context (its two sessions end): the next session goes there, though
  // the first has room for none and the third none either
  leases[2].reset();
  leases[3].reset();
  lease();
  EXPECT_EQ(of[9], of[2]);
  // and once the first has room, it comes first again
  leases[0].reset();
  leases[1].reset();
  leases[6].reset();
  lease();
  EXPECT_EQ(of[10], of[0]);
}

TEST(IoPool, APackOfZeroAlwaysTakesTheFewest) {
  IoPool pool(2, 0);
  IoPool::Lease a(pool), b(pool);
  EXPECT_NE(&a.context(), &b.context());
}

TEST(IoPool, EveryContextRunsOnAThreadOfItsOwnUntilReleased) {
  IoPool pool(3);
  std::vector<std::unique_ptr<IoPool::Lease>> leases;
  for (int i = 0; i < 3; ++i) leases.push_back(std::make_unique<IoPool::Lease>(pool));
  std::mutex m;
  std::set<std::thread::id> threads;
  std::atomic<int> ran{0}, on_thread{0};
  // the first context runs dry by itself: in the server its own work (signals, the listener) keeps
  // it; here a guard does
  auto main_work = boost::asio::make_work_guard(pool.main());
  std::thread runner([&] { pool.run([&](bool) { ++on_thread; }); });
  // the contexts without work stay up (their guards) until release(): work posted later still runs
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  for (auto& l : leases)
    boost::asio::post(l->context(), [&] {
      std::lock_guard lock(m);
      threads.insert(std::this_thread::get_id());
      ++ran;
    });
  for (int i = 0; i < 200 && ran.load() < 3; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  EXPECT_EQ(ran.load(), 3);
  main_work.reset();
  pool.release();  // the others end with their work
  runner.join();
  EXPECT_EQ(threads.size(), 3u);
  EXPECT_EQ(on_thread.load(), 3);
}

}  // namespace
}  // namespace rovlab::live

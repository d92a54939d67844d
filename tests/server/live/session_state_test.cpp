// The live session's lifecycle (SessionMachine) in-process: no Asio, no socket, no sleep. The
// test owns the clock (a time point it advances) and the peer (a fake SessionActions that keeps
// what the session sends, closes and asks for), and walks the transitions of api/PROTOCOL.md's
// "Session states, events and timeouts".
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "rovlab/live/session_state.hpp"

namespace rovlab::live {
namespace {

using M = SessionMachine::Message;
using C = SessionMachine::Checkpoint;

// the injected clock: time moves only when the test says so
struct TestClock {
  Clock::time_point now{};  // steady clock epoch
  void advance(double s) { now += std::chrono::nanoseconds(std::int64_t(s * 1e9)); }
};

// the fake peer and session: records every action the machine asks for
struct FakePeer : SessionActions {
  std::vector<nlohmann::json> sent;     // messages to the client, parsed
  std::vector<std::uint16_t> closes;    // policy closes
  int lost = 0, dropped = 0, released = 0;
  std::vector<Ending> ends;             // ended(): the session stored the run
  bool drain = false;                   // ended() answers: last frames still to show

  void send(std::string text) override { sent.push_back(nlohmann::json::parse(text)); }
  void close(std::uint16_t code, const char*) override { closes.push_back(code); }
  void lose_peer(bool drop) override {
    ++lost;
    dropped += drop ? 1 : 0;
  }
  void release_peer() override { ++released; }
  bool ended(const Ending& e) override {
    ends.push_back(e);
    return drain;
  }
  // the codes of the error messages sent, in order
  std::vector<std::string> error_codes() const {
    std::vector<std::string> out;
    for (const auto& m : sent)
      if (m.at("type") == "error") out.push_back(m.at("code").get<std::string>());
    return out;
  }
};

SessionTimeouts timeouts(double grace = 10) {
  SessionTimeouts t;
  t.idle_timeout = 120;
  t.reconnect_grace = grace;
  t.stall_timeout = 5;
  return t;
}

// a machine with a client attached, optionally started
struct Fixture {
  TestClock clock;
  FakePeer peer;
  SessionMachine sm;
  explicit Fixture(double grace = 10, bool start = true) : sm(timeouts(grace), peer, clock.now) {
    sm.open(clock.now);
    EXPECT_TRUE(sm.attach(clock.now, 0.0));
    if (start) {
      EXPECT_TRUE(sm.message(clock.now, M::kStart));
    }
  }
};

TEST(SessionMachine, StartRunsAndStopCompletes) {
  Fixture f(10, false);
  EXPECT_EQ(f.sm.phase(), Phase::kReady);
  EXPECT_EQ(f.sm.state(), State::kReady);
  EXPECT_TRUE(f.sm.message(f.clock.now, M::kStart));
  EXPECT_EQ(f.sm.phase(), Phase::kRunning);
  EXPECT_EQ(f.sm.state(), State::kRunning);
  f.clock.advance(3);
  EXPECT_FALSE(f.sm.message(f.clock.now, M::kStop));  // the machine ends it; nothing for the glue
  ASSERT_EQ(f.peer.ends.size(), 1u);
  EXPECT_EQ(f.peer.ends[0].status, "completed");
  EXPECT_FALSE(f.peer.ends[0].error);
  EXPECT_EQ(f.peer.ends[0].close_code, 1000);
  EXPECT_EQ(f.sm.phase(), Phase::kStoring);
  EXPECT_EQ(f.sm.state(), State::kEnded);
  EXPECT_FALSE(f.sm.deadline());  // no timeout once ending
  f.sm.done();
  EXPECT_EQ(f.sm.phase(), Phase::kEnded);
  EXPECT_TRUE(f.peer.sent.empty());
}

TEST(SessionMachine, DoubleStartIsRefusedAndDoubleStopEndsOnce) {
  Fixture f;
  EXPECT_FALSE(f.sm.message(f.clock.now, M::kStart));
  EXPECT_EQ(f.peer.error_codes(), std::vector<std::string>{"invalid_message"});
  EXPECT_EQ(f.peer.sent.back().at("field"), "/type");
  EXPECT_EQ(f.sm.phase(), Phase::kRunning);

  EXPECT_FALSE(f.sm.message(f.clock.now, M::kStop));
  EXPECT_FALSE(f.sm.message(f.clock.now, M::kStop));  // already storing: told it has ended
  EXPECT_EQ(f.peer.ends.size(), 1u);
  EXPECT_EQ(f.peer.error_codes(), (std::vector<std::string>{"invalid_message", "session_ended"}));
  // an abort or a second finish after the end changes nothing
  f.sm.abort();
  f.sm.finish("failed", "late");
  EXPECT_EQ(f.peer.ends.size(), 1u);
  EXPECT_EQ(f.sm.end()->status, "completed");
}

TEST(SessionMachine, StopBeforeStartAbortsWithoutARun) {
  Fixture f(10, false);
  EXPECT_FALSE(f.sm.message(f.clock.now, M::kStop));
  ASSERT_EQ(f.peer.ends.size(), 1u);
  EXPECT_EQ(f.peer.ends[0].status, "aborted");
}

TEST(SessionMachine, InputBeforeStartIsHeldAndAfterTheEndRefused) {
  Fixture f(10, false);
  // before the start an input is recorded (at t_sim = 0, by the glue) and the state stays ready
  EXPECT_TRUE(f.sm.message(f.clock.now, M::kInput));
  EXPECT_EQ(f.sm.phase(), Phase::kReady);
  EXPECT_TRUE(f.sm.message(f.clock.now, M::kStart));
  EXPECT_TRUE(f.sm.message(f.clock.now, M::kInput));
  EXPECT_TRUE(f.sm.message(f.clock.now, M::kPing));
  f.sm.message(f.clock.now, M::kStop);
  // once storing, inputs and pings are refused with session_ended
  EXPECT_FALSE(f.sm.message(f.clock.now, M::kInput));
  EXPECT_FALSE(f.sm.message(f.clock.now, M::kPing));
  EXPECT_EQ(f.peer.error_codes(), (std::vector<std::string>{"session_ended", "session_ended"}));
  // and no connection attaches to an ended session
  EXPECT_FALSE(f.sm.attach(f.clock.now, 1.0));
}

TEST(SessionMachine, WhileTheLastFramesDrainInputsAreStillRecorded) {
  Fixture f;
  f.peer.drain = true;
  f.sm.finish("completed", std::nullopt);  // the scenario's end
  EXPECT_EQ(f.sm.phase(), Phase::kDraining);
  EXPECT_EQ(f.sm.state(), State::kEnded);
  EXPECT_TRUE(f.sm.message(f.clock.now, M::kInput));
  EXPECT_FALSE(f.sm.message(f.clock.now, M::kStop));  // ignored, not an error
  EXPECT_TRUE(f.peer.error_codes().empty());
  // a shutdown while draining stores it now, as completed
  EXPECT_TRUE(f.sm.interrupt());
  EXPECT_EQ(f.sm.end()->status, "completed");
  f.sm.storing();
  EXPECT_EQ(f.sm.phase(), Phase::kStoring);
}

TEST(SessionMachine, ADisconnectWithinTheGraceIsOneRunWithAGap) {
  Fixture f;
  f.clock.advance(4);
  f.sm.message(f.clock.now, M::kInput);  // the client's last message, at t_sim = 4
  f.clock.advance(1);
  f.sm.detach(f.clock.now, 5.0);  // noticed 1 s later
  EXPECT_EQ(f.sm.phase(), Phase::kDetached);
  EXPECT_EQ(f.sm.state(), State::kRunning);
  EXPECT_EQ(f.peer.lost, 1);
  EXPECT_EQ(f.peer.dropped, 0);
  EXPECT_EQ(f.peer.released, 1);  // a reconnect may take the slot
  ASSERT_EQ(f.sm.gaps().size(), 1u);
  EXPECT_DOUBLE_EQ(f.sm.gaps()[0].t_start, 4.0);
  EXPECT_FALSE(f.sm.gaps()[0].t_end);
  EXPECT_EQ(f.sm.gaps()[0].reason, "disconnected");
  // the timer wakes for the grace's end; before it nothing happens
  EXPECT_EQ(*f.sm.deadline(), f.clock.now + std::chrono::seconds(10));
  f.clock.advance(9);
  EXPECT_FALSE(f.sm.timer(f.clock.now, 14.0));
  EXPECT_TRUE(f.sm.attach(f.clock.now, 14.0));
  EXPECT_EQ(f.sm.phase(), Phase::kRunning);
  ASSERT_EQ(f.sm.gaps().size(), 1u);
  EXPECT_DOUBLE_EQ(*f.sm.gaps()[0].t_end, 14.0);
  EXPECT_TRUE(f.peer.ends.empty());  // one run, still going
  // the grace is over: the idle timeout counts again from the reconnect
  EXPECT_EQ(*f.sm.deadline(), f.clock.now + std::chrono::seconds(120));
  f.clock.advance(30);
  EXPECT_FALSE(f.sm.timer(f.clock.now, 44.0));
  EXPECT_TRUE(f.peer.ends.empty());
}

TEST(SessionMachine, PastTheGraceTheRunEndsAbortedWithTheGapOpen) {
  Fixture f;
  f.clock.advance(2);
  f.sm.detach(f.clock.now, 2.0);
  f.clock.advance(10);
  EXPECT_TRUE(f.sm.timer(f.clock.now, 12.0));
  ASSERT_EQ(f.peer.ends.size(), 1u);
  EXPECT_EQ(f.peer.ends[0].status, "aborted");
  EXPECT_EQ(f.peer.ends[0].error, "the client did not reconnect within 10 s");
  ASSERT_EQ(f.sm.gaps().size(), 1u);
  EXPECT_FALSE(f.sm.gaps()[0].t_end);
  EXPECT_FALSE(f.sm.attach(f.clock.now, 12.0));  // too late
}

TEST(SessionMachine, WithoutAGraceADisconnectEndsTheRunAtOnce) {
  Fixture f(0);
  f.clock.advance(2);
  f.sm.detach(f.clock.now, 2.0);
  ASSERT_EQ(f.peer.ends.size(), 1u);
  EXPECT_EQ(f.peer.ends[0].status, "aborted");
  EXPECT_EQ(f.peer.ends[0].error, "the client disconnected");
  EXPECT_EQ(f.sm.gaps().size(), 1u);
}

TEST(SessionMachine, AConnectionClosedForAPolicyViolationEndsTheRunWithoutGrace) {
  Fixture f;
  f.sm.refuse(1008, "input rate exceeded");
  EXPECT_EQ(f.peer.closes, std::vector<std::uint16_t>{1008});
  EXPECT_TRUE(f.sm.refusing());
  f.sm.detach(f.clock.now, 1.0);
  ASSERT_EQ(f.peer.ends.size(), 1u);
  EXPECT_EQ(f.peer.ends[0].status, "aborted");
  EXPECT_TRUE(f.sm.gaps().empty());
}

TEST(SessionMachine, AReadySessionLosesItsConnectionAndStaysReady) {
  Fixture f(10, false);
  f.sm.detach(f.clock.now, 0.0);
  EXPECT_EQ(f.sm.phase(), Phase::kReady);
  EXPECT_EQ(f.peer.released, 1);
  EXPECT_EQ(f.peer.lost, 0);
  EXPECT_TRUE(f.sm.attach(f.clock.now, 0.0));
  EXPECT_TRUE(f.sm.gaps().empty());
}

TEST(SessionMachine, AClientThatAckedAndFellSilentIsDroppedAsStalled) {
  Fixture f;
  f.clock.advance(1);
  f.sm.message(f.clock.now, M::kInput);
  f.clock.advance(1);
  f.sm.ack(f.clock.now);  // at t_sim = 2, the last thing heard
  f.clock.advance(4.5);
  EXPECT_FALSE(f.sm.timer(f.clock.now, 6.5));  // within the stall timeout
  EXPECT_EQ(f.peer.lost, 0);
  f.clock.advance(0.5);
  EXPECT_FALSE(f.sm.timer(f.clock.now, 7.0));  // detached, not ended
  EXPECT_EQ(f.peer.dropped, 1);                // cut without a close handshake
  EXPECT_EQ(f.sm.phase(), Phase::kDetached);
  ASSERT_EQ(f.sm.gaps().size(), 1u);
  EXPECT_EQ(f.sm.gaps()[0].reason, "stalled");
  EXPECT_DOUBLE_EQ(f.sm.gaps()[0].t_start, 2.0);
  // a client that never acked is not stalled by silence: the idle timeout applies
  Fixture g;
  g.clock.advance(60);
  EXPECT_FALSE(g.sm.timer(g.clock.now, 60.0));
  EXPECT_EQ(g.peer.lost, 0);
}

TEST(SessionMachine, AStallWithoutAGraceEndsTheRun) {
  Fixture f(0);
  f.sm.ack(f.clock.now);
  f.clock.advance(5);
  EXPECT_TRUE(f.sm.timer(f.clock.now, 5.0));
  ASSERT_EQ(f.peer.ends.size(), 1u);
  EXPECT_EQ(f.peer.ends[0].error, "the client stalled");
}

TEST(SessionMachine, AnIdleClientEndsTheSessionWithIdleTimeout) {
  Fixture f(10, false);
  f.clock.advance(100);
  f.sm.message(f.clock.now, M::kPing);
  EXPECT_EQ(*f.sm.deadline(), f.clock.now + std::chrono::seconds(120));
  f.clock.advance(119);
  EXPECT_FALSE(f.sm.timer(f.clock.now, 0.0));
  f.clock.advance(1);
  EXPECT_TRUE(f.sm.timer(f.clock.now, 0.0));
  EXPECT_EQ(f.peer.error_codes(), std::vector<std::string>{"idle_timeout"});
  ASSERT_EQ(f.peer.ends.size(), 1u);
  EXPECT_EQ(f.peer.ends[0].status, "aborted");
  EXPECT_EQ(f.peer.ends[0].close_code, 4000);
}

TEST(SessionMachine, CheckpointFailuresAreRetriedThenTheRunEndsFailed) {
  Fixture f;
  EXPECT_TRUE(f.sm.checkpoint_due(f.clock.now, true));
  ASSERT_TRUE(f.sm.begin_checkpoint());
  EXPECT_FALSE(f.sm.begin_checkpoint());  // one in flight at a time
  EXPECT_EQ(f.sm.checkpoint_done(f.clock.now, false), C::kRetry);
  EXPECT_EQ(*f.sm.retry_at(), f.clock.now + std::chrono::milliseconds(250));
  EXPECT_EQ(*f.sm.deadline(), *f.sm.retry_at());  // the timer wakes for the retry
  // a checkpoint instant meanwhile waits for the retry, which carries its samples
  EXPECT_FALSE(f.sm.checkpoint_due(f.clock.now, true));
  f.clock.advance(0.2);
  EXPECT_FALSE(f.sm.checkpoint_due(f.clock.now, false));
  f.clock.advance(0.05);
  EXPECT_TRUE(f.sm.checkpoint_due(f.clock.now, false));
  ASSERT_TRUE(f.sm.begin_checkpoint());
  EXPECT_FALSE(f.sm.retry_at());
  EXPECT_EQ(f.sm.checkpoint_done(f.clock.now, false), C::kRetry);
  EXPECT_EQ(*f.sm.retry_at(), f.clock.now + std::chrono::milliseconds(500));  // doubled
  f.clock.advance(0.5);
  ASSERT_TRUE(f.sm.begin_checkpoint());
  EXPECT_TRUE(f.peer.ends.empty());
  EXPECT_EQ(f.sm.checkpoint_done(f.clock.now, false), C::kFailed);  // the third failure
  EXPECT_EQ(f.peer.error_codes(), std::vector<std::string>{"storage_failed"});
  ASSERT_EQ(f.peer.ends.size(), 1u);
  EXPECT_EQ(f.peer.ends[0].status, "failed");
  EXPECT_EQ(f.peer.ends[0].error, "storage failed: a checkpoint of the run failed 3 times");
  EXPECT_EQ(f.peer.ends[0].close_code, 1011);
  EXPECT_FALSE(f.sm.begin_checkpoint());  // no checkpoint once ending
}

TEST(SessionMachine, ASuccessfulCheckpointResetsTheFailureCount) {
  Fixture f;
  for (int round = 0; round < 3; ++round) {
    ASSERT_TRUE(f.sm.begin_checkpoint());
    EXPECT_EQ(f.sm.checkpoint_done(f.clock.now, false), C::kRetry);
    ASSERT_TRUE(f.sm.begin_checkpoint());
    EXPECT_EQ(f.sm.checkpoint_done(f.clock.now, true), C::kStored);
  }
  EXPECT_TRUE(f.peer.ends.empty());
  // no checkpoint before the start
  Fixture g(10, false);
  EXPECT_FALSE(g.sm.begin_checkpoint());
}

TEST(SessionMachine, ACheckpointFailingWhileTheRunEndsIsLeftToTheFinalWrite) {
  Fixture f;
  ASSERT_TRUE(f.sm.begin_checkpoint());
  EXPECT_EQ(f.sm.checkpoint_done(f.clock.now, false), C::kRetry);
  ASSERT_TRUE(f.sm.begin_checkpoint());
  EXPECT_EQ(f.sm.checkpoint_done(f.clock.now, false), C::kRetry);
  f.clock.advance(0.5);
  ASSERT_TRUE(f.sm.begin_checkpoint());
  f.sm.message(f.clock.now, M::kStop);  // the run ends while the write is in flight
  EXPECT_TRUE(f.sm.checkpoint_in_flight());
  EXPECT_EQ(f.sm.checkpoint_done(f.clock.now, false), C::kGaveUp);
  ASSERT_EQ(f.peer.ends.size(), 1u);
  EXPECT_EQ(f.peer.ends[0].status, "completed");
}

TEST(SessionMachine, InterruptTellsTheClientAndEndsInterrupted) {
  Fixture f;
  EXPECT_FALSE(f.sm.interrupt());
  EXPECT_EQ(f.peer.error_codes(), std::vector<std::string>{"shutting_down"});
  ASSERT_EQ(f.peer.ends.size(), 1u);
  EXPECT_EQ(f.peer.ends[0].status, "interrupted");
  EXPECT_EQ(f.peer.ends[0].close_code, 1012);
  EXPECT_FALSE(f.sm.interrupt());  // a second shutdown: nothing more
  EXPECT_EQ(f.peer.ends.size(), 1u);
}

}  // namespace
}  // namespace rovlab::live

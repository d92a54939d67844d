// A live session's lifecycle as one explicit state machine, without Asio, a Simulation or a
// database: ready -> running -> (detached, within the reconnect grace) -> draining -> storing ->
// ended, with the connection's timeouts (idle, stall, reconnect grace) and the checkpoint retry.
// LiveSession (live.hpp) feeds it the events it sees, each with the time it happened (the
// injected clock: a test passes its own), and carries out what it asks through SessionActions
// (a test's fake peer reads them). The table it implements is api/PROTOCOL.md, "Session states,
// events and timeouts".
#pragma once

#include <chrono>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace rovlab::live {

using Clock = std::chrono::steady_clock;

// the state a client and the registry see (hello, status, POST /api/sessions)
enum class State { kReady, kRunning, kEnded };
const char* to_string(State s);

// the lifecycle, finer than State
enum class Phase {
  kReady,     // no run yet; a client may connect, disconnect and connect again
  kRunning,   // the run ticks with a client attached
  kDetached,  // the run ticks without a client, the stick at zero: the reconnect grace
  kDraining,  // ended completed: the last video_delay of frames is still shown, inputs recorded
  kStoring,   // ended: the final write of the run is under way
  kEnded,     // the client was told (end, or close 1012); the session is gone
};
const char* to_string(Phase p);

// checkpoint writes tried at most this many times (the first and the retries) before the run
// ends as failed with storage_failed; the samples and inputs stay in hand until one succeeds
inline constexpr int kCheckpointAttempts = 3;
// the first retry's delay; each further one doubles it [s]
inline constexpr double kCheckpointRetryDelay = 0.25;

// WebSocket close codes used (PROTOCOL.md)
inline constexpr std::uint16_t kCloseNormal = 1000;
inline constexpr std::uint16_t kClosePolicy = 1008;
inline constexpr std::uint16_t kCloseTooBig = 1009;
inline constexpr std::uint16_t kCloseServerError = 1011;
inline constexpr std::uint16_t kCloseRestart = 1012;
inline constexpr std::uint16_t kCloseIdle = 4000;

// {"type":"error","code":...,"message":...}
std::string error_message(std::string_view code, std::string_view message,
                          std::string_view field = {});

// a stretch of a live run in which no client drove it: [t_start, t_end] of simulated time, the
// stick held at zero from the moment the loss was noticed (run document: live.gaps)
struct Gap {
  double t_start = 0;              // the last client message before the loss [s]
  std::optional<double> t_end;     // the reconnect; none if the run ended first [s]
  std::string reason;              // "disconnected" | "stalled"
};

// the connection's timeouts (Limits in live.hpp, from the serve flags)
struct SessionTimeouts {
  double idle_timeout = 120;     // no client message for this long ends the session [s]
  double reconnect_grace = 10;   // a lost client may come back within this; 0: none [s]
  double stall_timeout = 5;      // a client that acked frames and then fell silent [s]
};

// how the session ended
struct Ending {
  std::string status;                 // completed | aborted | failed | interrupted
  std::optional<std::string> error;   // why, for the run's record (failed) and the log
  std::uint16_t close_code = kCloseNormal;  // the WebSocket close code after end
};

// What the machine asks of its session. LiveSession carries these out on its strand; a test's
// fake records them.
class SessionActions {
 public:
  virtual ~SessionActions() = default;
  // a message to the attached client (none attached: dropped)
  virtual void send(std::string text) = 0;
  // closes the attached connection for a policy reason (code 1008, 1009)
  virtual void close(std::uint16_t code, const char* reason) = 0;
  // the attached connection no longer drives the run: forget it and hold the stick at zero;
  // drop: cut it at once (it stalled), no close handshake
  virtual void lose_peer(bool drop) = 0;
  // a new connection may reserve the session (the upgrade's one-connection slot is free)
  virtual void release_peer() = 0;
  // the session ended: store the run. Returns true if the last frames are still to be shown
  // first (then the machine drains until storing() is called)
  virtual bool ended(const Ending& e) = 0;
};

// The lifecycle. Every event takes now, the time it happened on the session's steady clock, and
// t_sim, the run's simulated time then [s], where it matters.
class SessionMachine {
 public:
  // a client message, after the glue checked its rate and parsed it (frame_ack: ack())
  enum class Message { kInput, kStart, kStop, kPing };
  // what became of a checkpoint write
  enum class Checkpoint {
    kStored,  // written: its samples and inputs count as stored
    kRetry,   // failed; kept in hand, retried at retry_at()
    kFailed,  // failed kCheckpointAttempts times: the run ended failed (storage_failed)
    kGaveUp,  // failed while the run was already ending: the final write carries them
  };

  SessionMachine(SessionTimeouts t, SessionActions& actions, Clock::time_point now);

  Phase phase() const { return phase_; }
  State state() const;
  bool ending() const { return phase_ >= Phase::kDraining; }
  bool attached() const { return attached_; }
  // a policy close was asked: later messages are ignored
  bool refusing() const { return refusing_; }
  const std::vector<Gap>& gaps() const { return gaps_; }
  // the end, once there is one
  const std::optional<Ending>& end() const { return end_; }

  // the registry accepted the session: the idle timeout counts from now
  void open(Clock::time_point now);
  // a connection is up; false if the session has ended (the glue tells it so and closes it).
  // Within the grace this is the client back: running again, its gap closed at t_sim.
  bool attach(Clock::time_point now, double t_sim);
  // the attached connection went away: while running the grace begins (a gap opens at the
  // client's last message) or, for a connection the server closed, the run ends aborted
  void detach(Clock::time_point now, double t_sim);
  // a client message; true if the glue acts on it (records the input, starts the run's clock,
  // answers the ping). start when not ready and anything once ended are answered here
  bool message(Clock::time_point now, Message m);
  // a frame_ack (it counts for the stall timeout, also after the end)
  void ack(Clock::time_point now);
  // the glue refused the connection (message rate, size): close it, ignore what follows
  void refuse(std::uint16_t code, const char* reason);
  // the timer fired: the grace, the stall and the idle timeouts. True if the session ended here
  bool timer(Clock::time_point now, double t_sim);
  // the next instant the timer must fire for the machine; none once ending
  std::optional<Clock::time_point> deadline() const;

  // ends the session (no-op once ending): stop, the scenario's end, a numerical failure
  void finish(std::string status, std::optional<std::string> error,
              std::uint16_t close_code = kCloseNormal);
  // DELETE /api/sessions/{id}
  void abort() { finish("aborted", std::nullopt); }
  // server shutdown: tells the client and ends interrupted (close 1012). True if a completed
  // session was draining its last frames: the glue stores it now
  bool interrupt();
  // the final write begins (the frames drained, or none)
  void storing();
  // the client was told; the session is gone
  void done() { phase_ = Phase::kEnded; }

  // the checkpoint retry. due: whether a checkpoint is to be written at this tick (interval:
  // the tick crossed a checkpoint instant); begin: the write starts (false if not allowed now)
  bool checkpoint_due(Clock::time_point now, bool interval) const;
  bool begin_checkpoint();
  Checkpoint checkpoint_done(Clock::time_point now, bool ok);
  bool checkpoint_in_flight() const { return checkpoint_in_flight_; }
  const std::optional<Clock::time_point>& retry_at() const { return retry_at_; }
  void cancel_retry() { retry_at_.reset(); }

 private:
  void lose(Clock::time_point now, double t_sim, const char* reason, bool drop);
  bool run_ticking() const { return phase_ == Phase::kRunning || phase_ == Phase::kDetached; }

  SessionTimeouts timeouts_;
  SessionActions& act_;
  Phase phase_ = Phase::kReady;
  std::optional<Ending> end_;

  // the connection
  bool attached_ = false;
  bool refusing_ = false;
  Clock::time_point last_msg_;              // the last client message (not frame_ack)
  Clock::time_point last_ack_;              // the last frame_ack on this connection
  bool acks_seen_ = false;                  // this connection acknowledges frames
  std::optional<Clock::time_point> grace_until_;  // while detached
  std::vector<Gap> gaps_;

  // the checkpoint retry
  bool checkpoint_in_flight_ = false;
  int checkpoint_failures_ = 0;             // consecutive
  std::optional<Clock::time_point> retry_at_;
};

}  // namespace rovlab::live

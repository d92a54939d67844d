// The live session's lifecycle (session_state.hpp): every transition of api/PROTOCOL.md's
// "Session states, events and timeouts" table, in one place.
#include "rovlab/live/session_state.hpp"

#include <algorithm>
#include <cmath>

namespace rovlab::live {

namespace {

std::chrono::nanoseconds seconds_ns(double s) {
  return std::chrono::nanoseconds(std::llround(s * 1e9));
}

}  // namespace

const char* to_string(State s) {
  switch (s) {
    case State::kReady: return "ready";
    case State::kRunning: return "running";
    case State::kEnded: return "ended";
  }
  return "ended";
}

const char* to_string(Phase p) {
  switch (p) {
    case Phase::kReady: return "ready";
    case Phase::kRunning: return "running";
    case Phase::kDetached: return "detached";
    case Phase::kDraining: return "draining";
    case Phase::kStoring: return "storing";
    case Phase::kEnded: return "ended";
  }
  return "ended";
}

SessionMachine::SessionMachine(SessionTimeouts t, SessionActions& actions, Clock::time_point now)
    : timeouts_(t), act_(actions), last_msg_(now) {}

State SessionMachine::state() const {
  if (phase_ == Phase::kReady) return State::kReady;
  return run_ticking() ? State::kRunning : State::kEnded;
}

// ---- the connection ------------------------------------------------------------------------

void SessionMachine::open(Clock::time_point now) { last_msg_ = now; }

bool SessionMachine::attach(Clock::time_point now, double t_sim) {
  if (ending()) return false;
  attached_ = true;
  refusing_ = false;
  last_msg_ = now;
  acks_seen_ = false;
  if (phase_ == Phase::kDetached) {
    // the same client (its token) is back within the grace: the gap ends here
    grace_until_.reset();
    if (!gaps_.empty() && !gaps_.back().t_end) gaps_.back().t_end = t_sim;
    phase_ = Phase::kRunning;
  }
  return true;
}

void SessionMachine::detach(Clock::time_point now, double t_sim) {
  attached_ = false;
  if (phase_ == Phase::kRunning && refusing_) {
    // closed by the server for a policy violation (rate abuse, a message too big): no grace
    act_.release_peer();
    finish("aborted", "the client disconnected");
  } else if (phase_ == Phase::kRunning) {
    lose(now, t_sim, "disconnected", false);
  } else {
    act_.release_peer();
  }
}

void SessionMachine::lose(Clock::time_point now, double t_sim, const char* reason, bool drop) {
  // a run needs its person: without one the stick holds at zero and the stretch is recorded as
  // a gap; the client may come back within the grace, else the run ends as aborted
  attached_ = false;
  act_.lose_peer(drop);
  // the gap begins at the last message the client sent (after it, nobody drove the run), at
  // most at the present
  const auto last_heard = acks_seen_ ? std::max(last_msg_, last_ack_) : last_msg_;
  const double since_msg = std::chrono::duration<double>(now - last_heard).count();
  gaps_.push_back({std::clamp(t_sim - since_msg, 0.0, t_sim), std::nullopt, reason});
  act_.release_peer();  // from now on a reconnect may take the slot
  if (timeouts_.reconnect_grace <= 0) {
    finish("aborted", std::string("the client ") + reason);
    return;
  }
  grace_until_ = now + seconds_ns(timeouts_.reconnect_grace);
  phase_ = Phase::kDetached;
}

bool SessionMachine::message(Clock::time_point now, Message m) {
  if (ending()) {
    // while the last frames of a completed run are shown, inputs are still recorded
    if (phase_ == Phase::kDraining && m == Message::kInput) return true;
    if (phase_ == Phase::kDraining && m == Message::kStop) return false;
    act_.send(error_message("session_ended", "the session has ended"));
    return false;
  }
  last_msg_ = now;
  switch (m) {
    case Message::kInput:  // before the start too: such inputs belong to t_sim = 0
    case Message::kPing:
      return true;
    case Message::kStart:
      if (phase_ != Phase::kReady) {
        act_.send(error_message("invalid_message", "the session has already started", "/type"));
        return false;
      }
      phase_ = Phase::kRunning;
      return true;
    case Message::kStop:
      finish(run_ticking() ? "completed" : "aborted", std::nullopt);
      return false;
  }
  return false;
}

void SessionMachine::ack(Clock::time_point now) {
  acks_seen_ = true;
  last_ack_ = now;
}

void SessionMachine::refuse(std::uint16_t code, const char* reason) {
  refusing_ = true;
  if (attached_) act_.close(code, reason);
}

bool SessionMachine::timer(Clock::time_point now, double t_sim) {
  if (ending()) return false;
  if (grace_until_) {
    if (now < *grace_until_) return false;
    finish("aborted", "the client did not reconnect within " +
                          std::to_string(int(std::lround(timeouts_.reconnect_grace))) + " s");
    return true;
  }
  if (attached_ && acks_seen_ && phase_ == Phase::kRunning &&
      now - std::max(last_msg_, last_ack_) >= seconds_ns(timeouts_.stall_timeout)) {
    // frames go out and nothing comes back from a client that acknowledged them: it has
    // stopped (a frozen tab, a stopped process). Dropped like a lost connection.
    lose(now, t_sim, "stalled", true);
    return ending();
  }
  if (now - last_msg_ >= seconds_ns(timeouts_.idle_timeout)) {
    act_.send(error_message("idle_timeout", "no message from the client for " +
                                                std::to_string(int(timeouts_.idle_timeout)) + " s"));
    finish("aborted", "idle timeout", kCloseIdle);
    return true;
  }
  return false;
}

std::optional<Clock::time_point> SessionMachine::deadline() const {
  if (ending()) return std::nullopt;
  Clock::time_point next = grace_until_ ? *grace_until_ : last_msg_ + seconds_ns(timeouts_.idle_timeout);
  if (run_ticking() && retry_at_) next = std::min(next, *retry_at_);
  return next;
}

// ---- the end -------------------------------------------------------------------------------

void SessionMachine::finish(std::string status, std::optional<std::string> error,
                            std::uint16_t close_code) {
  if (ending()) return;
  grace_until_.reset();
  end_ = Ending{std::move(status), std::move(error), close_code};
  phase_ = Phase::kDraining;  // what ended() finds (the glue reads state() as ended)
  if (!act_.ended(*end_)) storing();
}

bool SessionMachine::interrupt() {
  if (!ending()) {
    // told first: inputs that arrive while the run is stored get session_ended after this
    act_.send(error_message("shutting_down", "the server is shutting down; the run is stored as interrupted"));
    finish("interrupted", std::nullopt, kCloseRestart);
    return false;
  }
  // a completed session showing its last frames: stored as completed, now
  return phase_ == Phase::kDraining;
}

void SessionMachine::storing() {
  if (phase_ == Phase::kDraining) phase_ = Phase::kStoring;
}

// ---- the checkpoint retry ------------------------------------------------------------------

bool SessionMachine::checkpoint_due(Clock::time_point now, bool interval) const {
  // a retry pending carries the samples of a checkpoint instant too
  if (interval) return !retry_at_;
  return retry_at_ && now >= *retry_at_;
}

bool SessionMachine::begin_checkpoint() {
  if (!run_ticking() || checkpoint_in_flight_) return false;
  retry_at_.reset();
  checkpoint_in_flight_ = true;
  return true;
}

SessionMachine::Checkpoint SessionMachine::checkpoint_done(Clock::time_point now, bool ok) {
  checkpoint_in_flight_ = false;
  if (ok) {
    checkpoint_failures_ = 0;
    return Checkpoint::kStored;
  }
  if (++checkpoint_failures_ < kCheckpointAttempts) {
    // kept in hand: the retry (after a short, doubling delay) carries them with what came since
    retry_at_ = now + seconds_ns(kCheckpointRetryDelay * double(1 << (checkpoint_failures_ - 1)));
    return Checkpoint::kRetry;
  }
  if (ending()) return Checkpoint::kGaveUp;
  const std::string what =
      "a checkpoint of the run failed " + std::to_string(kCheckpointAttempts) + " times";
  act_.send(error_message("storage_failed", "the server cannot store this run (" + what +
                                                "); it ends as failed with what was stored"));
  finish("failed", "storage failed: " + what, kCloseServerError);
  return Checkpoint::kFailed;
}

}  // namespace rovlab::live

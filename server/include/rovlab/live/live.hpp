// Live sessions: a Simulation driven by a person over a WebSocket, ticking at h on a drift-free
// schedule t_n = t_0 + n h on the session's own strand, sending frames video_delay after they were
// simulated, recording every input, checkpointing the run through the storage writer.
//
// The network layer (net_*) owns the sockets; a session talks to its connection only through
// Peer, and every call into a session is posted onto its strand.
#pragma once

#include <array>
#include <atomic>
#include <boost/asio/io_context.hpp>
#include <chrono>
#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "rovlab/core/simulation.hpp"
#include "rovlab/live/clock.hpp"
#include "rovlab/live/io_pool.hpp"
#include "rovlab/live/messages.hpp"
#include "rovlab/live/session_state.hpp"
#include "rovlab/storage/storage.hpp"

namespace rovlab::live {

// ---- tokens and ids ------------------------------------------------------------------------

// n bytes from the kernel's CSPRNG (getrandom(2)), hex-encoded; throws if it is unavailable
std::string random_hex(std::size_t n_bytes);
inline std::string make_token() { return random_hex(32); }  // 256 bits
inline std::string make_id() { return random_hex(8); }      // 64 bits, also the run id
// given == secret, in a time that depends only on the secret's length (public)
bool token_equal(std::string_view given, std::string_view secret);

// wall clock now [Unix ms, fractional]
double unix_ms();

// ---- rate limiting -------------------------------------------------------------------------

// token bucket: rate per second, burst tokens at most
class RateLimiter {
 public:
  RateLimiter(double rate, double burst) : rate_(rate), burst_(burst), tokens_(burst) {}
  bool allow(Clock::time_point now);

 private:
  double rate_, burst_, tokens_;
  std::optional<Clock::time_point> last_;
};

// ---- frames --------------------------------------------------------------------------------

// a pose at a display instant, interpolated between plant sub-steps
struct FramePose {
  std::int64_t k = 0;    // frame number, at t = k / frame_rate
  double t = 0;          // [s]
  Vec6 eta = Vec6::Zero();
};

// Turns the plant's sub-step states into poses at k / rate (linear interpolation; angles along
// the short way round). Sub-states must come in time order.
class FrameSampler {
 public:
  FrameSampler(double rate, const Vec6& eta0);
  // the frames that fall in (previous sub-state, s]; frame 0 (t = 0) comes with the first call
  void add(const SubState& s, std::vector<FramePose>& out);
  std::int64_t next_k() const { return next_k_; }

 private:
  double rate_;
  SubState prev_;
  std::int64_t next_k_ = 0;
};

// what a frame message carries besides the pose
struct FrameExtras {
  int marks_reached = 0;
  bool saturated = false;
  std::optional<double> delay_ms;  // measured effective delay, once known
  double t_server = 0;             // send time [Unix ms]
};

// the session's view of its scenario: compact, sent in hello and in the POST response
nlohmann::json scenario_view(const Scenario& s, double frame_rate);
// {"type":"frame",...} (PROTOCOL.md): marks as the session's camera sees them
std::string frame_message(const Scenario& s, const FramePose& f, const FrameExtras& x);
namespace detail {
// a frame's number: v with that many decimals (at most), trailing zeros trimmed, "-0" as "0",
// null for NaN and the infinities; append_fixed_to_chars is its reference (std::to_chars),
// append_fixed the fast one the frames use (live_frames_fast_test.cpp holds them together)
void append_fixed(std::string& out, double v, int precision);
void append_fixed_to_chars(std::string& out, double v, int precision);
}  // namespace detail
// error_message(code, message, field): session_state.hpp

// ---- configuration -------------------------------------------------------------------------

struct Limits {
  std::size_t max_sessions = 64;          // live sessions at once (503 server_full past it)
  std::size_t max_message = 8 * 1024;     // WebSocket message size [bytes]
  double input_rate = 120;                // input messages per second (burst: one second's worth)
  double idle_timeout = 120;              // no client message for this long ends a session [s]
  std::size_t send_queue = 16;            // messages queued per connection; old frames dropped
  // a running session whose connection drops (or stalls) waits this long for the same client
  // to reconnect, the stick at zero, before it ends as aborted; 0: it ends at once [s]
  double reconnect_grace = 10;
  // a running client that acknowledged frames and then sends nothing for this long while frames
  // go out (a frozen tab, a stopped process) is dropped, as if its connection had closed [s]
  double stall_timeout = 5;
};

// kCheckpointAttempts, kCheckpointRetryDelay: session_state.hpp

struct LiveConfig {
  double frame_rate = 30;           // frames per second of simulated time
  double checkpoint_interval = 5;   // [s] of simulated time between checkpoints
  // [s] of session time: a session's timer (its next tick, frame or timeout) is rounded up to the
  // next multiple of this on the steady clock, so that the deadlines of many sessions due within
  // one step fire in one wake-up of their I/O thread instead of one each (issue 17: at 300
  // sessions a third of the server's CPU was waking for single deadlines). A tick or frame is
  // then up to this late (half of it on average); 0: every deadline exact. Scaled like the rest of
  // a session's schedule: at time_scale k the step on the wall clock is timer_grid / k.
  double timer_grid = 0.001;
  // [s] of session time: the frame period is cut into round(1 / (frame_rate phase_slot)) slots
  // (at least one) of a lattice all sessions share, and a run starts at the first instant at or
  // after its start message from which its frames fall on the lattice; so the sessions of an I/O
  // thread send their frames, and read their acks, in a few bursts a period instead of at
  // scattered instants (issue 17: 100 sessions 1.04-1.11 -> 0.83-0.95 ms of CPU per
  // session-second). A run then starts up to one slot after the start message (its t_start says
  // when); 0: at once.
  double phase_slot = 0.004;
  Limits limits;
  // several servers on one database (docs/SCALING.md): this server's name, the prefix of its
  // session (and run) ids, "NAME-<16 hex>", so that a reverse proxy can route
  // /ws/sessions/NAME-* to it; and where its WebSockets are reached, the start of the ws_url it
  // answers (else a path on the host the client used). Empty: none.
  std::string instance_name;
  std::string public_url;
};

// a new session's (and its run's) id: "<instance name>-<16 hex>", or the 16 hex alone
inline std::string make_session_id(const LiveConfig& c) {
  return c.instance_name.empty() ? make_id() : c.instance_name + "-" + make_id();
}

// ---- the connection as the session sees it -------------------------------------------------

class Peer {
 public:
  virtual ~Peer() = default;
  // queues a text message; droppable ones (frames) may be dropped when the queue is full.
  // Thread-safe (dispatched onto the connection's strand: a call when the caller is on it).
  virtual void send(std::shared_ptr<const std::string> text, bool droppable) = 0;
  // closes with that code once what is queued before it has been written
  virtual void close(std::uint16_t code, std::string reason) = 0;
  // drops the connection at once (a client that stopped reading): no close handshake; the
  // connection then reports itself gone (LiveSession::detach)
  virtual void drop() = 0;
};

// the WebSocket close codes (kCloseNormal ...): session_state.hpp

class Registry;

// what sessions share; outlives every session
struct Services {
  IoPool& io;  // a new session takes a context by IoPool::Lease (packed, then the fewest)
  storage::Storage& storage;
  Registry& registry;
  LiveConfig config;
  // the jobs a run's end queues in its transaction, given the run's operator kind and end status
  // (the app layer's rule, app::jobs_on_end); unset: none
  std::function<std::vector<storage::QueuedJob>(const std::string& operator_kind, const std::string& status)>
      jobs_on_end;
};

// the outcome of an abort or a shutdown, once stored
struct EndResult {
  std::optional<std::string> run_id;  // none when the session never started
  std::string status;                 // completed | aborted | failed | interrupted
  bool stored = false;                // the final write succeeded
};

// The Asio side of a session: the strand, the timer, the Simulation, frames and the storage
// writes. Its lifecycle (state, connection timeouts, checkpoint retry) is the SessionMachine's;
// LiveSession is that machine's SessionActions.
class LiveSession : public std::enable_shared_from_this<LiveSession>, private SessionActions {
 public:
  using EndCallback = std::function<void(const EndResult&)>;

  // trial: the experiment and trial index the run records (storage::RunLink; its token is the
  // session's own, set here). time_scale k >= 1: the session clock runs k times real time (sim
  // time advances k s per wall second; ticks, frames and the video delay all on that clock;
  // admin-only, for scripted operators: POST /api/sessions {"time_scale": k})
  LiveSession(Services& svc, std::string id, std::string token, Scenario scenario,
              std::optional<std::string> participant, storage::RunLink trial = {},
              double time_scale = 1.0);
  ~LiveSession();

  // immutable after construction: safe from any thread
  const std::string& id() const { return id_; }
  const std::string& token() const { return token_; }
  // The session's executor, its "strand": its context's own. A context runs on exactly one
  // thread (IoPool), so whatever is posted to it runs in order and never at the same time, as
  // on a strand, without a strand's queue, lock and invoker per handler. Its connection runs on
  // it too (net::websocket_session), so that a message to or from the client is a call, not a
  // post. (The word strand below means this executor.)
  const Executor& executor() const { return exec_; }
  const Scenario& scenario() const { return scenario_; }
  const nlohmann::json& view() const { return view_; }
  double created_at() const { return created_at_; }
  // the participant's code and the experiment trial the run records (none for free runs)
  const std::optional<std::string>& participant() const { return participant_; }
  const storage::RunLink& link() const { return link_; }
  // snapshots, safe from any thread
  State state() const { return state_.load(); }
  double t_sim() const { return t_sim_.load(); }
  double time_scale() const { return time_scale_; }  // simulated seconds per wall second

  // arms the idle timer; call once after the registry accepted the session
  void open();
  // one connection at a time: true if this caller may attach (then attach() follows)
  bool reserve_peer();
  void release_peer() override;  // the reserved upgrade failed before attach (also an action)
  // the connection is up: sends hello (posted onto the strand)
  void attach(std::shared_ptr<Peer> peer);
  // the connection went away (posted)
  void detach(const Peer* peer);
  // one text message from the client (posted); binary is refused
  void receive(std::string text, bool binary);
  // abort (DELETE /api/sessions/{id}): ends as aborted, cb after the store (posted)
  void abort(EndCallback cb);
  // server shutdown: ends as interrupted, closes with 1012, cb after the store (posted)
  void interrupt(EndCallback cb);
  // the connection dropped a frame (called from its strand)
  void note_dropped() { frames_dropped_.fetch_add(1, std::memory_order_relaxed); }
  // a snapshot of the gaps so far (tests); posted, cb on the strand
  void gaps(std::function<void(std::vector<Gap>)> cb);

 private:
  struct PendingFrame {
    FramePose pose;
    Clock::time_point send_at;
    double sim_wall_ms;  // when it was simulated on the schedule [Unix ms]
    int marks_reached;
    bool saturated;
  };
  struct SentFrame {
    std::int64_t k = -1;
    double sim_wall_ms = 0;  // when it was simulated on the schedule [Unix ms]
    double sent_ms = 0;
  };

  // SessionActions
  void send(std::string text) override { send(std::move(text), false); }
  void close(std::uint16_t code, const char* reason) override;
  void lose_peer(bool drop) override;
  bool ended(const Ending& e) override;

  void on_message(const std::string& text, bool binary);
  void on_input(const InputMessage& m);
  void on_frame_ack(const FrameAckMessage& m);
  void start();
  // the first instant at or after t from which a run started then has its frames on the lattice
  // of LiveConfig::phase_slot (t itself when there is none)
  Clock::time_point on_lattice(Clock::time_point t) const;
  void arm();
  void on_timer();
  void tick();
  void send_due_frames(Clock::time_point now);
  void send(std::string text, bool droppable);
  void send_status();
  void checkpoint();
  void on_checkpoint(bool ok, std::size_t upto, std::size_t n_inputs);
  // the samples and inputs not yet stored, with the summary so far (nothing is moved out: they
  // count as stored only once the write succeeded)
  storage::RunAppend make_append() const;
  void on_final_write(bool ok);
  void store();  // the final write of the run
  void on_stored(bool ok);
  void maybe_end();
  std::string live_json() const;
  double sim_wall_ms(double t_sim) const { return t_start_ms_ + t_sim * 1000.0 / time_scale_; }

  Services& svc_;
  const std::string id_, token_;
  const Scenario scenario_;
  const std::optional<std::string> participant_;
  const storage::RunLink link_;
  const double time_scale_;  // simulated seconds per wall second (1: real time)
  const nlohmann::json view_;
  const double created_at_;
  const IoPool::Lease io_;  // the I/O thread's context this session (and its connection) runs on
  Executor exec_;  // io_.context()'s: see executor()
  SteadyTimer timer_;

  std::atomic<State> state_{State::kReady};
  std::atomic<double> t_sim_{0.0};
  std::atomic<bool> peer_reserved_{false};
  std::atomic<std::uint64_t> frames_dropped_{0};

  // everything below: on the strand only
  std::shared_ptr<Peer> peer_;
  ExternalOperator operator_;
  std::unique_ptr<Simulation> sim_;
  FrameSampler sampler_;
  std::vector<FramePose> scratch_frames_;
  std::deque<PendingFrame> pending_;
  std::array<SentFrame, 256> sent_{};
  std::vector<double> delays_ms_;  // measured effective delays
  std::optional<double> last_delay_ms_;
  ClockOffset clock_;                  // server - client wall clock, for frame_ack's t_client
  std::optional<std::array<double, 2>> last_pong_;  // the last pong's t_client, t_server [Unix ms]
  bool input_unapplied_ = false;       // inputs_.back() not yet sampled by a tick

  Clock::time_point t0_;            // the schedule: tick n at t0 + n h
  double t_start_ms_ = 0;           // t0 on the wall clock [Unix ms]
  std::int64_t h_ns_ = 0;           // the control period on the wall clock, h / time_scale [ns]
  std::int64_t grid_ns_ = 0;        // LiveConfig::timer_grid on the wall clock [ns]; 0: none
  double slot_ns_ = 0;              // a slot of LiveConfig::phase_slot's lattice on the wall clock [ns]; 0: none
  std::int64_t n_ = 0;              // next tick
  std::int64_t resyncs_ = 0;
  double resync_ms_ = 0;            // wall time skipped by re-syncs [ms]
  std::int64_t frames_sent_ = 0;

  SessionMachine machine_;  // the lifecycle
  RateLimiter input_limit_, message_limit_;
  std::int64_t last_seq_ = -1;
  bool have_seq_ = false;

  // the record: what the storage writer has stored so far
  bool run_started_ = false;
  std::size_t samples_stored_ = 0;            // samples whose checkpoint succeeded
  std::int64_t chunk_ = 0;                    // the next chunk's number
  std::vector<storage::InputRecord> inputs_;  // not yet stored
  std::int64_t inputs_total_ = 0;
  double next_checkpoint_ = 0;
  bool store_waiting_ = false;                // the final write waits for a checkpoint in flight
  int final_attempts_ = 0;
  std::optional<storage::RunAppend> final_append_;
  std::optional<storage::RunEnd> final_end_;
  bool storage_failed_ = false;               // the run could not be stored whole

  // ending
  std::optional<std::string> end_error_;
  bool stored_ = false;
  EndResult result_;
  std::uint16_t close_code_ = kCloseNormal;
  std::string end_summary_json_ = "null";
  std::vector<EndCallback> end_callbacks_;
};

// The live sessions by id. The mutex guards only the map.
class Registry {
 public:
  explicit Registry(std::size_t max_sessions) : max_(max_sessions) {}
  // false when the limit is reached or shutting down
  bool insert(std::shared_ptr<LiveSession> s);
  std::shared_ptr<LiveSession> find(const std::string& id) const;
  void remove(const std::string& id);
  std::vector<std::shared_ptr<LiveSession>> all() const;
  std::size_t size() const;
  // refuses new sessions from now on
  void close();
  bool closed() const;

 private:
  mutable std::mutex mutex_;
  std::map<std::string, std::shared_ptr<LiveSession>> sessions_;
  std::size_t max_;
  bool closed_ = false;
};

}  // namespace rovlab::live

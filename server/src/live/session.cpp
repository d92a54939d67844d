// A live session: one Simulation stepped on its own strand at h on the drift-free schedule
// t_n = t_0 + n h (tick n at t_n samples the held joystick and steps from n h to (n+1) h), frames
// from the plant sub-steps sent video_delay after they were simulated, every input recorded, the
// run checkpointed every few seconds and stored when the session ends.
//
// Pacing follows MuJoCo's viewer loop (simulate/main.cc): step while the simulation lags the
// clock, at most a few steps per wake; past that, re-synchronise the schedule instead of bursting.
#include <algorithm>
#include <boost/asio/bind_executor.hpp>
#include <boost/asio/dispatch.hpp>
#include <boost/asio/post.hpp>
#include <cmath>
#include <iostream>

#include "rovlab/io/documents.hpp"
#include "rovlab/live/live.hpp"
#include "rovlab/live/messages.hpp"
#include "rovlab/io/run_io.hpp"

namespace rovlab::live {

namespace net = boost::asio;

namespace {

// more than this many periods behind the schedule: re-sync instead of catching up
constexpr int kResyncPeriods = 3;
// ticks stepped at most per wake while catching up
constexpr int kMaxCatchUp = 2;
// measured delays kept per run (a 400 s run at 30 Hz has 12000)
constexpr std::size_t kMaxDelays = 200000;
// a live session's run has a person at the joystick (the runs table's operator)
constexpr const char* kOperatorKind = "human";

std::chrono::nanoseconds seconds_ns(double s) {
  return std::chrono::nanoseconds(std::llround(s * 1e9));
}

const char* camera_name(Camera c) { return c == Camera::kInboard ? "inboard" : "external"; }

}  // namespace

LiveSession::LiveSession(Services& svc, std::string id, std::string token, Scenario scenario,
                         std::optional<std::string> participant, storage::RunLink trial, double time_scale)
    : svc_(svc),
      id_(std::move(id)),
      token_(std::move(token)),
      scenario_(std::move(scenario)),
      participant_(std::move(participant)),
      link_{std::move(trial.experiment_id), trial.trial_index, token_, trial.practice},
      time_scale_(time_scale),
      view_(scenario_view(scenario_, svc.config.frame_rate)),
      created_at_(unix_ms()),
      io_(svc.io),
      exec_(io_.context().get_executor()),
      timer_(exec_),
      operator_(scenario_.model_operator.delta_max),
      sampler_(svc.config.frame_rate, Vec6::Zero()),
      machine_({svc.config.limits.idle_timeout, svc.config.limits.reconnect_grace,
                svc.config.limits.stall_timeout},
               *this, Clock::now()),
      input_limit_(svc.config.limits.input_rate, svc.config.limits.input_rate),
      message_limit_(2 * svc.config.limits.input_rate, 2 * svc.config.limits.input_rate) {
  // validates the scenario (throws ModelError)
  sim_ = std::make_unique<Simulation>(scenario_, &operator_);
  // the session lets each stored checkpoint go (on_checkpoint): room for two checkpoints'
  // samples, not for the whole run's, which would be written page by page and stay resident
  const double per_checkpoint = svc.config.checkpoint_interval / scenario_.controller.h;
  sim_->set_record_capacity(std::size_t(std::min(2.0 * per_checkpoint + 16, double(sim_->total_ticks() + 1))));
  sampler_ = FrameSampler(svc.config.frame_rate, sim_->eta());
  // the schedule runs on the scaled clock: h simulated seconds are h / k wall seconds
  h_ns_ = std::llround(scenario_.controller.h * 1e9 / time_scale_);
  grid_ns_ = std::llround(std::max(0.0, svc.config.timer_grid) * 1e9 / time_scale_);
  const double rate = svc.config.frame_rate;
  if (svc.config.phase_slot > 0 && rate > 0) {
    const double slots = std::max(1.0, std::round(1.0 / (rate * svc.config.phase_slot)));
    slot_ns_ = 1e9 / (rate * time_scale_) / slots;
  }
}

LiveSession::~LiveSession() = default;

// ---- entry points (posted onto the strand) -------------------------------------------------

void LiveSession::open() {
  net::post(exec_, [self = shared_from_this()] {
    self->machine_.open(Clock::now());
    self->arm();
  });
}

bool LiveSession::reserve_peer() {
  if (state_.load() == State::kEnded) return false;
  bool expected = false;
  return peer_reserved_.compare_exchange_strong(expected, true);
}

void LiveSession::release_peer() { peer_reserved_.store(false); }

void LiveSession::attach(std::shared_ptr<Peer> peer) {
  net::post(exec_, [self = shared_from_this(), peer = std::move(peer)]() mutable {
    if (!self->machine_.attach(Clock::now(), self->sim_->time())) {
      peer->send(std::make_shared<const std::string>(
                     error_message("session_ended", "the session has ended")),
                 false);
      peer->close(kCloseNormal, "session ended");
      return;
    }
    self->peer_ = std::move(peer);
    nlohmann::json hello = {{"type", "hello"},
                            {"v", 1},
                            {"session", self->id_},
                            {"state", to_string(self->state_.load())},
                            {"scenario", self->view_}};
    // a reconnecting client continues its seq above the last one recorded
    hello["last_seq"] = self->have_seq_ ? nlohmann::json(self->last_seq_) : nlohmann::json(nullptr);
    self->send(hello.dump());
    if (self->state_.load() == State::kRunning) self->send_status();
    self->arm();
  });
}

void LiveSession::detach(const Peer* peer) {
  net::post(exec_, [self = shared_from_this(), peer] {
    if (self->peer_.get() != peer) return;
    self->peer_.reset();
    self->machine_.detach(Clock::now(), self->sim_->time());
    self->arm();
  });
}

void LiveSession::lose_peer(bool drop) {
  // the run goes on without its person: the stick holds at zero
  auto p = std::move(peer_);
  peer_.reset();
  operator_.set_axes(Vec3::Zero());
  if (drop && p) p->drop();
}

void LiveSession::close(std::uint16_t code, const char* reason) {
  if (peer_) peer_->close(code, reason);
}

void LiveSession::gaps(std::function<void(std::vector<Gap>)> cb) {
  net::post(exec_, [self = shared_from_this(), cb = std::move(cb)] { cb(self->machine_.gaps()); });
}

void LiveSession::receive(std::string text, bool binary) {
  // the connection reads on this strand: a call, not a post (LiveSession::executor)
  net::dispatch(exec_, [self = shared_from_this(), text = std::move(text), binary] {
    self->on_message(text, binary);
  });
}

void LiveSession::abort(EndCallback cb) {
  net::post(exec_, [self = shared_from_this(), cb = std::move(cb)]() mutable {
    if (self->machine_.phase() == Phase::kEnded) return cb(self->result_);
    self->end_callbacks_.push_back(std::move(cb));
    self->machine_.abort();
  });
}

void LiveSession::interrupt(EndCallback cb) {
  net::post(exec_, [self = shared_from_this(), cb = std::move(cb)]() mutable {
    if (self->machine_.phase() == Phase::kEnded) return cb(self->result_);
    self->end_callbacks_.push_back(std::move(cb));
    if (self->machine_.interrupt()) {
      // a completed session showing its last frames: stored as completed, now
      self->pending_.clear();
      self->store();
    }
  });
}

// ---- messages from the client --------------------------------------------------------------

void LiveSession::on_message(const std::string& text, bool binary) {
  if (machine_.refusing()) return;
  const auto now = Clock::now();
  if (!message_limit_.allow(now)) {
    send(error_message("input_rate_exceeded", "too many messages: the limit is " +
                                                  std::to_string(int(2 * svc_.config.limits.input_rate)) +
                                                  " per second"));
    machine_.refuse(kClosePolicy, "message rate exceeded");
    return;
  }
  const ParsedMessage parsed = parse_client_message(text, binary, svc_.config.limits.max_message);
  if (!parsed.ok()) {
    const MessageError& e = parsed.error();
    send(error_message(e.code, e.message, e.field));
    if (e.close) machine_.refuse(kCloseTooBig, "message too big");
    return;
  }
  const ClientMessage& m = parsed.message();
  if (const auto* ack = std::get_if<FrameAckMessage>(&m)) {  // acks of the last frames still count after the end
    on_frame_ack(*ack);
    return;
  }
  const auto* input = std::get_if<InputMessage>(&m);
  const auto* ping = std::get_if<PingMessage>(&m);
  using M = SessionMachine::Message;
  const M kind = input ? M::kInput : ping ? M::kPing : std::holds_alternative<StartMessage>(m) ? M::kStart : M::kStop;
  if (!machine_.message(now, kind)) return;  // refused, answered or ended there
  if (input) {
    on_input(*input);
  } else if (kind == M::kStart) {
    start();
  } else if (ping) {
    const double t2 = unix_ms();
    // the previous exchange completes with its pong's arrival on the client (NTP); this ping's
    // own arrival bounds the offset from above
    if (ping->t_pong && last_pong_) clock_.add_exchange((*last_pong_)[0], (*last_pong_)[1], *ping->t_pong);
    clock_.add_upper_bound(t2 - ping->t_client);
    last_pong_ = {ping->t_client, t2};
    send(nlohmann::json({{"type", "pong"}, {"t_client", ping->t_client}, {"t_server", t2}}).dump());
  }
}

void LiveSession::on_input(const InputMessage& m) {
  const auto now = Clock::now();
  if (!input_limit_.allow(now)) {
    send(error_message("input_rate_exceeded",
                       "too many inputs: the limit is " +
                           std::to_string(int(svc_.config.limits.input_rate)) + " per second"));
    machine_.refuse(kClosePolicy, "input rate exceeded");
    return;
  }
  const std::int64_t n = m.seq;
  if (have_seq_ && n <= last_seq_) {
    send(error_message("invalid_message",
                       "\"seq\" must increase strictly (last was " + std::to_string(last_seq_) + ")",
                       "/seq"));
    return;
  }
  storage::InputRecord r;
  r.axes = m.axes;
  // record it with its arrival time, then hold it for the next tick
  r.seq = n;
  r.t_client = m.t_client;
  r.t_server = unix_ms();
  r.t_sim = run_started_
                ? std::max(0.0, time_scale_ * std::chrono::duration<double>(now - t0_).count())
                : 0.0;
  inputs_.push_back(r);
  input_unapplied_ = true;  // the next tick applies it, unless a later one supersedes it
  ++inputs_total_;
  have_seq_ = true;
  last_seq_ = n;
  operator_.set_axes(Vec3(r.axes[0], r.axes[1], r.axes[2]));
}

void LiveSession::on_frame_ack(const FrameAckMessage& m) {
  machine_.ack(Clock::now());
  const std::int64_t kk = m.k;
  const SentFrame& f = sent_[std::size_t(kk) % sent_.size()];
  if (f.k != kk) return;  // too old, or never sent: nothing to measure
  // effective delay = simulated -> displayed, the display read on the server's clock from the
  // client's t_client and the clock offset (live_clock.hpp); the ack itself bounds the offset
  const double arrival = unix_ms();
  clock_.add_upper_bound(arrival - m.t_client);
  clock_.add_lower_bound(f.sent_ms - m.t_client);
  const double display = std::clamp(m.t_client + clock_.offset().value_or(arrival - m.t_client), f.sent_ms, arrival);
  // (wall ms, scaled to simulated ms on a session clock at k x real time)
  const double eff = time_scale_ * (display - f.sim_wall_ms);
  last_delay_ms_ = eff;
  if (delays_ms_.size() < kMaxDelays) delays_ms_.push_back(eff);
}

// ---- the schedule --------------------------------------------------------------------------

void LiveSession::start() {
  state_.store(State::kRunning);  // the machine is running already
  const auto now = Clock::now();
  t0_ = on_lattice(now);
  t_start_ms_ = unix_ms() + std::chrono::duration<double, std::milli>(t0_ - now).count();
  n_ = 0;
  next_checkpoint_ = svc_.config.checkpoint_interval;
  run_started_ = true;
  // inputs before the start belong to t_sim = 0
  storage::RunStart r;
  r.id = id_;
  r.scenario_name = scenario_.name;
  r.camera = camera_name(scenario_.camera);
  r.operator_kind = kOperatorKind;
  r.participant = participant_;
  r.scenario_json = io::scenario_to_json(scenario_).dump();
  r.created_at = created_at_;
  svc_.storage.start_run(std::move(r), link_);
  send_status();
  arm();
}

Clock::time_point LiveSession::on_lattice(Clock::time_point t) const {
  if (slot_ns_ <= 0) return t;
  // frame k is due at t0 + (k / frame_rate + video_delay) / time_scale: on the lattice (every
  // point of which is a whole number of slots from every other) when t0 + video_delay /
  // time_scale is. The lattice sits half a slot off the multiples of a slot, which keeps its
  // points off the steps of the timer grid: a deadline on a step, give or take the nanosecond of
  // rounding, would split a slot's sessions over two wake-ups. (The steady clock counts from boot:
  // never negative; a double holds it to the nanosecond for 104 days of uptime and to 8 ns after
  // two years, far inside the timer grid's step.)
  const double ns = double(std::chrono::duration_cast<std::chrono::nanoseconds>(t.time_since_epoch()).count()) +
                    scenario_.video_delay / time_scale_ * 1e9 - slot_ns_ / 2;
  const double past = std::fmod(ns, slot_ns_);
  return past > 0 ? t + std::chrono::nanoseconds(std::llround(std::ceil(slot_ns_ - past))) : t;
}

void LiveSession::arm() {
  if (machine_.phase() == Phase::kEnded) return;
  Clock::time_point next = Clock::time_point::max();
  if (const auto d = machine_.deadline()) {
    next = *d;  // the timeouts and the checkpoint retry
    if (machine_.state() == State::kRunning) next = std::min(next, t0_ + std::chrono::nanoseconds(n_ * h_ns_));
  }
  if (!pending_.empty()) next = std::min(next, pending_.front().send_at);
  if (next == Clock::time_point::max()) return;
  if (grid_ns_ > 1) {
    // up to the next step of the grid every session shares (LiveConfig::timer_grid)
    // (the steady clock counts from boot: never negative)
    const std::int64_t t = std::chrono::duration_cast<std::chrono::nanoseconds>(next.time_since_epoch()).count();
    next = Clock::time_point(std::chrono::duration_cast<Clock::duration>(
        std::chrono::nanoseconds((t + grid_ns_ - 1) / grid_ns_ * grid_ns_)));
  }
  timer_.expires_at(next);
  timer_.async_wait([self = shared_from_this()](const boost::system::error_code& ec) {
    if (ec) return;  // re-armed or cancelled
    self->on_timer();
  });
}

void LiveSession::on_timer() {
  if (machine_.phase() == Phase::kEnded) return;
  const auto now = Clock::now();
  // the grace, the stall and the idle timeouts; an end there stored or drains the run already
  if (machine_.timer(now, sim_->time())) return;
  if (machine_.state() == State::kRunning) {
    const auto due = t0_ + std::chrono::nanoseconds(n_ * h_ns_);
    const auto late = now - due;
    if (late > std::chrono::nanoseconds(kResyncPeriods * h_ns_)) {
      // a stall (the machine, not the client): move the schedule instead of bursting through
      // the missed ticks; the client learns the new t_start from a status message
      // (to the lattice's next point at or after it: the run keeps its frames on the lattice)
      const auto moved = on_lattice(t0_ + late) - t0_;
      t0_ += moved;
      t_start_ms_ += std::chrono::duration<double, std::milli>(moved).count();
      resync_ms_ += std::chrono::duration<double, std::milli>(moved).count();
      ++resyncs_;
      send_status();
    }
    for (int steps = 0; steps < kMaxCatchUp && machine_.state() == State::kRunning &&
                        t0_ + std::chrono::nanoseconds(n_ * h_ns_) <= now;
         ++steps)
      tick();
  }
  send_due_frames(now);
  if (machine_.phase() == Phase::kDraining && pending_.empty()) store();
  maybe_end();
  arm();
}

void LiveSession::tick() {
  // tick n samples the held joystick: the latest input, if no tick has applied it yet
  if (input_unapplied_ && !inputs_.empty()) inputs_.back().tick = n_;
  input_unapplied_ = false;
  bool more = false;
  try {
    more = sim_->step();
  } catch (const SimulationError& e) {
    send(error_message("numerical_failure", e.what()));
    machine_.finish("failed", std::string(e.what()), kCloseNormal);
    return;
  }
  ++n_;
  t_sim_.store(sim_->time());

  // frames: the display instants inside this step, from the plant's sub-steps
  scratch_frames_.clear();
  for (const SubState& s : sim_->last_substeps()) sampler_.add(s, scratch_frames_);
  const Sample* last = sim_->record().empty() ? nullptr : &sim_->record().back();
  // each frame is shown video_delay (simulated) after it was simulated, on the session clock
  for (const FramePose& f : scratch_frames_) {
    pending_.push_back({f, t0_ + seconds_ns((f.t + scenario_.video_delay) / time_scale_), sim_wall_ms(f.t),
                        last ? last->marks_reached : 0, last && last->saturated != 0});
  }

  if (!more || sim_->finished()) {
    const Summary s = sim_->summary();
    if (s.failed) {
      send(error_message("numerical_failure", s.error));
      machine_.finish("failed", s.error);
    } else {
      machine_.finish("completed", std::nullopt);
    }
    return;
  }
  const bool interval = sim_->time() + 1e-9 >= next_checkpoint_;
  if (interval) next_checkpoint_ += svc_.config.checkpoint_interval;
  if (machine_.checkpoint_due(Clock::now(), interval)) checkpoint();
}

void LiveSession::send_due_frames(Clock::time_point now) {
  while (!pending_.empty() && pending_.front().send_at <= now) {
    const PendingFrame& p = pending_.front();
    FrameExtras x;
    x.marks_reached = p.marks_reached;
    x.saturated = p.saturated;
    x.delay_ms = last_delay_ms_;
    x.t_server = unix_ms();
    if (peer_) {
      peer_->send(std::make_shared<const std::string>(frame_message(scenario_, p.pose, x)),
                  /*droppable=*/true);
      ++frames_sent_;
      sent_[std::size_t(p.pose.k) % sent_.size()] = {p.pose.k, p.sim_wall_ms, x.t_server};
    }
    pending_.pop_front();
  }
}

void LiveSession::send(std::string text, bool droppable) {
  if (peer_) peer_->send(std::make_shared<const std::string>(std::move(text)), droppable);
}

void LiveSession::send_status() {
  nlohmann::json st = {{"type", "status"},
                       {"state", to_string(machine_.state())},
                       {"t_sim", sim_->time()}};
  if (run_started_) st["t_start"] = t_start_ms_;
  send(st.dump());
}

// ---- the record ----------------------------------------------------------------------------

storage::RunAppend LiveSession::make_append() const {
  storage::RunAppend a;
  a.id = id_;
  a.chunk = chunk_;
  a.first_tick = std::int64_t(samples_stored_);
  // the simulation holds the samples from tick record_offset() on: those not stored yet, and
  // those of a checkpoint in flight
  const auto& rec = sim_->record();
  const auto from = std::int64_t(samples_stored_) - sim_->record_offset();
  a.samples.assign(rec.begin() + std::ptrdiff_t(from), rec.end());
  a.inputs = inputs_;
  // Simulation keeps the summary's sums as it steps: O(1) here, not a scan of the record
  a.summary_json = io::summary_to_json(sim_->summary()).dump();
  a.duration = sim_->time();
  return a;
}

void LiveSession::checkpoint() {
  if (!machine_.begin_checkpoint()) return;  // not running, or one in flight
  storage::RunAppend a = make_append();
  const std::size_t upto = samples_stored_ + a.samples.size();
  const std::size_t n_inputs = a.inputs.size();
  svc_.storage.append_run(std::move(a), [self = shared_from_this(), upto, n_inputs](bool ok) {
    net::post(self->exec_, [self, ok, upto, n_inputs] { self->on_checkpoint(ok, upto, n_inputs); });
  });
}

void LiveSession::on_checkpoint(bool ok, std::size_t upto, std::size_t n_inputs) {
  switch (machine_.checkpoint_done(Clock::now(), ok)) {
    case SessionMachine::Checkpoint::kStored:
      // now, and only now, these count as stored
      samples_stored_ = upto;
      // stored: the session no longer holds them, so a long run's memory stays one checkpoint's
      sim_->forget_record_before(std::int64_t(upto));
      ++chunk_;
      inputs_.erase(inputs_.begin(), inputs_.begin() + std::ptrdiff_t(std::min(n_inputs, inputs_.size())));
      break;
    case SessionMachine::Checkpoint::kRetry:  // kept in hand until machine_.retry_at()
      arm();
      break;
    case SessionMachine::Checkpoint::kFailed:  // the run ended failed (storage_failed)
      storage_failed_ = true;
      return;
    case SessionMachine::Checkpoint::kGaveUp:  // the final write carries them
      break;
  }
  if (store_waiting_) {
    store_waiting_ = false;
    store();
  }
}

std::string LiveSession::live_json() const {
  nlohmann::json gaps_json = nlohmann::json::array();
  for (const Gap& g : machine_.gaps())
    gaps_json.push_back({{"t_start", g.t_start},
                         {"t_end", g.t_end ? nlohmann::json(*g.t_end) : nlohmann::json(nullptr)},
                         {"reason", g.reason}});
  nlohmann::json delay = nullptr;
  if (!delays_ms_.empty()) {
    std::vector<double> d = delays_ms_;
    std::sort(d.begin(), d.end());
    double sum = 0;
    for (double v : d) sum += v;
    auto q = [&](double p) { return d[std::min(d.size() - 1, std::size_t(p * double(d.size())))]; };
    delay = {{"count", d.size()}, {"mean", sum / double(d.size())}, {"p50", q(0.5)},
             {"p95", q(0.95)},    {"max", d.back()}};
  }
  const auto theta = clock_.offset();
  const auto rtt = clock_.rtt();
  const char* method = clock_.method();
  return nlohmann::json({{"time_scale", time_scale_},
                         {"frame_rate", svc_.config.frame_rate},
                         {"video_delay_ms", scenario_.video_delay * 1000.0},
                         {"effective_delay_ms", delay},
                         {"clock_offset", {{"offset_ms", theta ? nlohmann::json(*theta) : nlohmann::json(nullptr)},
                                           {"rtt_ms", rtt ? nlohmann::json(*rtt) : nlohmann::json(nullptr)},
                                           {"method", method ? nlohmann::json(method) : nlohmann::json(nullptr)}}},
                         {"frames_sent", frames_sent_},
                         {"frames_dropped", frames_dropped_.load()},
                         {"resyncs", resyncs_},
                         {"resync_ms", resync_ms_},
                         {"inputs", inputs_total_},
                         {"gaps", gaps_json}})
      .dump();
}

// ---- the end -------------------------------------------------------------------------------

bool LiveSession::ended(const Ending& e) {
  close_code_ = e.close_code;
  result_.status = e.status;
  end_error_ = e.error;
  // a completed run still shows its last video_delay of frames (and records the inputs that
  // come meanwhile) before it is stored; any other end drops them and stores at once
  if (e.status != "completed") pending_.clear();
  state_.store(State::kEnded);
  send_status();
  const bool draining = !pending_.empty();
  if (!draining) store();
  arm();
  return draining;
}

void LiveSession::store() {
  machine_.storing();
  if (!run_started_) {
    stored_ = true;
    result_.stored = true;
    maybe_end();
    return;
  }
  if (machine_.checkpoint_in_flight()) {
    // the final chunk starts where that one ends, if it succeeds: wait for its outcome
    store_waiting_ = true;
    return;
  }
  machine_.cancel_retry();
  if (!final_append_) {
    if (result_.status == "failed" && end_error_) sim_->fail(*end_error_);
    final_append_ = make_append();
    end_summary_json_ = final_append_->summary_json;
    storage::RunEnd e;
    e.status = result_.status;
    e.ended_at = unix_ms();
    e.error = result_.status == "failed" ? end_error_ : std::nullopt;
    // a practice trial's run is not identified (issue 15: practice runs are not in the report)
    if (svc_.jobs_on_end && !link_.practice) e.jobs = svc_.jobs_on_end(kOperatorKind, e.status);
    final_end_ = std::move(e);
    result_.run_id = id_;
  }
  final_end_->live_json = live_json();
  ++final_attempts_;
  svc_.storage.finish_run(*final_append_, *final_end_, [self = shared_from_this()](bool ok) {
    net::post(self->exec_, [self, ok] { self->on_final_write(ok); });
  });
}

void LiveSession::on_final_write(bool ok) {
  if (ok) return on_stored(true);
  if (final_attempts_ < kCheckpointAttempts) {
    // the same write again, after a short delay (the strand is free meanwhile)
    auto t = std::make_shared<SteadyTimer>(exec_);
    t->expires_after(seconds_ns(kCheckpointRetryDelay * double(1 << (final_attempts_ - 1))));
    t->async_wait([self = shared_from_this(), t](const boost::system::error_code&) { self->store(); });
    return;
  }
  // the record cannot be stored whole: the run is marked failed with a small write, which may
  // succeed where the samples did not; if even that fails, the next start-up turns it interrupted
  const std::string reason = "storage failed: the run's final write failed " +
                             std::to_string(kCheckpointAttempts) + " times; its samples since tick " +
                             std::to_string(samples_stored_) + " are lost";
  std::cerr << "rovlab: session " << id_ << ": " << reason << std::endl;
  if (!storage_failed_) {
    storage_failed_ = true;
    if (result_.status != "interrupted")
      send(error_message("storage_failed", "the server cannot store this run (its final write failed); "
                                           "it ends as failed with what was stored"));
  }
  if (result_.status != "interrupted") {
    result_.status = "failed";
    close_code_ = kCloseServerError;
  }
  const std::string status = result_.status;
  svc_.storage.fail_run(id_, reason, unix_ms(), [self = shared_from_this(), status](bool marked) {
    if (!marked)
      std::cerr << "rovlab: session " << self->id_ << ": the run could not even be marked " << status
                << "; it stays running in the database until the next start-up turns it interrupted"
                << std::endl;
    net::post(self->exec_, [self] { self->on_stored(false); });
  });
}

void LiveSession::on_stored(bool ok) {
  stored_ = true;
  result_.stored = ok;
  maybe_end();
}

void LiveSession::maybe_end() {
  if (!machine_.ending() || machine_.phase() == Phase::kEnded || !stored_ || !pending_.empty()) return;
  machine_.done();
  timer_.cancel();
  if (peer_) {
    if (result_.status == "interrupted") {
      peer_->close(kCloseRestart, "service restart");  // shutting_down was sent by interrupt()
    } else {
      std::string end = "{\"type\":\"end\",\"run_id\":";
      end += result_.run_id ? nlohmann::json(*result_.run_id).dump() : "null";
      end += ",\"status\":" + nlohmann::json(result_.status).dump();
      end += ",\"summary\":" + (result_.run_id ? end_summary_json_ : std::string("null")) + "}";
      send(std::move(end));
      peer_->close(close_code_, "");
    }
  }
  for (auto& cb : end_callbacks_) cb(result_);
  end_callbacks_.clear();
  svc_.registry.remove(id_);
}

}  // namespace rovlab::live

// The property test: the real Session in virtual time against a randomised, hostile robot (valid
// frames, wrong behaviour): NACKs of anything, random EVENTs, resets mid-run, silence, bursts,
// duplicated and stale frames, credits and held masks that lie, out-of-range fields, another
// robot id after a reconnect, telemetry from the future. For every seed:
//  - the session ends within kBoundS of virtual time after start (the reference's 2 s and a fixed
//    margin: the sum of every phase's deadline, PROTOCOL.md 8.6, with room to spare), with an
//    outcome other than kPending;
//  - it never sends a SETPOINTS frame with more samples than the HELLO_ACK it acted on allows, nor
//    a sample at or beyond next_index + min(free_slots, capacity) of the last telemetry it got;
//  - every byte it sent decodes as valid frames, and its last note says how the session ended.
// GROUND_HOSTILE_SEEDS sets the number of seeds (default 10 000 in a release build; 1 000 under
// AddressSanitizer, where each seed costs about ten times as much: CI runs both builds).
#include <gtest/gtest.h>

#include <cstdlib>
#include <deque>
#include <random>
#include <string>
#include <vector>

#include "ground/config.hpp"
#include "ground/session.hpp"
#include "ground/wire.hpp"
#include "test_parts_support.hpp"

using namespace ground;

namespace {

constexpr Micros kMs = 1000;
constexpr Micros kSec = 1'000'000;
constexpr double kBoundS = 2.0 + 75.0;  // reference duration + margin [s]

std::string cfg_path(const std::string& rel) {
  return std::string(GROUND_SOURCE_DIR) + "/config/" + rel;
}

// A robot that follows the protocol's shapes but not its rules, driven by one seed.
class HostileRobot {
 public:
  explicit HostileRobot(std::uint32_t seed) : rng_(seed) {
    // Per-seed character: how often each misbehaviour happens.
    p_silent_reply_ = u(0, 0.3);
    p_nack_ = u(0, 0.08);
    p_event_ = u(0, 0.05);
    p_lie_credit_ = u(0, 0.2);
    p_dup_ = u(0, 0.1);
    p_stale_ = u(0, 0.05);
    p_reset_ = u(0, 0.002);
    p_silence_ = u(0, 0.01);
    p_future_ = u(0, 0.05);
    telemetry_ms_ = 20 + static_cast<int>(u(0, 80));
    capacity_ = static_cast<std::uint16_t>(2 + rng_() % 63);
    max_per_frame_ = static_cast<std::uint8_t>(1 + rng_() % 10);
  }

  // Bytes from the session at time now.
  void receive(std::span<const std::uint8_t> bytes, Micros now) {
    dec_.feed(bytes, [&](const wire::Frame& f) { on_frame(f, now); });
  }
  // The robot's own doings up to now; appends what it sends to out.
  void step(Micros now, std::vector<std::uint8_t>& out) {
    if (now < silent_until_) {
      queue_.clear();
      return;
    }
    if (chance(p_silence_ * 0.05)) silent_until_ = now + static_cast<Micros>(u(0.1, 3.0) * kSec);
    if (chance(p_reset_)) reset(now);
    if (now >= next_telemetry_) {
      next_telemetry_ = now + telemetry_ms_ * kMs;
      if (session_) send(telemetry(now), now);
      if (chance(p_event_)) send(random_event(now), now);
    }
    for (auto& b : queue_) out.insert(out.end(), b.begin(), b.end());
    queue_.clear();
  }
  // When step() next has something to do (replies go out at the next step anyway).
  Micros next_event(Micros now) const {
    const Micros at = now < silent_until_ ? silent_until_ : next_telemetry_;
    return std::max(at, now + kMs);
  }

 private:
  double u(double lo, double hi) { return std::uniform_real_distribution<double>(lo, hi)(rng_); }
  bool chance(double p) { return u(0, 1) < p; }

  void send(const wire::Message& m, Micros now) {
    std::vector<std::uint8_t> bytes;
    wire::encode(m, seq_++, bytes);
    if (chance(p_dup_)) bytes.insert(bytes.end(), bytes.begin(), bytes.end());
    if (chance(p_stale_) && !old_.empty()) {
      const auto& o = old_[rng_() % old_.size()];
      bytes.insert(bytes.end(), o.begin(), o.end());
    }
    old_.push_back(bytes);
    if (old_.size() > 64) old_.pop_front();
    queue_.push_back(std::move(bytes));
    (void)now;
  }

  void reset(Micros now) {
    session_ = false;
    state_ = RL_ST_IDLE;
    seq_ = 0;
    next_ = 0;
    send(wire::Event{RL_EV_RESET, 0, 0, 0.0}, now);
  }

  wire::Message random_event(Micros) {
    wire::Event e;
    e.code = static_cast<std::uint8_t>(1 + rng_() % 10);
    e.arg = static_cast<std::uint8_t>(rng_());
    e.detail = static_cast<std::uint16_t>(rng_());
    e.robot_time_s = u(0, 1e6);
    return e;
  }

  wire::Telemetry telemetry(Micros now) {
    wire::Telemetry t;
    t.robot_time_s = static_cast<double>(now) / 1e6;
    if (state_ == RL_ST_RUNNING || state_ == RL_ST_ARMED)
      t.traj_time_s = static_cast<double>(now - t0_) / 1e6;
    if (chance(p_future_)) t.traj_time_s = u(-100, 1e5);
    t.x = u(-1, 1);
    t.y = u(-1, 1);
    t.theta = u(-3, 3);
    t.v = u(-0.5, 0.5);
    t.state = state_;
    if (state_ == RL_ST_STOPPING && now - stop_at_ > 300 * kMs) state_ = RL_ST_STOPPED;
    if (chance(p_lie_credit_ * 0.1)) t.state = static_cast<std::uint8_t>(rng_() % 7);
    t.next_index = next_;
    t.free_slots = static_cast<std::uint8_t>(std::min<unsigned>(capacity_, 255));
    t.held_mask = 0;
    if (chance(p_lie_credit_)) {
      t.next_index = static_cast<std::uint32_t>(rng_() % 200);
      t.free_slots = static_cast<std::uint8_t>(rng_());
      t.held_mask = static_cast<std::uint32_t>(rng_());
    }
    t.flags = RL_TF_SESSION | RL_TF_PARAMS_OK | RL_TF_GAINS_OK;
    if (state_ == RL_ST_RUNNING && t.traj_time_s > 2.0) t.flags |= RL_TF_TRAJ_DONE;
    if (chance(p_future_)) t.flags = static_cast<std::uint16_t>(rng_());
    return t;
  }

  void reply_ack(const wire::Frame& f, Micros now) {
    if (chance(p_silent_reply_)) return;
    if (chance(p_nack_)) {
      send(wire::Nack{f.seq, f.type, static_cast<std::uint8_t>(1 + rng_() % 11),
                      static_cast<std::uint8_t>(rng_() % 16)},
           now);
      return;
    }
    send(wire::Ack{f.seq, f.type}, now);
  }

  void on_frame(const wire::Frame& f, Micros now) {
    if (now < silent_until_) return;
    if (const auto* h = std::get_if<wire::Hello>(&f.msg)) {
      if (chance(p_silent_reply_)) return;
      if (chance(p_nack_)) {
        send(
            wire::Nack{f.seq, RL_MSG_HELLO,
                       static_cast<std::uint8_t>(chance(0.5) ? RL_NACK_BAD_STATE : RL_NACK_VERSION),
                       0xFF},
            now);
        return;
      }
      wire::HelloAck a;
      a.version = RL_PROTOCOL_VERSION;
      a.robot_id = chance(0.8) ? 7u : static_cast<std::uint32_t>(rng_());
      a.session_id = chance(0.95) ? h->session_id : static_cast<std::uint32_t>(rng_());
      a.capabilities = 0x1F;
      a.setpoint_capacity = capacity_;
      a.max_setpoints_per_frame = max_per_frame_;
      a.control_rate_hz = 100;
      a.telemetry_period_ms = static_cast<std::uint16_t>(telemetry_ms_);
      session_ = true;
      state_ = RL_ST_READY;
      next_ = 0;
      send(a, now);
    } else if (std::get_if<wire::SetParams>(&f.msg) || std::get_if<wire::SetGains>(&f.msg)) {
      reply_ack(f, now);
    } else if (const auto* sp = std::get_if<wire::Setpoints>(&f.msg)) {
      if (chance(p_nack_ * 0.02)) {
        send(wire::Nack{f.seq, RL_MSG_SETPOINTS, RL_NACK_BAD_PERIOD, 1}, now);
        return;
      }
      if (sp->first_index <= next_ && sp->first_index + sp->samples.size() > next_)
        next_ = sp->first_index + static_cast<std::uint32_t>(sp->samples.size());
    } else if (std::get_if<wire::Start>(&f.msg)) {
      reply_ack(f, now);
      state_ = RL_ST_RUNNING;
      t0_ = now + 100 * kMs;
    } else if (std::get_if<wire::Stop>(&f.msg)) {
      reply_ack(f, now);
      if (state_ == RL_ST_RUNNING || state_ == RL_ST_ARMED) {
        state_ = RL_ST_STOPPING;
        stop_at_ = now;
      }
    } else if (std::get_if<wire::Estop>(&f.msg)) {
      reply_ack(f, now);
      state_ = RL_ST_ESTOP;
    } else if (const auto* ping = std::get_if<wire::Ping>(&f.msg)) {
      if (chance(p_silent_reply_)) return;
      wire::Pong pong;
      pong.id = chance(0.9) ? ping->id : static_cast<std::uint32_t>(rng_());
      pong.ground_time_us = ping->ground_time_us;
      pong.robot_rx_us = static_cast<std::uint32_t>(rng_());
      pong.robot_tx_us = chance(0.9) ? pong.robot_rx_us + 50 : static_cast<std::uint32_t>(rng_());
      send(pong, now);
    }
  }

  std::mt19937 rng_;
  wire::Decoder dec_;
  std::deque<std::vector<std::uint8_t>> queue_, old_;
  double p_silent_reply_, p_nack_, p_event_, p_lie_credit_, p_dup_, p_stale_, p_reset_, p_silence_,
      p_future_;
  int telemetry_ms_;
  std::uint16_t capacity_;
  std::uint8_t max_per_frame_;
  bool session_ = false;
  std::uint8_t state_ = RL_ST_IDLE;
  std::uint16_t seq_ = 0;
  std::uint32_t next_ = 0;
  Micros next_telemetry_ = 0, silent_until_ = 0, t0_ = 0, stop_at_ = 0;
};

struct SeedResult {
  bool ended = false;
  Outcome outcome = Outcome::kPending;
  double end_s = 0;
  int frame_violations = 0, credit_violations = 0;
  std::uint64_t bad_tx_bytes = 0;
  bool final_note = false;
  std::uint64_t steps = 0;
};

SeedResult run_seed(std::uint32_t seed, const SessionConfig& base) {
  SessionConfig cfg = base;
  cfg.session_id = 0x5EED0000u ^ seed;
  cfg.resume = (seed % 3) == 0;
  Session s(cfg);
  HostileRobot robot(seed);
  std::mt19937 link_rng(seed ^ 0x9E3779B9u);
  std::deque<std::pair<Micros, std::vector<std::uint8_t>>> up, down;  // in flight, whole frames
  wire::Decoder tx_dec;
  SeedResult r;
  // What the session was told: the limits of the HELLO_ACK it accepted, and the credit of the
  // last telemetry (or the whole capacity when a prefill restarts the stream).
  std::uint32_t window = 0;
  unsigned cap = 0xFFFF, max_n = RL_SETPOINTS_MAX;
  s.on_frame_rx = [&](const wire::Frame& f, Micros) {
    if (const auto* t = std::get_if<wire::Telemetry>(&f.msg))
      window = t->next_index + std::min<unsigned>(t->free_slots, cap);
  };
  std::string last_note;
  // After every call into the session: the limits it now acts on, then its output, checked
  // against them, and on its way (1..30 ms).
  Phase phase = Phase::kIdle;
  Micros now = 0;
  auto after_call = [&] {
    if (const auto ack = s.robot(); ack && ack->session_id == cfg.session_id) {
      cap = ack->setpoint_capacity;
      max_n = ack->max_setpoints_per_frame;
    }
    if (s.phase() == Phase::kPrefill && phase != Phase::kPrefill) window = cap;
    phase = s.phase();
    if (s.has_output()) {
      const std::vector<std::uint8_t> out = s.take_output();
      tx_dec.feed(out, [&](const wire::Frame& f) {
        if (const auto* sp = std::get_if<wire::Setpoints>(&f.msg)) {
          if (sp->samples.size() > max_n) ++r.frame_violations;
          if (sp->first_index + sp->samples.size() > window) ++r.credit_violations;
        }
      });
      up.emplace_back(now + static_cast<Micros>(1 + link_rng() % 30) * kMs, out);
    }
    for (SessionNote& n : s.take_notes()) last_note = n.text;
  };
  s.start(now);
  after_call();
  const Micros limit = static_cast<Micros>(kBoundS * 1e6);
  Micros reopen_at = -1;
  while (!s.done() && now <= limit) {
    ++r.steps;
    Micros next = std::min(s.next_wakeup(), robot.next_event(now));
    if (!up.empty()) next = std::min(next, up.front().first);
    if (!down.empty()) next = std::min(next, down.front().first);
    if (reopen_at >= 0) next = std::min(next, reopen_at);
    now = std::max(next, now + 1);
    while (!up.empty() && up.front().first <= now) {
      robot.receive(up.front().second, now);
      up.pop_front();
    }
    std::vector<std::uint8_t> rx;
    robot.step(now, rx);
    if (!rx.empty()) down.emplace_back(now + static_cast<Micros>(1 + link_rng() % 30) * kMs, rx);
    while (!down.empty() && down.front().first <= now) {
      // Frame by frame, so that each output is checked against what the session knew then.
      std::vector<std::uint8_t> frame;
      for (std::uint8_t b : down.front().second) {
        frame.push_back(b);
        if (b == 0x00) {
          s.on_bytes(frame, now);
          after_call();
          frame.clear();
        }
      }
      down.pop_front();
    }
    if (now >= s.next_wakeup()) {
      s.on_timer(now);
      after_call();
    }
    if (s.phase() == Phase::kLinkLost && reopen_at < 0) reopen_at = now + 100 * kMs;
    if (reopen_at >= 0 && now >= reopen_at) {
      reopen_at = -1;
      s.link_reopened(now);
      after_call();
    }
  }
  after_call();
  r.ended = s.done();
  r.outcome = s.outcome();
  r.end_s = static_cast<double>(now) / 1e6;
  r.bad_tx_bytes = tx_dec.stats().bytes_dropped;
  r.final_note = last_note.rfind("session ", 0) == 0;
  return r;
}

}  // namespace

TEST(HostileRobot, EverySeedEndsInBoundWithinTheAdvertisedLimits) {
#if defined(__SANITIZE_ADDRESS__)
  int seeds = 1'000;
#else
  int seeds = 10'000;
#endif
  if (const char* e = std::getenv("GROUND_HOSTILE_SEEDS")) seeds = std::atoi(e);
  const RobotConfig robot = RobotConfig::load(cfg_path("robot.json"));
  const GainsConfig gains = GainsConfig::load(cfg_path("gains.json"));
  SessionConfig base;
  base.params = to_wire(robot);
  base.gains = to_wire(gains);
  base.trajectory = test::straight(2.0, 0.2);
  double worst_end_s = 0;
  std::uint64_t steps = 0;
  std::array<int, 6> outcomes{};
  for (int i = 0; i < seeds; ++i) {
    const auto seed = static_cast<std::uint32_t>(i + 1);
    const SeedResult r = run_seed(seed, base);
    worst_end_s = std::max(worst_end_s, r.end_s);
    steps += r.steps;
    ++outcomes[static_cast<std::size_t>(r.outcome)];
    ASSERT_TRUE(r.ended) << "seed " << seed << " still running after " << kBoundS << " s";
    ASSERT_NE(r.outcome, Outcome::kPending) << "seed " << seed;
    ASSERT_EQ(r.frame_violations, 0) << "seed " << seed << ": frames above max_setpoints_per_frame";
    ASSERT_EQ(r.credit_violations, 0) << "seed " << seed << ": samples beyond the credit";
    ASSERT_EQ(r.bad_tx_bytes, 0u) << "seed " << seed;
    ASSERT_TRUE(r.final_note) << "seed " << seed << ": no closing note";
  }
  std::printf(
      "hostile robot: %d seeds, latest end %.2f s of virtual time (bound %.0f s), %.0f "
      "steps a seed; outcomes completed %d, link lost %d, refused %d, faulted %d, "
      "interrupted %d\n",
      seeds, worst_end_s, kBoundS, static_cast<double>(steps) / seeds, outcomes[1], outcomes[2],
      outcomes[3], outcomes[4], outcomes[5]);
}

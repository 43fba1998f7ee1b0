// What a robot written from PROTOCOL.md alone exposed (issue 11), and the session's bounds: the
// limits HELLO_ACK advertises (samples per frame, capacity), a deadline for every phase, a
// refused SETPOINTS, STOP retried, the STOP timeout's wake-ups, nothing agreed on a reopened link
// before its HELLO_ACK, the reopen window, and an interrupt while the link is silent.
#include <gtest/gtest.h>

#include "session_harness.hpp"

using namespace ground;
using namespace ground::test;

namespace {

SessionConfig plain_config() {
  return Rig{}.config(R"({"kind": "circle"})", /*anchored=*/false);
}

// Handshake and prefill with a hand-made robot, START ACKed at 100 ms: the session runs.
void to_running(Session& s, Peer& p) {
  const std::vector<Logged> pre = to_prefill(s, p);
  ASSERT_FALSE(pre.empty());
  p.send(Peer::telemetry(RL_ST_READY, 27, 5), 60 * kMs);
  p.drain(60 * kMs);
  ASSERT_EQ(p.sent_of<wire::Start>().size(), 1u);
  p.send(wire::Ack{p.sent_of<wire::Start>().at(0).f.seq, RL_MSG_START}, 100 * kMs);
  p.drain(100 * kMs);
  ASSERT_EQ(s.phase(), Phase::kRunning);
}

// The running phase's deadline of a session to_running() started: start_delay + duration +
// done_timeout after START's ACK (100 ms).
Micros running_deadline(const Session& s, const SessionConfig& cfg) {
  return 100 * kMs + Micros{cfg.start_delay_ms} * 1000 +
         static_cast<Micros>(s.segment().duration() * 1e6) + cfg.done_timeout_us;
}

bool running_past_s(const Session& s, double t_s) {
  return s.phase() == Phase::kRunning && s.track().traj_time_s > t_s;
}

}  // namespace

// ---- the robot's limits ---------------------------------------------------------------------

TEST(RobotLimits, FramesHonourMaxSetpointsPerFrameOfHelloAck) {
  // A robot that advertises max_setpoints_per_frame = 2 gets no frame of more than 2 samples
  // (before: frames of 5, the session's own batch). The prefill's 27 samples: 13 x 2 + 1.
  Session s(plain_config());
  Peer p(s);
  const std::vector<Logged> pre =
      to_prefill(s, p, [](wire::HelloAck& a) { a.max_setpoints_per_frame = 2; });
  ASSERT_EQ(pre.size(), 14u);
  for (const Logged& l : pre) EXPECT_LE(as<wire::Setpoints>(l)->samples.size(), 2u);
}

TEST(RobotLimits, CapacityBoundsTheWindowWhateverTheCreditSays) {
  // Capacity 10 in HELLO_ACK: the prefill is 10 samples (the lead wants 27), and telemetry
  // claiming 250 free slots beyond next_index 10 moves the window to 20, not 260.
  Session s(plain_config());
  Peer p(s);
  s.start(0);
  p.drain(0);
  wire::HelloAck a = Peer::hello_ack(s.config().session_id);
  a.setpoint_capacity = 10;
  p.send(a, 10 * kMs);
  p.drain(10 * kMs);
  p.send(wire::Ack{p.sent_of<wire::SetParams>().at(0).f.seq, RL_MSG_SET_PARAMS}, 20 * kMs);
  p.drain(20 * kMs);
  p.send(wire::Ack{p.sent_of<wire::SetGains>().at(0).f.seq, RL_MSG_SET_GAINS}, 30 * kMs);
  p.drain(30 * kMs);
  std::uint32_t highest = 0;
  for (const Logged& l : p.sent_of<wire::Setpoints>()) {
    const auto* sp = as<wire::Setpoints>(l);
    highest = std::max<std::uint32_t>(highest, sp->first_index + sp->samples.size());
  }
  EXPECT_EQ(highest, 10u);
  p.send(Peer::telemetry(RL_ST_READY, 10, 250), 40 * kMs);
  p.advance(200 * kMs);
  for (const Logged& l : p.sent_of<wire::Setpoints>()) {
    const auto* sp = as<wire::Setpoints>(l);
    EXPECT_LE(sp->first_index + sp->samples.size(), 20u);
  }
}

TEST(RobotLimits, HelloAckWithNoSamplesPerFrameIsRefused) {
  Session s(plain_config());
  Peer p(s);
  s.start(0);
  p.drain(0);
  wire::HelloAck a = Peer::hello_ack(s.config().session_id);
  a.max_setpoints_per_frame = 0;
  p.send(a, 10 * kMs);
  EXPECT_EQ(s.outcome(), Outcome::kRefused);
  EXPECT_EQ(s.outcome_text(), "robot accepts 0 setpoints per frame (PROTOCOL.md 7.2: 1..10)");
}

// ---- deadlines ------------------------------------------------------------------------------

TEST(Deadlines, PrefillNeverConfirmedEndsAfterThePhaseTimeout) {
  // A robot that answers everything but never stores a sample (telemetry next_index 0 every
  // 20 ms): before, "prefill" forever. Now the run ends phase_timeout (5 s) after the prefill
  // began (30 ms), as faulted (exit 4), naming what the robot holds.
  Session s(plain_config());
  Peer p(s);
  to_prefill(s, p);
  Micros ended = -1;
  for (Micros t = 40 * kMs; t < 20 * kSec; t += 20 * kMs) {
    p.advance(t);
    if (s.done()) {
      ended = t;
      break;
    }
    p.send(Peer::telemetry(RL_ST_READY, 0, 32), t);
  }
  ASSERT_TRUE(s.done());
  EXPECT_EQ(s.outcome(), Outcome::kFaulted);
  // Found in the 20 ms step that contains 30 ms + 5 s.
  EXPECT_GE(ended, 30 * kMs + 5 * kSec);
  EXPECT_LE(ended, 30 * kMs + 5 * kSec + 20 * kMs);
  EXPECT_NE(s.outcome_text().find("did not confirm the prefill within 5.0 s"), std::string::npos)
      << s.outcome_text();
}

TEST(Deadlines, TrajDoneWaitHasItsOwnDeadline) {
  // A robot whose trajectory time stalls at 1 s while it keeps reporting RUNNING: the session's
  // estimate (last reported + time since) never passes the end, so before there was no end.
  // Now STOP goes start_delay + duration + done_timeout after START's ACK (100 ms).
  SessionConfig cfg = plain_config();
  Session s(cfg);
  Peer p(s);
  to_running(s, p);
  const Micros deadline = running_deadline(s, cfg);
  Micros stop_at = -1;
  for (Micros t = 120 * kMs; t < deadline + 2 * kSec; t += 20 * kMs) {
    p.advance(t);
    // The credit keeps up with whatever was sent: no underrun, no fault, only no end.
    p.send(Peer::telemetry(RL_ST_RUNNING, 27, 5, 1.0), t);
    p.drain(t);
    if (!p.sent_of<wire::Stop>().empty()) {
      stop_at = p.sent_of<wire::Stop>().at(0).t;
      break;
    }
  }
  ASSERT_GE(stop_at, 0) << "no STOP";
  EXPECT_GE(stop_at, deadline);
  EXPECT_LE(stop_at, deadline + 20 * kMs);
  EXPECT_EQ(s.phase(), Phase::kStopping);
}

TEST(Deadlines, TheRunningDeadlineFiresOnceWhenTrajDoneCameEarly) {
  // A robot that reports TRAJ_DONE while the reference is not all sent yet (the session keeps
  // streaming until it is) and is still RUNNING at the running phase's deadline: nothing is
  // due then, and the deadline must not stay due. Before, it did, and schedule() asked for a
  // wake-up 1 us later until the phase changed (fuzz_session: 5.8 M wake-ups in 16 s of run).
  SessionConfig cfg = plain_config();
  Session s(cfg);
  Peer p(s);
  to_running(s, p);
  const Micros deadline = running_deadline(s, cfg);
  int wakeups_near = 0;  // from 1 s before the deadline to 1 s after it
  for (Micros t = 120 * kMs; t < deadline + kSec && !s.done(); t += 20 * kMs) {
    while (s.next_wakeup() <= t && !s.done()) {
      const Micros w = s.next_wakeup();
      s.on_timer(w);
      if (w >= deadline - kSec) ++wakeups_near;
    }
    p.drain(t);
    p.send(Peer::telemetry(RL_ST_RUNNING, 27, 5, 1.0, RL_TF_TRAJ_DONE), t);
    p.drain(t);
  }
  EXPECT_EQ(s.phase(), Phase::kRunning) << "the robot said done, not all was sent: still running";
  // 2 s: a wake-up per top-up and heartbeat (20-100 ms), retries and pings: far below 1000.
  EXPECT_LT(wakeups_near, 1000);
}

// ---- a refused SETPOINTS --------------------------------------------------------------------

TEST(SetpointsNack, DuringPrefillEndsRefusedWithTheRobotsReason) {
  // Before, a NACK of SETPOINTS was dropped: a robot refusing every frame kept the session in
  // prefill forever. Now it ends as refused (exit 4) with the reason and the field named, at
  // the third NACK: the first kDamagedSetpointNacks are taken as frames damaged on the link
  // (PROTOCOL.md 8.4), warned about, and the session goes on.
  Session s(plain_config());
  Peer p(s);
  const std::vector<Logged> pre = to_prefill(s, p);
  ASSERT_GE(pre.size(), 3u);
  static_assert(kDamagedSetpointNacks == 2);
  for (int i = 0; i < 2; ++i) {
    p.send(wire::Nack{pre[i].f.seq, RL_MSG_SETPOINTS, RL_NACK_BAD_PERIOD, 1}, (40 + i) * kMs);
    EXPECT_EQ(s.phase(), Phase::kPrefill) << i;
    EXPECT_EQ(s.outcome(), Outcome::kPending) << i;
  }
  const std::vector<SessionNote> notes = s.take_notes();
  ASSERT_FALSE(notes.empty());
  EXPECT_EQ(notes.back().level, SessionNote::Level::kWarn);
  EXPECT_NE(notes.back().text.find("damaged on the link"), std::string::npos) << notes.back().text;
  EXPECT_NE(notes.back().text.find("2 of 2 tolerated"), std::string::npos) << notes.back().text;
  p.send(wire::Nack{pre[2].f.seq, RL_MSG_SETPOINTS, RL_NACK_BAD_PERIOD, 1}, 42 * kMs);
  EXPECT_EQ(s.outcome(), Outcome::kRefused);
  EXPECT_EQ(s.outcome_text(),
            "robot refused SETPOINTS: " + std::string(rl_nack_reason_text(RL_NACK_BAD_PERIOD)) +
                " (field 1 'period_ms')");
}

TEST(SetpointsNack, WhileRunningStopsTheRobotThenEndsRefused) {
  Session s(plain_config());
  Peer p(s);
  to_running(s, p);
  p.send(Peer::telemetry(RL_ST_RUNNING, 27, 5, 0.0), 120 * kMs);
  const std::uint16_t seq = p.sent_of<wire::Setpoints>().back().f.seq;
  // One damaged frame mid-run (a BAD_LENGTH: a byte lost, the CRC matching by chance): warned,
  // the run goes on; the third NACK of the session ends it.
  p.send(wire::Nack{seq, RL_MSG_SETPOINTS, RL_NACK_BAD_LENGTH, 0xFF}, 125 * kMs);
  p.drain(125 * kMs);
  EXPECT_EQ(s.phase(), Phase::kRunning);
  EXPECT_TRUE(p.sent_of<wire::Stop>().empty());
  p.send(wire::Nack{seq, RL_MSG_SETPOINTS, RL_NACK_OUT_OF_RANGE, 2}, 128 * kMs);
  p.drain(128 * kMs);
  EXPECT_EQ(s.phase(), Phase::kRunning);
  p.send(wire::Nack{seq, RL_MSG_SETPOINTS, RL_NACK_OUT_OF_RANGE, 2}, 130 * kMs);
  p.drain(130 * kMs);
  ASSERT_EQ(s.phase(), Phase::kStopping);
  ASSERT_EQ(p.sent_of<wire::Stop>().size(), 1u);
  p.send(wire::Ack{p.sent_of<wire::Stop>().at(0).f.seq, RL_MSG_STOP}, 140 * kMs);
  p.send(Peer::telemetry(RL_ST_STOPPED, 0, 32), 160 * kMs);
  EXPECT_EQ(s.outcome(), Outcome::kRefused);
  EXPECT_NE(s.outcome_text().find("robot refused SETPOINTS"), std::string::npos);
  EXPECT_NE(s.outcome_text().find("(field 2 'count')"), std::string::npos) << s.outcome_text();
}

TEST(SetpointsNack, OfAFrameNotSentOnThisLinkIsOnlyNews) {
  // A NACK whose seq this session never used for a frame (a stale reply) does not end it.
  Session s(plain_config());
  Peer p(s);
  to_prefill(s, p);
  p.send(wire::Nack{4000, RL_MSG_SETPOINTS, RL_NACK_BAD_STATE, 0xFF}, 40 * kMs);
  EXPECT_EQ(s.phase(), Phase::kPrefill);
}

// ---- how a run ends ---------------------------------------------------------------------------

TEST(Stop, RetriedWhenItsAckIsLost) {
  // PROTOCOL.md 8.6: STOP is retried every retry_interval until ACKed (10 tries), then ESTOP.
  SessionConfig cfg = plain_config();
  Session s(cfg);
  Peer p(s);
  to_running(s, p);
  p.send(Peer::telemetry(RL_ST_RUNNING, 27, 5, 0.0), 120 * kMs);
  s.request_stop(130 * kMs);
  p.drain(130 * kMs);
  // The robot keeps reporting RUNNING (so the link is alive) and never ACKs.
  for (Micros t = 140 * kMs; t <= 130 * kMs + 10 * cfg.retry_interval_us + 10 * kMs;
       t += 20 * kMs) {
    p.advance(t);
    p.send(Peer::telemetry(RL_ST_RUNNING, 27, 5, 0.0), t);
  }
  p.drain(0);
  const std::vector<Logged> stops = p.sent_of<wire::Stop>();
  ASSERT_EQ(stops.size(), 10u);
  for (std::size_t i = 1; i < stops.size(); ++i)
    EXPECT_EQ(stops[i].t - stops[i - 1].t, cfg.retry_interval_us) << i;
  EXPECT_EQ(p.sent_of<wire::Estop>().size(), 1u);
}

TEST(Stop, TimeoutDoesNotSpinWhileEstopIsRetried) {
  // The STOP timeout expires (STOP ACKed, no STOPPED in 5 s): ESTOP goes out and is retried
  // 300 ms apart. While it is pending the expired STOP timeout must not ask for a wake-up 1 us
  // later again and again (before: ~300 000 wake-ups per retry interval).
  SessionConfig cfg = plain_config();
  Session s(cfg);
  Peer p(s);
  to_running(s, p);
  s.request_stop(130 * kMs);
  p.drain(130 * kMs);
  p.send(wire::Ack{p.sent_of<wire::Stop>().at(0).f.seq, RL_MSG_STOP}, 140 * kMs);
  int wakeups = 0;
  for (Micros t = 160 * kMs; t < 140 * kMs + cfg.stop_timeout_us + 2 * kSec && !s.done();
       t += 20 * kMs) {
    while (s.next_wakeup() <= t && !s.done()) {
      s.on_timer(s.next_wakeup());
      ++wakeups;
    }
    p.drain(t);
    if (!s.done()) p.send(Peer::telemetry(RL_ST_STOPPING, 27, 5, 1.0), t);
  }
  EXPECT_EQ(p.sent_of<wire::Estop>().size() >= 2, true) << "ESTOP retried";
  // 7 s: at most a wake-up per heartbeat_idle (100 ms), retry and ping: a few hundred.
  EXPECT_LT(wakeups, 500);
}

TEST(Interrupt, WhileTheLinkIsSilentEndsAtOnceAsInterrupted) {
  // Nothing from the robot for the watchdog (500 ms) and Ctrl-C: exit 130 at once; before, STOP
  // was retried into the dead link, the link was reopened, HELLO sent, and the exit was 3.
  Session s(plain_config());
  Peer p(s);
  to_running(s, p);
  p.send(Peer::telemetry(RL_ST_RUNNING, 27, 5, 0.0), 120 * kMs);
  p.advance(700 * kMs);
  s.request_stop(700 * kMs);
  EXPECT_TRUE(s.done());
  EXPECT_EQ(s.outcome(), Outcome::kInterrupted);
  EXPECT_TRUE(p.drain(700 * kMs).empty());
}

TEST(Interrupt, LinkLostWhileStoppingForAnInterruptEndsAsInterrupted) {
  Session s(plain_config());
  Peer p(s);
  to_running(s, p);
  p.send(Peer::telemetry(RL_ST_RUNNING, 27, 5, 0.0), 120 * kMs);
  s.request_stop(130 * kMs);
  p.drain(130 * kMs);
  ASSERT_EQ(s.phase(), Phase::kStopping);
  p.advance(3 * kSec);  // silence: the link times out 1 s after the last frame
  EXPECT_TRUE(s.done());
  EXPECT_EQ(s.outcome(), Outcome::kInterrupted) << s.outcome_text();
  EXPECT_TRUE(p.sent_of<wire::Hello>().size() == 1u) << "no new HELLO";
}

// ---- a reopened link
// ------------------------------------------------------------------------------

TEST(Reopen, NothingButHelloBeforeTheNewHelloAck) {
  // After a lost link is reopened, HEARTBEAT and PING wait for the new HELLO_ACK (before, the
  // old one kept them going: a robot that had not accepted this session got its watchdog fed).
  Session s(plain_config());
  Peer p(s);
  to_running(s, p);
  p.send(Peer::telemetry(RL_ST_RUNNING, 27, 5, 0.0), 120 * kMs);
  p.advance(1500 * kMs);
  ASSERT_EQ(s.phase(), Phase::kLinkLost);
  s.link_reopened(1500 * kMs);
  const std::size_t before = p.sent().size();
  p.advance(2500 * kMs);
  for (std::size_t i = before; i < p.sent().size(); ++i)
    EXPECT_EQ(p.sent()[i].f.type, RL_MSG_HELLO) << rl_type_name(p.sent()[i].f.type);
}

TEST(Reopen, SilentRobotIsTriedForTheWholeReopenWindow) {
  // --reopen-for 5 s: the link is lost at ~1.12 s; the reopened link's HELLOs (5 tries, 1.5 s)
  // get no answer, so the link counts as lost again (the driver reopens it) and HELLO starts
  // over, until 5 s after the first loss. Before, the first 1.5 s of HELLOs ended the run.
  SessionConfig cfg = plain_config();
  cfg.reopen_window_us = 5 * kSec;
  Session s(cfg);
  Peer p(s);
  to_running(s, p);
  p.send(Peer::telemetry(RL_ST_RUNNING, 27, 5, 0.0), 120 * kMs);
  Micros lost_at = -1;
  Micros ended = -1;
  int reopens = 0;
  for (Micros t = 130 * kMs; t < 20 * kSec; t += 10 * kMs) {
    p.advance(t);
    if (s.done()) {
      ended = t;
      break;
    }
    if (s.phase() == Phase::kLinkLost) {
      if (lost_at < 0) lost_at = t;
      s.link_reopened(t);  // the driver reopens the port (at once here)
      ++reopens;
    }
  }
  ASSERT_TRUE(s.done());
  EXPECT_EQ(s.outcome(), Outcome::kLinkLost);
  // Lost at 1.12 s; reopened then and after each 1.5 s of unanswered HELLOs (2.62, 4.12, 5.62 s:
  // 4.5 s into the window); the HELLOs ending at 7.12 s are past the window: the end.
  EXPECT_EQ(reopens, 4);
  EXPECT_GE(ended - lost_at, 5 * kSec) << "HELLOs for the whole window";
  EXPECT_LE(ended - lost_at, 5 * kSec + 1500 * kMs + 10 * kMs) << "and at most one round more";
  EXPECT_GE(p.sent_of<wire::Hello>().size(), 1u + 4u * 5u);
}

// ---- the robot's watchdog (PROTOCOL.md 8.7)
// -------------------------------------------------------

TEST(Watchdog, BrakingStartsAtTheWatchdogAndStandstillFollowsTheDeceleration) {
  // The real firmware on the ideal plant, with a lead of 1 s (more than the 0.5 s watchdog, so
  // the buffer does not run dry first); from 4 s of trajectory time on, every frame from the
  // ground is dropped. T = the step the last frame reached the robot. PROTOCOL.md 8.7: braking
  // (STOPPING) starts at T + watchdog_ms (500 ms) within the 1 ms service; the reference then
  // decelerates at 1 m/s^2 from the speed v it had, so the true robot comes to rest (|v| <
  // 0.02 m/s, |omega| < 0.2 rad/s) at T + 0.5 s + v / (1 m/s^2) + the tracking lag (< 0.15 s), and
  // the robot reports STOPPED then.
  EmuCase c("ideal");
  c.cfg.lead_s = 1.0;
  Loop& l = c.make();
  bool cut = false;
  l.up_filter = [&](wire::Frame&, Micros) { return cut ? Loop::Fate::kDrop : Loop::Fate::kKeep; };
  Micros braking = -1, stopped = -1, at_rest = -1;
  double v_at_braking = 0;
  l.on_step = [&](Micros t) {
    const std::uint8_t st = c.robot_state();
    if (braking < 0 && st == RL_ST_STOPPING) {
      braking = t;
      v_at_braking = c.robot->firmware().run.stop_speed;
    }
    if (stopped < 0 && braking >= 0 && st == RL_ST_STOPPED) stopped = t;
  };
  l.on_truth = [&](const emu::Truth& tr) {
    const Micros t = static_cast<Micros>(std::llround(tr.t_s * 1e6));
    const bool rest = std::abs(tr.v) < 0.02 && std::abs(tr.omega) < 0.2;
    if (braking >= 0 && rest && at_rest < 0) at_rest = t;
    if (!rest) at_rest = -1;
  };
  l.run_until([&] { return running_past_s(*c.session, 4.0); });
  cut = true;
  l.run_until([&] { return stopped >= 0 && l.now() > stopped + 200 * kMs; }, l.now() + 10 * kSec);
  ASSERT_GE(braking, 0);
  ASSERT_GE(stopped, 0);
  ASSERT_GE(at_rest, 0);
  ASSERT_FALSE(l.robot_rx().empty());
  const Micros last = l.robot_rx().back().t;
  // on_step runs before the step: the state seen at step t was reached in step t - 1 ms.
  const Micros brake_after = braking - kMs - last;
  EXPECT_GE(brake_after, c.cfg.params.watchdog_ms * kMs);
  EXPECT_LE(brake_after, c.cfg.params.watchdog_ms * kMs + kMs);
  ASSERT_GT(v_at_braking, 0.1);
  const double ramp_s = v_at_braking / 1.0;
  const double rest_after_s = static_cast<double>(at_rest - last) / 1e6;
  // At rest once the reference speed is below the 0.02 m/s threshold: (v - 0.02) / 1 s into it.
  EXPECT_GE(rest_after_s, 0.5 + ramp_s - 0.02 - 0.01);
  EXPECT_LE(rest_after_s, 0.5 + ramp_s + 0.15);
  const double stopped_after_s = static_cast<double>(stopped - kMs - last) / 1e6;
  EXPECT_LE(stopped_after_s, 0.5 + ramp_s + 0.15);
  std::printf(
      "[ figures  ] watchdog: braking %.3f s, at rest %.3f s, STOPPED %.3f s after the last "
      "frame (v %.3f m/s)\n",
      static_cast<double>(brake_after) / 1e6, rest_after_s, stopped_after_s, v_at_braking);
}

// The setpoint stream (include/ground/session/setpoint_stream.hpp) on its own: top-up by lead
// and credit, frame sizing, the END flag, selective repeat (a later frame arrived, a timeout,
// blind, SETPOINT_GAP), copies near the deadline, and the wake-ups it asks for.
#include <gtest/gtest.h>

#include <vector>

#include "ground/session/setpoint_stream.hpp"
#include "test_parts_support.hpp"

using namespace ground;
using namespace ground::detail;
using ground::test::straight;

namespace {

constexpr Micros kMs = 1000;

SetpointStream::Config config() {
  SetpointStream::Config c;
  c.period_ms = 20;
  c.lead_s = 0.51;  // 0.51 / 0.02 = 25.5: no rounding question at the boundary
  c.samples_per_frame = 5;
  c.send_interval_us = 50 * kMs;
  return c;
}

// A clean link, the robot not moving yet, a setpoint timeout of 100 ms.
StreamConditions at_rest() {
  StreamConditions c;
  c.timeout_us = 100 * kMs;
  return c;
}

std::vector<std::uint32_t> first_indices(const SetpointStream::Frames& frames) {
  std::vector<std::uint32_t> out;
  for (const auto& f : frames) out.push_back(f.first_index);
  return out;
}

wire::Telemetry credit(std::uint32_t next_index, std::uint8_t free_slots, std::uint32_t held = 0) {
  wire::Telemetry t;
  t.next_index = next_index;
  t.free_slots = free_slots;
  t.held_mask = held;  // bit i: sample next_index + 1 + i is held
  return t;
}

// A 2 s reference at 0.2 m/s (samples 0..100), 32 free slots, prefilled at time 0 with the
// robot at rest: samples 0..26 in frames of 5 (send orders 1..6).
SetpointStream prefilled() {
  SetpointStream s(config(), straight(2.0, 0.2));
  s.restart(32);
  SetpointStream::Frames out;
  s.top_up(0, true, at_rest(), out);
  return s;
}

}  // namespace

TEST(SampleCount, BothEndsOfTheReferenceIncluded) {
  // ceil(duration / period) + 1: 1 s at 20 ms is samples 0..50.
  EXPECT_EQ(sample_count(1.0, 20), 51u);
  // 1.01 s: 50.5 periods round up to 51, samples 0..51.
  EXPECT_EQ(sample_count(1.01, 20), 52u);
  // 0.1 s at 20 ms is 5 periods even though 0.1 * 1000 / 20 is not exactly 5 in binary.
  EXPECT_EQ(sample_count(0.1, 20), 6u);
  EXPECT_EQ(sample_count(0.0, 20), 1u);
}

TEST(SetpointStream, PrefillIsTheLeadInFramesOfFive) {
  SetpointStream s(config(), straight(2.0, 0.2));
  s.restart(32);
  SetpointStream::Frames out;
  EXPECT_FALSE(s.top_up(0, true, at_rest(), out));
  // floor(0.51 / 0.02) + 2 = 27 samples (within the 32 free slots): 5 5 5 5 5 2.
  ASSERT_EQ(out.size(), 6u);
  EXPECT_EQ(first_indices(out), (std::vector<std::uint32_t>{0, 5, 10, 15, 20, 25}));
  EXPECT_EQ(out.back().samples.size(), 2u);
  EXPECT_EQ(s.sent_upto(), 27u);
  EXPECT_EQ(s.samples_sent(), 27u);
  // Sample k is p(k * 20 ms): sample 26 at 0.52 s, x = 0.2 * 0.52 = 0.104 m.
  EXPECT_NEAR(out.back().samples[1].x, 0.104, 1e-12);
  EXPECT_EQ(out.back().period_ms, 20);
  EXPECT_FALSE(out.back().end);
}

TEST(SetpointStream, TheCreditWindowBoundsTheTopUp) {
  SetpointStream s(config(), straight(2.0, 0.2));
  s.restart(8);
  SetpointStream::Frames out;
  s.top_up(0, true, at_rest(), out);
  EXPECT_EQ(first_indices(out), (std::vector<std::uint32_t>{0, 5}));
  EXPECT_EQ(s.sent_upto(), 8u);
  // Telemetry: the robot used 3 and has 8 free again: the window is 3 + 8 = 11.
  s.on_telemetry(credit(3, 8));
  out.clear();
  s.top_up(1 * kMs, true, at_rest(), out);
  EXPECT_EQ(first_indices(out), (std::vector<std::uint32_t>{8}));
  EXPECT_EQ(s.sent_upto(), 11u);
}

TEST(SetpointStream, TheLastFrameCarriesEnd) {
  // 0.1 s: samples 0..5, all within the lead.
  SetpointStream s(config(), straight(0.1, 0.2));
  s.restart(32);
  SetpointStream::Frames out;
  s.top_up(0, true, at_rest(), out);
  ASSERT_EQ(out.size(), 2u);
  EXPECT_FALSE(out[0].end);
  EXPECT_TRUE(out[1].end);
  EXPECT_TRUE(s.all_sent());
  EXPECT_FALSE(s.next_top_up(0));
}

TEST(SetpointStream, TopUpWaitsForAFrameOrTheSendInterval) {
  SetpointStream s(config(), straight(4.0, 0.2));
  s.restart(64);
  SetpointStream::Frames out;
  s.top_up(0, true, at_rest(), out);  // 27 samples, next top-up not before 50 ms
  ASSERT_EQ(s.sent_upto(), 27u);
  StreamConditions c = at_rest();
  c.moving = true;
  // At trajectory time 0.06 s the horizon wants floor(0.57 / 0.02) + 2 = 30: 3 new samples,
  // less than a frame of 5, and the send interval has not passed: nothing yet.
  c.traj_time_s = 0.06;
  out.clear();
  s.top_up(10 * kMs, false, c, out);
  EXPECT_TRUE(out.empty());
  // The wake-up asked for: the send interval (50 ms) is later than one period (10 + 20 ms).
  EXPECT_EQ(s.next_top_up(10 * kMs), 50 * kMs);
  // At 50 ms the interval has passed: the 3 go out.
  s.top_up(50 * kMs, false, c, out);
  EXPECT_EQ(first_indices(out), (std::vector<std::uint32_t>{27}));
  EXPECT_EQ(s.sent_upto(), 30u);
  // At 0.16 s: floor(0.67 / 0.02) + 2 = 35, 5 new, a whole frame: at once (before the interval).
  out.clear();
  c.traj_time_s = 0.16;
  s.top_up(60 * kMs, false, c, out);
  EXPECT_EQ(first_indices(out), (std::vector<std::uint32_t>{30}));
}

TEST(SetpointStream, ALaterFrameHeldShowsTheEarlierOneLost) {
  SetpointStream s = prefilled();
  SetpointStream::Frames out;
  // The robot wants 0 and holds 5..9 (bits 4..8: sample next_index + 1 + i): the frame of 5..9
  // arrived, so the one of 0..4, sent before it on the same byte stream, was lost. Known at
  // once: no timeout needed (now = the send time).
  s.on_telemetry(credit(0, 27, 0x1F0u));
  out.clear();
  const auto said = s.resend_lost(0, at_rest(), out);
  ASSERT_TRUE(said);
  EXPECT_EQ(said->first, 0u);
  EXPECT_EQ(said->last, 4u);
  EXPECT_EQ(said->count, 5u);
  EXPECT_STREQ(said->why, "telemetry");
  EXPECT_EQ(first_indices(out), (std::vector<std::uint32_t>{0}));
  EXPECT_EQ(s.samples_resent(), 5u);
}

TEST(SetpointStream, ASampleNotShownAfterTheTimeoutIsLost) {
  SetpointStream s = prefilled();
  SetpointStream::Frames out;
  s.on_telemetry(credit(10, 22));  // 0..9 arrived; 10..26 not shown yet
  out.clear();
  // 99 ms after the send: within the 100 ms timeout, and the robot is not moving (no deadline).
  EXPECT_FALSE(s.resend_lost(99 * kMs, at_rest(), out));
  EXPECT_TRUE(out.empty());
  // 100 ms: 10..26 are resent, in frames of 5 from 10: 10 15 20 25.
  const auto said = s.resend_lost(100 * kMs, at_rest(), out);
  ASSERT_TRUE(said);
  EXPECT_EQ(said->first, 10u);
  EXPECT_EQ(said->last, 26u);
  EXPECT_EQ(first_indices(out), (std::vector<std::uint32_t>{10, 15, 20, 25}));
}

TEST(SetpointStream, UrgentSamplesAreResentAfterHalfATimeout) {
  SetpointStream s = prefilled();
  SetpointStream::Frames out;
  s.on_telemetry(credit(10, 22));
  StreamConditions c = at_rest();
  c.moving = true;
  // Sample k is needed from trajectory time (k - 1) * 0.02 s; at 0.21 s its slack is
  // (k - 1) * 0.02 - 0.21. Urgent, with less than two timeouts (0.2 s) of slack: k <= 21. Those
  // are resent half a timeout (50 ms) after their send; 22..26 wait for the whole timeout.
  c.traj_time_s = 0.21;
  out.clear();
  const auto said = s.resend_lost(50 * kMs, c, out);
  ASSERT_TRUE(said);
  EXPECT_EQ(said->first, 10u);
  EXPECT_EQ(said->last, 21u);
}

TEST(SetpointStream, BlindResendWithoutTelemetrySaidOncePerSilence) {
  SetpointStream s = prefilled();
  SetpointStream::Frames out;
  s.on_telemetry(credit(10, 22));
  StreamConditions c = at_rest();
  c.last_telemetry_us = 0;
  // A blind resend is due a timeout after both the oldest unconfirmed send and the telemetry.
  EXPECT_EQ(s.next_blind_resend(c), 100 * kMs);
  out.clear();
  auto said = s.top_up(100 * kMs, false, c, out);
  ASSERT_TRUE(said);
  EXPECT_STREQ(said->why, "no telemetry");
  EXPECT_EQ(first_indices(out), (std::vector<std::uint32_t>{10, 15, 20, 25}));
  // Another timeout of silence: resent again, not said again.
  out.clear();
  said = s.top_up(200 * kMs, false, c, out);
  EXPECT_FALSE(said);
  EXPECT_EQ(first_indices(out), (std::vector<std::uint32_t>{10, 15, 20, 25}));
  // Telemetry ends the silence: the next one is said.
  s.on_telemetry(credit(10, 22));
  out.clear();
  said = s.top_up(300 * kMs, false, c, out);
  EXPECT_TRUE(said);
}

TEST(SetpointStream, AGapResendsWhatWentWithTheMissingSample) {
  SetpointStream s = prefilled();
  SetpointStream::Frames out;
  s.on_telemetry(credit(5, 27));
  StreamConditions c = at_rest();
  c.last_rtt_ms = 30;
  out.clear();
  // Reported 20 ms after the send, less than the 30 ms round trip: it may predate a resend.
  EXPECT_FALSE(s.on_gap(10, 20 * kMs, c, out));
  EXPECT_TRUE(out.empty());
  // At 30 ms: the frame that carried 10 (10..14) goes again, not more.
  const auto said = s.on_gap(10, 30 * kMs, c, out);
  ASSERT_TRUE(said);
  EXPECT_EQ(said->first, 10u);
  EXPECT_EQ(said->last, 14u);
  EXPECT_STREQ(said->why, "gap");
  // detail holds the low 16 bits of the index: 10 + 65536 is the same sample.
  out.clear();
  EXPECT_TRUE(s.on_gap(static_cast<std::uint16_t>(10 + 65536), 60 * kMs, c, out));
}

TEST(SetpointStream, FrameSizeAndCopiesFollowTheLoss) {
  SetpointStream s(config(), straight(4.0, 0.2));
  s.restart(32);
  StreamConditions c = at_rest();
  EXPECT_EQ(s.frame_samples(c), 5u);
  // A sample costs (16 n + 16) / (n (1 - e)^(16 n + 16)) bytes; at e = 1 %: n = 1 44.1, 2 38.9,
  // 3 40.6, 4 44.7, 5 50.4: frames of 2.
  c.byte_loss = 0.01;
  EXPECT_EQ(s.frame_samples(c), 2u);
  // Not moving: one copy, whatever the loss.
  EXPECT_EQ(s.send_copies(30, c), 1);
  // Moving: a 48-byte frame is lost with p = 1 - 0.99^48 = 0.383, and a miss chance of 1e-6
  // wants N = log(1e-6) / log(p) = 14.4 sends. With 10 rounds of slack left they are spread
  // 1 : 2 : ... : 10, this one ceil(2 N / (10 * 11)) = 1 copy; with no slack (1 round) all of
  // them, ceil(2 N / 2) = 15, at most 5.
  c.moving = true;
  c.traj_time_s = 0.0;
  EXPECT_EQ(s.send_copies(200, c), 1);  // slack 199 * 0.02 = 3.98 s, 39 timeouts: 10 rounds
  EXPECT_EQ(s.send_copies(1, c), 5);    // slack 0
  // A clean link: one copy even at the deadline.
  c.byte_loss = 0.0;
  EXPECT_EQ(s.send_copies(1, c), 1);
}

TEST(SetpointStream, CopiesGoOutAsRepeatedFrames) {
  SetpointStream s(config(), straight(4.0, 0.2));
  s.restart(32);
  StreamConditions c = at_rest();
  c.moving = true;
  c.byte_loss = 0.01;
  SetpointStream::Frames out;
  // Sample 0 has no slack: 5 copies of each frame of 2 (the horizon wants 27 samples).
  s.top_up(0, true, c, out);
  ASSERT_EQ(out.size(), 14u * 5u);
  EXPECT_EQ(out[0], out[4]);
  EXPECT_NE(out[4], out[5]);
  EXPECT_EQ(s.samples_sent(), 27u * 5u);
}

TEST(SetpointStream, RestartForgetsTheTransmitState) {
  SetpointStream s = prefilled();
  SetpointStream::Frames out;
  s.set_reference(straight(0.1, 0.2));  // a resumed segment: counted, not yet restarted
  EXPECT_EQ(s.sample_count(), 6u);
  EXPECT_EQ(s.sent_upto(), 27u);
  s.restart(32);
  EXPECT_EQ(s.sent_upto(), 0u);
  EXPECT_FALSE(s.next_blind_resend(at_rest()));
  // The last run's send interval is forgotten too (the last top-up at 0 would have made it
  // 50 ms): not before one period from now.
  EXPECT_EQ(s.next_top_up(0), 20 * kMs);
  EXPECT_EQ(s.next_top_up(40 * kMs), 60 * kMs);
  // Counters run over the whole session.
  EXPECT_EQ(s.samples_sent(), 27u);
}

// ---- the robot's advertised limits (HELLO_ACK) ------------------------------------------------

TEST(SetpointStream, FramesNeverExceedTheRobotsMaxSamplesPerFrame) {
  // A robot that accepts at most 2 samples per SETPOINTS (max_setpoints_per_frame = 2) gets
  // frames of 2, although the session would batch 5: the prefill's 27 samples are 13 x 2 + 1.
  SetpointStream s(config(), straight(2.0, 0.2));
  s.set_robot_limits(2, 32);
  s.restart(32);
  SetpointStream::Frames out;
  s.top_up(0, true, at_rest(), out);
  ASSERT_EQ(out.size(), 14u);
  for (const auto& f : out) EXPECT_LE(f.samples.size(), 2u);
  EXPECT_EQ(s.sent_upto(), 27u);
}

TEST(SetpointStream, CreditBeyondTheAdvertisedCapacityIsNotUsed) {
  // Capacity 8: telemetry that claims 200 free slots past next_index 0 still allows samples
  // 0..7 only (the prefill would want 27).
  SetpointStream s(config(), straight(2.0, 0.2));
  s.set_robot_limits(10, 8);
  s.restart(32);  // a window larger than the capacity is cut too
  SetpointStream::Frames out;
  s.top_up(0, true, at_rest(), out);
  EXPECT_EQ(s.sent_upto(), 8u);
  s.on_telemetry(credit(0, 200));
  out.clear();
  s.top_up(60 * kMs, true, at_rest(), out);
  EXPECT_EQ(s.sent_upto(), 8u);
  EXPECT_TRUE(out.empty());
}

TEST(SetpointStream, RestartForgetsTheLastRunsTopUpInterval) {
  // Run 1: a window of 3 (less than a frame of 5) sent at t = 0; its next top-up would be
  // due at 50 ms. Run 2 (a resume) restarts at 10 ms with a window of 3: its first non-forced
  // top-up is due at once (nothing was sent in this run), not at the old run's 50 ms.
  SetpointStream s(config(), straight(2.0, 0.2));
  s.restart(3);
  SetpointStream::Frames out;
  s.top_up(0, true, at_rest(), out);
  s.restart(3);
  out.clear();
  s.top_up(10 * kMs, false, at_rest(), out);
  EXPECT_EQ(s.sent_upto(), 3u);
  EXPECT_EQ(out.size(), 1u);
}

TEST(SetpointStream, RestartForgetsTheLastRunsBlindResendNote) {
  // Run 1: no telemetry for a timeout (100 ms): the blind resend at 200 ms is said, the next
  // one (310 ms) not. Run 2 restarts at 320 ms: its first blind resend (430 ms) is said again.
  SetpointStream s(config(), straight(2.0, 0.2));
  s.restart(3);
  SetpointStream::Frames out;
  s.top_up(0, true, at_rest(), out);
  EXPECT_TRUE(s.top_up(200 * kMs, false, at_rest(), out).has_value());
  EXPECT_FALSE(s.top_up(310 * kMs, false, at_rest(), out).has_value()) << "said once";
  s.restart(3);
  s.top_up(320 * kMs, true, at_rest(), out);
  EXPECT_TRUE(s.top_up(430 * kMs, false, at_rest(), out).has_value());
}

TEST(SetpointStream, PacedFramesStopAtTheByteAllowance) {
  // 200 bytes allowed: frames of 5 are 96 bytes on the wire, so two go (8 bytes left) and the
  // third waits for the next call (the first frame of a call always goes).
  SetpointStream s(config(), straight(2.0, 0.2));
  s.restart(32);
  StreamConditions c = at_rest();
  c.byte_allowance = 200;
  SetpointStream::Frames out;
  s.top_up(0, true, c, out);
  EXPECT_EQ(out.size(), 2u);
  EXPECT_EQ(s.sent_upto(), 10u);
  // Nothing allowed: still one frame per call.
  c.byte_allowance = 0;
  out.clear();
  s.top_up(20 * kMs, true, c, out);
  EXPECT_EQ(out.size(), 1u);
  EXPECT_EQ(s.sent_upto(), 15u);
}

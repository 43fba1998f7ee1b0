// ground::wire: SI conversion (rounding, saturation, NaN, angle wrap), encode/Decoder,
// unpack errors, describe().
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>

#include "ground/wire.hpp"

namespace ground::wire {
namespace {

std::vector<Message> one_of_each() {
  Setpoints sp;
  sp.first_index = 7;
  sp.period_ms = 20;
  sp.end = true;
  sp.samples = {Setpoint{0.1, -0.2, 0.3, -0.4, 1.5, -2.5}, Setpoint{1.0, 2.0, 0.0, 0.0, 0.0, 0.0}};
  SetParams params;
  params.raw.mass_kg = 2.5f;
  params.raw.encoder_cpr = 1920;
  SetGains gains;
  gains.raw.controller = 1;
  gains.raw.h2_phi12 = -0.5f;
  Telemetry t;
  t.robot_time_s = 12.345;
  t.x = 0.5;
  t.theta = -1.0;
  t.state = RL_ST_RUNNING;
  t.held_mask = 0x80000005u;  // samples next + 1, next + 3 and next + 32 held
  return {Hello{1, 1, 0, 1, 0xABCD},
          HelloAck{1, 0, 3, 7, 42, 0xABCD, 0x1F, 64, 10, 100, 20},
          Ack{5, RL_MSG_SET_PARAMS},
          Nack{6, RL_MSG_SET_GAINS, RL_NACK_OUT_OF_RANGE, 3},
          params,
          gains,
          sp,
          Start{300},
          Stop{0.5},
          Estop{},
          Ping{1, 2},
          Pong{1, 2, 3, 4},
          Heartbeat{99},
          t,
          Event{RL_EV_WATCHDOG_STOP, 0, 0, 1.5}};
}

TEST(Wire, TypeOfEveryAlternative) {
  const auto msgs = one_of_each();
  ASSERT_EQ(msgs.size(), std::variant_size_v<Message>);
  const uint8_t want[] = {0x01, 0x02, 0x03, 0x04, 0x10, 0x11, 0x20, 0x21,
                          0x22, 0x23, 0x30, 0x31, 0x32, 0x40, 0x41};
  for (size_t i = 0; i < msgs.size(); ++i) {
    EXPECT_EQ(type_of(msgs[i]), want[i]) << i;
  }
}

TEST(Wire, EveryMessageRoundTripsThroughTheDecoder) {
  std::vector<uint8_t> stream;
  uint16_t seq = 100;
  for (const Message& m : one_of_each()) {
    const size_t before = stream.size();
    const size_t n = encode(m, seq++, stream);
    EXPECT_EQ(stream.size(), before + n);
    EXPECT_LE(n, RL_MAX_FRAME);
  }
  Decoder dec;
  std::vector<Frame> got;
  // Feed in awkward chunks of 7 bytes.
  for (size_t i = 0; i < stream.size(); i += 7) {
    const size_t n = std::min<size_t>(7, stream.size() - i);
    dec.feed(std::span<const uint8_t>(stream.data() + i, n),
             [&](const Frame& f) { got.push_back(f); });
  }
  const auto msgs = one_of_each();
  ASSERT_EQ(got.size(), msgs.size());
  for (size_t i = 0; i < msgs.size(); ++i) {
    EXPECT_EQ(got[i].msg, msgs[i]) << describe(msgs[i]) << "\n  vs " << describe(got[i].msg);
    EXPECT_EQ(got[i].seq, 100 + i);
    EXPECT_EQ(got[i].type, type_of(msgs[i]));
  }
  EXPECT_EQ(dec.stats().frames_ok, msgs.size());
  EXPECT_EQ(dec.unpack_errors(), 0u);
}

TEST(Wire, RoundsToTheNearestLsb) {
  // 0.12344 m = 1234.4 counts -> 1234; 0.12346 m -> 1235; -0.00005 m = -0.5 counts -> -1
  // (half away from zero).
  EXPECT_EQ(to_wire(Setpoint{0.12344, 0, 0, 0, 0, 0}).x, 1234);
  EXPECT_EQ(to_wire(Setpoint{0.12346, 0, 0, 0, 0, 0}).x, 1235);
  EXPECT_EQ(to_wire(Setpoint{-0.00005, 0, 0, 0, 0, 0}).x, -1);
  // 0.25 m/s = 2500 counts of 0.1 mm/s; 1.0005 m/s^2 = 1000.5 -> 1001 counts of 1 mm/s^2.
  EXPECT_EQ(to_wire(Setpoint{0, 0, 0.25, 0, 1.0005, 0}).vx, 2500);
  EXPECT_EQ(to_wire(Setpoint{0, 0, 0.25, 0, 1.0005, 0}).ax, 1001);
  // And back: 1234 counts = 0.1234 m exactly as the double nearest 0.1234.
  rl_setpoint w{1234, -1, 2500, 0, 1001, 0};
  EXPECT_EQ(from_wire(w).x, 0.1234);
  EXPECT_EQ(from_wire(w).y, -0.0001);
  EXPECT_EQ(from_wire(w).ax, 1.001);
}

TEST(Wire, SaturatesToTheFieldRangeAndMapsNanToZero) {
  // vx is int16 in 0.1 mm/s: +-3.2767 m/s. 5 m/s -> 32767, -5 m/s -> -32768.
  const rl_setpoint w = to_wire(Setpoint{1e9, -1e9, 5.0, -5.0, 40.0, NAN});
  EXPECT_EQ(w.x, std::numeric_limits<int32_t>::max());
  EXPECT_EQ(w.y, std::numeric_limits<int32_t>::min());
  EXPECT_EQ(w.vx, 32767);
  EXPECT_EQ(w.vy, -32768);
  EXPECT_EQ(w.ax, 32767);
  EXPECT_EQ(w.ay, 0);
  Telemetry t;
  t.err_x = 10.0;         // saturating error field: 3.2767 m
  t.robot_time_s = -1.0;  // unsigned: 0
  t.volts_left = std::numeric_limits<double>::infinity();
  const rl_telemetry tw = to_wire(t);
  EXPECT_EQ(tw.err_x, 32767);
  EXPECT_EQ(tw.robot_time_ms, 0u);
  EXPECT_EQ(tw.volts_left, 32767);
  // STOP: 0.5 m/s^2 = 500 mm/s^2; 100 m/s^2 saturates at 65535.
  EXPECT_EQ(to_rl(Stop{0.5}).u.stop.decel_mm_s2, 500);
  EXPECT_EQ(to_rl(Stop{100.0}).u.stop.decel_mm_s2, 65535);
}

TEST(Wire, AnglesAreWrappedBeforeQuantisation) {
  Telemetry t;
  t.theta = 3.0 * std::numbers::pi / 2.0;  // 270 deg = -90 deg = -15707.96 counts -> -15708
  t.ins_yaw = -std::numbers::pi;           // -31415.93 -> -31416, not wrapped
  EXPECT_EQ(to_wire(t).theta, -15708);
  EXPECT_EQ(to_wire(t).ins_yaw, -31416);
  t.ins_yaw = 3.1416;  // the wire's +pi, 31416 counts, is not wrapped
  EXPECT_EQ(to_wire(t).ins_yaw, 31416);
  t.ins_yaw = 2.0 * std::numbers::pi + 0.1;  // -> 0.1 rad = 1000 counts
  EXPECT_EQ(to_wire(t).ins_yaw, 1000);
  t.ins_yaw = -7.0;  // -7 + 2 pi = -0.716815 -> -7168
  EXPECT_EQ(to_wire(t).ins_yaw, -7168);
}

TEST(Wire, SetpointsCountOutsideTheRangeThrowsNamingIt) {
  Setpoints empty;
  std::vector<uint8_t> out;
  try {
    encode(empty, 0, out);
    FAIL() << "no throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "wire: SETPOINTS with 0 samples; allowed 1..10");
  }
  Setpoints big;
  big.samples.resize(11);
  try {
    encode(big, 0, out);
    FAIL() << "no throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "wire: SETPOINTS with 11 samples; allowed 1..10");
  }
  EXPECT_TRUE(out.empty());
  big.samples.resize(10);
  const size_t n = encode(big, 0, out);
  EXPECT_EQ(n, out.size());
}

TEST(Wire, PayloadOfTheWrongLengthIsAnUnpackError) {
  // A frame with a valid CRC and a known type but a 2-byte ACK payload (ACK has 3).
  const uint8_t payload[2] = {1, 2};
  uint8_t buf[RL_MAX_FRAME];
  const size_t n = rl_frame_encode(RL_MSG_ACK, 1, payload, sizeof payload, buf, sizeof buf);
  ASSERT_GT(n, 0u);
  std::vector<uint8_t> stream(buf, buf + n);
  encode(Ack{1, 2}, 2, stream);
  Decoder dec;
  std::vector<Frame> got;
  dec.feed(stream, [&](const Frame& f) { got.push_back(f); });
  ASSERT_EQ(got.size(), 1u);
  EXPECT_EQ(got[0].seq, 2);
  EXPECT_EQ(dec.unpack_errors(), 1u);
  EXPECT_EQ(dec.stats().frames_ok, 2u);  // both frames were valid at the framing level
  dec.reset();
  EXPECT_EQ(dec.unpack_errors(), 0u);
  EXPECT_EQ(dec.stats().frames_ok, 0u);
}

TEST(Wire, ResetDropsAPartialFrame) {
  std::vector<uint8_t> a;
  encode(Ping{1, 2}, 1, a);
  Decoder dec;
  int n = 0;
  dec.feed(std::span<const uint8_t>(a.data(), 5), [&](const Frame&) { ++n; });
  dec.reset();
  dec.feed(std::span<const uint8_t>(a.data() + 5, a.size() - 5), [&](const Frame&) { ++n; });
  EXPECT_EQ(n, 0);
  dec.feed(a, [&](const Frame&) { ++n; });
  EXPECT_EQ(n, 1);
}

TEST(Wire, Describe) {
  EXPECT_EQ(describe(Ack{5, RL_MSG_SET_PARAMS}), "ACK SET_PARAMS seq 5");
  EXPECT_EQ(describe(Nack{6, RL_MSG_SET_GAINS, RL_NACK_NOT_POSITIVE_DEFINITE, 4}),
            "NACK SET_GAINS seq 6: Phi not positive definite field 4 (h2_phi12)");
  EXPECT_EQ(describe(Nack{7, RL_MSG_START, RL_NACK_NO_SETPOINTS, 0xFF}),
            "NACK START seq 7: setpoint buffer empty");
  EXPECT_EQ(describe(Estop{}), "ESTOP");
  EXPECT_EQ(describe(Stop{0.5}), "STOP decel 0.500 m/s^2");
  EXPECT_EQ(describe(Event{RL_EV_UNDERRUN_STOP, 0, 0, 2.25}),
            "EVENT buffer underrun stop arg 0 detail 0 t=2.250s");
  Telemetry t;
  t.state = RL_ST_READY;
  EXPECT_NE(describe(t).find("state=READY"), std::string::npos);
  SetParams p;
  p.raw.mass_kg = 2.5f;
  EXPECT_NE(describe(p).find("mass_kg=2.5"), std::string::npos);
}

}  // namespace
}  // namespace ground::wire

// The link meter (include/ground/session/link_meter.hpp): frames lost robot -> ground, round
// trips and clock offset from PING/PONG, the loss in bytes and the setpoint timeout.
#include <gtest/gtest.h>

#include <cmath>

#include "ground/session/link_meter.hpp"

using namespace ground;
using namespace ground::detail;

TEST(LinkMeter, SequenceGapsAreLostFramesButAResetIsNot) {
  LinkMeter m;
  m.on_rx_frame(10);
  m.on_rx_frame(11);
  EXPECT_EQ(m.stats().rx_seq_gaps, 0u);
  m.on_rx_frame(14);  // 12 and 13 lost
  EXPECT_EQ(m.stats().rx_seq_gaps, 2u);
  // One frame after no loss: 0; two lost then one received: 1 - 0.98^2 = 0.0396, times the
  // weight of the frame received, 0.98: 0.038808 (a moving average over ~50 frames).
  LinkMeter a;
  a.on_rx_frame(0);
  EXPECT_EQ(a.frame_loss(), 0.0);
  a.on_rx_frame(3);
  EXPECT_NEAR(a.frame_loss(), (1.0 - 0.98 * 0.98) * 0.98, 1e-12);
  m.on_rx_frame(5014);  // a jump of 5000: the robot restarted its sequence
  EXPECT_EQ(m.stats().rx_seq_gaps, 2u);
  m.forget_rx_seq();  // a reopened link: no comparison with the old sequence
  m.on_rx_frame(0);
  EXPECT_EQ(m.stats().rx_seq_gaps, 2u);
  EXPECT_EQ(m.stats().rx_frames, 5u);
}

TEST(LinkMeter, RoundTripLessTheRobotsTurnaroundAndTheClockOffset) {
  LinkMeter m;
  EXPECT_EQ(m.last_rtt_ms(), 0.0);
  const wire::Ping p = m.ping(1000);
  EXPECT_EQ(p.id, 1u);
  EXPECT_EQ(p.ground_time_us, 1000u);
  wire::Pong pong;
  pong.id = p.id;
  pong.robot_rx_us = 5000;
  pong.robot_tx_us = 5300;  // 300 us in the robot
  m.on_pong(pong, 21000);
  // (21000 - 1000 - 300) us = 19.7 ms.
  ASSERT_EQ(m.stats().rtt_ms.size(), 1u);
  EXPECT_NEAR(m.last_rtt_ms(), 19.7, 1e-12);
  // Robot midpoint 5150, ground midpoint (1000 + 21000) / 2 = 11000: -5.85 ms.
  EXPECT_NEAR(m.stats().clock_offset_ms, -5.85, 1e-12);
  // The same PONG again matches nothing.
  m.on_pong(pong, 30000);
  EXPECT_EQ(m.stats().rtt_ms.size(), 1u);
}

TEST(LinkMeter, OnlyTheLastEightPingsAreMatched) {
  LinkMeter m;
  for (int i = 0; i < 9; ++i) m.ping(i * 1000);  // ids 1..9; 1 is forgotten
  wire::Pong pong;
  pong.id = 1;
  m.on_pong(pong, 20000);
  EXPECT_TRUE(m.stats().rtt_ms.empty());
  // A PONG of 5 also forgets 2..4, older than it.
  pong.id = 5;
  m.on_pong(pong, 20000);
  pong.id = 3;
  m.on_pong(pong, 20000);
  EXPECT_EQ(m.stats().rtt_ms.size(), 1u);
  EXPECT_NEAR(m.last_rtt_ms(), (20000 - 4000) / 1000.0, 1e-12);
}

TEST(LinkMeter, SetpointTimeoutFromTheWorstOfTheLastFourRoundTrips) {
  LinkMeter m;
  // No round trip yet, telemetry every 50 ms: 2 * 50 + 20 = 120 ms.
  EXPECT_EQ(m.setpoint_timeout(50), 120'000);
  // Round trips 90, 10, 80, 5, 6 ms: the last four are 10, 80, 5, 6, the worst 80: 200 ms.
  const double rtts[] = {90, 10, 80, 5, 6};
  for (int i = 0; i < 5; ++i) {
    const wire::Ping p = m.ping(0);
    wire::Pong pong;
    pong.id = p.id;
    m.on_pong(pong, static_cast<Micros>(rtts[i] * 1000));
  }
  EXPECT_EQ(m.setpoint_timeout(50), 200'000);
  // A period of 0 counts as 1 ms: 80 + 2 + 20 = 102 ms.
  EXPECT_EQ(m.setpoint_timeout(0), 102'000);
}

TEST(LinkMeter, ByteLossFromTheFrameLossAtTheMeanFrameLength) {
  LinkMeter m;
  EXPECT_EQ(m.byte_loss(), 0.0);  // nothing received
  m.on_rx_bytes(400);
  m.on_rx_frame(0);
  m.on_rx_frame(1);
  EXPECT_EQ(m.byte_loss(), 0.0);  // no loss (under 1e-3 counts as none)
  m.on_rx_frame(4);               // 2 lost
  // Frame loss f = (1 - 0.98^2) * 0.98 (see above); 400 bytes over 3 received + 2 lost frames:
  // 80 bytes a frame; a byte is lost with 1 - (1 - f)^(1 / 80).
  const double f = (1.0 - 0.98 * 0.98) * 0.98;
  EXPECT_NEAR(m.frame_loss(), f, 1e-12);
  EXPECT_NEAR(m.byte_loss(), 1.0 - std::pow(1.0 - f, 1.0 / 80.0), 1e-12);
}

// The firmware against the ground side's own codec (ground::wire, C++): handshake,
// SET_PARAMS, SET_GAINS, a streamed trajectory under credit, START, telemetry, PING/PONG,
// END, STOP, all in memory with a simulated robot under the firmware.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "fw_harness.hpp"
#include "ground/wire.hpp"

namespace wire = ground::wire;
using fwtest::Harness;

namespace {

// Counter-clockwise circle of radius 0.4 m through C's start point (L, 0), speed ramped
// up over 1 s to 0.25 m/s (same construction as the closed-loop test).
wire::Setpoint circle_at(double t, double lookahead) {
  const double rho = 0.4, w = 0.25 / rho;
  double phi, phid, phidd;
  if (t < 1.0) {
    phi = w * (t * t * t - 0.5 * t * t * t * t);
    phid = w * (3 * t * t - 2 * t * t * t);
    phidd = w * (6 * t - 6 * t * t);
  } else {
    phi = w / 2 + w * (t - 1);
    phid = w;
    phidd = 0;
  }
  const double c = std::cos(phi), s = std::sin(phi);
  wire::Setpoint p;
  p.x = lookahead + rho * s;
  p.y = rho * (1 - c);
  p.vx = rho * phid * c;
  p.vy = rho * phid * s;
  p.ax = rho * (phidd * c - phid * phid * s);
  p.ay = rho * (phidd * s + phid * phid * c);
  return p;
}

struct Ground {
  Harness& h;
  wire::Decoder dec;
  std::vector<wire::Frame> frames;
  uint16_t seq = 100;
  explicit Ground(Harness& hh) : h(hh) {
    h.tap = [this](const std::vector<uint8_t>& bytes) {
      dec.feed(std::span<const uint8_t>(bytes),
               [this](const wire::Frame& f) { frames.push_back(f); });
    };
  }
  uint16_t send(const wire::Message& m) {
    std::vector<uint8_t> bytes;
    wire::encode(m, seq, bytes);
    h.send_bytes(bytes);
    return seq++;
  }
  template <class T>
  std::vector<T> all() const {
    std::vector<T> out;
    for (const auto& f : frames)
      if (const T* m = std::get_if<T>(&f.msg)) out.push_back(*m);
    return out;
  }
  bool acked(uint16_t s) const {
    for (const auto& a : all<wire::Ack>())
      if (a.acked_seq == s) return true;
    return false;
  }
};

}  // namespace

TEST(FwWire, HandshakeStreamAndTelemetryWithTheGroundCodec) {
  Harness h(0, true);
  Ground g(h);
  const double lookahead = h.plant.robot.lookahead;

  wire::Hello hello;
  hello.session_id = 0x5EED;
  g.send(hello);
  h.run_ms(1);
  const auto acks = g.all<wire::HelloAck>();
  ASSERT_EQ(acks.size(), 1u);
  EXPECT_EQ(acks[0].session_id, 0x5EEDu);
  EXPECT_EQ(acks[0].setpoint_capacity, FW_SETPOINT_CAPACITY);
  EXPECT_EQ(acks[0].control_rate_hz, 100);

  wire::SetParams sp;
  sp.raw = fwtest::make_params(h.plant.robot);
  wire::SetGains sg;
  sg.raw = fwtest::make_h2_gains(0.2f, 1.0f, 4.0f);
  const uint16_t sp_seq = g.send(sp);
  const uint16_t sg_seq = g.send(sg);
  h.run_ms(1);
  EXPECT_TRUE(g.acked(sp_seq));
  EXPECT_TRUE(g.acked(sg_seq));

  // 6 s of reference at 20 ms: samples 0..300, the last flagged END.
  const uint16_t period_ms = 20;
  const uint32_t n_samples = 301;
  uint32_t sent = 0;
  auto send_upto = [&](uint32_t limit) {
    limit = std::min(limit, n_samples);
    while (sent < limit) {
      wire::Setpoints f;
      f.first_index = sent;
      f.period_ms = period_ms;
      while (f.samples.size() < RL_SETPOINTS_MAX && sent < limit) {
        f.samples.push_back(circle_at(sent * period_ms * 1e-3, lookahead));
        ++sent;
      }
      f.end = (sent == n_samples);
      g.send(f);
    }
  };
  send_upto(FW_SETPOINT_CAPACITY);  // pre-fill
  wire::Start st;
  st.delay_ms = 100;
  const uint16_t st_seq = g.send(st);
  h.run_until_input_read();
  EXPECT_TRUE(g.acked(st_seq));

  // Run 7 s: top up by the credit of each telemetry frame, ping now and then.
  size_t seen = 0;
  uint32_t ping_id = 0;
  bool saw_armed = false, saw_running = false;
  for (int ms = 0; ms < 7000; ++ms) {
    h.run_ms(1);
    const auto tel = g.all<wire::Telemetry>();
    for (; seen < tel.size(); ++seen) {
      const wire::Telemetry& t = tel[seen];
      if (t.state == RL_ST_ARMED) {
        saw_armed = true;
        EXPECT_LT(t.traj_time_s, 0.0);
      }
      if (t.state == RL_ST_RUNNING) saw_running = true;
      send_upto(t.next_index + t.free_slots);
    }
    if (ms % 500 == 0) {
      wire::Ping p;
      p.id = ++ping_id;
      p.ground_time_us = static_cast<uint32_t>(ms) * 1000u;
      g.send(p);
    }
  }
  EXPECT_TRUE(saw_armed);
  EXPECT_TRUE(saw_running);
  EXPECT_EQ(sent, n_samples);

  const auto tel = g.all<wire::Telemetry>();
  ASSERT_GT(tel.size(), 340u);  // 7 s at 50 Hz = 350
  const wire::Telemetry& last = tel.back();
  EXPECT_EQ(last.state, RL_ST_RUNNING);  // trajectory done, waiting for STOP
  EXPECT_TRUE(last.flags & RL_TF_TRAJ_DONE);
  EXPECT_TRUE(last.flags & RL_TF_SESSION);
  EXPECT_TRUE(last.flags & RL_TF_PARAMS_OK);
  EXPECT_TRUE(last.flags & RL_TF_GAINS_OK);
  EXPECT_TRUE(last.flags & RL_TF_INS_OK);
  EXPECT_NEAR(last.traj_time_s, 6.0, 1e-9);  // held at the last sample, 300 * 20 ms
  // The robot's pose in telemetry matches the simulated robot, and its error is small.
  EXPECT_NEAR(last.x, h.plant.x, 0.005);
  EXPECT_NEAR(last.y, h.plant.y, 0.005);
  // (From 2 s until the end: this reference does not come to rest at its last sample, so
  // holding that sample at zero velocity brakes the robot hard, as it must.)
  double max_err = 0;
  for (const auto& t : tel)
    if (t.traj_time_s > 2.0 && !(t.flags & RL_TF_TRAJ_DONE))
      max_err = std::max(max_err, std::hypot(t.err_x, t.err_y));
  EXPECT_LT(max_err, 0.002);

  const auto pongs = g.all<wire::Pong>();
  ASSERT_EQ(pongs.size(), ping_id);
  EXPECT_EQ(pongs.back().id, ping_id);
  EXPECT_EQ(g.all<wire::Nack>().size(), 0u);

  wire::Stop stop;
  stop.decel_mps2 = 1.0;
  const uint16_t stop_seq = g.send(stop);
  h.run_ms(200);
  EXPECT_TRUE(g.acked(stop_seq));
  bool stopped_event = false;
  for (const auto& e : g.all<wire::Event>()) stopped_event |= (e.code == RL_EV_STOPPED);
  EXPECT_TRUE(stopped_event);
  EXPECT_EQ(g.all<wire::Telemetry>().back().state, RL_ST_STOPPED);
  EXPECT_EQ(g.dec.stats().crc_errors, 0u);
  EXPECT_EQ(g.dec.unpack_errors(), 0u);
  EXPECT_EQ(h.fw.stats.tx_dropped_telemetry, 0u);
}

// The firmware's link behaviour through its C API and a fake HAL: handshake, every bound
// and NACK case, credit, watchdog and underrun timing, ESTOP, the TX queue, clock wrap.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <functional>
#include <iostream>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "fw_harness.hpp"

using fwtest::Harness;

namespace {

// A slow straight line of C from (L, 0) at 0.1 m/s (the reference never moves far).
std::vector<rl_setpoint> line_samples(uint32_t first, uint32_t n, uint16_t period_ms,
                                      double speed = 0.1) {
  std::vector<rl_setpoint> out;
  for (uint32_t k = first; k < first + n; ++k) {
    const double t = k * period_ms * 1e-3;
    out.push_back(fwtest::to_setpoint({0.08 + speed * t, 0, speed, 0, 0, 0}));
  }
  return out;
}

// Send samples [first, first + n) in frames of up to 10.
void stream(Harness& h, uint32_t first, uint32_t n, uint16_t period_ms, uint8_t end_flag = 0) {
  const auto all = line_samples(first, n, period_ms);
  for (uint32_t i = 0; i < n; i += RL_SETPOINTS_MAX) {
    const uint32_t c = std::min<uint32_t>(RL_SETPOINTS_MAX, n - i);
    std::vector<rl_setpoint> batch(all.begin() + i, all.begin() + i + c);
    h.setpoints(first + i, period_ms, batch, (i + c == n) ? end_flag : 0);
  }
}

void configured(Harness& h) {
  h.configure(fwtest::make_params(fwtest::Robot{}), fwtest::make_h2_gains());
}

}  // namespace

TEST(FwLink, StaticRamWithinBudget) {
  // Host figures (8-byte pointers; the dsPIC's are 2 bytes, so this is conservative).
  std::cout << "sizeof(fw_state) = " << sizeof(fw_state) << " of " << FW_STATIC_RAM_BUDGET
            << "\n  setpoint ring " << sizeof(fw_setpoints) << " (" << FW_SETPOINT_CAPACITY << " x "
            << sizeof(rl_setpoint) << " + indices)"
            << "\n  rx decoder    " << sizeof(rl_decoder) << "\n  tx queue      " << sizeof(fw_txq)
            << "\n  estimator     " << sizeof(fw_estimator) << "\n  model         "
            << sizeof(fw_model) << "\n  gains         "
            << sizeof(fw_h2_gains) + sizeof(fw_kan_gains) << "\n  kanayama st.  "
            << sizeof(fw_kan_state) << "\n  run           " << sizeof(fw_run)
            << "\n  event queue   " << sizeof(fw_event_queue) << "\n  stats         "
            << sizeof(fw_stats) << "\n  other         "
            << sizeof(fw_state) - sizeof(fw_setpoints) - sizeof(rl_decoder) - sizeof(fw_txq) -
                   sizeof(fw_estimator) - sizeof(fw_model) - sizeof(fw_h2_gains) -
                   sizeof(fw_kan_gains) - sizeof(fw_kan_state) - sizeof(fw_run) -
                   sizeof(fw_event_queue) - sizeof(fw_stats)
            << " (HAL pointer, clocks, ids, flags, padding)\n";
  EXPECT_LE(sizeof(fw_state), FW_STATIC_RAM_BUDGET);
  EXPECT_EQ(sizeof(rl_setpoint), 16u);
}

TEST(FwLink, TelemetrySizesAgreeWithTheCodec) {
  rl_msg m{};
  m.type = RL_MSG_TELEMETRY;
  EXPECT_EQ(rl_msg_payload_size(&m), FW_TELEMETRY_PAYLOAD);
  // Worst case on the wire: a body without zero bytes, one COBS code byte, the delimiter.
  EXPECT_EQ(FW_TX_MAX_FRAME, RL_HEADER_SIZE + FW_TELEMETRY_PAYLOAD + RL_CRC_SIZE + 2u);
}

TEST(FwLink, ResetEventAtInitAndNoTelemetryBeforeHello) {
  Harness h;
  ASSERT_FALSE(h.received.empty());
  EXPECT_EQ(h.received.front().msg.type, RL_MSG_EVENT);
  EXPECT_EQ(h.received.front().msg.u.event.code, RL_EV_RESET);
  h.run_ms(300);
  EXPECT_EQ(h.count_type(RL_MSG_TELEMETRY), 0u);
  EXPECT_EQ(fw_robot_state(&h.fw), RL_ST_IDLE);
}

TEST(FwLink, HelloAckAndTelemetryAtTheIdlePeriodUntilSetParams) {
  Harness h;
  h.hello(RL_PROTOCOL_VERSION, RL_PROTOCOL_VERSION, 0xABCD1234u);
  h.run_ms(1);
  ASSERT_EQ(h.count_type(RL_MSG_HELLO_ACK), 1u);
  rl_hello_ack a{};
  for (const auto& f : h.received)
    if (f.msg.type == RL_MSG_HELLO_ACK) a = f.msg.u.hello_ack;
  EXPECT_EQ(a.version, RL_PROTOCOL_VERSION);
  EXPECT_EQ(a.fw_major, FW_VERSION_MAJOR);
  EXPECT_EQ(a.robot_id, 0xC0FFEEu);
  EXPECT_EQ(a.session_id, 0xABCD1234u);
  EXPECT_EQ(a.capabilities, RL_CAP_H2 | RL_CAP_KANAYAMA_PI | RL_CAP_INS | RL_CAP_ENCODERS |
                                RL_CAP_STOP_ALONG_PATH | RL_CAP_H2I);
  EXPECT_EQ(a.setpoint_capacity, FW_SETPOINT_CAPACITY);
  EXPECT_EQ(a.max_setpoints_per_frame, RL_SETPOINTS_MAX);
  EXPECT_EQ(a.control_rate_hz, 100);
  // Before any SET_PARAMS the idle period (PROTOCOL.md 8.1): 200 ms, 70 B each, 36.5 % of a
  // 9600 baud line (it was 20 ms, 3500 B/s, more than such a line carries).
  EXPECT_EQ(a.telemetry_period_ms, 200);
  h.run_ms(1000);
  // A frame each time robot time passes a multiple of 200 ms: at 200, 400, 600, 800 and (if its
  // 20 ms tick is already due) 1000 ms.
  EXPECT_GE(h.count_type(RL_MSG_TELEMETRY), 4u);
  EXPECT_LE(h.count_type(RL_MSG_TELEMETRY), 5u);
  std::vector<uint32_t> times;
  for (const auto& f : h.received)
    if (f.msg.type == RL_MSG_TELEMETRY) times.push_back(f.msg.u.telemetry.robot_time_ms);
  for (std::size_t i = 1; i < times.size(); ++i) EXPECT_EQ(times[i] - times[i - 1], 200u);
  const auto t = h.last_telemetry();
  ASSERT_TRUE(t);
  EXPECT_TRUE(t->flags & RL_TF_SESSION);
  EXPECT_EQ(t->state, RL_ST_IDLE);
  EXPECT_EQ(t->next_index, 0u);
  EXPECT_EQ(t->free_slots, FW_SETPOINT_CAPACITY);
}

TEST(FwLink, SetParamsPeriodTakesEffectAtOnce) {
  // The idle period's next frame is at 200 ms; a SET_PARAMS with 40 ms at 100 ms brings it
  // forward: the next one is due one period of the 20 ms schedule after it at the latest
  // (PROTOCOL.md 8.1: within 40 ms), then every 40 ms: by 1000 ms, ~120, 160, ..., 1000 ms.
  Harness h;
  h.hello(RL_PROTOCOL_VERSION, RL_PROTOCOL_VERSION, 1u);
  h.run_ms(100);
  EXPECT_EQ(h.count_type(RL_MSG_TELEMETRY), 0u);
  const uint16_t seq = h.set_params(fwtest::make_params(fwtest::Robot{}, 40, 500, 10));
  h.run_ms(45);
  EXPECT_TRUE(h.ack_for(seq));
  EXPECT_GE(h.count_type(RL_MSG_TELEMETRY), 1u) << "within one new period of the SET_PARAMS";
  h.run_ms(855);
  std::vector<uint32_t> times;
  for (const auto& f : h.received)
    if (f.msg.type == RL_MSG_TELEMETRY) times.push_back(f.msg.u.telemetry.robot_time_ms);
  ASSERT_GE(times.size(), 21u);
  for (std::size_t i = 2; i < times.size(); ++i) EXPECT_EQ(times[i] - times[i - 1], 40u) << i;
}

TEST(FwLink, AcceptedHelloMakesThePoseTheOrigin) {
  Harness h;
  configured(h);
  for (int i = 0; i < 50; ++i) {  // pushed forward: 24 counts per 10 ms on both wheels
    h.hal.enc_left += 24;
    h.hal.enc_right += 24;
    h.run_ms(10);
  }
  fw_kin k;
  fw_estimate(&h.fw, &k);
  EXPECT_NEAR(k.x, 50 * 24 * (2 * M_PI / 1440) * 0.03, 1e-4);  // 0.157 m
  const uint16_t resets = h.fw.stats.pose_resets;
  h.hello();
  h.run_ms(1);
  EXPECT_EQ(h.fw.stats.pose_resets, resets + 1);
  fw_estimate(&h.fw, &k);
  EXPECT_FLOAT_EQ(k.x, 0.0f);
  EXPECT_FLOAT_EQ(k.theta, 0.0f);
  h.run_ms(25);
  EXPECT_EQ(h.last_telemetry()->x, 0);
}

TEST(FwLink, TelemetryPeriodFromSetParams) {
  Harness h;
  h.configure(fwtest::make_params(fwtest::Robot{}, 50, 500), fwtest::make_h2_gains());
  const size_t before = h.count_type(RL_MSG_TELEMETRY);
  h.run_ms(1000);
  EXPECT_NEAR(static_cast<double>(h.count_type(RL_MSG_TELEMETRY) - before), 20.0, 1.0);  // 1000/50
}

TEST(FwLink, VersionNegotiation) {
  Harness h;
  const uint16_t too_new = h.hello(RL_PROTOCOL_VERSION + 1, RL_PROTOCOL_VERSION + 3);
  const uint16_t too_old = h.hello(0, RL_PROTOCOL_VERSION - 1);
  h.run_ms(100);
  ASSERT_TRUE(h.nack_for(too_new));
  EXPECT_EQ(h.nack_for(too_new)->reason, RL_NACK_VERSION);
  EXPECT_EQ(h.nack_for(too_new)->acked_type, RL_MSG_HELLO);
  ASSERT_TRUE(h.nack_for(too_old));
  EXPECT_EQ(h.nack_for(too_old)->reason, RL_NACK_VERSION);
  EXPECT_EQ(h.fw.session, 0);
  EXPECT_EQ(h.count_type(RL_MSG_TELEMETRY), 0u);  // no session
  h.hello(0, 9);                                  // a range containing our version is accepted
  h.run_ms(260);                                  // the idle telemetry period: 200 ms
  EXPECT_EQ(h.count_type(RL_MSG_HELLO_ACK), 1u);
  EXPECT_GE(h.count_type(RL_MSG_TELEMETRY), 1u);
}

TEST(FwLink, VersionOneGroundGetsNackVersionInItsOwnHeaderVersion) {
  // A ground of protocol version 1 (HELLO 1..1, header version 1; hello_v1.txt): the robot,
  // version 2 only, answers NACK VERSION in header version 1, which that ground's decoder
  // delivers (PROTOCOL.md 8.2); no session starts.
  Harness h;
  std::vector<uint8_t> nack_versions;
  rl_decoder d;
  rl_decoder_init(&d);
  h.tap = [&](const std::vector<uint8_t>& bytes) {
    size_t off = 0;
    while (off < bytes.size()) {
      rl_frame f;
      int got = 0;
      off += rl_decoder_feed(&d, bytes.data() + off, bytes.size() - off, &f, &got);
      if (got && f.type == RL_MSG_NACK) nack_versions.push_back(f.version);
    }
  };
  rl_msg m{};
  m.type = RL_MSG_HELLO;
  m.u.hello = rl_hello{1, 1, 0, 1, 0xC0FFEE02u};
  uint8_t payload[RL_MAX_PAYLOAD];
  size_t len = 0;
  ASSERT_EQ(rl_msg_pack(&m, payload, sizeof payload, &len), RL_OK);
  std::vector<uint8_t> frame(RL_MAX_FRAME);
  frame.resize(rl_frame_encode_v(1, RL_MSG_HELLO, 77, payload, len, frame.data(), frame.size()));
  h.send_bytes(frame);
  h.run_ms(50);
  const auto n = h.nack_for(77);
  ASSERT_TRUE(n);
  EXPECT_EQ(n->reason, RL_NACK_VERSION);
  EXPECT_EQ(n->field, 0xFF);
  ASSERT_EQ(nack_versions.size(), 1u);
  EXPECT_EQ(nack_versions[0], 1u);
  EXPECT_EQ(h.fw.session, 0);
  EXPECT_EQ(h.count_type(RL_MSG_TELEMETRY), 0u);
}

// ---- every bound ---------------------------------------------------------------------------

namespace {

template <class T>
bool make_out(T& field, double lo, double hi, int which) {
  if constexpr (std::is_floating_point_v<T>) {
    switch (which) {
      case 0:
        field = static_cast<T>(lo - std::max(std::abs(lo) * 0.5, 1e-3));
        return true;
      case 1:
        field = static_cast<T>(hi + std::max(std::abs(hi) * 0.5, 1.0));
        return true;
      default:
        field = std::numeric_limits<T>::quiet_NaN();
        return true;
    }
  } else {
    switch (which) {
      case 0:
        if (lo <= 0) return false;
        field = static_cast<T>(lo - 1);
        return true;
      case 1:
        if (hi >= static_cast<double>(std::numeric_limits<T>::max())) return false;
        field = static_cast<T>(hi + 1);
        return true;
      default:
        return false;
    }
  }
}

using ParamsMutator = std::function<bool(rl_set_params&, int)>;
using GainsMutator = std::function<bool(rl_set_gains&, int)>;

std::vector<ParamsMutator> params_mutators() {
  std::vector<ParamsMutator> v;
#define X(ctype, name, unit, lo, hi, doc) \
  v.push_back([](rl_set_params& p, int w) { return make_out(p.name, lo, hi, w); });
  RL_PARAMS_FIELDS(X)
#undef X
  return v;
}

std::vector<GainsMutator> gains_mutators() {
  std::vector<GainsMutator> v;
#define X(ctype, name, unit, lo, hi, doc) \
  v.push_back([](rl_set_gains& g, int w) { return make_out(g.name, lo, hi, w); });
  RL_GAINS_FIELDS(X)
#undef X
  return v;
}

// Another valid parameter set, different in every field: a half-applied NACKed message
// would show in the model.
rl_set_params other_params() {
  fwtest::Robot r;
  r.m *= 1.1;
  r.ic *= 1.1;
  r.d *= 1.1;
  r.lookahead *= 1.1;
  r.r *= 1.1;
  r.half_track *= 1.1;
  r.jm *= 1.1;
  r.ra *= 1.1;
  r.kt *= 1.1;
  r.kb *= 1.1;
  r.n *= 1.1;
  r.v_supply *= 1.1;
  r.cpr += 1;
  return fwtest::make_params(r, 30, 600, 20);
}

}  // namespace

TEST(FwLink, EveryParamsFieldOutOfRangeIsNackedWithItsIndexAndNothingApplied) {
  Harness h;
  configured(h);
  const fw_model applied = h.fw.model;
  const auto muts = params_mutators();
  ASSERT_EQ(muts.size(), 16u);
  int cases = 0;
  for (size_t i = 0; i < muts.size(); ++i) {
    for (int which = 0; which < 3; ++which) {
      rl_set_params bad = other_params();
      if (!muts[i](bad, which)) continue;
      const size_t events_before = h.events(RL_EV_PARAM_REFUSED).size();
      const uint16_t seq = h.set_params(bad);
      h.run_ms(1);
      const auto n = h.nack_for(seq);
      ASSERT_TRUE(n) << "field " << rl_params_field_name(static_cast<uint8_t>(i)) << " case "
                     << which;
      EXPECT_EQ(n->reason, RL_NACK_OUT_OF_RANGE) << rl_params_field_name(static_cast<uint8_t>(i));
      EXPECT_EQ(n->field, i) << rl_params_field_name(static_cast<uint8_t>(i));
      EXPECT_EQ(n->acked_type, RL_MSG_SET_PARAMS);
      EXPECT_FALSE(h.ack_for(seq));
      const auto ev = h.events(RL_EV_PARAM_REFUSED);
      ASSERT_EQ(ev.size(), events_before + 1);
      EXPECT_EQ(ev.back().arg, RL_MSG_SET_PARAMS);
      EXPECT_EQ(ev.back().detail, i);
      EXPECT_EQ(std::memcmp(&h.fw.model, &applied, sizeof applied), 0)
          << "model changed by a refused " << rl_params_field_name(static_cast<uint8_t>(i));
      EXPECT_EQ(h.fw.telemetry_period_ms, 20);
      EXPECT_EQ(h.fw.watchdog_ms, 500);
      EXPECT_EQ(h.fw.control_period_ms, 10);
      ++cases;
    }
  }
  // 12 floats x 3 (below, above, NaN) + cpr, telemetry, watchdog, control period x 2 (below,
  // above) = 44
  EXPECT_EQ(cases, 44);
  // The other set itself is valid and is applied whole.
  const uint16_t ok = h.set_params(other_params());
  h.run_ms(1);
  EXPECT_TRUE(h.ack_for(ok));
  EXPECT_EQ(h.fw.telemetry_period_ms, 30);
  EXPECT_EQ(h.fw.control_period_ms, 20);
  EXPECT_NEAR(h.fw.model.lookahead, 0.088, 1e-6);
}

TEST(FwLink, ControlPeriodOutsideFiveToFiftyMsIsNackedNamingIt) {
  // control_period_ms is SET_PARAMS field 15, bounds 5..50 ms (PROTOCOL.md 7.5): 4 and 51 are
  // refused with OUT_OF_RANGE naming field 15 and nothing applied; 5 and 50 are accepted.
  Harness h;
  configured(h);
  for (const uint16_t bad : {0, 4, 51, 1000}) {
    const uint16_t seq = h.set_params(fwtest::make_params(fwtest::Robot{}, 1000, 500, bad));
    h.run_ms(1);
    ASSERT_TRUE(h.nack_for(seq)) << bad;
    EXPECT_EQ(h.nack_for(seq)->reason, RL_NACK_OUT_OF_RANGE) << bad;
    EXPECT_EQ(h.nack_for(seq)->field, 15) << bad;
    EXPECT_STREQ(rl_params_field_name(15), "control_period_ms");
    EXPECT_EQ(h.fw.control_period_ms, 10) << bad;
    EXPECT_EQ(h.fw.telemetry_period_ms, 20) << bad;  // nothing of it applied
  }
  // Telemetry faster than control: OUT_OF_RANGE naming telemetry_period_ms (13).
  const uint16_t fast = h.set_params(fwtest::make_params(fwtest::Robot{}, 20, 500, 40));
  h.run_ms(1);
  ASSERT_TRUE(h.nack_for(fast));
  EXPECT_EQ(h.nack_for(fast)->reason, RL_NACK_OUT_OF_RANGE);
  EXPECT_EQ(h.nack_for(fast)->field, 13);
  EXPECT_EQ(h.fw.control_period_ms, 10);
  for (const uint16_t good : {5, 50, 10}) {
    const uint16_t seq = h.set_params(fwtest::make_params(fwtest::Robot{}, 50, 500, good));
    h.run_ms(1);
    EXPECT_TRUE(h.ack_for(seq)) << good;
    EXPECT_EQ(h.fw.control_period_ms, good);
  }
}

namespace {

// Control ticks in one second of HAL time with the control period set to period_ms, and the
// rate HELLO_ACK reports afterwards.
void ticks_at(uint16_t period_ms, uint32_t want_ticks, uint8_t want_rate_hz) {
  Harness h;
  h.configure(
      fwtest::make_params(fwtest::Robot{}, std::max<uint16_t>(period_ms, 20), 500, period_ms),
      fwtest::make_h2_gains());
  h.run_ms(100);  // past the rescheduling at SET_PARAMS
  const uint32_t before = h.fw.stats.control_ticks;
  h.run_ms(1000);
  // Ticks at T0 + k period: a 1 s window holds floor or ceil of 1000 / period of them.
  const uint32_t ticks = h.fw.stats.control_ticks - before;
  EXPECT_TRUE(ticks == want_ticks || (1000u % period_ms != 0 && ticks + 1u == want_ticks))
      << period_ms << " ms: " << ticks << " ticks";
  EXPECT_EQ(h.fw.stats.control_overruns, 0u);
  const size_t acks = h.count_type(RL_MSG_HELLO_ACK);
  h.hello();
  h.run_ms(1);
  ASSERT_EQ(h.count_type(RL_MSG_HELLO_ACK), acks + 1);
  rl_hello_ack a{};
  for (const auto& f : h.received)
    if (f.msg.type == RL_MSG_HELLO_ACK) a = f.msg.u.hello_ack;
  EXPECT_EQ(a.control_rate_hz, want_rate_hz) << period_ms << " ms";
}

}  // namespace

TEST(FwLink, ControlTicksAtTheSetPeriodAndHelloAckReportsItsRate) {
  ticks_at(10, 100, 100);  // the default
  ticks_at(20, 50, 50);    // 1000 ms / 20 ms
  ticks_at(40, 25, 25);
  ticks_at(5, 200, 200);
  ticks_at(50, 20, 20);
  ticks_at(7, 143, 143);  // 1000 / 7 = 142.9: 142 or 143 ticks in a 1 s window; rate rounded
}

TEST(FwLink, ControlPeriodCannotChangeDuringARun) {
  // SET_PARAMS is refused (BAD_STATE) while ARMED, RUNNING or STOPPING: the period of a run is
  // the one it started with.
  Harness h;
  h.configure(fwtest::make_params(fwtest::Robot{}, 40, 500, 20), fwtest::make_h2_gains());
  stream(h, 0, 20, 20);
  h.start(100);
  h.run_ms(1);
  ASSERT_EQ(fw_robot_state(&h.fw), RL_ST_ARMED);
  const uint16_t armed = h.set_params(fwtest::make_params(fwtest::Robot{}, 40, 500, 40));
  h.run_ms(150);
  ASSERT_EQ(fw_robot_state(&h.fw), RL_ST_RUNNING);
  const uint16_t running = h.set_params(fwtest::make_params(fwtest::Robot{}, 40, 500, 40));
  h.run_ms(1);
  EXPECT_EQ(h.nack_for(armed)->reason, RL_NACK_BAD_STATE);
  EXPECT_EQ(h.nack_for(running)->reason, RL_NACK_BAD_STATE);
  EXPECT_EQ(h.fw.control_period_ms, 20);
}

TEST(FwLink, EveryGainsFieldOutOfRangeIsNackedWithItsIndexAndNothingApplied) {
  Harness h;
  configured(h);
  const fw_h2_gains h2 = h.fw.h2;
  const fw_kan_gains kan = h.fw.kan;
  const uint8_t ctrl = h.fw.controller;
  const fw_h2i_gains h2i = h.fw.h2i;
  const auto muts = gains_mutators();
  ASSERT_EQ(muts.size(), 13u);
  int cases = 0;
  for (size_t i = 0; i < muts.size(); ++i) {
    for (int which = 0; which < 3; ++which) {
      rl_set_gains bad = fwtest::make_kanayama_gains();  // differs from the applied H2 set
      bad.h2_alpha2 = 0.3f;
      bad.kan_kx = 7.0f;
      // h2i_ki, h2i_fmax (11, 12) are on the wire with controller 3 only.
      if (i >= 11) {
        bad.controller = RL_CTRL_H2I;
        bad.h2i_ki = 1.0f;
        bad.h2i_fmax = 1.0f;
      }
      if (!muts[i](bad, which)) continue;
      const uint16_t seq = h.set_gains(bad);
      h.run_ms(1);
      const auto n = h.nack_for(seq);
      ASSERT_TRUE(n) << rl_gains_field_name(static_cast<uint8_t>(i));
      const uint8_t want = (i == 0) ? RL_NACK_BAD_CONTROLLER : RL_NACK_OUT_OF_RANGE;
      EXPECT_EQ(n->reason, want) << rl_gains_field_name(static_cast<uint8_t>(i));
      EXPECT_EQ(n->field, i) << rl_gains_field_name(static_cast<uint8_t>(i));
      EXPECT_EQ(h.events(RL_EV_PARAM_REFUSED).back().detail, i);
      EXPECT_EQ(h.fw.controller, ctrl);
      EXPECT_EQ(std::memcmp(&h.fw.h2, &h2, sizeof h2), 0);
      EXPECT_EQ(std::memcmp(&h.fw.kan, &kan, sizeof kan), 0);
      EXPECT_EQ(std::memcmp(&h.fw.h2i, &h2i, sizeof h2i), 0);
      ++cases;
    }
  }
  // controller x 2 (0 and 4) + 12 floats x 3 = 38
  EXPECT_EQ(cases, 38);
}

TEST(FwLink, H2iGainsAppliedIntegralResetAtStartAndCapabilityAdvertised) {
  Harness h;
  h.hello();
  h.run_ms(1);
  h.set_params(fwtest::make_params(fwtest::Robot{}));
  rl_set_gains g = fwtest::make_h2_gains();
  g.controller = RL_CTRL_H2I;
  g.h2i_ki = 4.0f;
  g.h2i_fmax = 2.0f;
  const uint16_t seq = h.set_gains(g);
  h.run_ms(1);
  ASSERT_TRUE(h.ack_for(seq));
  EXPECT_EQ(h.fw.controller, RL_CTRL_H2I);
  EXPECT_EQ(h.fw.h2i.ki, 4.0f);
  EXPECT_EQ(h.fw.h2i.fmax, 2.0f);
  // A left-over integral (as after an earlier run) is zeroed by START.
  h.fw.ctl.h2i.w[0] = 1.5f;
  h.fw.ctl.h2i.w[1] = -1.5f;
  h.setpoints(0, 10, line_samples(0, 2, 10));
  const uint16_t st = h.start(200);
  h.run_ms(1);
  ASSERT_TRUE(h.ack_for(st));
  EXPECT_EQ(h.fw.ctl.h2i.w[0], 0.0f);
  EXPECT_EQ(h.fw.ctl.h2i.w[1], 0.0f);
  // ARMED (before trajectory time 0): the integral is held at 0 however long it waits.
  h.run_ms(150);
  EXPECT_EQ(fw_robot_state(&h.fw), RL_ST_ARMED);
  EXPECT_EQ(h.fw.ctl.h2i.w[0], 0.0f);
}

TEST(FwLink, SetGainsLengthMustMatchItsController) {
  // PROTOCOL.md 7.6: 49 bytes exactly when controller is 3, else 41; anything else BAD_LENGTH.
  Harness h;
  configured(h);
  const uint8_t ctrl = h.fw.controller;
  rl_set_gains g = fwtest::make_h2_gains();
  g.controller = RL_CTRL_H2I;
  g.h2i_ki = 1.0f;
  g.h2i_fmax = 1.0f;
  rl_msg m{};
  m.type = RL_MSG_SET_GAINS;
  m.u.set_gains = g;
  uint8_t payload[RL_MAX_PAYLOAD];
  size_t len = 0;
  ASSERT_EQ(rl_msg_pack(&m, payload, sizeof payload, &len), RL_OK);
  ASSERT_EQ(len, 49u);
  uint8_t buf[RL_MAX_FRAME];
  // controller 3 cut to the old 41 bytes, and controller 1 with the 49.
  size_t n = rl_frame_encode(RL_MSG_SET_GAINS, 91, payload, 41, buf, sizeof buf);
  h.send_bytes(std::vector<uint8_t>(buf, buf + n));
  payload[0] = RL_CTRL_H2;
  n = rl_frame_encode(RL_MSG_SET_GAINS, 92, payload, 49, buf, sizeof buf);
  h.send_bytes(std::vector<uint8_t>(buf, buf + n));
  h.run_ms(1);
  ASSERT_TRUE(h.nack_for(91));
  EXPECT_EQ(h.nack_for(91)->reason, RL_NACK_BAD_LENGTH);
  ASSERT_TRUE(h.nack_for(92));
  EXPECT_EQ(h.nack_for(92)->reason, RL_NACK_BAD_LENGTH);
  EXPECT_EQ(h.fw.controller, ctrl);
}

TEST(FwLink, PhiNotPositiveDefiniteIsNacked) {
  Harness h;
  configured(h);
  rl_set_gains g = fwtest::make_h2_gains(0.2f, 1.0f, 4.0f);
  g.h2_phi12 = 4.0f;  // det = 4*4 - 4^2 = 0: not positive definite
  const uint16_t seq = h.set_gains(g);
  h.run_ms(1);
  ASSERT_TRUE(h.nack_for(seq));
  EXPECT_EQ(h.nack_for(seq)->reason, RL_NACK_NOT_POSITIVE_DEFINITE);
  EXPECT_EQ(h.nack_for(seq)->field, 4);  // h2_phi12
  EXPECT_FLOAT_EQ(h.fw.h2.phi12, 0.0f);
}

TEST(FwLink, ConfigurationNeedsASessionAndNoActiveRun) {
  Harness h;
  const uint16_t early = h.set_params(fwtest::make_params(fwtest::Robot{}));
  const uint16_t early_sp = h.setpoints(0, 10, line_samples(0, 2, 10));
  h.run_ms(1);
  ASSERT_TRUE(h.nack_for(early));
  EXPECT_EQ(h.nack_for(early)->reason, RL_NACK_BAD_STATE);
  ASSERT_TRUE(h.nack_for(early_sp));
  EXPECT_EQ(h.nack_for(early_sp)->reason, RL_NACK_BAD_STATE);
  EXPECT_EQ(h.fw.params_ok, 0);

  configured(h);
  EXPECT_EQ(fw_robot_state(&h.fw), RL_ST_READY);
  stream(h, 0, 20, 20);
  const uint16_t st = h.start(200);
  h.run_ms(1);
  ASSERT_TRUE(h.ack_for(st));
  EXPECT_EQ(fw_robot_state(&h.fw), RL_ST_ARMED);
  const uint16_t p_armed = h.set_params(fwtest::make_params(fwtest::Robot{}));
  const uint16_t again = h.start(0);
  h.run_ms(1);
  EXPECT_EQ(h.nack_for(p_armed)->reason, RL_NACK_BAD_STATE);
  EXPECT_EQ(h.nack_for(again)->reason, RL_NACK_BAD_STATE);
  h.run_ms(250);
  EXPECT_EQ(fw_robot_state(&h.fw), RL_ST_RUNNING);
  const uint16_t g_run = h.set_gains(fwtest::make_kanayama_gains());
  h.stop(100);  // 0.1 m/s^2: STOPPING lasts about 1 s
  h.run_ms(20);
  ASSERT_EQ(fw_robot_state(&h.fw), RL_ST_STOPPING);
  const uint16_t p_stopping = h.set_params(fwtest::make_params(fwtest::Robot{}));
  h.run_ms(1);
  EXPECT_EQ(h.nack_for(g_run)->reason, RL_NACK_BAD_STATE);
  EXPECT_EQ(h.nack_for(p_stopping)->reason, RL_NACK_BAD_STATE);
  EXPECT_EQ(h.fw.controller, RL_CTRL_H2);
}

TEST(FwLink, StartNeedsParamsGainsAndTwoSamples) {
  Harness h;
  h.hello();
  const uint16_t s1 = h.start();
  h.set_params(fwtest::make_params(fwtest::Robot{}));
  const uint16_t s2 = h.start();
  h.set_gains(fwtest::make_h2_gains());
  const uint16_t s3 = h.start();
  h.setpoints(0, 10, line_samples(0, 1, 10));
  const uint16_t s4 = h.start();
  h.setpoints(1, 10, line_samples(1, 1, 10));
  const uint16_t s5 = h.start();
  h.run_ms(1);
  EXPECT_EQ(h.nack_for(s1)->reason, RL_NACK_NO_PARAMS);
  EXPECT_EQ(h.nack_for(s2)->reason, RL_NACK_NO_GAINS);
  EXPECT_EQ(h.nack_for(s3)->reason, RL_NACK_NO_SETPOINTS);
  EXPECT_EQ(h.nack_for(s4)->reason, RL_NACK_NO_SETPOINTS);  // one sample is not enough
  EXPECT_TRUE(h.ack_for(s5));
  EXPECT_EQ(fw_robot_state(&h.fw), RL_ST_ARMED);
}

TEST(FwLink, SetpointPeriodOutOfRangeOrChangedIsNacked) {
  Harness h;
  configured(h);
  const uint16_t zero = h.setpoints(0, 0, line_samples(0, 2, 10));
  const uint16_t big = h.setpoints(0, 1001, line_samples(0, 2, 10));
  const uint16_t ok = h.setpoints(0, 20, line_samples(0, 2, 20));
  const uint16_t changed = h.setpoints(2, 10, line_samples(2, 2, 10));
  h.run_ms(1);
  EXPECT_EQ(h.nack_for(zero)->reason, RL_NACK_BAD_PERIOD);
  EXPECT_EQ(h.nack_for(zero)->field, 1);  // period_ms
  EXPECT_EQ(h.nack_for(big)->reason, RL_NACK_BAD_PERIOD);
  EXPECT_FALSE(h.nack_for(ok));
  EXPECT_EQ(h.nack_for(changed)->reason, RL_NACK_BAD_PERIOD);
  EXPECT_EQ(fw_sp_next_index(&h.fw.sp), 2u);
}

TEST(FwLink, BadPayloadLengthIsNacked) {
  Harness h;
  // A START frame with a 1-byte payload (needs 3), built by the frame encoder directly.
  uint8_t payload[1] = {0};
  uint8_t buf[RL_MAX_FRAME];
  const size_t n = rl_frame_encode(RL_MSG_START, 77, payload, 1, buf, sizeof buf);
  h.send_bytes(std::vector<uint8_t>(buf, buf + n));
  h.run_ms(1);
  ASSERT_TRUE(h.nack_for(77));
  EXPECT_EQ(h.nack_for(77)->reason, RL_NACK_BAD_LENGTH);
}

TEST(FwLink, SetpointCountAboveTheAdvertisedMaximumIsNackedNamingCount) {
  // PROTOCOL.md 7.7: a SETPOINTS count outside 1..max_setpoints_per_frame (this firmware
  // advertises RL_SETPOINTS_MAX = 10) is NACK OUT_OF_RANGE with field 2 (`count`); nothing is
  // stored. Built by hand (the codec refuses to pack them): count 11 in the largest payload
  // (8 + 16 x 10 = 168 bytes), and count 0 in a header alone.
  Harness h;
  configured(h);
  uint8_t buf[RL_MAX_FRAME];
  std::vector<uint8_t> eleven(8 + 16 * 10, 0);
  eleven[4] = 20;  // period_ms
  eleven[6] = 11;  // count
  const size_t n =
      rl_frame_encode(RL_MSG_SETPOINTS, 91, eleven.data(), eleven.size(), buf, sizeof buf);
  ASSERT_GT(n, 0u);
  h.send_bytes(std::vector<uint8_t>(buf, buf + n));
  std::vector<uint8_t> zero(8, 0);
  zero[4] = 20;
  const size_t m = rl_frame_encode(RL_MSG_SETPOINTS, 92, zero.data(), zero.size(), buf, sizeof buf);
  ASSERT_GT(m, 0u);
  h.send_bytes(std::vector<uint8_t>(buf, buf + m));
  h.run_ms(1);
  for (const uint16_t seq : {91, 92}) {
    ASSERT_TRUE(h.nack_for(seq)) << seq;
    EXPECT_EQ(h.nack_for(seq)->reason, RL_NACK_OUT_OF_RANGE) << seq;
    EXPECT_EQ(h.nack_for(seq)->field, 2) << seq;  // count
  }
  EXPECT_EQ(fw_sp_next_index(&h.fw.sp), 0u);
}

TEST(FwLink, CreditGapAndOverlapInTelemetry) {
  Harness h;
  configured(h);
  stream(h, 0, 10, 20);
  h.run_ms(25);
  auto t = h.last_telemetry();
  ASSERT_TRUE(t);
  EXPECT_EQ(t->next_index, 10u);
  EXPECT_EQ(t->free_slots, FW_SETPOINT_CAPACITY - 10u);  // 35
  EXPECT_EQ(t->held_mask, 0u);
  h.setpoints(15, 20, line_samples(15, 5, 20));  // a hole: 10..14 missing, 15..19 kept
  h.setpoints(20, 20, line_samples(20, 5, 20));  // still the same hole
  h.run_ms(25);
  auto gaps = h.events(RL_EV_SETPOINT_GAP);
  ASSERT_EQ(gaps.size(), 1u);
  EXPECT_EQ(gaps[0].detail, 10u);  // the hole's first index (= next index wanted)
  EXPECT_EQ(h.last_telemetry()->next_index, 10u);
  EXPECT_EQ(h.last_telemetry()->free_slots, FW_SETPOINT_CAPACITY - 10u);  // window end still 45
  // held_mask bit i = sample 11 + i: 15..24 held = bits 4..13 = 0x3FF0.
  EXPECT_EQ(h.last_telemetry()->held_mask, 0x3FF0u);
  h.setpoints(5, 20, line_samples(5, 10, 20));  // overlap 5..9, new 10..14: the hole is filled
  h.run_ms(25);
  EXPECT_EQ(h.last_telemetry()->next_index, 25u);
  EXPECT_EQ(h.last_telemetry()->free_slots, FW_SETPOINT_CAPACITY - 25u);
  EXPECT_EQ(h.last_telemetry()->held_mask, 0u);
  EXPECT_EQ(h.events(RL_EV_SETPOINT_GAP).size(), 1u);
}

TEST(FwLink, ArmedThenRunningWithNegativeTrajectoryTime) {
  Harness h;
  configured(h);
  stream(h, 0, 30, 20);
  h.start(100);
  const uint32_t t_start = h.hal.now_us;
  h.run_ms(60);
  auto t = h.last_telemetry();
  ASSERT_TRUE(t);
  EXPECT_EQ(t->state, RL_ST_ARMED);
  EXPECT_LT(t->traj_time_ms, 0);
  EXPECT_GE(t->traj_time_ms, -100);
  float p[2], tt;
  ASSERT_EQ(fw_current_reference(&h.fw, p, &tt), 1);
  EXPECT_LT(tt, 0.0f);
  EXPECT_NEAR(p[0], 0.08, 1e-6);  // the first sample, held
  EXPECT_TRUE(h.events(RL_EV_STARTED).empty());
  h.run_ms(60);
  ASSERT_EQ(h.events(RL_EV_STARTED).size(), 1u);
  // Started at the first control tick at or after START + 100 ms (ticks are 10 ms apart).
  const uint32_t started_ms = h.events(RL_EV_STARTED)[0].robot_time_ms;
  EXPECT_GE(started_ms, (t_start / 1000) + 100);
  EXPECT_LE(started_ms, (t_start / 1000) + 110);
  EXPECT_EQ(fw_robot_state(&h.fw), RL_ST_RUNNING);
  ASSERT_EQ(fw_current_reference(&h.fw, p, &tt), 1);
  EXPECT_GT(tt, 0.0f);
  EXPECT_LT(tt, 0.021f);
}

TEST(FwLink, WatchdogStopsAfterTimeoutNotBefore) {
  Harness h;
  configured(h);
  stream(h, 0, 32, 20);  // 640 ms of reference: no underrun within the test
  h.start(0);
  h.run_until_input_read();  // 700 bytes: two services at 512 bytes per service
  ASSERT_EQ(h.fw.last_rx_us, h.hal.now_us);
  const uint32_t last_frame_ms = h.fw.time_ms;
  h.run_ms(499);  // 499 ms after the last frame
  EXPECT_EQ(fw_robot_state(&h.fw), RL_ST_RUNNING);
  EXPECT_TRUE(h.events(RL_EV_WATCHDOG_STOP).empty());
  h.run_ms(1);  // 500 ms
  ASSERT_EQ(h.events(RL_EV_WATCHDOG_STOP).size(), 1u);
  EXPECT_EQ(h.events(RL_EV_WATCHDOG_STOP)[0].robot_time_ms - last_frame_ms, 500u);
  EXPECT_EQ(fw_robot_state(&h.fw), RL_ST_STOPPING);
  h.run_ms(300);
  EXPECT_EQ(fw_robot_state(&h.fw), RL_ST_STOPPED);
  ASSERT_EQ(h.events(RL_EV_STOPPED).size(), 1u);
  EXPECT_EQ(h.events(RL_EV_STOPPED)[0].arg, FW_STOP_CAUSE_WATCHDOG);
  EXPECT_TRUE(h.last_telemetry()->flags & RL_TF_WATCHDOG);
  EXPECT_FLOAT_EQ(h.hal.volts_left, 0.0f);
}

TEST(FwLink, HeartbeatsKeepTheWatchdogFed) {
  Harness h;
  configured(h);
  stream(h, 0, 32, 100);  // 3.2 s of reference
  h.start(0);
  for (int i = 0; i < 25; ++i) {  // 2.5 s, a heartbeat every 100 ms
    h.heartbeat();
    h.run_ms(100);
  }
  EXPECT_EQ(fw_robot_state(&h.fw), RL_ST_RUNNING);
  EXPECT_TRUE(h.events(RL_EV_WATCHDOG_STOP).empty());
}

TEST(FwLink, RobotToGroundTypesDoNotFeedTheWatchdog) {
  Harness h;
  configured(h);
  stream(h, 0, 32, 20);
  h.start(0);
  h.run_until_input_read();
  rl_msg echo{};
  echo.type = RL_MSG_TELEMETRY;  // an echoing link sends the robot its own telemetry
  for (int i = 0; i < 10; ++i) {
    h.send(echo);
    h.run_ms(50);
  }
  EXPECT_EQ(h.events(RL_EV_WATCHDOG_STOP).size(), 1u);
  EXPECT_GE(h.fw.stats.rx_ignored, 9u);
  EXPECT_EQ(h.count_type(RL_MSG_NACK), 0u);
}

TEST(FwLink, UnderrunStopsWhenTheReferenceNeedsAMissingSample) {
  Harness h;
  configured(h);
  stream(h, 0, 32, 10);  // samples 0..31: the reference needs sample 32 from t = 310 ms
  h.start(0);
  h.run_until_input_read();
  const uint32_t t0_ms = h.hal.now_us / 1000;
  for (int i = 0; i < 6; ++i) {  // heartbeats keep the watchdog out of it
    h.heartbeat();
    h.run_ms(50);
  }
  // 301 ms after START: trajectory time about 300 ms, no underrun yet.
  EXPECT_TRUE(h.events(RL_EV_UNDERRUN_STOP).empty());
  EXPECT_EQ(fw_robot_state(&h.fw), RL_ST_RUNNING);
  h.heartbeat();
  h.run_ms(30);
  const auto ev = h.events(RL_EV_UNDERRUN_STOP);
  ASSERT_EQ(ev.size(), 1u);
  // The tick that first needs sample 32 is the first one at trajectory time >= 310 ms.
  EXPECT_GE(ev[0].robot_time_ms - t0_ms, 310u);
  EXPECT_LE(ev[0].robot_time_ms - t0_ms, 320u);
  EXPECT_EQ(ev[0].detail, 32u);  // next index wanted
  // The reference was held at the last sample received (index 31: x = 0.08 + 0.1 * 0.31);
  // the robot (no plant: at rest) then completes the stop on the same tick.
  EXPECT_NEAR(h.fw.run.ref_p[0], 0.08 + 0.031, 1e-4);
  h.heartbeat();
  h.run_ms(50);
  EXPECT_EQ(fw_robot_state(&h.fw), RL_ST_STOPPED);
  EXPECT_TRUE(h.last_telemetry()->flags & RL_TF_UNDERRUN);
  EXPECT_EQ(h.events(RL_EV_STOPPED).back().arg, FW_STOP_CAUSE_UNDERRUN);
}

TEST(FwLink, EndOfTrajectoryHoldsTheLastPointAndReportsOnce) {
  Harness h;
  configured(h);
  stream(h, 0, 20, 10, RL_SPF_END);  // last sample 19 at 190 ms
  h.start(0);
  for (int i = 0; i < 8; ++i) {
    h.heartbeat();
    h.run_ms(50);
  }
  ASSERT_EQ(h.events(RL_EV_TRAJ_DONE).size(), 1u);
  EXPECT_TRUE(h.events(RL_EV_UNDERRUN_STOP).empty());
  EXPECT_EQ(fw_robot_state(&h.fw), RL_ST_RUNNING);  // the ground sends STOP
  EXPECT_TRUE(h.last_telemetry()->flags & RL_TF_TRAJ_DONE);
  EXPECT_EQ(h.last_telemetry()->traj_time_ms, 190);
  float p[2], tt;
  ASSERT_EQ(fw_current_reference(&h.fw, p, &tt), 1);
  EXPECT_NEAR(p[0], 0.08 + 0.019, 1e-4);
  EXPECT_NEAR(tt, 0.19, 1e-5);
  const uint16_t s = h.stop(1000);
  h.run_ms(20);
  EXPECT_TRUE(h.ack_for(s));
  EXPECT_EQ(fw_robot_state(&h.fw), RL_ST_STOPPED);
  EXPECT_EQ(h.events(RL_EV_STOPPED).size(), 1u);
}

TEST(FwLink, EstopZeroVoltsOnTheNextServiceUntilHello) {
  Harness h(0, true);
  configured(h);
  stream(h, 0, 32, 20);
  h.start(0);
  h.run_ms(200);
  ASSERT_EQ(fw_robot_state(&h.fw), RL_ST_RUNNING);
  h.hal.volts_left = 1.0f;  // pretend the last command was non-zero
  const uint16_t e = h.estop();
  h.service();  // same instant: no control tick due, the ESTOP alone must zero the motors
  EXPECT_FLOAT_EQ(h.hal.volts_left, 0.0f);
  EXPECT_FLOAT_EQ(h.hal.volts_right, 0.0f);
  EXPECT_EQ(fw_robot_state(&h.fw), RL_ST_ESTOP);
  EXPECT_TRUE(h.ack_for(e));
  EXPECT_EQ(h.events(RL_EV_ESTOP).size(), 1u);
  h.run_ms(100);
  EXPECT_FLOAT_EQ(h.hal.volts_left, 0.0f);
  const uint16_t p = h.set_params(fwtest::make_params(fwtest::Robot{}));
  const uint16_t s = h.start(0);
  const uint16_t sp = h.setpoints(0, 20, line_samples(0, 2, 20));
  h.run_ms(1);
  EXPECT_EQ(h.nack_for(p)->reason, RL_NACK_BAD_STATE);
  EXPECT_EQ(h.nack_for(s)->reason, RL_NACK_BAD_STATE);
  EXPECT_FALSE(h.nack_for(sp));  // dropped silently
  EXPECT_EQ(fw_robot_state(&h.fw), RL_ST_ESTOP);
  h.hello();
  h.run_ms(1);
  EXPECT_EQ(fw_robot_state(&h.fw), RL_ST_READY);
}

TEST(FwLink, HelloDuringARunStopsItAndIsRefused) {
  Harness h;
  configured(h);
  stream(h, 0, 32, 20);
  h.start(0);
  h.run_ms(100);
  const uint16_t hs = h.hello();
  h.run_ms(1);
  EXPECT_EQ(h.nack_for(hs)->reason, RL_NACK_BAD_STATE);
  h.run_ms(200);
  EXPECT_EQ(fw_robot_state(&h.fw), RL_ST_STOPPED);
  EXPECT_EQ(h.events(RL_EV_STOPPED).back().arg, FW_STOP_CAUSE_HELLO);
}

TEST(FwLink, PingPong) {
  Harness h(5000000u);
  h.hello();
  rl_msg m{};
  m.type = RL_MSG_PING;
  m.u.ping.id = 99;
  m.u.ping.ground_time_us = 123456;
  h.send(m);
  h.run_ms(1);
  rl_pong pong{};
  int found = 0;
  for (const auto& f : h.received)
    if (f.msg.type == RL_MSG_PONG) {
      pong = f.msg.u.pong;
      ++found;
    }
  ASSERT_EQ(found, 1);
  EXPECT_EQ(pong.id, 99u);
  EXPECT_EQ(pong.ground_time_us, 123456u);
  EXPECT_EQ(pong.robot_rx_us, 5001000u);  // the service that read it
  EXPECT_EQ(pong.robot_tx_us, 5001000u);  // fake clock does not move within a service
}

TEST(FwLink, SchedulesSurviveTheUint32ClockWrap) {
  // Start 250 ms before the microsecond clock wraps.
  Harness h(0xFFFFFFFFu - 250000u);
  configured(h);
  const uint32_t ticks0 = h.fw.stats.control_ticks;
  const size_t tel0 = h.count_type(RL_MSG_TELEMETRY);
  h.run_ms(1000);
  EXPECT_EQ(h.fw.stats.control_ticks - ticks0, 100u);     // 1000 ms / 10 ms
  EXPECT_EQ(h.count_type(RL_MSG_TELEMETRY) - tel0, 50u);  // 1000 ms / 20 ms
  EXPECT_EQ(h.fw.stats.control_overruns, 0u);
  // Watchdog across the wrap: START 200 ms before the wrap, then no frames; it must fire
  // 500 ms later (300 ms after the wrap), not at the wrap and not never.
  Harness w(0xFFFFFFFFu - 200000u);
  configured(w);
  stream(w, 0, 32, 20);
  w.start(0);
  w.run_until_input_read();
  ASSERT_TRUE(fw_robot_state(&w.fw) == RL_ST_ARMED || fw_robot_state(&w.fw) == RL_ST_RUNNING);
  const uint32_t last_ms = w.fw.time_ms;
  w.run_ms(499);
  EXPECT_TRUE(w.events(RL_EV_WATCHDOG_STOP).empty());
  EXPECT_LT(w.hal.now_us, 0x80000000u);  // the clock has wrapped meanwhile
  w.run_ms(1);
  ASSERT_EQ(w.events(RL_EV_WATCHDOG_STOP).size(), 1u);
  EXPECT_EQ(w.events(RL_EV_WATCHDOG_STOP)[0].robot_time_ms - last_ms, 500u);
}

TEST(FwLink, TelemetryIsDroppedButAcksAreNotWhenTheUartIsFull) {
  Harness h;
  h.hello();
  h.run_ms(1);
  h.hal.write_limit = 0;  // UART stuck
  h.run_ms(2500);         // 10 telemetry frames offered (the idle period, 200 ms), at most 2 fit
  EXPECT_GE(h.fw.stats.tx_dropped_telemetry, 8u);
  const uint16_t p = h.set_params(fwtest::make_params(fwtest::Robot{}));
  const uint16_t e = h.estop();
  h.run_ms(1);
  EXPECT_EQ(h.fw.stats.tx_dropped_priority, 0u);
  h.hal.write_limit = 3;  // trickle: 3 bytes per call, at most 6 per service
  h.run_ms(200);
  EXPECT_TRUE(h.ack_for(p));
  EXPECT_TRUE(h.ack_for(e));
  EXPECT_EQ(h.events(RL_EV_ESTOP).size(), 1u);
  EXPECT_EQ(h.dec.stats.crc_errors, 0u);
  EXPECT_EQ(h.dec.stats.cobs_errors, 0u);
}

TEST(FwLink, GarbageOnTheLineIsSkipped) {
  Harness h;
  std::mt19937 rng(3u);
  std::vector<uint8_t> junk(300);
  for (auto& b : junk) b = static_cast<uint8_t>(rng());
  junk.push_back(0);  // delimiter: the decoder resynchronises here
  h.send_bytes(junk);
  const uint16_t hs = h.hello();
  h.run_ms(2);
  EXPECT_EQ(h.count_type(RL_MSG_HELLO_ACK), 1u);
  (void)hs;
  const rl_decoder_stats* st = fw_link_stats(&h.fw);
  EXPECT_GT(st->crc_errors + st->cobs_errors + st->short_frames + st->oversize + st->bad_version +
                st->unknown_type,
            0u);
}

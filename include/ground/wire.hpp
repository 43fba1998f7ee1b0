// Typed wire messages in SI units over the C99 codec (protocol/, robotlink).
//
// Each message of protocol/PROTOCOL.md has one struct here; physical fields are doubles in
// SI units and are converted to and from the wire's fixed point in exactly one place
// (to_wire / from_wire). Conversions to the wire round to the nearest LSB (half away from
// zero) and saturate to the field's integer range; NaN becomes 0. Angles are wrapped to
// [-pi, pi] first (wire range -31416..31416). The framing, CRC and byte order are the C codec's;
// nothing is re-implemented here.
//
// Decoding never throws: bad frames are counted by the C decoder (stats()), payloads of a
// wrong length or with an invalid structure are counted by unpack_errors().
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <variant>
#include <vector>

#include "robotlink/frame.h"
#include "robotlink/messages.h"

namespace ground::wire {

// ---- scales: wire counts per SI unit (the inverse of the LSBs in messages.h) -----------
inline constexpr double pos_counts_per_m = 1.0e4;        // RL_POS_LSB_M
inline constexpr double vel_counts_per_mps = 1.0e4;      // RL_VEL_LSB_MPS
inline constexpr double acc_counts_per_mps2 = 1.0e3;     // RL_ACC_LSB_MPS2
inline constexpr double angle_counts_per_rad = 1.0e4;    // RL_ANGLE_LSB_RAD
inline constexpr double rate_counts_per_radps = 1.0e3;   // RL_RATE_LSB_RADPS
inline constexpr double wheel_counts_per_radps = 1.0e2;  // RL_WHEEL_LSB_RADPS
inline constexpr double volt_counts_per_v = 1.0e3;       // RL_VOLT_LSB_V
inline constexpr double err_counts_per_m = 1.0e4;        // RL_ERR_LSB_M
inline constexpr double ms_per_s = 1.0e3;                // times on the wire are in ms
inline constexpr double mm_per_m = 1.0e3;                // STOP deceleration in mm/s^2

// ---- messages --------------------------------------------------------------------------

// One reference sample of the controlled point C in trajectory time.
struct Setpoint {
  double x = 0, y = 0;    // p_r [m]
  double vx = 0, vy = 0;  // dp_r/dt [m/s]
  double ax = 0, ay = 0;  // d2p_r/dt2 [m/s^2]
  bool operator==(const Setpoint&) const = default;
};

struct Telemetry {
  static constexpr uint8_t wire_type = RL_MSG_TELEMETRY;
  double robot_time_s = 0;              // robot clock [s] (ms on the wire, wraps at 2^32 ms)
  double traj_time_s = 0;               // trajectory time [s], negative while ARMED
  double x = 0, y = 0;                  // axle midpoint A [m]
  double theta = 0;                     // heading [rad] in [-pi, pi]
  double v = 0;                         // forward speed [m/s]
  double omega = 0;                     // yaw rate [rad/s]
  int32_t enc_left = 0, enc_right = 0;  // encoder counts
  double wheel_rate_left = 0, wheel_rate_right = 0;  // [rad/s]
  double ins_yaw = 0;                                // [rad]
  double ins_yaw_rate = 0;                           // [rad/s]
  double ins_ax = 0, ins_ay = 0;                     // body-frame acceleration [m/s^2]
  double volts_left = 0, volts_right = 0;            // motor commands [V]
  double err_x = 0, err_y = 0;                       // p - p_r of C [m], saturating at +-3.2767 m
  uint32_t next_index = 0;                           // next setpoint index wanted (credit)
  uint8_t free_slots = 0;                            // free setpoint buffer slots (credit)
  uint8_t state = 0;                                 // rl_robot_state
  uint16_t flags = 0;                                // RL_TF_*
  uint32_t held_mask = 0;  // bit i: sample next_index + 1 + i is held (selective repeat)
  bool operator==(const Telemetry&) const = default;
};

struct Hello {
  static constexpr uint8_t wire_type = RL_MSG_HELLO;
  uint8_t min_version = RL_PROTOCOL_VERSION, max_version = RL_PROTOCOL_VERSION;
  uint8_t tool_major = 0, tool_minor = 0;
  uint32_t session_id = 0;
  bool operator==(const Hello&) const = default;
};

struct HelloAck {
  static constexpr uint8_t wire_type = RL_MSG_HELLO_ACK;
  uint8_t version = 0;  // protocol version the robot chose
  uint8_t fw_major = 0, fw_minor = 0, fw_patch = 0;
  uint32_t robot_id = 0;
  uint32_t session_id = 0;
  uint16_t capabilities = 0;       // RL_CAP_*
  uint16_t setpoint_capacity = 0;  // samples
  uint8_t max_setpoints_per_frame = 0;
  uint8_t control_rate_hz = 0;       // [Hz]
  uint16_t telemetry_period_ms = 0;  // [ms]
  bool operator==(const HelloAck&) const = default;
};

struct Ack {
  static constexpr uint8_t wire_type = RL_MSG_ACK;
  uint16_t acked_seq = 0;
  uint8_t acked_type = 0;
  bool operator==(const Ack&) const = default;
};

struct Nack {
  static constexpr uint8_t wire_type = RL_MSG_NACK;
  uint16_t acked_seq = 0;
  uint8_t acked_type = 0;
  uint8_t reason = 0;    // rl_nack_reason
  uint8_t field = 0xFF;  // offending field index, 0xFF if none
  bool operator==(const Nack&) const = default;
};

// Parameters and gains stay in their wire form (binary32 floats and integers named by the
// X-macros of messages.h, already in SI units); equality compares field by field.
struct SetParams {
  static constexpr uint8_t wire_type = RL_MSG_SET_PARAMS;
  rl_set_params raw{};
  bool operator==(const SetParams& o) const;
};

struct SetGains {
  static constexpr uint8_t wire_type = RL_MSG_SET_GAINS;
  rl_set_gains raw{};
  bool operator==(const SetGains& o) const;
};

struct Setpoints {
  static constexpr uint8_t wire_type = RL_MSG_SETPOINTS;
  uint32_t first_index = 0;       // index of samples[0]; sample k is at time k * period
  uint16_t period_ms = 0;         // [ms]
  bool end = false;               // RL_SPF_END: the last sample is the trajectory's last
  std::vector<Setpoint> samples;  // 1..RL_SETPOINTS_MAX
  bool operator==(const Setpoints&) const = default;
};

struct Start {
  static constexpr uint8_t wire_type = RL_MSG_START;
  uint16_t delay_ms = 0;  // trajectory time 0 is this long after reception [ms]
  bool operator==(const Start&) const = default;
};

struct Stop {
  static constexpr uint8_t wire_type = RL_MSG_STOP;
  double decel_mps2 = 0;  // deceleration along the path [m/s^2] (mm/s^2 on the wire)
  bool operator==(const Stop&) const = default;
};

struct Estop {
  static constexpr uint8_t wire_type = RL_MSG_ESTOP;
  bool operator==(const Estop&) const = default;
};

struct Ping {
  static constexpr uint8_t wire_type = RL_MSG_PING;
  uint32_t id = 0;
  uint32_t ground_time_us = 0;  // ground clock, low 32 bits [us]
  bool operator==(const Ping&) const = default;
};

struct Pong {
  static constexpr uint8_t wire_type = RL_MSG_PONG;
  uint32_t id = 0;
  uint32_t ground_time_us = 0;  // echoed from PING [us]
  uint32_t robot_rx_us = 0;     // robot clock at PING reception [us]
  uint32_t robot_tx_us = 0;     // robot clock when PONG was queued [us]
  bool operator==(const Pong&) const = default;
};

struct Heartbeat {
  static constexpr uint8_t wire_type = RL_MSG_HEARTBEAT;
  uint32_t ground_time_ms = 0;  // [ms]
  bool operator==(const Heartbeat&) const = default;
};

struct Event {
  static constexpr uint8_t wire_type = RL_MSG_EVENT;
  uint8_t code = 0;         // rl_event_code
  uint8_t arg = 0;          // code-specific
  uint16_t detail = 0;      // code-specific
  double robot_time_s = 0;  // [s] (ms on the wire)
  bool operator==(const Event&) const = default;
};

using Message = std::variant<Hello, HelloAck, Ack, Nack, SetParams, SetGains, Setpoints, Start,
                             Stop, Estop, Ping, Pong, Heartbeat, Telemetry, Event>;

// The RL_MSG_* code of msg.
uint8_t type_of(const Message& msg);

// ---- conversions -----------------------------------------------------------------------
rl_setpoint to_wire(const Setpoint& s);
Setpoint from_wire(const rl_setpoint& s);
rl_telemetry to_wire(const Telemetry& t);
Telemetry from_wire(const rl_telemetry& t);

// The C message for msg. @throws std::invalid_argument for Setpoints whose sample count is
// outside 1..RL_SETPOINTS_MAX (the message names the count and the range).
rl_msg to_rl(const Message& msg);
// The typed message for a C message; std::nullopt for an unknown type.
std::optional<Message> from_rl(const rl_msg& msg);

// Append one complete wire frame (COBS + 0x00) for msg with header seq to out.
// Returns the bytes appended (at most RL_MAX_FRAME). @throws as to_rl.
size_t encode(const Message& msg, uint16_t seq, std::vector<uint8_t>& out);

// ---- decoding --------------------------------------------------------------------------
struct Frame {
  uint8_t type = 0;  // RL_MSG_*, equal to type_of(msg)
  uint16_t seq = 0;  // header sequence number
  Message msg;
  uint8_t version = RL_PROTOCOL_VERSION;  // header version (differs only for a HELLO or NACK)
};

// Streaming decoder over rl_decoder: feed chunks of any size, in order; on_frame(const
// Frame&) is called for each valid frame whose payload unpacks. Frames split across
// chunks are reassembled; garbage is skipped up to the next 0x00.
class Decoder {
 public:
  Decoder() { rl_decoder_init(&dec_); }

  template <class F>
  void feed(std::span<const uint8_t> bytes, F&& on_frame) {
    const uint8_t* p = bytes.data();
    size_t n = bytes.size();
    while (n > 0) {
      rl_frame raw{};
      int got = 0;
      const size_t used = rl_decoder_feed(&dec_, p, n, &raw, &got);
      p += used;
      n -= used;
      if (got != 0) {
        if (std::optional<Frame> frame = unpack(raw)) {
          on_frame(static_cast<const Frame&>(*frame));
        }
      }
    }
  }

  // Framing counters (frames_ok counts frames whose payload then failed to unpack, too).
  const rl_decoder_stats& stats() const { return dec_.stats; }
  // Delivered frames whose payload had a wrong length or invalid structure.
  uint64_t unpack_errors() const { return unpack_errors_; }
  // Forget any partial frame and zero all counters.
  void reset() {
    rl_decoder_init(&dec_);
    unpack_errors_ = 0;
  }

 private:
  std::optional<Frame> unpack(const rl_frame& raw);

  rl_decoder dec_{};
  uint64_t unpack_errors_ = 0;
};

// Decode the first valid frame in bytes (e.g. one logged frame, with or without its
// trailing 0x00) with a fresh decoder; std::nullopt if there is none.
std::optional<Frame> decode_one(std::span<const uint8_t> bytes);

// One line for humans and logs, e.g. "TELEMETRY t=1.234s x=0.1000 y=-0.0500 ...".
std::string describe(const Message& msg);

}  // namespace ground::wire

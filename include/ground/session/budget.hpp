// The link budget (PROTOCOL.md 9): bytes per second each way for a choice of telemetry period,
// setpoint sample period and samples per frame, computed from the message sizes of the codec
// (rl_msg_payload_size) and the framing overhead, so that the document's table cannot drift
// from the binary (tests/session/test_budget.cpp regenerates the table and compares).
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace ground::detail {

// Bytes one frame of this payload costs on the wire: header 4 + CRC 2 + COBS 1 (every legal
// body is under 254 bytes) + delimiter 1.
inline constexpr unsigned kFrameOverhead = 8;
// The payload size of a message type (RL_MSG_*); SETPOINTS with `count` samples.
unsigned payload_bytes(std::uint8_t type, unsigned count = 1);
inline unsigned frame_bytes(std::uint8_t type, unsigned count = 1) {
  return payload_bytes(type, count) + kFrameOverhead;
}

struct TrafficChoice {
  unsigned telemetry_period_ms = 20;  // robot -> ground TELEMETRY
  unsigned sample_period_ms = 20;     // setpoint samples
  unsigned samples_per_frame = 5;     // SETPOINTS count, at most
  double send_interval_s = 0.05;      // a top-up at least this often (frames may be shorter)
  double ping_interval_s = 1.0;
  double heartbeat_idle_s = 0.1;
  double rare_per_s = 1.0;       // EVENT and ACK each at most this often (robot -> ground)
  double repeat_fraction = 0.1;  // allowance for setpoint resends, a fraction of the stream
};

struct BudgetLine {
  std::string what;    // "TELEMETRY, 50 Hz"
  std::string bytes;   // "62 + 8 = 70"
  std::string rate;    // "50 /s"
  double bytes_per_s;  // [B/s]
  bool bound = false;  // an upper bound ("≤"), not an expected figure
};

struct DirectionBudget {
  std::vector<BudgetLine> lines;
  double bytes_per_s = 0;  // [B/s] the total
};

struct LinkBudget {
  DirectionBudget down;  // robot -> ground
  DirectionBudget up;    // ground -> robot
};

LinkBudget link_budget(const TrafficChoice& c);

// The byte rate of a serial line at `baud`, 8N1: 10 bit times per byte [B/s].
inline double serial_byte_rate(double baud) {
  return baud / 10.0;
}

// PROTOCOL.md section 9's table for the defaults on a line of byte_rate [B/s] (markdown).
std::string budget_table_markdown(const TrafficChoice& c, double byte_rate);

// The link plan: the telemetry period, setpoint sample period and frame size the session uses
// on a line of a given byte rate, chosen so that each direction stays within max_fraction of
// the line (PROTOCOL.md 9).
struct PlanRequest {
  double byte_rate = 11520;             // [B/s] each way
  unsigned telemetry_period_ms = 20;    // wanted (the robot configuration's); SET_PARAMS 10..1000
  unsigned sample_period_ms = 20;       // wanted (--period); 1..1000
  unsigned samples_per_frame = 5;       // wanted
  double send_interval_s = 0.05;        // the session's top-up interval, wanted
  unsigned max_samples_per_frame = 10;  // RL_SETPOINTS_MAX (the robot's limit comes later)
  unsigned max_sample_period_ms = 100;  // coarser samples are not a reference worth tracking
  double max_fraction = 0.5;
};

struct LinkPlan {
  double byte_rate = 0;   // [B/s]
  TrafficChoice traffic;  // a changed plan tops up in whole frames (send_interval = a frame's time)
  LinkBudget budget;
  double down_fraction = 0, up_fraction = 0;  // of the line, each direction
  bool changed = false;                       // differs from the request
  // "9600 B/s line: telemetry every 200 ms (robot -> ground 23.4 %), samples every 40 ms in
  // frames of 10 (ground -> robot 41.8 %)"
  std::string describe() const;
};

// The first plan that fits, trying telemetry periods from the wanted one up (20, 25, 40, 50,
// 100, 200, 250, 500, 1000 ms) and, independently, sample periods from the wanted one up to
// max_sample_period_ms with frames from the wanted size up to the largest; empty when no
// allowed choice fits, with `why` giving the figures of the leanest choice.
std::optional<LinkPlan> plan_link(const PlanRequest& r, std::string& why);

}  // namespace ground::detail

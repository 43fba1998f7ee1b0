// Test support for the firmware: a fake HAL with a controllable clock, a small plant
// (the reduced dynamics of DESIGN.md section 3 with DC motors, in double precision), and a
// ground side that talks to the firmware through the C codec.
#pragma once

#include <cmath>
#include <cstdint>
#include <deque>
#include <functional>
#include <optional>
#include <vector>

#include "firmware/firmware.h"
#include "robotlink/frame.h"
#include "robotlink/messages.h"

namespace fwtest {

// Physical robot, SI units. The defaults are a small geared robot; the firmware gets the
// same figures through SET_PARAMS (an exact model) unless a test changes them.
struct Robot {
  double m = 1.5;             // [kg]
  double ic = 0.012;          // [kg m^2] about the centre of mass
  double d = 0.02;            // [m] centre of mass ahead of A
  double lookahead = 0.08;    // [m] L
  double r = 0.03;            // [m]
  double half_track = 0.075;  // [m] R
  double jm = 2.0e-6;         // [kg m^2] rotor
  double ra = 2.0;            // [ohm]
  double kt = 0.01;           // [N m/A]
  double kb = 0.01;           // [V s/rad]
  double n = 30.0;            // gear ratio
  double v_supply = 12.0;     // [V]
  uint32_t cpr = 1440;        // counts per wheel revolution
};

rl_set_params make_params(const Robot& robot, uint16_t telemetry_ms = 20,
                          uint16_t watchdog_ms = 500, uint16_t control_ms = 10);
rl_set_gains make_h2_gains(float alpha2 = 0.2f, float eta = 1.0f, float phi = 4.0f);
rl_set_gains make_kanayama_gains();

// Reduced dynamics with DC motors: Mbar nudot + Vbar nu = Bbar tau,
// tau_i = (N K_T/R_a) u_i - (N^2 K_T K_b / R_a) omega_i.
struct Plant {
  Robot robot;
  double x = 0, y = 0, theta = 0, v = 0, omega = 0;     // A, heading, nu
  double phi_left = 0, phi_right = 0;                   // wheel angles [rad]
  void step(double dt, double u_left, double u_right);  // RK4, volts held over dt
  int32_t counts_left() const;
  int32_t counts_right() const;
};

// Fake HAL: clock, byte pipes, sensors, motor command log.
struct FakeHal {
  uint32_t now_us = 0;
  int32_t enc_left = 0, enc_right = 0;
  fw_ins_reading ins{0.0f, 0.0f, 0.0f, 0.0f, 1};
  float volts_left = 0, volts_right = 0;
  int motor_calls = 0;
  std::deque<uint8_t> to_robot;
  std::vector<uint8_t> from_robot;
  size_t write_limit = static_cast<size_t>(-1);  // bytes accepted per uart_write call
  fw_hal hal{};
  FakeHal();
  FakeHal(const FakeHal&) = delete;
  FakeHal& operator=(const FakeHal&) = delete;
};

struct Frame {
  uint16_t seq;
  rl_msg msg;
};

// Reference trajectory of C: p(t), pdot(t), pddot(t).
struct RefPoint {
  double x, y, vx, vy, ax, ay;
};
using Trajectory = std::function<RefPoint(double t)>;
rl_setpoint to_setpoint(const RefPoint& p);

// The firmware with a fake HAL and (optionally) a plant under it.
class Harness {
 public:
  explicit Harness(uint32_t start_us = 0, bool with_plant = false, Robot robot = Robot{});
  Harness(const Harness&) = delete;
  Harness& operator=(const Harness&) = delete;

  FakeHal hal;
  fw_state fw{};
  bool with_plant;
  Plant plant;
  std::vector<Frame> received;  // every frame the robot sent, in order
  // Sees every byte the robot sends, before the harness decodes it (e.g. another decoder).
  std::function<void(const std::vector<uint8_t>&)> tap;
  rl_decoder dec{};

  uint16_t send(const rl_msg& msg);  // returns the header seq used
  void send_bytes(const std::vector<uint8_t>& bytes);
  void service();                                     // one fw_service at the current time
  void run_us(uint32_t us, uint32_t step_us = 1000);  // advance, plant, service every step
  void run_ms(uint32_t ms) { run_us(ms * 1000u); }
  // 1 ms steps until the robot has read every byte sent (it reads at most 512 per service).
  void run_until_input_read();

  // Ground-side helpers.
  uint16_t hello(uint8_t min_v = RL_PROTOCOL_VERSION, uint8_t max_v = RL_PROTOCOL_VERSION,
                 uint32_t session = 0x1234u);
  uint16_t set_params(const rl_set_params& p);
  uint16_t set_gains(const rl_set_gains& g);
  uint16_t setpoints(uint32_t first, uint16_t period_ms, const std::vector<rl_setpoint>& s,
                     uint8_t flags = 0);
  uint16_t start(uint16_t delay_ms = 0);
  uint16_t stop(uint16_t decel_mm_s2 = 1000);
  uint16_t estop();
  uint16_t heartbeat();
  // HELLO + SET_PARAMS + SET_GAINS, each answered, then one ms of service.
  void configure(const rl_set_params& p, const rl_set_gains& g);

  // Streaming a trajectory by the credit in telemetry (or, before any telemetry, from 0).
  void set_trajectory(Trajectory t, uint16_t period_ms, uint32_t samples);
  void top_up();                       // send what the last telemetry's credit allows
  void run_streaming_ms(uint32_t ms);  // run_ms in 1 ms steps, top_up after each telemetry

  // Look-ups in received.
  std::optional<rl_ack> ack_for(uint16_t seq) const;
  std::optional<rl_nack> nack_for(uint16_t seq) const;
  std::vector<rl_event> events(uint8_t code) const;
  std::vector<rl_telemetry> telemetry() const;
  std::optional<rl_telemetry> last_telemetry() const;
  size_t count_type(uint8_t type) const;

 private:
  uint16_t seq_ = 0;
  Trajectory traj_;
  uint16_t traj_period_ms_ = 0;
  uint32_t traj_samples_ = 0;
  uint32_t sent_upto_ = 0;  // next index not yet sent
  size_t telemetry_seen_ = 0;
  void collect();
};

}  // namespace fwtest

// The emulated robot: the firmware of src/firmware running against the simulated plant and
// sensors through its HAL. Nothing here re-implements the robot's behaviour: every byte it
// answers and every volt it applies comes from the firmware code a real robot runs.
//
// Time is passed in (virtual microseconds in-process, monotonic time in process mode).
// step(now) runs the firmware's service loop at `now` and then integrates the plant over
// the plant period (1 ms), so calling it every millisecond gives a 1 kHz plant and the
// firmware's own 100 Hz control tick.
//
// Truth pairs the plant state and the firmware's reference of the same instant: truth() after
// step(now) is the plant state at `now` (the one the firmware's sensors read, kept before the
// plant moves on to now + 1 ms), and it holds the firmware's reference only when the firmware
// ran a control tick at `now` (the reference is computed on the ticks, DESIGN.md section 3).
//
// Actuation delay (scenario actuation_delay_ms, D): the volts the firmware commands at t reach
// the plant at t + D exactly (the plant step is split at that instant). It lives here, between
// hal_set_motor_volts and the plant, not in the plant: it is the timing of the robot's computer
// and driver (computation, PWM update, driver latency), measured on the robot's clock, while
// the plant's input stays "the volts at the driver now" and the plant keeps no clock of its
// own. Truth::volts_* stay the commanded volts; Plant::applied_*_v the delayed ones after the
// driver.
//
// Truth-fed control (scenario controller_state "truth", a diagnostic): the firmware's HAL
// estimate_hook is set, and at each control tick, after the estimator's update and before the
// law, it overwrites the estimate (fw_state est.kin: pose of A in the odometry frame, heading
// wrapped to (-pi, pi], v, omega) with the plant's state at that instant, in float. The
// estimator itself runs as always (its next update starts from that pose); telemetry then
// reports the truth as the estimate. Without it (the default) hal.estimate_hook is null and the
// firmware runs exactly as on a robot.
#pragma once

#include <array>
#include <cstdint>
#include <deque>
#include <memory>
#include <span>
#include <vector>

#include "firmware/firmware.h"
#include "ground/emu/scenario.hpp"
#include "ground/plant.hpp"
#include "ground/runlog.hpp"
#include "ground/sensors.hpp"

namespace ground::emu {

using Micros = std::int64_t;

// The truth the firmware cannot see, in the firmware's odometry frame (its origin is the true
// pose at the last odometry reset, fw_init or an accepted HELLO), where its estimate and its
// reference live.
struct Truth {
  double t_s = 0;                          // [s]
  double x = 0, y = 0, theta = 0;          // true axle midpoint A and heading [m], [rad]
  double v = 0, omega = 0;                 // [m/s], [rad/s]
  double cx = 0, cy = 0;                   // true controlled point C [m]
  bool has_ref = false;                    // the firmware has an active reference of t_s
  double ref_x = 0, ref_y = 0;             // the firmware's reference of C [m]
  double traj_time_s = 0;                  // its trajectory time [s]
  double err_m = 0;                        // |C_true - p_ref| [m] (valid with has_ref)
  double volts_left = 0, volts_right = 0;  // [V]
};

// The TRUTH record payload of a truth log (runlog::TruthValues, protocol/LOGFORMAT.md): 10
// little-endian binary64 values t_s, x, y, theta, v, omega, cx, cy, ref_x, ref_y (the
// reference NaN when none).
inline constexpr std::size_t kTruthPayloadSize = runlog::kTruthPayloadSize;
std::vector<std::uint8_t> encode_truth(const Truth& t);  // kTruthPayloadSize bytes
// @returns false when the payload is not kTruthPayloadSize bytes.
bool decode_truth(std::span<const std::uint8_t> payload, Truth& out);

class EmuRobot {
 public:
  static constexpr Micros kPlantPeriodUs = 1000;  // 1 kHz

  // The robot's model as the firmware will be told it (robot.json) is not needed here: the
  // ground uploads it. `scenario` gives the true plant, sensors, start pose and actuation delay.
  // @throws ConfigError when the plant is not stable at the plant period (its
  // max_stable_step_s() is shorter), naming the scenario.
  EmuRobot(const Scenario& scenario, std::uint32_t robot_id = 0x454D5531u /* "EMU1" */);
  ~EmuRobot();
  EmuRobot(const EmuRobot&) = delete;
  EmuRobot& operator=(const EmuRobot&) = delete;

  // Bytes arriving at the robot's UART.
  void deliver(std::span<const std::uint8_t> bytes);
  // Firmware service at now, then the plant over one plant period.
  void step(Micros now);
  // Bytes the firmware wrote to its UART since the last call.
  std::vector<std::uint8_t> take_tx();
  bool has_tx() const { return !tx_.empty(); }

  // The truth at now() (see the header comment): state at now(), reference when a control tick
  // ran at now().
  Truth truth() const;
  const fw_state& firmware() const { return *fw_; }
  // Whether the firmware ran a control tick at the current instant (only then does truth()
  // carry the firmware's reference: it is that of the tick).
  bool ticked_now() const;
  const Plant& plant() const { return plant_; }
  Micros now() const { return now_; }

  // An exogenous voltage added to each motor's input from the next step on, until changed
  // (0, 0: none): at the plant's input, after the actuation delay, as a disturbance the
  // firmware does not know of. `ground gains` identifies the closed loop by a one-tick pulse
  // of it (src/cli/loop_check.hpp). Truth::volts_* stay the commanded volts.
  void set_input_disturbance(double left_v, double right_v) {
    disturbance_[0] = left_v;
    disturbance_[1] = right_v;
  }

 private:
  static std::uint32_t hal_micros(void* ctx);
  static void hal_read_encoders(void* ctx, std::int32_t* left, std::int32_t* right);
  static void hal_read_ins(void* ctx, fw_ins_reading* out);
  static void hal_set_motor_volts(void* ctx, float left, float right);
  static void hal_estimate_truth(void* ctx, fw_kin* estimate);
  // Follows the firmware's odometry origin to the true pose where it was last reset.
  void follow_pose_resets();
  static std::size_t hal_uart_read(void* ctx, std::uint8_t* buf, std::size_t max);
  static std::size_t hal_uart_write(void* ctx, const std::uint8_t* buf, std::size_t len);

  Plant plant_;
  QuadratureEncoder enc_left_, enc_right_;
  Ins ins_;
  fw_hal hal_{};
  std::unique_ptr<fw_state> fw_;
  Micros now_ = 0;
  PlantState at_now_;  // the plant state at now_ (before the step to now_ + 1 ms)
  Pose2 odom_origin_;  // true pose where the firmware's odometry is (0, 0, 0)
  std::uint16_t pose_resets_ = 0;
  double volts_[2] = {0, 0};  // left, right [V] as commanded
  struct Command {
    Micros due;  // [us] when it reaches the plant
    double left, right;
  };
  Micros delay_us_ = 0;             // actuation delay (0: none)
  std::deque<Command> pending_;     // commanded, not yet at the plant (delay only)
  double applied_[2] = {0, 0};      // left, right [V] at the plant's input (delay only)
  double disturbance_[2] = {0, 0};  // left, right [V] added at the plant's input
  std::vector<std::uint8_t> rx_;    // bytes waiting in the UART receive buffer
  std::size_t rx_pos_ = 0;
  std::vector<std::uint8_t> tx_;
};

}  // namespace ground::emu

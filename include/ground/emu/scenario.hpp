// Emulator scenarios (config/scenarios/*.json): how the simulated robot, its sensors and its
// link differ from the model the firmware is told (config/robot.json).
//
//   {
//     "description": "...",
//     "seed": 1,                                  // every random draw derives from it
//     "plant": { PlantDeviations (plant.hpp) },   // optional: mass_scale, coulomb_friction_nm, ...
//     "encoder_cpr": 2048,                        // optional: counts per wheel rev (default:
//     robot's) "actuation_delay_ms": 10,                   // optional: command -> plant latency
//     "control_period_ms": 20,                    // optional: the robot's control tick
//     "ins": { InsParams (sensors.hpp) },         // optional: noise, bias, drift
//     "uplink": { LinkImpairments },              // ground -> robot, optional
//     "downlink": { LinkImpairments },            // robot -> ground, optional
//     "start_pose": [x_m, y_m, theta_rad]         // optional: true start of the axle midpoint
//   }
// Every field is validated (jsonconf): unknown fields, wrong types and out-of-range values
// are errors naming the file and the field. Every field, with its unit and default:
//
//   top level
//     description          text, ""          what the scenario exercises
//     seed                 integer, 1        seeds the sensor noise and the link impairments
//     encoder_cpr          [counts/rev]      true encoder resolution (absent: the robot's)
//     actuation_delay_ms   [ms], absent = 0  firmware command -> plant input latency
//     control_period_ms    [ms] 5..50, absent = the robot's: the control period the ground tells
//                          the emulated robot in SET_PARAMS (robot_for; in-process runs:
//                          tx --emulate, bench; a `ground emu` server's robot is told whatever
//                          its ground's robot.json says)
//     (emu/robot.hpp) start_pose           [m, m, rad]       true initial pose of the axle
//     midpoint, [0, 0, 0]
//     controller_state     "estimate" | "truth", absent = "estimate": what the firmware's
//                          control law reads at each control tick. "truth" is a diagnostic
//                          (emu/robot.hpp): the emulator overwrites the estimator's output
//                          (pose of the axle midpoint, v, omega) with the plant's true state
//                          after the estimator's update and before the law, so that a run
//                          shows what the law alone does, without the estimate's error
//   plant (PlantDeviations; the true plant is robot.json changed by these)
//     mass_scale [1] 1, inertia_scale [1] 1 (on I_c), com_offset_delta_m [m] 0 (added to d),
//     wheel_radius_scale [1] 1 (both wheels), half_track_scale [1] 1 (the true track width),
//     rotor_inertia_scale [1] 1, motor_resistance_scale [1] 1, torque_constant_scale [1] 1
//     (K_T and K_b of both motors), left_motor_scale [1] 1, right_motor_scale [1] 1 (each
//     motor's K_T and K_b), coulomb_friction_nm [N m] 0, viscous_friction_nms [N m s/rad] 0
//     (per wheel, at the wheel), coulomb_smoothing_radps [rad/s] 0.05 (the tanh width);
//     effects, each absent = off (plant.hpp, "Effects"):
//     left_wheel_radius_scale [1], right_wheel_radius_scale [1] (each wheel, on top of
//     wheel_radius_scale), wheel_inertia_kgm2 [kg m^2] (each wheel's own spin inertia),
//     backlash_deg [deg] (gearbox play per wheel), stiction_torque_nm [N m] (breakaway torque
//     per wheel, >= coulomb_friction_nm), longitudinal_friction_coefficient [1] and
//     lateral_friction_coefficient [1] (tyre grip mu_x, mu_y), caster_offset_m [m] (caster ahead
//     of the axle: the wheels' normal load), driver_deadband_v [V], pwm_bits [bits],
//     battery_resistance_ohm [ohm] (supply sag under load)
//   ins (InsParams)
//     yaw_noise_std_rad [rad] 0, yaw_offset_rad [rad] 0, yaw_drift_radps [rad/s] 0,
//     yaw_rate_noise_std_radps [rad/s] 0, yaw_rate_bias_radps [rad/s] 0 (gyro bias),
//     accel_noise_std_mps2 [m/s^2] 0, sensor_offset_m [m] 0 (INS ahead of the axle),
//     dropout_start_s [s] 0, dropout_s [s] 0 (the INS gives no reading, valid = 0, from plant
//     time dropout_start_s for dropout_s; 0: never)
//   uplink, downlink (LinkImpairments)
//     latency_ms [ms] 0, jitter_ms [ms] 0 (uniform extra per write), drop_rate [1] 0,
//     flip_rate [1] 0 (per byte), outage_rate_hz [1/s] 0, outage_ms [ms] 0, baud [bit/s] 0
//     (0: no serialisation limit)
// (A test checks that every declared field is named in this comment.)
//
// Populations. Every number field of "plant", "ins", "uplink" and "downlink", and
// actuation_delay_ms, may be a distribution instead of a value:
//   {"uniform": [lo, hi]}                                     lo <= x <= hi
//   {"normal": {"mean": m, "std": s, "min": lo, "max": hi}}   N(m, s^2) truncated to [lo, hi]
// Both bounds must lie inside the field's declared range, so every draw is a valid value (the
// cross-field rules, e.g. stiction >= Coulomb, are checked per draw). Integer fields (encoder_cpr,
// baud, pwm_bits, seed) take values only. Population::draw(k) gives draw k, a concrete scenario:
//   seed_k = mix(seed, k) >> 11,   each field's u = stream(mix(seed_k, fnv1a(field path)))
// (splitmix64; 53 bits so that the seed field holds it exactly; the normal by its inverse CDF
// at u), so draw k is the same whatever else is
// drawn, in whatever order, on whatever thread, and adding a distribution to one field leaves
// the other fields' draws unchanged. A drawn scenario is an ordinary one: its file holds the
// drawn values and seed = seed_k (the noise and link seed of that draw), so the run log's header
// reproduces it exactly. A single run of a file with distributions (load_scenario,
// make_scenario: `ground tx --emulate --scenario population`) uses draw 0 and says so in the
// description: it is a typical member of the population, reproducible, and its header records
// what was drawn.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "ground/config.hpp"
#include "ground/emu/channel.hpp"
#include "ground/plant.hpp"
#include "ground/sensors.hpp"
#include "ground/trajectory.hpp"

namespace ground::emu {

struct ScenarioFile {
  std::string description;
  std::uint64_t seed = 1;
  PlantDeviations plant;
  std::optional<std::uint32_t> encoder_cpr;
  std::optional<double> actuation_delay_ms;        // [ms]
  std::optional<std::uint16_t> control_period_ms;  // [ms]
  InsParams ins;
  LinkImpairments uplink, downlink;
  Eigen::Vector3d start_pose{0, 0, 0};          // [m, m, rad]
  std::optional<std::string> controller_state;  // "estimate" (absent) or "truth"

  static const jsonconf::Table<ScenarioFile>& table();
};

// What the firmware's control law reads at each control tick (scenario controller_state).
enum class ControllerState {
  kEstimate,  // the firmware's estimate, as on a robot
  kTruth,     // the plant's true state, written over the estimate (a diagnostic)
};

struct Scenario {
  std::string name;               // "nominal", "reference", or the file's path
  ScenarioFile file;              // as written (drawn values for a population's draw)
  PlantParams plant;              // the true plant: file.plant applied to the robot model
  std::uint32_t encoder_cpr = 0;  // [counts/rev] true encoder resolution
  double actuation_delay_ms = 0;  // [ms] command -> plant latency
  std::optional<std::uint16_t> control_period_ms;  // [ms] overrides the robot's (robot_for)
  InsParams ins;
  LinkImpairments uplink, downlink;
  Pose2 start;  // true initial pose of A
  std::uint64_t seed = 1;
  ControllerState controller_state = ControllerState::kEstimate;

  nlohmann::json to_json() const;  // for run-log headers
};

// Builds a scenario from a file against the robot model (draw 0 when it holds distributions).
// @throws ConfigError naming the file.
Scenario load_scenario(const std::string& path, const std::string& name, const RobotConfig& robot);
// The same from JSON already read (tests, generated scenarios).
Scenario make_scenario(const nlohmann::json& j, const std::string& name, const RobotConfig& robot);
// The ideal scenario: plant = model, perfect sensors (robot's encoder resolution), ideal link.
Scenario ideal_scenario(const RobotConfig& robot, std::uint64_t seed = 1);

// The robot configuration the ground sends the emulated robot of this scenario: `robot` with the
// scenario's control_period_ms when it gives one, and the telemetry period raised to at least
// that (the robot refuses telemetry faster than its control loop, PROTOCOL.md 7.5).
RobotConfig robot_for(const Scenario& scenario, RobotConfig robot);

// What the scenario makes true on the emulated robot that the robot is told otherwise (the
// robot config it is sent): today the encoder resolution, when the scenario's encoder_cpr
// differs from robot.encoder_cpr (a real mistake a scenario may reproduce: the run's odometry
// is then wrong by their ratio). One sentence per mismatch, naming both values; empty when none.
// The plant deviations are not mismatches of this kind: a true plant that differs from the
// model is what scenarios are for, and the robot is never told it.
std::vector<std::string> told_mismatches(const Scenario& scenario, const RobotConfig& robot);

// One field drawn from a distribution.
struct FieldDistribution {
  enum class Kind { kUniform, kNormal };
  std::string section;  // "plant", "ins", "uplink", "downlink", or "" for the top level
  std::string field;    // "mass_scale"
  Kind kind = Kind::kUniform;
  double lo = 0, hi = 0;        // bounds (uniform: the range; normal: the truncation)
  double mean = 0, stddev = 0;  // normal only
  std::string path() const { return section.empty() ? field : section + "." + field; }
  // The value at quantile u in [0, 1): lo + (hi - lo) u, or the truncated normal's inverse CDF.
  double quantile(double u) const;
};

// Seeds: the splitmix64 finaliser and the combination the draws use.
std::uint64_t splitmix64(std::uint64_t x);
std::uint64_t mix_seed(std::uint64_t a, std::uint64_t b);  // splitmix64(a ^ splitmix64(b))

class Population {
 public:
  // Reads a scenario file whose fields may hold distributions (header comment).
  // @throws ConfigError "<name>: <section>.<field>: <what is wrong>" for a distribution on a
  // field that cannot take one, an unknown distribution or key, bounds outside the field's
  // range, lo > hi, std <= 0, a truncation window holding (almost) none of the normal's mass;
  // and every error of the scenario itself (checked on draw 0).
  static Population from_json(const nlohmann::json& j, const std::string& name,
                              const RobotConfig& robot);
  static Population load(const std::string& path, const std::string& name,
                         const RobotConfig& robot);

  const std::vector<FieldDistribution>& distributions() const { return dists_; }
  bool has_distributions() const { return !dists_.empty(); }
  const std::string& name() const { return name_; }
  std::uint64_t seed() const { return seed_; }
  // seed_k: the draw's parameters and its noise and link seed (53 bits).
  std::uint64_t draw_seed(std::uint64_t k) const { return mix_seed(seed_, k) >> 11; }
  // The concrete scenario file of draw k (values in place of the distributions, seed_k).
  nlohmann::json draw_json(std::uint64_t k) const;
  // Draw k. Thread-safe (const). @throws ConfigError "<name> (draw k): ..." when a cross-field
  // rule fails for the values drawn.
  Scenario draw(std::uint64_t k) const;
  // The scenario itself when the file holds no distributions (empty otherwise).
  const Scenario& concrete() const { return concrete_; }

 private:
  nlohmann::json file_;
  std::string name_;
  RobotConfig robot_;
  std::vector<FieldDistribution> dists_;
  std::uint64_t seed_ = 1;
  Scenario concrete_;
};

}  // namespace ground::emu

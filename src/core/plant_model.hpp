// The models behind ground::Plant other than the rigid one (plant.hpp: "Effects"): the reduced
// model with unequal wheels (plant_reduced.cpp) and the hybrid model (plant_hybrid.cpp).
// Internal to ground_core.
#pragma once

#include <Eigen/Core>

#include <cmath>
#include <memory>

#include "ground/plant.hpp"

namespace ground::detail {

class PlantModel {
 public:
  virtual ~PlantModel() = default;
  virtual std::unique_ptr<PlantModel> clone() const = 0;

  virtual void set_state(const PlantState& s) = 0;
  // Advances by dt with the driver outputs ul, ur [V] (at the nominal supply) held.
  virtual void step(double dt, double ul, double ur) = 0;
  virtual void write_state(PlantState& s) const = 0;

  virtual double wheel_rate(int side) const = 0;  // 0 left, 1 right [rad/s]
  virtual double motor_rate(int side) const = 0;
  virtual double encoder_angle(int side) const = 0;
  // (vdot, v_ydot, omegadot) at the current state with the held inputs.
  virtual Eigen::Vector3d accelerations() const = 0;
  virtual double motor_torque(int side) const = 0;
  virtual double terminal_volts(int side) const = 0;
  virtual double bus_voltage() const = 0;
  virtual double kinetic_energy() const = 0;
  // 0 motor work, 1 friction, 2 slip, 3 electrical, 4 battery, 5 battery loss [J].
  virtual double energy(int k) const = 0;
  virtual double impact_loss() const = 0;
  virtual PlantContacts contacts() const = 0;
  // [s] RK4 bound of the parts the rigid bound does not cover (infinity: none).
  virtual double max_stable_step() const = 0;
};

// The hybrid model (plant_hybrid.cpp). @throws ConfigError when a mode has a free degree of
// freedom without inertia.
std::unique_ptr<PlantModel> make_hybrid_plant(const PlantParams& p, const MotorDriver& driver,
                                              const PlantState& s);
// The reduced model with unequal wheels, wheel inertia and battery sag (plant_reduced.cpp).
std::unique_ptr<PlantModel> make_reduced_plant(const PlantParams& p, const MotorDriver& driver,
                                               const PlantState& s);

// cos and sin of theta0 + delta from c0 = cos theta0, s0 = sin theta0: for |delta| <= 0.05 (an
// RK4 stage turns by h omega / 2 or h omega) by the Taylor series of cos and sin delta, whose
// first neglected terms are below 1e-21, otherwise directly. Saves three of RK4's four sincos.
inline void rotated(double c0, double s0, double theta0, double delta, double& c, double& s) {
  if (!(std::fabs(delta) <= 0.05)) {
    c = std::cos(theta0 + delta);
    s = std::sin(theta0 + delta);
    return;
  }
  // Horner forms with the reciprocals as constants (a division costs ten multiplications).
  const double d2 = delta * delta;
  const double sd =
      delta *
      (1 - d2 * (1.0 / 6) * (1 - d2 * (1.0 / 20) * (1 - d2 * (1.0 / 42) * (1 - d2 * (1.0 / 72)))));
  const double cd =
      1 - d2 * 0.5 *
              (1 - d2 * (1.0 / 12) *
                       (1 - d2 * (1.0 / 30) * (1 - d2 * (1.0 / 56) * (1 - d2 * (1.0 / 90)))));
  c = c0 * cd - s0 * sd;
  s = s0 * cd + c0 * sd;
}

}  // namespace ground::detail

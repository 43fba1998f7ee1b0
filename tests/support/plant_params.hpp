// The plant parameters the hand calculations of the plant tests use (a robot like
// config/robot.json with friction), and what they give:
//   k_u = N K_T / R_a = 30 * 0.01 / 5 = 0.06 N m/V,  k_w = N^2 K_T K_b / R_a = 0.018 N m s/rad,
//   J_r = N^2 J_m = 900 * 5e-7 = 4.5e-4 kg m^2 (the rotor, reflected to the wheel),
//   m_eff = 1.5 + 2 J_r / r^2 = 2.234694 kg.
#pragma once

#include "ground/plant.hpp"

namespace ground::test {

inline PlantParams test_params() {
  PlantParams p;
  p.mass_kg = 1.5;
  p.inertia_kgm2 = 0.01;
  p.com_offset_m = 0.0;
  p.wheel_radius_m = 0.035;
  p.half_track_m = 0.1;
  p.rotor_inertia_kgm2 = 5e-7;
  p.gear_ratio = 30;
  p.motor_resistance_ohm = 5;
  p.torque_constant_nm_a = 0.01;
  p.backemf_constant_vs_rad = 0.01;
  p.supply_voltage_v = 12;
  p.coulomb_friction_nm = 0.01;
  p.viscous_friction_nms = 0.001;
  p.coulomb_smoothing_radps = 0.05;
  return p;
}

}  // namespace ground::test

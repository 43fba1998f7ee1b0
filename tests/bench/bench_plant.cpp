// Core hot paths of the emulator and the streamer: one plant RK4 step, sensor reads, and a
// reference sample of each trajectory kind. The emulator needs ~1e6 plant steps per second
// of wall time for 1000x real time at 1 kHz, so a step must cost well under 1 us.
#include <benchmark/benchmark.h>

#include "ground/plant.hpp"
#include "ground/sensors.hpp"
#include "ground/trajectory_spec.hpp"
#include "plant_params.hpp"

namespace {

// The plant tests' robot with its centre of mass 1 cm ahead of the axle.
ground::PlantParams params() {
  ground::PlantParams p = ground::test::test_params();
  p.com_offset_m = 0.01;
  return p;
}

void BM_PlantStep(benchmark::State& state) {
  ground::Plant plant(params());
  double u = 3.0;
  for (auto _ : state) {
    plant.step(1e-3, u, 6.0 - u);
    u = u > 5.9 ? 0.1 : u + 1e-4;  // keep the state moving
    benchmark::DoNotOptimize(plant.state());
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_PlantStep);

// Unequal wheels (the reduced model: what every draw of config/scenarios/population.json runs).
void BM_PlantStepUnequalWheels(benchmark::State& state) {
  ground::PlantParams p = params();
  p.left_wheel_radius_scale = 0.99;
  p.right_wheel_radius_scale = 1.01;
  ground::Plant plant(p);
  double u = 3.0;
  for (auto _ : state) {
    plant.step(1e-3, u, 6.0 - u);
    u = u > 5.9 ? 0.1 : u + 1e-4;
    benchmark::DoNotOptimize(plant.state());
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_PlantStepUnequalWheels);

// Every plant effect on (the hybrid model: unequal wheels, backlash, stick-slip, tyre grip, the
// driver's PWM, deadband and battery sag), the same inputs.
ground::PlantParams all_effects() {
  ground::PlantParams p = params();
  p.left_wheel_radius_scale = 0.98;
  p.right_wheel_radius_scale = 1.01;
  p.wheel_inertia_kgm2 = 2e-5;
  p.backlash_deg = 1.0;
  p.stiction_torque_nm = 0.015;
  p.longitudinal_friction_coefficient = 0.6;
  p.lateral_friction_coefficient = 0.5;
  p.caster_offset_m = 0.08;
  p.driver_deadband_v = 0.2;
  p.pwm_bits = 10;
  p.battery_resistance_ohm = 0.3;
  return p;
}

void BM_PlantStepAllEffects(benchmark::State& state) {
  ground::Plant plant(all_effects());
  double u = 3.0;
  for (auto _ : state) {
    plant.step(1e-3, u, 6.0 - u);
    u = u > 5.9 ? 0.1 : u + 1e-4;
    benchmark::DoNotOptimize(plant.state());
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_PlantStepAllEffects);

// Reversals every 50 ms: the gears part and engage, the motors stick and break away, the tyres
// slip: the events' cost.
void BM_PlantStepAllEffectsReversing(benchmark::State& state) {
  ground::Plant plant(all_effects());
  int i = 0;
  for (auto _ : state) {
    const double u = (i++ / 50) % 2 ? -8.0 : 8.0;
    plant.step(1e-3, u, 0.5 * u);
    benchmark::DoNotOptimize(plant.state());
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_PlantStepAllEffectsReversing);

void BM_SensorsRead(benchmark::State& state) {
  ground::Plant plant(params());
  plant.step(1e-3, 4, 5);
  ground::InsParams ip;
  ip.yaw_noise_std_rad = 0.01;
  ip.yaw_rate_noise_std_radps = 0.01;
  ip.accel_noise_std_mps2 = 0.05;
  ground::Ins ins(ip, 1);
  const ground::QuadratureEncoder enc(1440);
  for (auto _ : state) {
    benchmark::DoNotOptimize(ground::read_encoders(plant, enc, enc));
    benchmark::DoNotOptimize(ins.read(plant));
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_SensorsRead);

void BM_TrajectorySample(benchmark::State& state, const char* json) {
  const auto traj = ground::make_trajectory(
      ground::TrajectorySpec::from_json(ground::jsonconf::parse(json, "bench"), "bench"), nullptr);
  double t = 0;
  const double end = traj->duration();
  for (auto _ : state) {
    benchmark::DoNotOptimize(traj->sample(t));
    t += 0.0137;
    if (t > end) t = 0;
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK_CAPTURE(BM_TrajectorySample, circle, R"({"kind": "circle"})");
BENCHMARK_CAPTURE(BM_TrajectorySample, square_rounded,
                  R"({"kind": "square", "corner_radius_m": 0.1})");
BENCHMARK_CAPTURE(BM_TrajectorySample, figure8, R"({"kind": "figure8"})");

}  // namespace

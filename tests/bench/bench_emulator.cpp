// Emulator speed (DESIGN.md section 7): a whole in-process session (handshake, upload,
// streaming, stop) against the emulated robot — 1 kHz plant, the firmware's 100 Hz control,
// 50 Hz telemetry — in virtual time. Target: >= 1000x real time, i.e. a 60 s run in < 60 ms,
// with every plant effect on (all_effects: the hybrid model) and on the population's robots
// (unequal wheels: the reduced model). Speed is given against wall time and against the
// thread's CPU time: on a shared machine the second is the one that does not depend on what
// else runs.
//
//   build/tests/bench/bench_emulator [repeats]
#include <time.h>

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "ground/config.hpp"
#include "ground/emu/inprocess.hpp"
#include "ground/emu/scenario.hpp"
#include "ground/session.hpp"
#include "ground/trajectory_spec.hpp"

using namespace ground;

namespace {

std::string cfg(const std::string& rel) {
  return std::string(GROUND_SOURCE_DIR) + "/config/" + rel;
}

double thread_cpu_s() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

struct Sample {
  double virtual_s, wall_s, cpu_s;
  std::uint64_t steps;
  Outcome outcome;
};

Sample run_once(const RobotConfig& robot, const GainsConfig& gains, const emu::Scenario& sc) {
  TrajectorySpec spec;
  spec.kind = TrajectoryKind::kCircle;
  spec.laps = 4.0;  // 4 x 2 pi 0.5 m / 0.2 m/s + ramps: about 64 s
  SessionConfig c;
  c.trajectory = make_trajectory(spec, nullptr);
  c.anchor_reference = [spec](const Pose2& p) -> std::shared_ptr<const Trajectory> {
    return make_trajectory(spec, &p);
  };
  c.params = to_wire(robot);
  c.gains = to_wire(gains);
  Session session(c);
  emu::EmuRobot bot(sc);
  emu::InProcessRun run(session, bot, sc);
  const double cpu0 = thread_cpu_s();
  const auto r = run.run();
  return {r.virtual_s, r.wall_s, thread_cpu_s() - cpu0, r.steps, session.outcome()};
}

}  // namespace

int main(int argc, char** argv) {
  const int repeats = argc > 1 ? std::max(1, std::atoi(argv[1])) : 7;
  const RobotConfig robot = RobotConfig::load(cfg("robot.json"));
  const GainsConfig gains = GainsConfig::load(cfg("gains.json"));
  std::printf(
      "emulator speed, in-process virtual time (1 kHz plant RK4, 100 Hz firmware control, 50 Hz "
      "telemetry)\n");
  std::printf("%-11s %-8s %10s %12s %12s %10s %11s %10s  %s\n", "scenario", "model", "virtual s",
              "wall ms min", "wall ms med", "speed x", "cpu ms med", "cpu x", "outcome");
  for (const std::string name : {"nominal", "reference", "lossy", "population", "all_effects"}) {
    const emu::Scenario sc = emu::load_scenario(cfg("scenarios/" + name + ".json"), name, robot);
    std::vector<Sample> s;
    for (int i = 0; i < repeats; ++i) s.push_back(run_once(robot, gains, sc));
    std::sort(s.begin(), s.end(),
              [](const Sample& a, const Sample& b) { return a.wall_s < b.wall_s; });
    const Sample& med = s[s.size() / 2];
    std::vector<double> cpu;
    for (const Sample& x : s) cpu.push_back(x.cpu_s);
    std::sort(cpu.begin(), cpu.end());
    const double cpu_med = cpu[cpu.size() / 2];
    const char* model = sc.plant.model_kind() == PlantModelKind::kRigid     ? "rigid"
                        : sc.plant.model_kind() == PlantModelKind::kReduced ? "reduced"
                                                                            : "hybrid";
    std::printf("%-11s %-8s %10.1f %12.1f %12.1f %10.0f %11.1f %10.0f  %s\n", name.c_str(), model,
                med.virtual_s, s.front().wall_s * 1e3, med.wall_s * 1e3, med.virtual_s / med.wall_s,
                cpu_med * 1e3, med.virtual_s / cpu_med, outcome_name(med.outcome));
  }
  std::printf("target: >= 1000x real time (a 60 s run in under 60 ms)\n");
  return 0;
}

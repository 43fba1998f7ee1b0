// Shared set-up for emulator tests: the project's own configuration files, a trajectory, a
// session configured as `ground tx` would, and an in-process run.
#pragma once

#include <memory>
#include <string>

#include "ground/config.hpp"
#include "ground/emu/inprocess.hpp"
#include "ground/emu/scenario.hpp"
#include "ground/session.hpp"
#include "ground/stats.hpp"
#include "ground/trajectory_spec.hpp"

namespace ground::test {

inline std::string config_path(const std::string& rel) {
  return std::string(GROUND_SOURCE_DIR) + "/config/" + rel;
}

struct EmuRun {
  RobotConfig robot = RobotConfig::load(config_path("robot.json"));
  GainsConfig gains = GainsConfig::load(config_path("gains.json"));
  SessionConfig cfg;
  std::unique_ptr<Session> session;
  std::unique_ptr<emu::EmuRobot> robot_emu;
  std::unique_ptr<emu::InProcessRun> run;
  emu::Scenario scenario;
  RunningStats truth_after_settle;
  emu::InProcessResult result;

  explicit EmuRun(const std::string& scenario_name,
                  const std::string& traj_json = R"({"kind": "circle"})",
                  Controller controller = Controller::kH2) {
    gains.controller = controller;
    scenario = emu::load_scenario(config_path("scenarios/" + scenario_name + ".json"),
                                  scenario_name, robot);
    const TrajectorySpec spec = TrajectorySpec::from_json(nlohmann::json::parse(traj_json), "test");
    cfg.trajectory = make_trajectory(spec, nullptr);
    cfg.params = to_wire(robot);
    cfg.gains = to_wire(gains);
  }
  void start() {
    session = std::make_unique<Session>(cfg);
    robot_emu = std::make_unique<emu::EmuRobot>(scenario);
    run = std::make_unique<emu::InProcessRun>(*session, *robot_emu, scenario);
    run->on_truth = [this](const emu::Truth& t) {
      if (t.has_ref && t.traj_time_s >= cfg.settle_s && session->phase() == Phase::kRunning)
        truth_after_settle.add(t.err_m);
    };
  }
  emu::InProcessResult go() {
    if (!session) start();
    result = run->run();
    return result;
  }
};

}  // namespace ground::test

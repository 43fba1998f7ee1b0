#include "ground/emu/scenario.hpp"

namespace ground::emu {

const jsonconf::Table<ScenarioFile>& ScenarioFile::table() {
  static const jsonconf::Table<ScenarioFile> t = [] {
    jsonconf::Table<ScenarioFile> t;
    t.field("description", &ScenarioFile::description).def(std::string()).doc("what the scenario exercises");
    t.field("seed", &ScenarioFile::seed).def(1).doc("seed of every random draw (noise, link impairments)");
    t.object("plant", &ScenarioFile::plant, PlantDeviations::table()).optional()
        .doc("how the true plant differs from the robot model");
    t.field("encoder_cpr", &ScenarioFile::encoder_cpr).unit("counts/rev").range(16, 10000000)
        .doc("true encoder counts per wheel revolution (default: the robot's)");
    t.object("ins", &ScenarioFile::ins, InsParams::table()).optional().doc("INS noise, bias and drift");
    t.object("uplink", &ScenarioFile::uplink, LinkImpairments::table()).optional()
        .doc("ground -> robot link impairments");
    t.object("downlink", &ScenarioFile::downlink, LinkImpairments::table()).optional()
        .doc("robot -> ground link impairments");
    t.field("start_pose", &ScenarioFile::start_pose).unit("m, m, rad").range(-1000, 1000)
        .def(std::vector<double>{0.0, 0.0, 0.0}).doc("true initial pose of the axle midpoint");
    return t;
  }();
  return t;
}

Scenario make_scenario(const nlohmann::json& j, const std::string& name, const RobotConfig& robot) {
  Scenario s;
  s.name = name;
  s.file = ScenarioFile::table().read(j, jsonconf::Source{name});
  s.plant = s.file.plant.apply(robot);
  s.plant.validate(name + ": plant");
  s.encoder_cpr = s.file.encoder_cpr.value_or(robot.encoder_cpr);
  s.ins = s.file.ins;
  s.uplink = s.file.uplink;
  s.downlink = s.file.downlink;
  s.start = Pose2{s.file.start_pose.x(), s.file.start_pose.y(), s.file.start_pose.z()};
  s.seed = s.file.seed;
  return s;
}

Scenario load_scenario(const std::string& path, const std::string& name, const RobotConfig& robot) {
  return make_scenario(jsonconf::load_file(path), name.empty() ? path : name, robot);
}

Scenario ideal_scenario(const RobotConfig& robot, std::uint64_t seed) {
  nlohmann::json j = {{"description", "ideal: plant = model, exact sensors, ideal link"}, {"seed", seed}};
  return make_scenario(j, "ideal", robot);
}

nlohmann::json Scenario::to_json() const {
  nlohmann::json j = ScenarioFile::table().to_json(file);
  j["name"] = name;
  return j;
}

}  // namespace ground::emu

// ground identify RUN.glog... [-o robot.json] [--robot FILE] [--json]: the robot's model from
// its own runs (src/ident/identify.hpp). Prints each parameter with its estimate, its standard
// uncertainty and the input's value, or why it cannot be identified from these logs, and the
// fits' residuals; -o writes the input robot.json with the identified values in.
// Exit codes: 0 every parameter the law uses identified (and written), 1 some not identifiable
// (written with them kept) or an estimate outside the robot's safe bounds (nothing written),
// 2 usage error, a log unreadable or without motion, logs of different robots.
#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <Eigen/Core>

#include <cmath>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "command.hpp"
#include "ground/config.hpp"
#include "ground/error.hpp"
#include "ground/jsonconf.hpp"
#include "ground/version.hpp"
#include "identify.hpp"
#include "options.hpp"
#include "output_file.hpp"
#include "resolve.hpp"
#include "umbmark.hpp"

namespace ground::cli {
namespace {

struct IdentifyArgs {
  std::vector<std::string> logs;
  std::vector<std::string> distances;  // --measured-distance, one per log
  double distance_sigma_m = 0.002;
  std::string output;
  RobotArgs robot;
  OutputArgs out;
};

// The parameters robot.json gets (the friction is reported only).
bool written(const std::string& name) {
  return name != "coulomb_friction_nm" && name != "viscous_friction_nms";
}

std::string robot_text(const RobotConfig& robot, const ident::Result& r,
                       const std::vector<std::string>& logs, const std::string& input) {
  std::string head =
      fmt::format("// Identified by ground {} (ground identify) from {}, starting from {}.\n",
                  kVersion, fmt::join(logs, ", "), input);
  for (const auto& e : r.estimates) {
    head += e.identified
                ? fmt::format("//   {} = {:.6g} +- {:.2g} {}\n", e.name, e.value, e.sigma, e.unit)
                : fmt::format("//   {}: not identified, kept ({})\n", e.name, e.why);
  }
  for (const auto& k : r.kept) head += "//   kept: " + k + "\n";
  return head + robot.to_json().dump(2) + "\n";
}

nlohmann::json result_json(const ident::Result& r, const std::string& input,
                           const std::string& output, bool wrote) {
  nlohmann::json est = nlohmann::json::array();
  for (const auto& e : r.estimates) {
    nlohmann::json j{{"name", e.name},   {"unit", e.unit},   {"input", e.input},
                     {"value", e.value}, {"sigma", e.sigma}, {"identified", e.identified}};
    if (!e.identified) j["why"] = e.why;
    est.push_back(j);
  }
  return {
      {"input", input},
      {"output", output.empty() ? nlohmann::json() : nlohmann::json(output)},
      {"written", wrote},
      {"frames", r.frames},
      {"yaw_rms_rad", r.yaw_rms_rad},
      {"wheel_rms_rad", r.wheel_rms_rad},
      {"estimates", est},
      {"kept", r.kept},
      {"scale_source", r.scale_source},
      {"accel_radius_m", r.accel_radius_m ? nlohmann::json(*r.accel_radius_m) : nlohmann::json()},
      {"accel_radius_sigma_m",
       r.accel_radius_sigma_m ? nlohmann::json(*r.accel_radius_sigma_m) : nlohmann::json()},
      {"unsafe", r.unsafe}};
}

// A --measured-distance value: "-" (that log not measured) or a distance in metres, > 0.
std::optional<double> parse_distance(const std::string& text) {
  if (text == "-") return std::nullopt;
  const auto d = jsonconf::parse_decimal(text);
  if (!d || !std::isfinite(*d) || !(*d > 0) || *d > 100) {
    throw Exit(kExitUsage,
               fmt::format("command line: --measured-distance = \"{}\": expected the measured "
                           "start-to-end distance in metres, > 0 and at most 100 (e.g. 1.234), "
                           "or - for a log not measured",
                           text));
  }
  return d;
}

void run_identify(const IdentifyArgs& a, Context& ctx) {
  ident::IdentifyOptions opt;
  if (!a.distances.empty() && a.distances.size() != a.logs.size()) {
    throw Exit(kExitUsage, fmt::format("command line: {} --measured-distance for {} logs: give "
                                       "one per log, in the same order (- for a log not "
                                       "measured), or none",
                                       a.distances.size(), a.logs.size()));
  }
  for (const auto& d : a.distances) opt.measured_distance_m.push_back(parse_distance(d));
  opt.distance_sigma_m = a.distance_sigma_m;
  const std::string robot_file = find_config(a.robot.robot_file, "robot.json");
  const RobotConfig input = RobotConfig::load(robot_file);
  std::vector<ident::RunData> runs;
  for (const std::string& log : a.logs) runs.push_back(ident::read_run(log));
  for (std::size_t i = 1; i < runs.size(); ++i) {
    if (runs[i].robot_id != runs[0].robot_id) {
      auto id = [](const ident::RunData& r) {
        return r.robot_id ? fmt::format("{:#010x}", *r.robot_id) : std::string("unknown");
      };
      throw Exit(kExitUsage,
                 fmt::format("{} is robot {} but {} is robot {} (HELLO_ACK robot_id): identify "
                             "one robot at a time",
                             runs[0].name, id(runs[0]), runs[i].name, id(runs[i])));
    }
  }
  const ident::Result r = ident::identify(runs, input, opt);
  bool all = true;
  for (const auto& e : r.estimates) all = all && (e.identified || !written(e.name));
  const bool wrote = !a.output.empty() && r.unsafe.empty();
  if (wrote) write_output_file(a.output, robot_text(r.robot, r, a.logs, robot_file), "-o");
  ctx.exit_code = r.unsafe.empty() && all ? kExitOk : kExitFailure;
  if (a.out.json) {
    fmt::print("{}\n", result_json(r, robot_file, a.output, wrote).dump(2));
    return;
  }
  fmt::print("identify: {} frame{} from {} log{} (input model {})\n", r.frames,
             r.frames == 1 ? "" : "s", a.logs.size(), a.logs.size() == 1 ? "" : "s", robot_file);
  fmt::print("{:<24} {:>12} {:>12} {:>10} {:>8}  {}\n", "parameter", "input", "estimate", "sigma",
             "sigma %", "unit");
  for (const auto& e : r.estimates) {
    if (e.identified) {
      fmt::print("{:<24} {:>12.6g} {:>12.6g} {:>10.3g} {:>8.3f}  {}\n", e.name, e.input, e.value,
                 e.sigma, e.value != 0 ? 100.0 * e.sigma / std::fabs(e.value) : 0.0, e.unit);
    } else {
      fmt::print("{:<24} {:>12.6g} {:>12}  not identifiable: {}\n", e.name, e.input, "kept", e.why);
    }
  }
  fmt::print(
      "fit residuals: yaw {:.4g} rad rms over {} frames, wheel increments {:.4g} rad rms "
      "({:.3g} counts) over {}\n",
      r.yaw_rms_rad, r.yaw_residuals, r.wheel_rms_rad,
      r.wheel_rms_rad * input.encoder_cpr / (2 * 3.14159265358979), r.wheel_residuals);
  if (r.find("wheel_radius_m")) fmt::print("length scale: {}\n", r.scale_source);
  if (r.accel_radius_m) {
    fmt::print(
        "length scale from the INS acceleration (reported only, not used): wheel_radius_m = "
        "{:.6g} +- {:.2g} m ({:.2f} %) over {} frames\n",
        *r.accel_radius_m, *r.accel_radius_sigma_m,
        100.0 * *r.accel_radius_sigma_m / *r.accel_radius_m, r.accel_frames);
  }
  for (const auto& k : r.kept) fmt::print("kept: {}\n", k);
  for (const auto& u : r.unsafe) fmt::print("outside the robot's safe bounds: {}\n", u);
  if (!a.output.empty()) {
    if (wrote) {
      fmt::print("wrote {}\n", a.output);
    } else {
      fmt::print("NOT written: {} (an estimate is outside the safe bounds)\n", a.output);
    }
  }
  if (!all) fmt::print("result: some parameters are not identifiable from these logs (kept)\n");
}

void setup_identify(CLI::App& app, Context& ctx) {
  auto args = std::make_shared<IdentifyArgs>();
  CLI::App* sub = app.add_subcommand(
      "identify",
      "Estimate the robot's model (wheel ratio, track, motors, mass, inertia, friction) from its "
      "run logs (best: ground tx --traj ident --log FILE)");
  sub->add_option("logs", args->logs, "Run logs of one robot")->required()->type_name("RUN.glog");
  sub->add_option("-o,--output", args->output,
                  "Write the input robot.json with the identified values (not written when an "
                  "estimate is outside the robot's safe bounds)")
      ->type_name("FILE");
  sub->add_option("--measured-distance", args->distances,
                  "The length scale: the straight-line distance [m] between the axle midpoint's "
                  "marks on the floor at the run's start and end, one per log in order (- for a "
                  "log not measured); without it the mean wheel radius is kept from the input")
      ->type_name("D");
  add_number_option(*sub, "--distance-sigma", args->distance_sigma_m,
                    "Standard uncertainty of each measured distance", "m", 0.002, 0.0, 0.1);
  add_robot_options(*sub, args->robot, {});
  add_output_options(*sub, args->out, {});
  sub->footer(
      "Exit codes: 0 every parameter the law uses identified, 1 some not identifiable from these "
      "logs (kept from the input) or an estimate outside the robot's safe bounds (nothing "
      "written), 2 usage error, a log unreadable or without motion, logs of different robots.");
  sub->callback([args, &ctx] { run_identify(*args, ctx); });
}

GROUND_COMMAND("identify", setup_identify);

// ---- ground calibrate --umbmark CW.glog CCW.glog [--measured-end X,Y ...] [-o robot.json] ----

struct CalibrateArgs {
  std::vector<std::string> logs;
  std::vector<std::string> measured;
  bool umbmark = false;
  std::string output;
  RobotArgs robot;
  OutputArgs out;
};

Eigen::Vector2d parse_xy(const std::string& text) {
  const auto comma = text.find(',');
  const auto x =
      comma == std::string::npos ? std::nullopt : jsonconf::parse_decimal(text.substr(0, comma));
  const auto y =
      comma == std::string::npos ? std::nullopt : jsonconf::parse_decimal(text.substr(comma + 1));
  if (!x || !y || std::fabs(*x) > 100 || std::fabs(*y) > 100) {
    throw Exit(kExitUsage, fmt::format("command line: --measured-end = \"{}\": expected X,Y in "
                                       "metres (within +-100), e.g. 0.012,-0.034",
                                       text));
  }
  return {*x, *y};
}

void run_calibrate(const CalibrateArgs& a, Context& ctx) {
  if (!a.umbmark) throw Exit(kExitUsage, "command line: give the method: --umbmark");
  if (!a.measured.empty() && a.measured.size() != a.logs.size()) {
    throw Exit(kExitUsage, fmt::format("command line: {} --measured-end for {} logs: give one per "
                                       "log, in the same order, or none",
                                       a.measured.size(), a.logs.size()));
  }
  std::vector<std::optional<Eigen::Vector2d>> measured;
  for (const auto& m : a.measured) measured.push_back(parse_xy(m));
  const std::string robot_file = find_config(a.robot.robot_file, "robot.json");
  const RobotConfig input = RobotConfig::load(robot_file);
  std::vector<ident::RunData> runs;
  for (const std::string& log : a.logs) runs.push_back(ident::read_run(log));
  for (std::size_t i = 1; i < runs.size(); ++i) {
    if (runs[i].robot_id != runs[0].robot_id) {
      throw Exit(kExitUsage, fmt::format("{} and {} are logs of different robots (HELLO_ACK "
                                         "robot_id): calibrate one robot at a time",
                                         runs[0].name, runs[i].name));
    }
  }
  const auto umb = ident::umb_runs(runs, measured);
  const ident::UmbResult r = ident::umbmark(umb, input);
  std::string unsafe;
  try {
    (void)to_wire(r.robot);
  } catch (const ConfigError& e) {
    unsafe = e.what();
  }
  const bool wrote = !a.output.empty() && unsafe.empty();
  if (wrote) {
    const std::string text =
        fmt::format(
            "// Calibrated by ground {} (ground calibrate --umbmark) from {}, starting from "
            "{}.\n//   E_d = D_R / D_L = {:.6g} +- {:.2g} (wheel radius ratio left/right "
            "{:.6g}: reported, not on the wire: SET_PARAMS carries one radius)\n//   E_b = "
            "{:.6g} +- {:.2g}: half_track_m {:.6g} -> {:.6g}\n",
            kVersion, fmt::join(a.logs, ", "), robot_file, r.e_d, r.e_d_sigma, r.wheel_radius_ratio,
            r.e_b, r.e_b_sigma, input.half_track_m, r.robot.half_track_m) +
        r.robot.to_json().dump(2) + "\n";
    write_output_file(a.output, text, "-o");
  }
  ctx.exit_code = unsafe.empty() ? kExitOk : kExitFailure;
  if (a.out.json) {
    nlohmann::json j{{"e_d", r.e_d},
                     {"e_d_sigma", r.e_d_sigma},
                     {"e_b", r.e_b},
                     {"e_b_sigma", r.e_b_sigma},
                     {"wheel_radius_ratio", r.wheel_radius_ratio},
                     {"half_track_m", r.robot.half_track_m},
                     {"rms_before_m", r.rms_before_m},
                     {"rms_after_m", r.rms_after_m},
                     {"written", wrote}};
    nlohmann::json rs = nlohmann::json::array();
    for (const auto& u : r.runs) {
      rs.push_back({{"log", u.name},
                    {"direction", u.cw ? "cw" : "ccw"},
                    {"truth", u.measured ? "measured" : "ins"},
                    {"end_m", {u.truth.x(), u.truth.y()}},
                    {"odometry_end_m", {u.odometry.x(), u.odometry.y()}},
                    {"corrected_end_m", {u.corrected.x(), u.corrected.y()}}});
    }
    j["runs"] = rs;
    if (!unsafe.empty()) j["unsafe"] = unsafe;
    fmt::print("{}\n", j.dump(2));
    return;
  }
  fmt::print("UMBmark: {} runs (model {})\n", r.runs.size(), robot_file);
  for (const auto& u : r.runs) {
    fmt::print(
        "  {:<3} {}: end ({:+.4f}, {:+.4f}) m {}; odometry ({:+.4f}, {:+.4f}), corrected "
        "({:+.4f}, {:+.4f})\n",
        u.cw ? "cw" : "ccw", u.name, u.truth.x(), u.truth.y(),
        u.measured ? "measured" : "from the INS heading", u.odometry.x(), u.odometry.y(),
        u.corrected.x(), u.corrected.y());
  }
  fmt::print("E_d = D_R / D_L = {:.6g} +- {:.2g} (wheel radius ratio left/right {:.6g})\n", r.e_d,
             r.e_d_sigma, r.wheel_radius_ratio);
  fmt::print("E_b = b_actual / b_nominal = {:.6g} +- {:.2g} (half_track_m {:.6g} -> {:.6g} m)\n",
             r.e_b, r.e_b_sigma, input.half_track_m, r.robot.half_track_m);
  fmt::print("end-position error rms: {:.4g} m with the input's wheels, {:.4g} m corrected\n",
             r.rms_before_m, r.rms_after_m);
  if (!unsafe.empty()) fmt::print("outside the robot's safe bounds: {}\n", unsafe);
  if (wrote) fmt::print("wrote {}\n", a.output);
  if (!a.output.empty() && !wrote) fmt::print("NOT written: {}\n", a.output);
}

void setup_calibrate(CLI::App& app, Context& ctx) {
  auto args = std::make_shared<CalibrateArgs>();
  CLI::App* sub = app.add_subcommand(
      "calibrate",
      "Odometry calibration: UMBmark (Borenstein and Feng) from a clockwise and a "
      "counter-clockwise square (ground tx --traj square --direction cw|ccw --log FILE)");
  sub->add_flag(
      "--umbmark", args->umbmark,
      "The UMBmark method: wheel-diameter ratio E_d and track width E_b from the squares' "
      "end-position errors");
  sub->add_option("logs", args->logs, "Run logs of squares, at least one cw and one ccw")
      ->required()
      ->type_name("RUN.glog");
  sub->add_option("--measured-end", args->measured,
                  "The axle midpoint's measured end position X,Y [m] in the start pose's frame (x "
                  "ahead, y left), one per log in order; without it the end is reconstructed from "
                  "the INS heading and the wheels' mean travel")
      ->type_name("X,Y");
  sub->add_option("-o,--output", args->output, "Write the corrected robot.json")->type_name("FILE");
  add_robot_options(*sub, args->robot, {});
  add_output_options(*sub, args->out, {});
  sub->footer(
      "Exit codes: 0 done, 1 the corrected robot is outside its safe bounds (nothing written), 2 "
      "usage error, a log unreadable, not a square, no cw or no ccw run, logs of different "
      "robots.");
  sub->callback([args, &ctx] { run_calibrate(*args, ctx); });
}

GROUND_COMMAND("calibrate", setup_calibrate);

}  // namespace
}  // namespace ground::cli

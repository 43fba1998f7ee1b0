// ground traj KIND [params] [--csv FILE] [--svg FILE]: generate a reference trajectory, print
// its duration, length and peaks, optionally check it against the robot's limits, write its
// samples as CSV and an SVG preview.
#include <fmt/format.h>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <fstream>
#include <functional>
#include <memory>
#include <optional>

#include "command.hpp"
#include "ground/config.hpp"
#include "ground/svg.hpp"
#include "ground/trajectory_checks.hpp"
#include "ground/trajectory_spec.hpp"
#include "options.hpp"
#include "output_file.hpp"
#include "resolve.hpp"
#include "traj_options.hpp"

namespace ground::cli {
namespace {

struct TrajArgs {
  TrajectorySpec spec;
  RobotArgs robot;  // robot.robot_file: --robot ("": none)
  std::string csv, svg;
  double dt_s = 0.01;
  std::optional<Pose2> anchor;
};

void write_file(const std::string& path, const std::string& content, const char* option) {
  write_output_file(path, content, option);
}

// Samples every dt from 0 to the end (the end sample included).
std::vector<std::pair<double, RefSample>> samples(const Trajectory& traj, double dt) {
  std::vector<std::pair<double, RefSample>> out;
  const double end = traj.duration();
  const long n = std::max(1L, static_cast<long>(std::ceil(end / dt - 1e-9)));
  out.reserve(static_cast<std::size_t>(n) + 1);
  for (long i = 0; i <= n; ++i) {
    const double t = std::min(end, static_cast<double>(i) * dt);
    out.emplace_back(t, traj.sample(t));
  }
  return out;
}

std::string csv_text(const std::vector<std::pair<double, RefSample>>& s) {
  std::string out = "t_s,x_m,y_m,vx_mps,vy_mps,ax_mps2,ay_mps2,psi_rad,speed_mps,omega_radps\n";
  // Values below half the last printed digit are printed as 0, never as "-0.000000".
  auto c = [](double v) { return std::fabs(v) < 5e-7 ? 0.0 : v; };
  for (const auto& [t, r] : s) {
    out += fmt::format("{:.4f},{:.6f},{:.6f},{:.6f},{:.6f},{:.6f},{:.6f},{:.6f},{:.6f},{:.6f}\n", t,
                       c(r.p.x()), c(r.p.y()), c(r.v.x()), c(r.v.y()), c(r.a.x()), c(r.a.y()),
                       c(r.psi), c(r.speed), c(r.omega));
  }
  return out;
}

std::string svg_text(const Trajectory& traj, const TrajectorySpec& spec,
                     const std::vector<std::pair<double, RefSample>>& s) {
  std::vector<Eigen::Vector2d> path, ticks;
  double next_tick = 1.0;
  for (const auto& [t, r] : s) {
    path.push_back(r.p);
    if (t >= next_tick - 1e-9) {
      ticks.push_back(r.p);
      next_tick += 1.0;
    }
  }
  svg::Plot plot(fmt::format("{} trajectory: {:.3g} m in {:.3g} s", kind_name(spec.kind),
                             traj.length(), traj.duration()));
  plot.labels("x [m]", "y [m]").equal_axes();
  plot.line("reference p_r", path, {"#1f77b4", 2.0});
  // One dot per second shows where the reference is slow (the ramps) and where it cruises.
  for (std::size_t i = 0; i < ticks.size(); ++i) {
    plot.marker(i == 0 ? "every 1 s" : "", ticks[i],
                {"#1f77b4", svg::Shape::kCircle, std::nullopt, 2.5});
  }
  const RefSample first = traj.sample(0), last = traj.sample(traj.duration());
  plot.marker("end", last.p, {"#d62728", svg::Shape::kSquare, std::nullopt, 5.0});
  plot.marker("start", first.p, {"#2ca02c", svg::Shape::kCircle, first.psi, 6.0});
  return plot.render();
}

void run(TrajArgs& a, Context& ctx) {
  const Pose2* anchor = a.anchor ? &*a.anchor : nullptr;
  const auto traj = make_trajectory(a.spec, anchor, command_line_source());
  const TrajectoryStats st = analyse(*traj, 1e-3);
  fmt::print("{}\n", traj->describe());
  fmt::print("duration       {:.3f} s\n", st.duration_s);
  fmt::print("length         {:.4f} m\n", st.length_m);
  fmt::print("peak speed     {:.4f} m/s at t = {:.3f} s\n", st.peak_speed_mps, st.peak_speed_t_s);
  fmt::print("peak accel     {:.4f} m/s^2 at t = {:.3f} s\n", st.peak_accel_mps2,
             st.peak_accel_t_s);
  fmt::print("peak yaw rate  {:.4f} rad/s at t = {:.3f} s\n", st.peak_yaw_rate_radps,
             st.peak_yaw_rate_t_s);
  if (st.peak_curvature_1pm > 0) {
    fmt::print("peak curvature {:.4f} 1/m (radius {:.4f} m) at t = {:.3f} s\n",
               st.peak_curvature_1pm, 1.0 / st.peak_curvature_1pm, st.peak_curvature_t_s);
  } else {
    fmt::print("peak curvature 0 1/m (straight)\n");
  }
  const RefSample end = traj->sample(traj->duration());
  fmt::print("start          ({:.4f}, {:.4f}) m heading {:.4f} rad\n", traj->sample(0).p.x(),
             traj->sample(0).p.y(), traj->sample(0).psi);
  fmt::print("end            ({:.4f}, {:.4f}) m\n", end.p.x(), end.p.y());

  std::vector<std::pair<double, RefSample>> s;
  if (!a.csv.empty() || !a.svg.empty()) {
    // Bounded output: the CSV of 10 M samples is about 1 GB.
    constexpr double kMaxSamples = 1e7;
    if (traj->duration() / a.dt_s > kMaxSamples) {
      throw Exit(kExitUsage,
                 fmt::format("--dt {} s: {:.4g} samples over the {:.4g} s trajectory, more than "
                             "the limit of {:.0f}; give a larger --dt",
                             a.dt_s, traj->duration() / a.dt_s, traj->duration(), kMaxSamples));
    }
    s = samples(*traj, a.dt_s);
  }
  if (!a.csv.empty()) {
    write_file(a.csv, csv_text(s), "--csv");
    fmt::print("csv            {} ({} samples every {} s)\n", a.csv, s.size(), a.dt_s);
  }
  if (!a.svg.empty()) {
    write_file(a.svg, svg_text(*traj, a.spec, s), "--svg");
    fmt::print("svg            {}\n", a.svg);
  }
  if (!a.robot.robot_file.empty()) {
    const std::string robot_file = find_config(a.robot.robot_file);
    const RobotConfig robot = RobotConfig::load(robot_file);  // invalid file: ConfigError, exit 2
    try {
      check_limits(*traj, robot, robot_file);
      fmt::print("limits         pass ({})\n", robot_file);
    } catch (const ConfigError& e) {
      fmt::print("limits         FAIL ({})\n", robot_file);
      throw Exit(kExitFailure, e.what());
    }
  }
  ctx.exit_code = kExitOk;
}

// The field of a command-line option `--name` of `ground traj` alone (not in the trajectory spec).
jsonconf::FieldInfo cli_field(const char* name, const char* unit, jsonconf::Range range) {
  jsonconf::FieldInfo info;
  info.name = name;
  info.cli = name;
  info.unit = unit;
  info.range = range;
  return info;
}

// An option's text read and checked as the jsonconf field `info` of type T, then handed to
// `set`: the parsing, range check and error text of the trajectory options ("command line: --dt
// = 0 is out of range [0.0001, 10] s").
template <class T, class Set>
std::function<void(const std::string&)> field_reader(jsonconf::FieldInfo info, Set set) {
  jsonconf::Codec<T>::configure(info);
  return [info, set](const std::string& text) {
    const jsonconf::Where w = jsonconf::Where(command_line_source()).child(info);
    set(jsonconf::Codec<T>::read(jsonconf::detail::from_text(text, info, w), info, w));
  };
}

void setup(CLI::App& app, Context& ctx) {
  auto args = std::make_shared<TrajArgs>();
  CLI::App* sub = app.add_subcommand(
      "traj",
      "Generate a reference trajectory: print its duration, length and peaks; write CSV/SVG");
  // The trajectory options are this subcommand's own: they stay in its "Options" (and the kind
  // in its usage line).
  add_trajectory_options(*sub, args->spec, "kind")->required();
  CLI::App& out = section(*sub, "Output");
  out.add_option("--csv", args->csv, "write the samples (t_s,x_m,y_m,vx_mps,...) to this CSV file")
      ->type_name("FILE");
  out.add_option("--svg", args->svg, "write an SVG preview of the path to this file")
      ->type_name("FILE");
  out.add_option_function<std::string>(
         "--dt",
         field_reader<double>(cli_field("dt", "s", {1e-4, 10}),
                              [args](double dt) { args->dt_s = dt; }),
         "[s] sample period of the CSV and SVG output (default 0.01); [0.0001, 10]")
      ->type_name("FLOAT");
  add_robot_options(*sub, args->robot,
                    {.optional_robot_use = "check the reference against its limits (exit 1 when "
                                           "exceeded)"});
  sub->add_option_function<std::string>(
         "--anchor",
         field_reader<Eigen::Vector3d>(cli_field("anchor", "m, m, rad", {-1.0e4, 1.0e4}),
                                       [args](const Eigen::Vector3d& v) {
                                         args->anchor = Pose2{v.x(), v.y(), v.z()};
                                       }),
         "start pose X,Y,THETA of the controlled point [m, m, rad] the trajectory is anchored at")
      ->type_name("X,Y,THETA");
  sub->callback([args, &ctx] { run(*args, ctx); });
}

GROUND_COMMAND("traj", setup);

}  // namespace
}  // namespace ground::cli

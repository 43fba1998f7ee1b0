// ground traj KIND [params] [--csv FILE|-] [--svg FILE|-] [--json]: generate a reference
// trajectory, print its duration, length and peaks, optionally check it against the robot's limits,
// write its samples as CSV and an SVG preview.
#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <cerrno>
#include <cmath>
#include <cstdio>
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
  OutputArgs out;
  std::string csv, svg;  // "-": stdout
  double dt_s = 0.01;
  std::optional<Pose2> anchor;
};

// "-" is stdout; a file is written whole or not at all (write_output_file).
void write_file(const std::string& path, const std::string& content, const char* option) {
  if (path == "-") {
    fmt::print("{}", content);
    std::fflush(stdout);
    if (std::ferror(stdout)) throw Exit(kExitFailure, "cannot write to stdout");
    return;
  }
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
  std::vector<Eigen::Vector2d> path, ticks, speed, omega;
  double next_tick = 1.0;
  double x0 = 1e300, x1 = -1e300, y0 = 1e300, y1 = -1e300;
  for (const auto& [t, r] : s) {
    path.push_back(r.p);
    speed.emplace_back(t, r.speed);
    omega.emplace_back(t, r.omega);
    x0 = std::min(x0, r.p.x());
    x1 = std::max(x1, r.p.x());
    y0 = std::min(y0, r.p.y());
    y1 = std::max(y1, r.p.y());
    if (t >= next_tick - 1e-9) {
      ticks.push_back(r.p);
      next_tick += 1.0;
    }
  }
  // The figure-eight's orientation, as drawn: which axis its long side lies along.
  std::string orientation;
  if (spec.kind == TrajectoryKind::kFigure8 && !s.empty()) {
    // The long axis: towards the point farthest from the centre of the bounding box.
    const Eigen::Vector2d centre(0.5 * (x0 + x1), 0.5 * (y0 + y1));
    Eigen::Vector2d far = centre;
    for (const auto& pt : path)
      if ((pt - centre).norm() > (far - centre).norm()) far = pt;
    double deg = std::atan2(far.y() - centre.y(), far.x() - centre.x()) * 180.0 / M_PI;
    deg = std::fmod(deg + 360.0, 180.0);
    orientation = deg < 5 || deg > 175 ? " · long axis along x (horizontal)"
                  : std::fabs(deg - 90) < 5
                      ? " · long axis along y (vertical)"
                      : fmt::format(" · long axis at {:.0f}\u00b0 from the x axis", deg);
  }
  svg::Plot plot(fmt::format("{} trajectory: {:.3g} m in {:.3g} s{}", kind_name(spec.kind),
                             traj.length(), traj.duration(), orientation));
  plot.id("path").labels("x [m]", "y [m]").equal_axes().size(800, 560).legend_below();
  plot.line("reference p_r", path, {"#1f77b4", 2.0});
  // One dot per second shows where the reference is slow (the ramps) and where it cruises.
  for (std::size_t i = 0; i < ticks.size(); ++i) {
    plot.marker(i == 0 ? "every 1 s" : "", ticks[i],
                {"#1f77b4", svg::Shape::kCircle, std::nullopt, 2.5});
  }
  const RefSample first = traj.sample(0), last = traj.sample(traj.duration());
  // The start a hollow ring, the end a small square inside it on a closed path.
  plot.marker("start", first.p, {"#2ca02c", svg::Shape::kRing, first.psi, 9.0});
  plot.marker("end", last.p, {"#d62728", svg::Shape::kSquare, std::nullopt, 3.5});

  // Speed over time: |pdot_r| and the heading rate of the reference.
  svg::Plot sp("speed of the reference over time");
  sp.id("speed").labels("time [s]", "speed [m/s], yaw rate [rad/s]").size(800, 300).legend_below();
  if (!s.empty()) sp.line("", {{s.front().first, 0.0}}, {"#ffffff", 0.0, "", 0.0});
  sp.line("speed |pdot_r| [m/s]", speed, {"#1f77b4", 1.8});
  sp.tag("speed-line");
  sp.line("yaw rate omega [rad/s]", omega, {"#ff7f0e", 1.4, "6 3"});
  sp.tag("omega-line");

  // Two panels on one page, the path above the speeds.
  const std::string a = plot.render(), b = sp.render();
  auto size_of = [](const std::string& doc, const char* name) {
    const std::string key = std::string(" ") + name + "=\"";
    const std::size_t at = doc.find(key);
    return at == std::string::npos ? 0.0 : std::strtod(doc.c_str() + at + key.size(), nullptr);
  };
  auto nested = [](std::string doc, double y) {
    const std::string open = "<svg xmlns=\"http://www.w3.org/2000/svg\" ";
    if (doc.rfind(open, 0) == 0)
      doc.replace(0, open.size(), fmt::format("<svg x=\"0\" y=\"{:.1f}\" ", y));
    return doc;
  };
  const double w = std::max(size_of(a, "width"), size_of(b, "width"));
  const double ha = size_of(a, "height"), h = ha + size_of(b, "height");
  return fmt::format(
             "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{0:.0f}\" height=\"{1:.0f}\" "
             "viewBox=\"0 0 {0:.0f} {1:.0f}\" font-family=\"Helvetica, Arial, sans-serif\" "
             "font-size=\"12\">\n<rect width=\"{0:.0f}\" height=\"{1:.0f}\" fill=\"#fff\"/>\n",
             w, h) +
         nested(a, 0) + nested(b, ha) + "</svg>\n";
}

// The result as text (on stdout, or on stderr when a file is written to stdout) or as JSON.
void print_result(std::FILE* to, const Trajectory& traj, const TrajectoryStats& st) {
  fmt::print(to, "{}\n", traj.describe());
  fmt::print(to, "duration       {:.3f} s\n", st.duration_s);
  fmt::print(to, "length         {:.4f} m\n", st.length_m);
  fmt::print(to, "peak speed     {:.4f} m/s at t = {:.3f} s\n", st.peak_speed_mps,
             st.peak_speed_t_s);
  fmt::print(to, "peak accel     {:.4f} m/s^2 at t = {:.3f} s\n", st.peak_accel_mps2,
             st.peak_accel_t_s);
  fmt::print(to, "peak yaw rate  {:.4f} rad/s at t = {:.3f} s\n", st.peak_yaw_rate_radps,
             st.peak_yaw_rate_t_s);
  if (st.peak_curvature_1pm > 0) {
    fmt::print(to, "peak curvature {:.4f} 1/m (radius {:.4f} m) at t = {:.3f} s\n",
               st.peak_curvature_1pm, 1.0 / st.peak_curvature_1pm, st.peak_curvature_t_s);
  } else {
    fmt::print(to, "peak curvature 0 1/m (straight)\n");
  }
  const RefSample start = traj.sample(0), end = traj.sample(traj.duration());
  fmt::print(to, "start          ({:.4f}, {:.4f}) m heading {:.4f} rad\n", start.p.x(), start.p.y(),
             start.psi);
  fmt::print(to, "end            ({:.4f}, {:.4f}) m\n", end.p.x(), end.p.y());
}

nlohmann::json result_json(const Trajectory& traj, const TrajectoryStats& st) {
  const RefSample start = traj.sample(0), end = traj.sample(traj.duration());
  return {{"description", traj.describe()},
          {"duration_s", st.duration_s},
          {"length_m", st.length_m},
          {"peak_speed_mps", st.peak_speed_mps},
          {"peak_speed_t_s", st.peak_speed_t_s},
          {"peak_accel_mps2", st.peak_accel_mps2},
          {"peak_accel_t_s", st.peak_accel_t_s},
          {"peak_yaw_rate_radps", st.peak_yaw_rate_radps},
          {"peak_yaw_rate_t_s", st.peak_yaw_rate_t_s},
          {"peak_curvature_1pm", st.peak_curvature_1pm},
          {"peak_curvature_t_s", st.peak_curvature_t_s},
          {"start", {{"x_m", start.p.x()}, {"y_m", start.p.y()}, {"psi_rad", start.psi}}},
          {"end", {{"x_m", end.p.x()}, {"y_m", end.p.y()}}}};
}

void run(TrajArgs& a, Context& ctx) {
  // "-" is stdout: the CSV or the SVG goes there, the text result to stderr. One of them only,
  // and not beside --json (which is stdout's too).
  const bool csv_out = a.csv == "-", svg_out = a.svg == "-";
  if (csv_out && svg_out) throw Exit(kExitUsage, "--csv - and --svg -: only one can be stdout");
  if (a.out.json && (csv_out || svg_out)) {
    throw Exit(kExitUsage,
               fmt::format("--json and --{} -: both would be on stdout", csv_out ? "csv" : "svg"));
  }
  std::FILE* text = csv_out || svg_out ? stderr : stdout;
  const Pose2* anchor = a.anchor ? &*a.anchor : nullptr;
  const auto traj = make_trajectory(a.spec, anchor, command_line_source());
  const TrajectoryStats st = analyse(*traj, 1e-3);
  nlohmann::json result;
  if (a.out.json) {
    result = result_json(*traj, st);
  } else {
    print_result(text, *traj, st);
  }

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
    if (a.out.json) {
      result["csv"] = {{"path", a.csv}, {"samples", s.size()}, {"dt_s", a.dt_s}};
    } else {
      fmt::print(text, "csv            {} ({} samples every {} s)\n", csv_out ? "stdout" : a.csv,
                 s.size(), a.dt_s);
    }
  }
  if (!a.svg.empty()) {
    write_file(a.svg, svg_text(*traj, a.spec, s), "--svg");
    if (a.out.json) {
      result["svg"] = a.svg;
    } else {
      fmt::print(text, "svg            {}\n", svg_out ? "stdout" : a.svg);
    }
  }
  ctx.exit_code = kExitOk;
  std::string limits_error;
  if (!a.robot.robot_file.empty()) {
    const std::string robot_file = find_config(a.robot.robot_file, "robot.json");
    const RobotConfig robot = RobotConfig::load(robot_file);  // invalid file: ConfigError, exit 2
    try {
      check_limits(*traj, robot, robot_file);
    } catch (const ConfigError& e) {
      limits_error = e.what();
    }
    if (a.out.json) {
      result["limits"] = {
          {"robot", robot_file},
          {"pass", limits_error.empty()},
          {"error", limits_error.empty() ? nlohmann::json() : nlohmann::json(limits_error)}};
    } else {
      fmt::print(text, "limits         {} ({})\n", limits_error.empty() ? "pass" : "FAIL",
                 robot_file);
    }
  }
  if (a.out.json) fmt::print("{}\n", result.dump(2));
  if (!limits_error.empty()) throw Exit(kExitFailure, limits_error);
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
  CLI::App& out = add_output_options(*sub, args->out, {});
  out.add_option("--csv", args->csv,
                 "Write the samples (t_s,x_m,y_m,vx_mps,...) to this CSV file ('-' for stdout)")
      ->type_name("FILE");
  out.add_option("--svg", args->svg,
                 "Write an SVG preview of the path to this file ('-' for stdout)")
      ->type_name("FILE");
  out.add_option_function<std::string>(
         "--dt",
         field_reader<double>(cli_field("dt", "s", {1e-4, 10}),
                              [args](double dt) { args->dt_s = dt; }),
         help_text("Sample period of the CSV and SVG output", "s", "0.01", "[0.0001, 10]"))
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
         help_text("Start pose X,Y,THETA of the controlled point the trajectory is anchored at",
                   "m, m, rad"))
      ->type_name("X,Y,THETA");
  sub->callback([args, &ctx] { run(*args, ctx); });
}

GROUND_COMMAND("traj", setup);

}  // namespace
}  // namespace ground::cli

#include "ground/emu/scenario.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

namespace ground::emu {

const jsonconf::Table<ScenarioFile>& ScenarioFile::table() {
  static const jsonconf::Table<ScenarioFile> t = [] {
    jsonconf::Table<ScenarioFile> t;
    t.field("description", &ScenarioFile::description)
        .def(std::string())
        .doc("what the scenario exercises");
    t.field("seed", &ScenarioFile::seed)
        .def(1)
        .doc("seed of every random draw (noise, link impairments)");
    t.object("plant", &ScenarioFile::plant, PlantDeviations::table())
        .optional()
        .doc("how the true plant differs from the robot model");
    t.field("encoder_cpr", &ScenarioFile::encoder_cpr)
        .unit("counts/rev")
        .range(16, 10000000)
        .doc("true encoder counts per wheel revolution (default: the robot's)");
    t.field("actuation_delay_ms", &ScenarioFile::actuation_delay_ms)
        .unit("ms")
        .range(0, 1000)
        .doc("latency from the firmware's motor command to the plant (default: none)");
    t.field("control_period_ms", &ScenarioFile::control_period_ms)
        .unit("ms")
        .range(5, 50)
        .doc("the robot's control period, sent in SET_PARAMS (default: the robot's)");
    t.object("ins", &ScenarioFile::ins, InsParams::table())
        .optional()
        .doc("INS noise, bias and drift");
    t.object("uplink", &ScenarioFile::uplink, LinkImpairments::table())
        .optional()
        .doc("ground -> robot link impairments");
    t.object("downlink", &ScenarioFile::downlink, LinkImpairments::table())
        .optional()
        .doc("robot -> ground link impairments");
    t.field("start_pose", &ScenarioFile::start_pose)
        .unit("m, m, rad")
        .range(-1000, 1000)
        .def(std::vector<double>{0.0, 0.0, 0.0})
        .doc("true initial pose of the axle midpoint");
    t.field("controller_state", &ScenarioFile::controller_state)
        .choices({"estimate", "truth"})
        .fallback(std::string("estimate"))
        .doc(
            "what the control law reads: the firmware's estimate, or the plant's truth written "
            "over it (a diagnostic)");
    return t;
  }();
  return t;
}

namespace {

// A file without distributions.
Scenario make_concrete(const nlohmann::json& j, const std::string& source,
                       const RobotConfig& robot) {
  Scenario s;
  s.name = source;
  s.file = ScenarioFile::table().read(j, jsonconf::Source{source});
  s.plant = s.file.plant.apply(robot);
  s.plant.validate(source + ": plant");
  s.encoder_cpr = s.file.encoder_cpr.value_or(robot.encoder_cpr);
  s.actuation_delay_ms = s.file.actuation_delay_ms.value_or(0.0);
  s.control_period_ms = s.file.control_period_ms;
  s.ins = s.file.ins;
  s.uplink = s.file.uplink;
  s.downlink = s.file.downlink;
  s.start = Pose2{s.file.start_pose.x(), s.file.start_pose.y(), s.file.start_pose.z()};
  s.seed = s.file.seed;
  s.controller_state = s.file.controller_state.value_or("estimate") == "truth"
                           ? ControllerState::kTruth
                           : ControllerState::kEstimate;
  return s;
}

bool looks_like_distribution(const nlohmann::json& v) {
  return v.is_object() && (v.contains("uniform") || v.contains("normal"));
}

}  // namespace

Scenario make_scenario(const nlohmann::json& j, const std::string& name, const RobotConfig& robot) {
  const Population pop = Population::from_json(j, name, robot);
  return pop.has_distributions() ? pop.draw(0) : pop.concrete();
}

Scenario load_scenario(const std::string& path, const std::string& name, const RobotConfig& robot) {
  return make_scenario(jsonconf::load_file(path), name.empty() ? path : name, robot);
}

RobotConfig robot_for(const Scenario& scenario, RobotConfig robot) {
  if (scenario.control_period_ms) {
    robot.control_period_ms = *scenario.control_period_ms;
    robot.telemetry_period_ms = std::max(robot.telemetry_period_ms, robot.control_period_ms);
  }
  return robot;
}

std::vector<std::string> told_mismatches(const Scenario& scenario, const RobotConfig& robot) {
  std::vector<std::string> out;
  if (scenario.encoder_cpr != robot.encoder_cpr) {
    out.push_back(fmt::format(
        "scenario {}: the emulated encoders have encoder_cpr {} counts/rev but the robot is "
        "told {} (robot config): its odometry will read {:.6g} times the true wheel travel",
        scenario.name, scenario.encoder_cpr, robot.encoder_cpr,
        static_cast<double>(scenario.encoder_cpr) / static_cast<double>(robot.encoder_cpr)));
  }
  return out;
}

Scenario ideal_scenario(const RobotConfig& robot, std::uint64_t seed) {
  nlohmann::json j = {{"description", "ideal: plant = model, exact sensors, ideal link"},
                      {"seed", seed}};
  return make_scenario(j, "ideal", robot);
}

nlohmann::json Scenario::to_json() const {
  nlohmann::json j = ScenarioFile::table().to_json(file);
  j["seed"] = seed;  // the seed the run uses (--seed overrides the file's)
  j["name"] = name;
  return j;
}

// ---- Populations ----

std::uint64_t splitmix64(std::uint64_t x) {
  std::uint64_t z = x + 0x9E3779B97F4A7C15ull;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

std::uint64_t mix_seed(std::uint64_t a, std::uint64_t b) {
  return splitmix64(a ^ splitmix64(b));
}

namespace {

std::uint64_t fnv1a(const std::string& s) {
  std::uint64_t h = 0xCBF29CE484222325ull;
  for (const char c : s) {
    h ^= static_cast<unsigned char>(c);
    h *= 0x100000001B3ull;
  }
  return h;
}

double normal_cdf(double z) {
  return 0.5 * std::erfc(-z / std::sqrt(2.0));
}

// A finite number at j[key] of a distribution object.
double dist_number(const nlohmann::json& obj, const char* key, const jsonconf::Where& w) {
  const auto it = obj.find(key);
  if (it == obj.end()) w.fail(fmt::format("normal distribution needs \"{}\"", key));
  if (!it->is_number() || !std::isfinite(it->get<double>())) {
    w.fail(
        fmt::format("normal \"{}\" = {} is not a finite number", key, jsonconf::detail::show(*it)));
  }
  return it->get<double>();
}

const char* const kDistributionHelp =
    "expected a number or a distribution {\"uniform\": [lo, hi]} or "
    "{\"normal\": {\"mean\": m, \"std\": s, \"min\": lo, \"max\": hi}}";

FieldDistribution parse_distribution(const nlohmann::json& v, const jsonconf::FieldInfo& info,
                                     const std::string& section, const jsonconf::Where& w) {
  FieldDistribution d;
  d.section = section;
  d.field = info.name;
  if (info.kind != jsonconf::Kind::kNumber) {
    w.fail("a distribution, but this field takes " + info.describe_value() +
           " (only number fields can be drawn)");
  }
  if (!v.is_object() || v.size() != 1 || !looks_like_distribution(v)) {
    w.fail(std::string(kDistributionHelp) + ", got " + jsonconf::detail::show(v));
  }
  if (const auto u = v.find("uniform"); u != v.end()) {
    d.kind = FieldDistribution::Kind::kUniform;
    if (!u->is_array() || u->size() != 2 || !(*u)[0].is_number() || !(*u)[1].is_number() ||
        !std::isfinite((*u)[0].get<double>()) || !std::isfinite((*u)[1].get<double>())) {
      w.fail("uniform needs [lo, hi], two finite numbers, got " + jsonconf::detail::show(*u));
    }
    d.lo = (*u)[0].get<double>();
    d.hi = (*u)[1].get<double>();
    if (d.lo > d.hi) w.fail(fmt::format("uniform [{}, {}] has lo > hi", d.lo, d.hi));
  } else {
    const nlohmann::json& n = v["normal"];
    d.kind = FieldDistribution::Kind::kNormal;
    if (!n.is_object())
      w.fail("normal needs {\"mean\", \"std\", \"min\", \"max\"}, got " +
             jsonconf::detail::show(n));
    for (auto it = n.begin(); it != n.end(); ++it) {
      if (it.key() != "mean" && it.key() != "std" && it.key() != "min" && it.key() != "max") {
        w.fail("normal: unknown key \"" + it.key() + "\" (expected mean, std, min, max)");
      }
    }
    d.mean = dist_number(n, "mean", w);
    d.stddev = dist_number(n, "std", w);
    d.lo = dist_number(n, "min", w);
    d.hi = dist_number(n, "max", w);
    if (!(d.stddev > 0)) w.fail(fmt::format("normal std = {} must be > 0", d.stddev));
    if (!(d.lo < d.hi)) w.fail(fmt::format("normal min = {} must be below max = {}", d.lo, d.hi));
    const double za = (d.lo - d.mean) / d.stddev, zb = (d.hi - d.mean) / d.stddev;
    const double mass =
        za + zb > 0 ? normal_cdf(-za) - normal_cdf(-zb) : normal_cdf(zb) - normal_cdf(za);
    if (!(mass > 1e-9)) {
      w.fail(
          fmt::format("normal window [{}, {}] holds only {:.3g} of N({}, {}^2): move the mean or "
                      "widen std",
                      d.lo, d.hi, mass, d.mean, d.stddev));
    }
  }
  if (info.range) {
    for (const double b : {d.lo, d.hi}) {
      if (!info.range->contains(b)) {
        std::string m = fmt::format("distribution bound {} is outside the field's range {}", b,
                                    info.range->text());
        if (!info.unit.empty() && info.unit != "1") m += " " + info.unit;
        if (!info.doc.empty()) m += " (" + info.doc + ")";
        w.fail(m);
      }
    }
  }
  return d;
}

template <class T>
void collect(const nlohmann::json& section, const jsonconf::Table<T>& table,
             const std::string& name, const jsonconf::Where& w,
             std::vector<FieldDistribution>& out) {
  if (!section.is_object()) return;  // the table read reports it
  for (auto it = section.begin(); it != section.end(); ++it) {
    if (!it->is_object()) continue;
    const auto* f = table.find(it.key());
    if (!f) continue;  // unknown field: the table read names it
    out.push_back(parse_distribution(*it, f->info(), name, w.child(std::string_view(it.key()))));
  }
}

}  // namespace

double FieldDistribution::quantile(double u) const {
  if (kind == Kind::kUniform) return lo + (hi - lo) * u;
  // The truncated normal's inverse CDF by bisection on the CDF (monotonic, exact to rounding).
  // Mirror windows above the mean so the CDF values stay small, where erfc is accurate.
  const bool mirror = (lo - mean) + (hi - mean) > 0;
  const double za = mirror ? (mean - hi) / stddev : (lo - mean) / stddev;
  const double zb = mirror ? (mean - lo) / stddev : (hi - mean) / stddev;
  const double q = mirror ? 1.0 - u : u;
  const double pa = normal_cdf(za), pb = normal_cdf(zb);
  const double target = pa + q * (pb - pa);
  double a = za, b = zb;
  for (int i = 0; i < 200 && b - a > 1e-15 * (1.0 + std::fabs(a) + std::fabs(b)); ++i) {
    const double m = 0.5 * (a + b);
    (normal_cdf(m) < target ? a : b) = m;
  }
  const double z = 0.5 * (a + b);
  return std::clamp(mean + stddev * (mirror ? -z : z), lo, hi);
}

Population Population::from_json(const nlohmann::json& j, const std::string& name,
                                 const RobotConfig& robot) {
  Population p;
  p.file_ = j;
  p.name_ = name;
  p.robot_ = robot;
  const jsonconf::Source source{name};
  const jsonconf::Where top(source);
  if (j.is_object()) {
    if (const auto it = j.find("seed"); it != j.end() && it->is_number_unsigned()) {
      p.seed_ = it->get<std::uint64_t>();
    }
    for (auto it = j.begin(); it != j.end(); ++it) {
      const std::string& key = it.key();
      if (key == "plant") {
        collect(*it, PlantDeviations::table(), key, top.child(std::string_view(key)), p.dists_);
      } else if (key == "ins") {
        collect(*it, InsParams::table(), key, top.child(std::string_view(key)), p.dists_);
      } else if (key == "uplink" || key == "downlink") {
        collect(*it, LinkImpairments::table(), key, top.child(std::string_view(key)), p.dists_);
      } else if (key == "actuation_delay_ms" && it->is_object()) {
        p.dists_.push_back(parse_distribution(*it, ScenarioFile::table().find(key)->info(), "",
                                              top.child(std::string_view(key))));
      } else if (looks_like_distribution(*it)) {
        top.child(std::string_view(key))
            .fail(
                "distributions are allowed in plant, ins, uplink, downlink and "
                "actuation_delay_ms, not here");
      }
    }
  }
  // Everything else about the file (types, ranges, unknown fields, cross-field rules) is
  // checked on draw 0: a population whose first member is invalid is refused as a whole.
  if (p.has_distributions()) {
    p.draw(0);
  } else {
    p.concrete_ = make_concrete(j, name, robot);
  }
  return p;
}

Population Population::load(const std::string& path, const std::string& name,
                            const RobotConfig& robot) {
  return from_json(jsonconf::load_file(path), name.empty() ? path : name, robot);
}

nlohmann::json Population::draw_json(std::uint64_t k) const {
  nlohmann::json j = file_;
  const std::uint64_t seed_k = draw_seed(k);
  for (const FieldDistribution& d : dists_) {
    const std::uint64_t stream = mix_seed(seed_k, fnv1a(d.path()));
    const double u = static_cast<double>(splitmix64(stream) >> 11) * 0x1.0p-53;
    (d.section.empty() ? j[d.field] : j[d.section][d.field]) = d.quantile(u);
  }
  j["seed"] = seed_k;
  const std::string what = fmt::format("draw {} of population {} (seed {})", k, name_, seed_);
  const auto d = j.find("description");
  const std::string desc = d != j.end() && d->is_string() ? d->get<std::string>() : std::string();
  j["description"] = desc.empty() ? what : desc + " (" + what + ")";
  return j;
}

Scenario Population::draw(std::uint64_t k) const {
  Scenario s = make_concrete(draw_json(k), fmt::format("{} (draw {})", name_, k), robot_);
  s.name = name_;
  return s;
}

}  // namespace ground::emu

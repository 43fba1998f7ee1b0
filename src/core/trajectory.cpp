// Reference trajectories: arc-length paths (lines, arcs, a lemniscate) travelled with a
// smoothstep speed profile, placed in the world by a rigid transform.
#include "ground/trajectory_checks.hpp"
#include "ground/trajectory_spec.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <sstream>

namespace ground {

namespace {

constexpr double kPi = std::numbers::pi;

constexpr double kDefaultRadius = 0.5;   // [m]
constexpr double kDefaultSpeed = 0.2;    // [m/s]
constexpr double kDefaultAccel = 0.25;   // [m/s^2]
constexpr double kDefaultSide = 1.0;     // [m]
constexpr double kDefaultSize = 2.0;     // [m]
constexpr double kDefaultLength = 1.0;   // [m]
constexpr double kMaxTurnDeg = 170.0;    // sharpest waypoint turn

double wrap_angle(double a) {
  a = std::remainder(a, 2.0 * kPi);
  if (a <= -kPi) a += 2.0 * kPi;
  return a;
}

Eigen::Vector2d left_normal(const Eigen::Vector2d& t) { return {-t.y(), t.x()}; }

double cross(const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  return a.x() * b.y() - a.y() * b.x();
}

Eigen::Matrix2d rotation(double theta) {
  Eigen::Matrix2d r;
  r << std::cos(theta), -std::sin(theta), std::sin(theta), std::cos(theta);
  return r;
}

// ---- speed profile ------------------------------------------------------------------------

// s(t) over a path of length S: smoothstep ramp up over T_r = 1.5 V / a, cruise at V, ramp down.
class SpeedProfile {
 public:
  SpeedProfile() = default;
  SpeedProfile(double length, double speed, double accel) : length_(length), v_(speed) {
    if (length <= 0) {
      v_ = 0;
      return;
    }
    ramp_ = 1.5 * v_ / accel;
    if (length < v_ * ramp_) {
      // Too short to reach V: the two ramps meet; S = V T_r = 1.5 V^2 / a.
      v_ = std::sqrt(length * accel / 1.5);
      ramp_ = 1.5 * v_ / accel;
      cruise_ = 0;
    } else {
      cruise_ = (length - v_ * ramp_) / v_;
    }
  }

  double duration() const { return 2.0 * ramp_ + cruise_; }
  double peak_speed() const { return v_; }

  // s [m], sdot [m/s], sddot [m/s^2] at t.
  void eval(double t, double& s, double& sd, double& sdd) const {
    const double end = duration();
    if (t <= 0 || end <= 0) {
      s = sd = sdd = 0;
      return;
    }
    if (t >= end) {
      s = length_;
      sd = sdd = 0;
      return;
    }
    if (t < ramp_) {
      const double x = t / ramp_;
      s = v_ * ramp_ * (x * x * x - 0.5 * x * x * x * x);
      sd = v_ * x * x * (3.0 - 2.0 * x);
      sdd = v_ / ramp_ * 6.0 * x * (1.0 - x);
    } else if (t < ramp_ + cruise_) {
      s = 0.5 * v_ * ramp_ + v_ * (t - ramp_);
      sd = v_;
      sdd = 0;
    } else {
      const double y = (end - t) / ramp_;
      s = length_ - v_ * ramp_ * (y * y * y - 0.5 * y * y * y * y);
      sd = v_ * y * y * (3.0 - 2.0 * y);
      sdd = -v_ / ramp_ * 6.0 * y * (1.0 - y);
    }
  }

 private:
  double length_ = 0;  // [m]
  double v_ = 0;       // [m/s]
  double ramp_ = 0;    // [s]
  double cruise_ = 0;  // [s]
};

// ---- paths --------------------------------------------------------------------------------

struct PathPoint {
  Eigen::Vector2d p{0, 0};  // [m]
  Eigen::Vector2d t{1, 0};  // unit tangent
  double kappa = 0;         // [1/m] signed curvature (left turn > 0)
};

class Path {
 public:
  virtual ~Path() = default;
  virtual double length() const = 0;             // [m] one lap
  virtual PathPoint at(double s) const = 0;      // s in [0, length()]
};

struct Segment {
  enum class Type { line, arc } type = Type::line;
  Eigen::Vector2d p0{0, 0};      // line: start
  Eigen::Vector2d dir{1, 0};     // line: unit direction
  Eigen::Vector2d centre{0, 0};  // arc
  double radius = 0;             // arc [m]
  double phi0 = 0;               // arc: angle of the start point seen from the centre [rad]
  double sigma = 1;              // arc: +1 counter-clockwise, -1 clockwise
  double length = 0;             // [m]

  PathPoint at(double u) const {
    PathPoint q;
    if (type == Type::line) {
      q.p = p0 + u * dir;
      q.t = dir;
      q.kappa = 0;
    } else {
      const double phi = phi0 + sigma * u / radius;
      const Eigen::Vector2d radial(std::cos(phi), std::sin(phi));
      q.p = centre + radius * radial;
      q.t = sigma * left_normal(radial);
      q.kappa = sigma / radius;
    }
    return q;
  }

  static Segment line(const Eigen::Vector2d& from, const Eigen::Vector2d& to) {
    Segment s;
    s.type = Type::line;
    s.p0 = from;
    s.length = (to - from).norm();
    s.dir = s.length > 0 ? Eigen::Vector2d((to - from) / s.length) : Eigen::Vector2d(1, 0);
    return s;
  }
  static Segment arc(const Eigen::Vector2d& centre, double radius, double phi0, double sigma,
                     double sweep) {
    Segment s;
    s.type = Type::arc;
    s.centre = centre;
    s.radius = radius;
    s.phi0 = phi0;
    s.sigma = sigma;
    s.length = radius * sweep;
    return s;
  }
};

class SegmentPath final : public Path {
 public:
  explicit SegmentPath(std::vector<Segment> segments) : segments_(std::move(segments)) {
    double s = 0;
    for (const auto& seg : segments_) {
      starts_.push_back(s);
      s += seg.length;
    }
    length_ = s;
  }
  double length() const override { return length_; }
  PathPoint at(double s) const override {
    // The segment that starts at or before s: at a sharp corner, the outgoing one.
    auto it = std::upper_bound(starts_.begin(), starts_.end(), s);
    std::size_t k = it == starts_.begin() ? 0 : static_cast<std::size_t>(it - starts_.begin()) - 1;
    const double u = std::clamp(s - starts_[k], 0.0, segments_[k].length);
    return segments_[k].at(u);
  }

 private:
  std::vector<Segment> segments_;
  std::vector<double> starts_;
  double length_ = 0;
};

// Gerono lemniscate g(u) = a (sin u, sin u cos u), u in [0, 2 pi), mirrored (m = -1 for a
// counter-clockwise first lobe) and rotated so that it starts at the origin heading +x.
// Travelled by arc length: u(s) from a table of cumulative lengths refined by Newton's method
// on s(u) = S_k + integral_{u_k}^{u} |g'| (5-point Gauss-Legendre), to ~1e-15 m.
class LemniscatePath final : public Path {
 public:
  LemniscatePath(double a, double mirror) : a_(a), m_(mirror) {
    // Start tangent M g'(0) = a (1, m): rotate by -atan2(m, 1).
    rot_ = rotation(-std::atan2(m_, 1.0));
    nodes_.resize(kNodes + 1);
    cum_.resize(kNodes + 1);
    const double du = 2.0 * kPi / kNodes;
    cum_[0] = 0;
    for (int k = 0; k <= kNodes; ++k) nodes_[static_cast<std::size_t>(k)] = k * du;
    for (int k = 0; k < kNodes; ++k) {
      const auto i = static_cast<std::size_t>(k);
      cum_[i + 1] = cum_[i] + integral(nodes_[i], nodes_[i + 1]);
    }
    length_ = cum_.back();
  }

  double length() const override { return length_; }

  PathPoint at(double s) const override {
    s = std::clamp(s, 0.0, length_);
    auto it = std::upper_bound(cum_.begin(), cum_.end(), s);
    std::size_t k = it == cum_.begin() ? 0 : static_cast<std::size_t>(it - cum_.begin()) - 1;
    if (k >= static_cast<std::size_t>(kNodes)) k = static_cast<std::size_t>(kNodes) - 1;
    const double u0 = nodes_[k], u1 = nodes_[k + 1];
    double u = u0 + (u1 - u0) * (s - cum_[k]) / (cum_[k + 1] - cum_[k]);
    for (int iter = 0; iter < 8; ++iter) {
      const double f = cum_[k] + integral(u0, u) - s;
      const double step = f / speed(u);
      u -= step;
      if (std::fabs(step) < 1e-15) break;
    }
    const Eigen::Vector2d g(a_ * std::sin(u), m_ * a_ * std::sin(u) * std::cos(u));
    const Eigen::Vector2d g1(a_ * std::cos(u), m_ * a_ * std::cos(2.0 * u));
    const Eigen::Vector2d g2(-a_ * std::sin(u), -m_ * 2.0 * a_ * std::sin(2.0 * u));
    const double n1 = g1.norm();
    PathPoint q;
    q.p = rot_ * g;
    q.t = rot_ * (g1 / n1);
    q.kappa = cross(g1, g2) / (n1 * n1 * n1);  // rotation keeps the sign; the mirror is in g
    return q;
  }

 private:
  static constexpr int kNodes = 2048;

  double speed(double u) const {
    const double c1 = std::cos(u), c2 = std::cos(2.0 * u);
    return a_ * std::sqrt(c1 * c1 + c2 * c2);
  }
  double integral(double lo, double hi) const {
    static constexpr std::array<double, 5> x = {0.0, -0.5384693101056831, 0.5384693101056831,
                                                -0.9061798459386640, 0.9061798459386640};
    static constexpr std::array<double, 5> w = {0.5688888888888889, 0.4786286704993665,
                                                0.4786286704993665, 0.2369268850561891,
                                                0.2369268850561891};
    const double mid = 0.5 * (lo + hi), half = 0.5 * (hi - lo);
    double sum = 0;
    for (std::size_t i = 0; i < 5; ++i) sum += w[i] * speed(mid + half * x[i]);
    return sum * half;
  }

  double a_;
  double m_;
  Eigen::Matrix2d rot_;
  std::vector<double> nodes_, cum_;
  double length_ = 0;
};

// ---- trajectories -------------------------------------------------------------------------

class PathTrajectory final : public Trajectory {
 public:
  PathTrajectory(std::shared_ptr<const Path> path, double laps, bool periodic, double speed,
                 double accel, const Pose2& frame, std::string description)
      : path_(std::move(path)), periodic_(periodic), rot_(rotation(frame.theta)),
        offset_(frame.x, frame.y), theta_(frame.theta) {
    total_ = periodic_ ? laps * path_->length() : path_->length();
    profile_ = SpeedProfile(total_, speed, accel);
    description_ = description + fmt::format(", {:.4g} m in {:.4g} s, peak speed {:.4g} m/s",
                                             total_, profile_.duration(), profile_.peak_speed());
  }

  double duration() const override { return profile_.duration(); }
  double length() const override { return total_; }
  std::string describe() const override { return description_; }

  RefSample sample(double t) const override {
    double s = 0, sd = 0, sdd = 0;
    profile_.eval(t, s, sd, sdd);
    const double lap = path_->length();
    if (periodic_ && lap > 0) {
      s -= std::floor(s / lap) * lap;
      if (s >= lap) s -= lap;
    }
    const PathPoint q = path_->at(s);
    RefSample r;
    r.p = rot_ * q.p + offset_;
    r.v = rot_ * (q.t * sd);
    r.a = rot_ * (q.t * sdd + q.kappa * left_normal(q.t) * (sd * sd));
    r.psi = wrap_angle(std::atan2(q.t.y(), q.t.x()) + theta_);
    r.speed = sd;
    r.omega = q.kappa * sd;
    return r;
  }

 private:
  std::shared_ptr<const Path> path_;
  bool periodic_;
  Eigen::Matrix2d rot_;
  Eigen::Vector2d offset_;
  double theta_;
  double total_ = 0;
  SpeedProfile profile_;
  std::string description_;
};

// ---- polylines ----------------------------------------------------------------------------

// Lines between the vertices with each corner rounded by an arc of `radius` (0: sharp).
// Closed: the lap starts just after the (rounded) corner at vertex 0 and ends with it.
std::vector<Segment> polyline(const std::vector<Eigen::Vector2d>& pts, bool closed, double radius,
                              const jsonconf::Where& w) {
  const std::size_t n = pts.size();
  const std::size_t edges = closed ? n : n - 1;
  std::vector<Eigen::Vector2d> dir(edges);
  std::vector<double> len(edges);
  for (std::size_t i = 0; i < edges; ++i) {
    const Eigen::Vector2d d = pts[(i + 1) % n] - pts[i];
    len[i] = d.norm();
    if (!(len[i] > 1e-9)) {
      w.fail(fmt::format("waypoints {} and {} coincide at ({}, {})", i + 1, (i + 1) % n + 1,
                         pts[i].x(), pts[i].y()));
    }
    dir[i] = d / len[i];
  }
  // Turn angle and tangent length of each vertex's corner.
  std::vector<double> turn(n, 0.0), tangent(n, 0.0);
  for (std::size_t k = 0; k < n; ++k) {
    if (!closed && (k == 0 || k == n - 1)) continue;
    const Eigen::Vector2d& din = dir[(k + edges - 1) % edges];
    const Eigen::Vector2d& dout = dir[k % edges];
    turn[k] = std::atan2(cross(din, dout), din.dot(dout));
    if (std::fabs(turn[k]) > kMaxTurnDeg * kPi / 180.0) {
      w.fail(fmt::format("the path turns by {:.1f} deg at waypoint {}; at most {} deg (a reversal "
                         "would run the look-ahead point backwards)",
                         std::fabs(turn[k]) * 180.0 / kPi, k + 1, kMaxTurnDeg));
    }
    tangent[k] = radius * std::tan(0.5 * std::fabs(turn[k]));
  }
  for (std::size_t i = 0; i < edges; ++i) {
    const std::size_t j = (i + 1) % n;
    if (tangent[i] + tangent[j] > len[i] * (1.0 + 1e-12) + 1e-12) {
      w.fail(fmt::format("corner radius {} m does not fit between waypoints {} and {}: the "
                         "rounded corners need {:.4g} m of a {:.4g} m segment",
                         radius, i + 1, j + 1, tangent[i] + tangent[j], len[i]));
    }
  }
  std::vector<Segment> segs;
  for (std::size_t i = 0; i < edges; ++i) {
    const std::size_t j = (i + 1) % n;
    const Eigen::Vector2d from = pts[i] + tangent[i] * dir[i];
    const Eigen::Vector2d to = pts[j] - tangent[j] * dir[i];
    if ((to - from).norm() > 1e-12) segs.push_back(Segment::line(from, to));
    if (tangent[j] > 0) {
      const double sigma = turn[j] > 0 ? 1.0 : -1.0;
      const Eigen::Vector2d centre = to + sigma * radius * left_normal(dir[i]);
      const Eigen::Vector2d r0 = to - centre;
      segs.push_back(Segment::arc(centre, radius, std::atan2(r0.y(), r0.x()), sigma,
                                  std::fabs(turn[j])));
    }
  }
  return segs;
}

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r\n");
  if (b == std::string::npos) return "";
  const auto e = s.find_last_not_of(" \t\r\n");
  return s.substr(b, e - b + 1);
}

bool parse_double(const std::string& text, double& out) {
  const std::string t = trim(text);
  if (t.empty()) return false;
  const char* first = t.data();
  if (*first == '+') ++first;
  const auto [ptr, ec] = std::from_chars(first, t.data() + t.size(), out);
  return ec == std::errc() && ptr == t.data() + t.size() && std::isfinite(out);
}

}  // namespace

const char* kind_name(TrajectoryKind k) {
  switch (k) {
    case TrajectoryKind::circle:
      return "circle";
    case TrajectoryKind::square:
      return "square";
    case TrajectoryKind::figure8:
      return "figure8";
    case TrajectoryKind::line:
      return "line";
    case TrajectoryKind::waypoints:
      return "waypoints";
  }
  return "?";
}

const jsonconf::Table<TrajectorySpec>& TrajectorySpec::table() {
  static const jsonconf::Table<TrajectorySpec> t = [] {
    using S = TrajectorySpec;
    jsonconf::Table<S> r;
    r.choice("kind", &S::kind,
             {{"circle", TrajectoryKind::circle},
              {"square", TrajectoryKind::square},
              {"figure8", TrajectoryKind::figure8},
              {"line", TrajectoryKind::line},
              {"waypoints", TrajectoryKind::waypoints}})
        .doc("what to draw");
    r.field("radius_m", &S::radius_m).unit("m").range(0.01, 1000).cli("radius")
        .doc("circle: radius (default 0.5)");
    r.field("centre_m", &S::centre_m).unit("m").range(-1.0e4, 1.0e4).cli("centre")
        .doc("circle: centre in absolute coordinates x,y (then the anchor is not used)");
    r.field("period_s", &S::period_s).unit("s").positive().max(1.0e5).cli("period")
        .doc("circle: time per lap at cruise speed, instead of --speed");
    r.field("speed_mps", &S::speed_mps).unit("m/s").positive().max(32767 * RL_VEL_LSB_MPS)
        .cli("speed").doc("cruise speed (default 0.2)");
    r.field("accel_mps2", &S::accel_mps2).unit("m/s^2").positive().max(32767 * RL_ACC_LSB_MPS2)
        .cli("accel").doc("peak acceleration of the start and stop ramps (default 0.25)");
    r.field("direction", &S::direction).choices({"ccw", "cw"}).cli("direction")
        .doc("circle, square, figure8: turning direction (of the first lobe); default ccw");
    r.field("laps", &S::laps).unit("1").positive().max(1000).cli("laps")
        .doc("circle, square, figure8: number of laps, may be fractional (default 1)");
    r.field("side_m", &S::side_m).unit("m").range(0.01, 1000).cli("side")
        .doc("square: side length (default 1)");
    r.field("corner_radius_m", &S::corner_radius_m).unit("m").range(0, 500).cli("corner-radius")
        .doc("square, waypoints: corner rounding radius; 0 = sharp corners (default 0)");
    r.field("size_m", &S::size_m).unit("m").range(0.05, 1000).cli("size")
        .doc("figure8: length tip to tip (default 2; width is half of it)");
    r.field("length_m", &S::length_m).unit("m").positive().max(1.0e4).cli("length")
        .doc("line: length (default 1)");
    r.field("file", &S::file).cli("file")
        .doc("waypoints: CSV file of x_m,y_m lines or JSON [[x, y], ...]");
    r.field("points_m", &S::points_m).unit("m").range(-1.0e4, 1.0e4).optional()
        .doc("waypoints: [[x, y], ...] given inline");
    r.field("absolute", &S::absolute).def(false).cli("absolute")
        .doc("use the coordinates as world coordinates instead of anchoring at the robot");
    return r;
  }();
  return t;
}

TrajectorySpec TrajectorySpec::from_json(const jsonconf::json& j, const std::string& source) {
  return table().read(j, jsonconf::Source{source});
}

TrajectorySpec TrajectorySpec::load(const std::string& path) {
  TrajectorySpec spec = table().load(path);
  if (spec.file && std::filesystem::path(*spec.file).is_relative()) {
    spec.file = (std::filesystem::path(path).parent_path() / *spec.file).lexically_normal().string();
  }
  return spec;
}

jsonconf::json TrajectorySpec::to_json() const {
  jsonconf::json j = table().to_json(*this);
  if (points_m.empty()) j.erase("points_m");
  if (!absolute) j.erase("absolute");
  return j;
}

std::vector<Eigen::Vector2d> load_waypoints(const std::string& path) {
  if (std::filesystem::path(path).extension() == ".json") {
    const jsonconf::json j = jsonconf::load_file(path);
    const jsonconf::Source src{path};
    jsonconf::FieldInfo info;
    info.name = "points_m";
    info.unit = "m";
    info.range = jsonconf::Range{-1.0e4, 1.0e4};
    jsonconf::Codec<std::vector<Eigen::Vector2d>>::configure(info);
    if (j.is_object()) {
      struct File {
        std::vector<Eigen::Vector2d> points_m;
      };
      jsonconf::Table<File> t;
      t.field("points_m", &File::points_m).unit("m").range(-1.0e4, 1.0e4).doc("waypoints [[x, y], ...]");
      return t.read(j, src).points_m;
    }
    return jsonconf::Codec<std::vector<Eigen::Vector2d>>::read(j, info, jsonconf::Where(src));
  }
  std::ifstream in(path);
  if (!in) throw ConfigError(path + ": cannot read: " + std::strerror(errno));
  std::vector<Eigen::Vector2d> pts;
  std::string line;
  int number = 0;
  bool header_seen = false;
  while (std::getline(in, line)) {
    ++number;
    const std::string t = trim(line);
    if (t.empty() || t[0] == '#') continue;
    const auto comma = t.find(',');
    double x = 0, y = 0;
    const bool two = comma != std::string::npos && t.find(',', comma + 1) == std::string::npos;
    if (two && parse_double(t.substr(0, comma), x) && parse_double(t.substr(comma + 1), y)) {
      if (std::fabs(x) > 1.0e4 || std::fabs(y) > 1.0e4) {
        throw ConfigError(fmt::format("{}:{}: waypoint ({}, {}) is outside +-10000 m", path,
                                      number, x, y));
      }
      pts.emplace_back(x, y);
      continue;
    }
    if (pts.empty() && !header_seen) {  // one header line ("x_m,y_m") before the data
      header_seen = true;
      continue;
    }
    throw ConfigError(fmt::format("{}:{}: expected two numbers x_m,y_m, got \"{}\"", path, number, t));
  }
  return pts;
}

std::unique_ptr<Trajectory> make_trajectory(const TrajectorySpec& spec, const Pose2* anchor,
                                            const jsonconf::Source& source) {
  using K = TrajectoryKind;
  const auto& table = TrajectorySpec::table();
  const jsonconf::Where top(source);
  auto where = [&](const char* name) { return top.child(table.find(name)->info()); };

  struct Applies {
    const char* name;
    bool given;
    std::vector<K> kinds;
  };
  const std::vector<Applies> applies = {
      {"radius_m", spec.radius_m.has_value(), {K::circle}},
      {"centre_m", spec.centre_m.has_value(), {K::circle}},
      {"period_s", spec.period_s.has_value(), {K::circle}},
      {"direction", spec.direction.has_value(), {K::circle, K::square, K::figure8}},
      {"laps", spec.laps.has_value(), {K::circle, K::square, K::figure8}},
      {"side_m", spec.side_m.has_value(), {K::square}},
      {"corner_radius_m", spec.corner_radius_m.has_value(), {K::square, K::waypoints}},
      {"size_m", spec.size_m.has_value(), {K::figure8}},
      {"length_m", spec.length_m.has_value(), {K::line}},
      {"file", spec.file.has_value(), {K::waypoints}},
      {"points_m", !spec.points_m.empty(), {K::waypoints}},
  };
  for (const auto& a : applies) {
    if (!a.given || std::find(a.kinds.begin(), a.kinds.end(), spec.kind) != a.kinds.end()) continue;
    std::vector<std::string> names;
    for (K k : a.kinds) names.emplace_back(kind_name(k));
    where(a.name).fail(fmt::format("does not apply to kind {} (only to: {})", kind_name(spec.kind),
                                   jsonconf::detail::join(names, ", ")));
  }

  double speed = spec.speed_mps.value_or(kDefaultSpeed);
  const double accel = spec.accel_mps2.value_or(kDefaultAccel);
  const double laps = spec.laps.value_or(1.0);
  const double sigma = spec.direction.value_or("ccw") == "cw" ? -1.0 : 1.0;
  const char* dir_text = sigma > 0 ? "ccw" : "cw";
  Pose2 frame{};
  if (anchor && !spec.absolute) frame = *anchor;

  std::shared_ptr<const Path> path;
  bool periodic = true;
  std::string what;
  switch (spec.kind) {
    case K::circle: {
      const double radius = spec.radius_m.value_or(kDefaultRadius);
      if (spec.period_s && spec.speed_mps) {
        where("period_s").fail("give either the lap time (period) or the speed, not both");
      }
      if (spec.period_s) speed = 2.0 * kPi * radius / *spec.period_s;
      // Centre at (0, sigma r): the circle starts at the origin heading +x.
      path = std::make_shared<SegmentPath>(std::vector<Segment>{Segment::arc(
          Eigen::Vector2d(0, sigma * radius), radius, -sigma * kPi / 2, sigma, 2.0 * kPi)});
      if (spec.centre_m) {
        frame = Pose2{spec.centre_m->x(), spec.centre_m->y() - sigma * radius, 0.0};
      }
      what = fmt::format("circle: radius {:.4g} m, {}, {:.4g} lap{}", radius, dir_text, laps,
                         laps == 1 ? "" : "s");
      if (spec.centre_m) what += fmt::format(", centre ({:.4g}, {:.4g}) m", spec.centre_m->x(), spec.centre_m->y());
      break;
    }
    case K::square: {
      const double side = spec.side_m.value_or(kDefaultSide);
      const double rc = spec.corner_radius_m.value_or(0.0);
      if (rc > 0.5 * side) {
        where("corner_radius_m")
            .fail(fmt::format("{} m is more than half the side ({} m)", rc, 0.5 * side));
      }
      // The lap starts at the origin, just after the (rounded) corner at (-rc, 0).
      const std::vector<Eigen::Vector2d> pts = {{-rc, 0}, {side - rc, 0}, {side - rc, sigma * side},
                                                {-rc, sigma * side}};
      path = std::make_shared<SegmentPath>(polyline(pts, true, rc, top));
      what = fmt::format("square: side {:.4g} m, corner radius {:.4g} m{}, {}, {:.4g} lap{}", side,
                         rc, rc == 0 ? " (sharp)" : "", dir_text, laps, laps == 1 ? "" : "s");
      break;
    }
    case K::figure8: {
      const double size = spec.size_m.value_or(kDefaultSize);
      // sigma = +1 (ccw first lobe) is the lemniscate mirrored: m = -1.
      path = std::make_shared<LemniscatePath>(0.5 * size, -sigma);
      what = fmt::format("figure8: size {:.4g} m, first lobe {}, {:.4g} lap{}", size, dir_text, laps,
                         laps == 1 ? "" : "s");
      break;
    }
    case K::line: {
      const double length = spec.length_m.value_or(kDefaultLength);
      path = std::make_shared<SegmentPath>(
          std::vector<Segment>{Segment::line(Eigen::Vector2d(0, 0), Eigen::Vector2d(length, 0))});
      periodic = false;
      what = fmt::format("line: length {:.4g} m", length);
      break;
    }
    case K::waypoints: {
      if (spec.file && !spec.points_m.empty()) {
        where("file").fail("give either a waypoint file or inline points_m, not both");
      }
      if (!spec.file && spec.points_m.empty()) {
        where("file").fail("the waypoints kind needs a file (or points_m in a JSON spec)");
      }
      std::vector<Eigen::Vector2d> pts = spec.file ? load_waypoints(*spec.file) : spec.points_m;
      const jsonconf::Where wp = spec.file ? jsonconf::Where(source, *spec.file) : where("points_m");
      if (pts.size() < 2) wp.fail(fmt::format("needs at least 2 waypoints, got {}", pts.size()));
      if (!spec.absolute) {
        // Relative: the first point at the origin, the first segment along +x.
        const Eigen::Vector2d p0 = pts[0];
        const Eigen::Vector2d d = pts[1] - p0;
        const Eigen::Matrix2d r = rotation(-std::atan2(d.y(), d.x()));
        for (auto& p : pts) p = r * (p - p0);
      }
      const double rc = spec.corner_radius_m.value_or(0.0);
      path = std::make_shared<SegmentPath>(polyline(pts, false, rc, wp));
      periodic = false;
      what = fmt::format("waypoints: {} points{}, corner radius {:.4g} m", pts.size(),
                         spec.file ? " from " + *spec.file : std::string(), rc);
      break;
    }
  }
  what += fmt::format(", speed {:.4g} m/s, ramp accel {:.4g} m/s^2", speed, accel);
  if (spec.absolute || spec.centre_m) {
    what += ", absolute";
  } else if (anchor) {
    what += fmt::format(", anchored at ({:.4g}, {:.4g}, {:.4g} rad)", anchor->x, anchor->y, anchor->theta);
  }
  return std::make_unique<PathTrajectory>(path, laps, periodic, speed, accel, frame, what);
}

TrajectoryStats analyse(const Trajectory& traj, double dt) {
  TrajectoryStats st;
  st.duration_s = traj.duration();
  st.length_m = traj.length();
  const double end = traj.duration();
  const long n = std::max(1L, static_cast<long>(std::ceil(end / dt - 1e-9)));
  for (long i = 0; i <= n; ++i) {
    const double t = std::min(end, static_cast<double>(i) * dt);
    const RefSample r = traj.sample(t);
    const double speed = r.v.norm();
    const double acc = r.a.norm();
    const double yaw = std::fabs(r.omega);
    // A new peak must beat the old one by more than rounding, so that a plateau (cruise) is
    // reported where it starts.
    auto peak = [t](double value, double& best, double& when) {
      if (value > best * (1.0 + 1e-9) + 1e-15) {
        best = value;
        when = t;
      }
    };
    peak(speed, st.peak_speed_mps, st.peak_speed_t_s);
    peak(acc, st.peak_accel_mps2, st.peak_accel_t_s);
    peak(yaw, st.peak_yaw_rate_radps, st.peak_yaw_rate_t_s);
    if (speed > 1e-3) peak(yaw / speed, st.peak_curvature_1pm, st.peak_curvature_t_s);
  }
  return st;
}

void check_limits(const Trajectory& traj, const RobotConfig& robot, const std::string& src) {
  const TrajectoryStats st = analyse(traj, 1e-3);
  const RobotLimits& l = robot.limits;
  auto over = [](double value, double limit) { return value > limit * (1.0 + 1e-9); };
  if (over(st.peak_speed_mps, l.max_speed_mps)) {
    throw ConfigError(fmt::format("trajectory exceeds limits.max_speed_mps: peak speed {:.4g} m/s at "
                                  "t = {:.3f} s (limit {} m/s in {})",
                                  st.peak_speed_mps, st.peak_speed_t_s, l.max_speed_mps, src));
  }
  if (over(st.peak_accel_mps2, l.max_accel_mps2)) {
    throw ConfigError(fmt::format("trajectory exceeds limits.max_accel_mps2: peak acceleration "
                                  "{:.4g} m/s^2 at t = {:.3f} s (limit {} m/s^2 in {})",
                                  st.peak_accel_mps2, st.peak_accel_t_s, l.max_accel_mps2, src));
  }
  if (over(st.peak_yaw_rate_radps, l.max_yaw_rate_radps)) {
    throw ConfigError(fmt::format("trajectory exceeds limits.max_yaw_rate_radps: peak yaw rate "
                                  "{:.4g} rad/s at t = {:.3f} s (limit {} rad/s in {})",
                                  st.peak_yaw_rate_radps, st.peak_yaw_rate_t_s,
                                  l.max_yaw_rate_radps, src));
  }
  const double kl = st.peak_curvature_1pm * robot.lookahead_m;
  if (!(kl < 1.0)) {
    throw ConfigError(fmt::format(
        "trajectory too curved for lookahead_m = {} m in {}: peak curvature {:.4g} 1/m at t = "
        "{:.3f} s gives |kappa| L = {:.3g}, which must be < 1 (the heading's zero dynamics need "
        "a radius of curvature above L)",
        robot.lookahead_m, src, st.peak_curvature_1pm, st.peak_curvature_t_s, kl));
  }
}

}  // namespace ground

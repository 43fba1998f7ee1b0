// Path geometry of the trajectory generators (internal to ground_core): planar paths
// parametrised by arc length, made of line segments and circular arcs (SegmentPath, polyline())
// or a Gerono lemniscate (LemniscatePath). No time here: path_trajectory.hpp travels a path with
// a speed profile; trajectory_spec.cpp picks the path for a TrajectorySpec.
#pragma once

#include <Eigen/Core>

#include <cmath>
#include <numbers>
#include <vector>

namespace ground::detail {

inline constexpr double kPi = std::numbers::pi;

// a wrapped to (-pi, pi].
inline double wrap_angle(double a) {
  a = std::remainder(a, 2.0 * kPi);
  if (a <= -kPi) a += 2.0 * kPi;
  return a;
}

// t turned by +90 deg.
inline Eigen::Vector2d left_normal(const Eigen::Vector2d& t) {
  return {-t.y(), t.x()};
}

// The z component of a x b.
inline double cross(const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  return a.x() * b.y() - a.y() * b.x();
}

// Rotation by theta [rad] counter-clockwise.
inline Eigen::Matrix2d rotation(double theta) {
  Eigen::Matrix2d r;
  r << std::cos(theta), -std::sin(theta), std::sin(theta), std::cos(theta);
  return r;
}

struct PathPoint {
  Eigen::Vector2d p{0, 0};  // [m]
  Eigen::Vector2d t{1, 0};  // unit tangent
  double kappa = 0;         // [1/m] signed curvature (left turn > 0)
};

class Path {
 public:
  virtual ~Path() = default;
  virtual double length() const = 0;         // [m] one lap
  virtual PathPoint at(double s) const = 0;  // s in [0, length()]
};

// A line segment or a circular arc, travelled by arc length u in [0, length].
struct Segment {
  enum class Type { kLine, kArc } type = Type::kLine;
  Eigen::Vector2d p0{0, 0};      // line: start
  Eigen::Vector2d dir{1, 0};     // line: unit direction
  Eigen::Vector2d centre{0, 0};  // arc
  double radius = 0;             // arc [m]
  double phi0 = 0;               // arc: angle of the start point seen from the centre [rad]
  double sigma = 1;              // arc: +1 counter-clockwise, -1 clockwise
  double length = 0;             // [m]

  PathPoint at(double u) const;

  // From `from` to `to` (a zero-length line heads +x).
  static Segment line(const Eigen::Vector2d& from, const Eigen::Vector2d& to);
  // Around `centre` from the angle phi0, turning by sweep [rad] >= 0 in the sense sigma.
  static Segment arc(const Eigen::Vector2d& centre, double radius, double phi0, double sigma,
                     double sweep);
};

// Segments one after the other (each starting where the previous one ends).
class SegmentPath final : public Path {
 public:
  explicit SegmentPath(std::vector<Segment> segments);
  double length() const override { return length_; }
  // At a sharp corner (two segments meeting at s), the outgoing segment.
  PathPoint at(double s) const override;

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
  // a [m]: half the length tip to tip; mirror: +1 or -1.
  LemniscatePath(double a, double mirror);
  double length() const override { return length_; }
  PathPoint at(double s) const override;

 private:
  static constexpr int kNodes = 2048;

  double speed(double u) const;                 // |g'(u)|
  double integral(double lo, double hi) const;  // of speed() over [lo, hi]

  double a_;
  double m_;
  Eigen::Matrix2d rot_;
  std::vector<double> nodes_, cum_;
  double length_ = 0;
};

// The sharpest turn a polyline may make at a waypoint [deg] (a reversal would run the
// look-ahead point backwards).
inline constexpr double kMaxTurnDeg = 170.0;

// Lines between the vertices with each corner rounded by an arc of `radius` (0: sharp).
// Closed: the lap starts just after the (rounded) corner at vertex 0 and ends with it.
// @throws std::invalid_argument (a message without a source, which the caller adds) for
//         coinciding consecutive vertices, a turn sharper than kMaxTurnDeg, or corners that do
//         not fit on a segment.
std::vector<Segment> polyline(const std::vector<Eigen::Vector2d>& pts, bool closed, double radius);

}  // namespace ground::detail

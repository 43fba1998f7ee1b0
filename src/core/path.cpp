// Path geometry: segments, arcs, the lemniscate and polylines with rounded corners (path.hpp).
#include "path.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <stdexcept>

namespace ground::detail {

PathPoint Segment::at(double u) const {
  PathPoint q;
  if (type == Type::kLine) {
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

Segment Segment::line(const Eigen::Vector2d& from, const Eigen::Vector2d& to) {
  Segment s;
  s.type = Type::kLine;
  s.p0 = from;
  s.length = (to - from).norm();
  s.dir = s.length > 0 ? Eigen::Vector2d((to - from) / s.length) : Eigen::Vector2d(1, 0);
  return s;
}

Segment Segment::arc(const Eigen::Vector2d& centre, double radius, double phi0, double sigma,
                     double sweep) {
  Segment s;
  s.type = Type::kArc;
  s.centre = centre;
  s.radius = radius;
  s.phi0 = phi0;
  s.sigma = sigma;
  s.length = radius * sweep;
  return s;
}

SegmentPath::SegmentPath(std::vector<Segment> segments) : segments_(std::move(segments)) {
  double s = 0;
  for (const auto& seg : segments_) {
    starts_.push_back(s);
    s += seg.length;
  }
  length_ = s;
}

PathPoint SegmentPath::at(double s) const {
  // The segment that starts at or before s: at a sharp corner, the outgoing one.
  auto it = std::upper_bound(starts_.begin(), starts_.end(), s);
  std::size_t k = it == starts_.begin() ? 0 : static_cast<std::size_t>(it - starts_.begin()) - 1;
  const double u = std::clamp(s - starts_[k], 0.0, segments_[k].length);
  return segments_[k].at(u);
}

LemniscatePath::LemniscatePath(double a, double mirror) : a_(a), m_(mirror) {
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

PathPoint LemniscatePath::at(double s) const {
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

double LemniscatePath::speed(double u) const {
  const double c1 = std::cos(u), c2 = std::cos(2.0 * u);
  return a_ * std::sqrt(c1 * c1 + c2 * c2);
}

double LemniscatePath::integral(double lo, double hi) const {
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

std::vector<Segment> polyline(const std::vector<Eigen::Vector2d>& pts, bool closed, double radius) {
  const std::size_t n = pts.size();
  const std::size_t edges = closed ? n : n - 1;
  std::vector<Eigen::Vector2d> dir(edges);
  std::vector<double> len(edges);
  for (std::size_t i = 0; i < edges; ++i) {
    const Eigen::Vector2d d = pts[(i + 1) % n] - pts[i];
    len[i] = d.norm();
    if (!(len[i] > 1e-9)) {
      throw std::invalid_argument(fmt::format("waypoints {} and {} coincide at ({}, {})", i + 1,
                                              (i + 1) % n + 1, pts[i].x(), pts[i].y()));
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
      throw std::invalid_argument(
          fmt::format("the path turns by {:.1f} deg at waypoint {}; at most {} deg (a reversal "
                      "would run the look-ahead point backwards)",
                      std::fabs(turn[k]) * 180.0 / kPi, k + 1, kMaxTurnDeg));
    }
    tangent[k] = radius * std::tan(0.5 * std::fabs(turn[k]));
  }
  for (std::size_t i = 0; i < edges; ++i) {
    const std::size_t j = (i + 1) % n;
    if (tangent[i] + tangent[j] > len[i] * (1.0 + 1e-12) + 1e-12) {
      throw std::invalid_argument(
          fmt::format("corner radius {} m does not fit between waypoints {} and {}: the "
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
      segs.push_back(
          Segment::arc(centre, radius, std::atan2(r0.y(), r0.x()), sigma, std::fabs(turn[j])));
    }
  }
  return segs;
}

}  // namespace ground::detail

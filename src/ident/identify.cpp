// `ground identify`'s estimation (identify.hpp).
#include "identify.hpp"

#include <ceres/ceres.h>
#include <fmt/format.h>

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <numbers>

#include "ground/error.hpp"
#include "ground/runlog.hpp"
#include "ground/wire.hpp"

namespace ground::ident {

namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kCoulombWidthRadps = 0.3;  // tanh width of the model's Coulomb friction
constexpr double kAnchorS = 5.0;            // yaw residuals: re-anchored this often [s]
// Rank: the smallest singular value of the column-normalised Jacobian below this fraction of the
// largest (columns within ~3 deg of a dependence: a plain circle's wheels keep one ratio, 0.014
// on the emulator; the ident run's, 0.44) is a direction the logs do not see.
constexpr double kMinSingular = 0.05;

double unwrap_to(double a, double ref) {
  return ref + std::remainder(a - ref, 2.0 * kPi);
}

// A stretch of consecutive frames (one period apart, one session).
struct Stretch {
  const std::vector<Frame>* frames;
  std::size_t begin, end;  // [begin, end)
};

std::vector<Stretch> stretches(const std::vector<RunData>& runs, double period_s) {
  std::vector<Stretch> out;
  for (const RunData& r : runs) {
    const auto& f = r.frames;
    std::size_t b = 0;
    for (std::size_t k = 1; k <= f.size(); ++k) {
      const bool cut = k == f.size() || f[k].session != f[k - 1].session ||
                       std::fabs(f[k].t_s - f[k - 1].t_s - period_s) > 0.25 * period_s;
      if (!cut) continue;
      if (k - b >= 5) out.push_back({&f, b, k});
      b = k;
    }
  }
  return out;
}

// ---- kinematics: yaw against the wheels ---------------------------------------------------

struct YawResidual {
  double dphi_r, dphi_l, dpsi, inv_sigma;
  template <class T>
  bool operator()(const T* ab, T* r) const {
    r[0] = (ab[0] * dphi_r - ab[1] * dphi_l - dpsi) * inv_sigma;
    return true;
  }
};

// ---- dynamics: the reduced model driven by the logged volts -------------------------------

struct Model {
  double r_l, r_r, half, n, kt0, kb0, ra, md, meff0, ieff0;
  int ticks;  // control ticks per telemetry period
};

// x = [kappa_L, kappa_R, m_eff / m_eff0, I_eff / I_eff0, tau_c / 0.01 N m, b / 1e-4 N m s/rad]
constexpr int kDyn = 6;
constexpr double kTauUnit = 0.01, kViscUnit = 1.0e-4;

struct StretchResidual {
  const Model* m;
  Stretch s;
  double period_s, inv_sigma;

  template <class T>
  bool operator()(const T* x, T* res) const {
    const auto& f = *s.frames;
    const double two_pi = 2.0 * kPi;
    const double cpr_scale = two_pi / cpr;
    // Initial rates from the first interval's counts.
    const double wl0 = (f[s.begin + 1].enc_left - f[s.begin].enc_left) * cpr_scale / period_s;
    const double wr0 = (f[s.begin + 1].enc_right - f[s.begin].enc_right) * cpr_scale / period_s;
    T v = T(0.5 * (m->r_r * wr0 + m->r_l * wl0));
    T om = T((m->r_r * wr0 - m->r_l * wl0) / (2.0 * m->half));
    const T kl = x[0], kr = x[1];
    const T meff = x[2] * m->meff0, ieff = x[3] * m->ieff0;
    const T tauc = x[4] * kTauUnit, visc = x[5] * kViscUnit;
    const T gu_l = m->n * m->kt0 * kl / m->ra, gu_r = m->n * m->kt0 * kr / m->ra;
    const T gb_l = m->n * m->kb0 * kl, gb_r = m->n * m->kb0 * kr;
    auto deriv = [&](const T& vv, const T& ww, double ul, double ur, T& dv, T& dw, T& wl, T& wr) {
      wl = (vv - m->half * ww) / m->r_l;
      wr = (vv + m->half * ww) / m->r_r;
      const T tl = gu_l * (ul - gb_l * wl) - tauc * tanh(wl / kCoulombWidthRadps) - visc * wl;
      const T tr = gu_r * (ur - gb_r * wr) - tauc * tanh(wr / kCoulombWidthRadps) - visc * wr;
      const T force = tr / m->r_r + tl / m->r_l;
      const T torque = m->half * (tr / m->r_r - tl / m->r_l);
      dv = (force + m->md * ww * ww) / meff;
      dw = (torque - m->md * vv * ww) / ieff;
    };
    const double tick = period_s / m->ticks;
    const int sub = 2;
    const double h = tick / sub;
    std::size_t out = 0;
    for (std::size_t k = s.begin + 1; k + 1 < s.end; ++k) {
      // The interval [k, k+1]: predicted wheel-angle increments.
      T pl = T(0), pr = T(0);
      const Frame& a = f[k];
      const Frame& b = f[k + 1];
      for (int j = 0; j < m->ticks; ++j) {
        const double w = j == 0 ? 0.0 : 0.5;
        const double ul = a.volts_left + w * (b.volts_left - a.volts_left);
        const double ur = a.volts_right + w * (b.volts_right - a.volts_right);
        for (int q = 0; q < sub; ++q) {
          T dv1, dw1, wl1, wr1, dv2, dw2, wl2, wr2;
          deriv(v, om, ul, ur, dv1, dw1, wl1, wr1);
          const T vm = v + 0.5 * h * dv1, omm = om + 0.5 * h * dw1;
          deriv(vm, omm, ul, ur, dv2, dw2, wl2, wr2);
          pl += h * wl2;
          pr += h * wr2;
          v += h * dv2;
          om += h * dw2;
        }
      }
      const double ml = (b.enc_left - a.enc_left) * cpr_scale;
      const double mr = (b.enc_right - a.enc_right) * cpr_scale;
      res[out++] = (pl - ml) * inv_sigma;
      res[out++] = (pr - mr) * inv_sigma;
    }
    return true;
  }
  double cpr = 1440;
};

// Relative uncertainties of the free parameters from the Jacobian at the solution, scaled by
// the residuals' variance; nullopt and the null direction when the Jacobian is rank deficient.
struct Uncertainty {
  bool full_rank = true;
  Eigen::MatrixXd cov;       // of the free parameters (in x)
  Eigen::VectorXd null_dir;  // when !full_rank
};

Uncertainty uncertainty(ceres::Problem& problem, double* block, int size,
                        const std::vector<int>& free_idx, double scale2) {
  Uncertainty u;
  ceres::Problem::EvaluateOptions eo;
  eo.parameter_blocks = {block};
  ceres::CRSMatrix crs;
  double cost = 0;
  problem.Evaluate(eo, &cost, nullptr, nullptr, &crs);
  Eigen::MatrixXd jac = Eigen::MatrixXd::Zero(crs.num_rows, crs.num_cols);
  for (int r = 0; r < crs.num_rows; ++r)
    for (int i = crs.rows[r]; i < crs.rows[r + 1]; ++i) jac(r, crs.cols[i]) = crs.values[i];
  // Columns: the free parameters (a subset manifold's tangent space) or all of them.
  const int nfree = static_cast<int>(free_idx.size());
  Eigen::MatrixXd j(crs.num_rows, nfree);
  for (int c = 0; c < nfree; ++c)
    j.col(c) = crs.num_cols == nfree ? jac.col(c) : jac.col(free_idx[c]);
  // Column-normalised to judge the rank by angles, not units.
  Eigen::VectorXd norms = j.colwise().norm();
  for (int c = 0; c < j.cols(); ++c) norms(c) = norms(c) > 0 ? norms(c) : 1.0;
  const Eigen::MatrixXd jn = j * norms.cwiseInverse().asDiagonal();
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(jn, Eigen::ComputeThinV);
  const Eigen::VectorXd sv = svd.singularValues();
  if (sv.size() == 0 || sv(sv.size() - 1) < kMinSingular * sv(0)) {
    u.full_rank = false;
    u.null_dir = svd.matrixV().col(sv.size() - 1);
    return u;
  }
  // Ceres' covariance of the free parameters (DENSE_SVD), times the residual variance.
  ceres::Covariance::Options co;
  co.algorithm_type = ceres::DENSE_SVD;
  co.null_space_rank = 0;
  ceres::Covariance cov(co);
  std::vector<std::pair<const double*, const double*>> blocks = {{block, block}};
  if (!cov.Compute(blocks, &problem)) {
    u.full_rank = false;
    u.null_dir = svd.matrixV().col(sv.size() - 1);
    return u;
  }
  Eigen::MatrixXd full(size, size);
  cov.GetCovarianceBlock(block, block, full.data());  // row-major; symmetric anyway
  u.cov = Eigen::MatrixXd(free_idx.size(), free_idx.size());
  for (std::size_t a = 0; a < free_idx.size(); ++a)
    for (std::size_t b = 0; b < free_idx.size(); ++b)
      u.cov(a, b) = full(free_idx[a], free_idx[b]) * scale2;
  return u;
}

// Solves `problem` over `x` (size n) holding `fixed` constant, dropping parameters that are not
// identifiable (rank, or relative uncertainty above the limit, relative to `ref`) one by one.
// Returns the covariance of x (zero rows/columns for the fixed ones) and the reasons.
struct Fit {
  Eigen::MatrixXd cov;
  std::vector<std::string> why;  // per parameter: "" or why not identified
  double rms = 0;
  double rho = 0;  // the residuals' correlation from one frame to the next
  std::size_t residuals = 0;
};

Fit solve(ceres::Problem& problem, double* x, int n, const std::vector<double>& ref,
          const std::vector<double>& x_input, const std::vector<std::string>& names, int lag) {
  Fit fit;
  fit.why.assign(n, "");
  fit.cov = Eigen::MatrixXd::Zero(n, n);
  std::vector<bool> fixed(n, false);
  for (int round = 0; round <= n; ++round) {
    std::vector<int> free_idx;
    for (int i = 0; i < n; ++i)
      if (!fixed[i]) free_idx.push_back(i);
    if (free_idx.empty()) return fit;
    std::vector<int> constant;
    for (int i = 0; i < n; ++i)
      if (fixed[i]) constant.push_back(i);
    if (constant.empty()) {
      if (problem.IsParameterBlockConstant(x)) problem.SetParameterBlockVariable(x);
      if (problem.GetManifold(x)) problem.SetManifold(x, nullptr);
    } else {
      problem.SetManifold(x, new ceres::SubsetManifold(n, constant));
    }
    ceres::Solver::Options so;
    so.linear_solver_type = ceres::DENSE_QR;
    so.max_num_iterations = 100;
    so.function_tolerance = 1e-10;
    so.parameter_tolerance = 1e-10;
    so.num_threads = 1;
    so.logging_type = ceres::SILENT;
    ceres::Solver::Summary sum;
    ceres::Solve(so, &problem, &sum);
    const std::size_t m = static_cast<std::size_t>(problem.NumResiduals());
    fit.residuals = m;
    const double dof = std::max<double>(1.0, static_cast<double>(m) - free_idx.size());
    // The residuals' variance, inflated by (1 + rho) / (1 - rho) for their correlation from one
    // frame to the next (rho at lag `lag`: model error and anchored yaw make neighbours alike;
    // independent residuals would overstate what the logs tell).
    std::vector<double> rv;
    problem.Evaluate(ceres::Problem::EvaluateOptions(), nullptr, &rv, nullptr, nullptr);
    double num = 0, den = 0;
    for (std::size_t i = 0; i < rv.size(); ++i) {
      den += rv[i] * rv[i];
      if (i >= static_cast<std::size_t>(lag)) num += rv[i] * rv[i - lag];
    }
    const double rho = std::clamp(den > 0 ? num / den : 0.0, 0.0, 0.99);
    fit.rho = rho;
    const double s2 = 2.0 * sum.final_cost / dof * (1.0 + rho) / (1.0 - rho);
    fit.rms = std::sqrt(2.0 * sum.final_cost / std::max<std::size_t>(m, 1));
    const Uncertainty u = uncertainty(problem, x, n, free_idx, s2);
    int worst = -1;
    std::string reason;
    if (!u.full_rank) {
      // The free parameters with the largest share of the unseen direction.
      // The parameter with the largest share of the unseen direction is held (both of a pair
      // that share it alike: the logs cannot tell them apart); the others it touches are named.
      const double top = u.null_dir.cwiseAbs().maxCoeff();
      std::vector<int> share, touch;
      for (int c = 0; c < u.null_dir.size(); ++c) {
        const double v = std::fabs(u.null_dir(c));
        if (v >= 0.9 * top)
          share.push_back(free_idx[c]);
        else if (v > 0.2)
          touch.push_back(free_idx[c]);
      }
      for (int i : share) {
        std::vector<std::string> others;
        for (int o : share)
          if (o != i) others.push_back(names[o]);
        for (int o : touch) others.push_back(names[o]);
        fixed[i] = true;
        x[i] = x_input[i];
        fit.why[i] = others.empty()
                         ? "the logs do not excite it (the fit's Jacobian is rank deficient in it)"
                         : fmt::format(
                               "the logs cannot tell it from {} (the fit's Jacobian is rank "
                               "deficient)",
                               fmt::join(others, ", "));
      }
      continue;
    } else {
      double worst_rel = kMaxRelativeSigma;
      for (std::size_t c = 0; c < free_idx.size(); ++c) {
        const int i = free_idx[c];
        const double rel = std::sqrt(std::max(0.0, u.cov(c, c))) / ref[i];
        if (rel > worst_rel) worst_rel = rel, worst = i;
      }
      if (worst >= 0) {
        reason = fmt::format(
            "relative uncertainty {:.3g} % from these logs (above {:.3g} %): not excited enough",
            100.0 * worst_rel, 100.0 * kMaxRelativeSigma);
      } else {
        for (std::size_t a = 0; a < free_idx.size(); ++a)
          for (std::size_t b = 0; b < free_idx.size(); ++b)
            fit.cov(free_idx[a], free_idx[b]) = u.cov(a, b);
        return fit;
      }
    }
    fixed[worst] = true;
    fit.why[worst] = reason;
    x[worst] = x_input[worst];
  }
  return fit;
}

// The mean wheel angle's increment for a unit mean radius: r_L = 2 q / (1 + q), r_R = 2 / (1 + q).
double unit_travel(const Frame& a, const Frame& b, double q, double rad_per_count) {
  return ((b.enc_left - a.enc_left) * q + (b.enc_right - a.enc_right)) * rad_per_count / (1.0 + q);
}

// The mean radius from the INS acceleration: over non-overlapping windows of kAccelWindowS of
// each stretch, r (w(end) - w(start)) = integral of ins_ax + bias (w: the mean wheel rate of the
// frame interval, unit radius), by linear least squares in (r, bias).
constexpr double kAccelWindowS = 0.5;
struct AccelScale {
  std::optional<double> r, sigma;
  std::size_t frames = 0;
};
AccelScale accel_scale(const std::vector<Stretch>& parts, double q, double rad_per_count,
                       double period_s) {
  const int w = std::max(2, static_cast<int>(std::lround(kAccelWindowS / period_s)));
  std::vector<double> dw, integ;
  AccelScale out;
  for (const Stretch& s : parts) {
    const auto& f = *s.frames;
    for (std::size_t k = s.begin; k + w + 1 < s.end; k += w) {
      const double dt0 = f[k + 1].t_s - f[k].t_s;
      const double dt1 = f[k + w + 1].t_s - f[k + w].t_s;
      const double w0 = unit_travel(f[k], f[k + 1], q, rad_per_count) / dt0;
      const double w1 = unit_travel(f[k + w], f[k + w + 1], q, rad_per_count) / dt1;
      // Interval midpoints k + 1/2 .. k + w + 1/2: the samples k + 1 .. k + w, each a frame
      // interval (the ends half each).
      double a = 0;
      for (int j = 0; j <= w; ++j) {
        const double wt = (j == 0 || j == w) ? 0.5 : 1.0;
        a += wt * 0.5 * (f[k + j].ins_ax + f[k + j + 1].ins_ax) * (f[k + j + 1].t_s - f[k + j].t_s);
      }
      // The window's span, midpoint to midpoint.
      dw.push_back(w1 - w0);
      integ.push_back(a);
      out.frames += static_cast<std::size_t>(w);
    }
  }
  if (dw.size() < 10) return out;
  const std::size_t n = dw.size();
  Eigen::MatrixXd A(n, 2);
  Eigen::VectorXd y(n);
  for (std::size_t i = 0; i < n; ++i) {
    A(static_cast<Eigen::Index>(i), 0) = dw[i];
    A(static_cast<Eigen::Index>(i), 1) = -w * period_s;  // bias b: integral = r dw - b T
    y(static_cast<Eigen::Index>(i)) = integ[i];
  }
  const Eigen::Matrix2d ata = A.transpose() * A;
  if (std::fabs(ata.determinant()) < 1e-12 * ata.norm() * ata.norm()) return out;
  const Eigen::Vector2d x = ata.ldlt().solve(A.transpose() * y);
  const Eigen::VectorXd res = A * x - y;
  const double s2 = res.squaredNorm() / std::max<double>(1.0, static_cast<double>(n) - 2.0);
  const Eigen::Matrix2d cov = ata.inverse() * s2;
  if (!(x(0) > 0) || !std::isfinite(x(0))) return out;
  out.r = x(0);
  out.sigma = std::sqrt(std::max(0.0, cov(0, 0)));
  return out;
}

}  // namespace

double unit_displacement(const RunData& run, double ratio, double encoder_cpr) {
  const auto& f = run.frames;
  Eigen::Vector2d p(0, 0);
  for (std::size_t k = 1; k < f.size(); ++k) {
    if (f[k].session != f[0].session) {
      throw ConfigError(fmt::format(
          "{}: the log holds more than one session (the wheel counts restart): a measured "
          "distance needs a log of one run",
          run.name));
    }
  }
  if (f.empty()) return 0;
  const double rad_per_count = 2.0 * kPi / encoder_cpr;
  double yaw_prev = f[0].ins_yaw;
  for (std::size_t k = 1; k < f.size(); ++k) {
    const double yaw = unwrap_to(f[k].ins_yaw, yaw_prev);
    const double mid = 0.5 * (yaw + yaw_prev);
    yaw_prev = yaw;
    const double ds = unit_travel(f[k - 1], f[k], ratio, rad_per_count);
    p += ds * Eigen::Vector2d(std::cos(mid), std::sin(mid));
  }
  return p.norm();
}

const Estimate* Result::find(const std::string& name) const {
  for (const Estimate& e : estimates)
    if (e.name == name) return &e;
  return nullptr;
}

RunData read_run(const std::string& path) {
  RunData run;
  run.name = path;
  runlog::Parser parser(path);
  run.header = parser.header();
  wire::Decoder dec;
  std::uint32_t session = 0;
  std::optional<double> last_t;
  while (const auto rec = parser.next()) {
    if (rec->kind != runlog::RecordKind::kRx) continue;
    dec.feed(rec->payload, [&](const wire::Frame& f) {
      if (const auto* ack = std::get_if<wire::HelloAck>(&f.msg)) {
        if (run.robot_id && *run.robot_id != ack->robot_id) {
          throw ConfigError(fmt::format(
              "{}: the log holds two robots (HELLO_ACK robot_id {:#010x}, then {:#010x})", path,
              *run.robot_id, ack->robot_id));
        }
        run.robot_id = ack->robot_id;
        ++session;
      } else if (const auto* tm = std::get_if<wire::Telemetry>(&f.msg)) {
        if (last_t && tm->robot_time_s <= *last_t) return;  // a repeat or out of order
        last_t = tm->robot_time_s;
        Frame fr;
        fr.t_s = tm->robot_time_s;
        fr.enc_left = tm->enc_left;
        fr.enc_right = tm->enc_right;
        fr.ins_yaw = tm->ins_yaw;
        fr.ins_ax = tm->ins_ax;
        fr.volts_left = tm->volts_left;
        fr.volts_right = tm->volts_right;
        fr.state = tm->state;
        fr.session = session;
        run.frames.push_back(fr);
      }
    });
  }
  if (run.frames.empty()) throw ConfigError(fmt::format("{}: no telemetry in the log", path));
  return run;
}

Result identify(const std::vector<RunData>& runs, const RobotConfig& input,
                const IdentifyOptions& opt) {
  Result res;
  res.robot = input;
  if (!opt.measured_distance_m.empty() && opt.measured_distance_m.size() != runs.size()) {
    throw ConfigError(fmt::format("{} measured distances for {} logs: give one per log or none",
                                  opt.measured_distance_m.size(), runs.size()));
  }
  for (std::size_t i = 0; i < opt.measured_distance_m.size(); ++i) {
    const auto& d = opt.measured_distance_m[i];
    if (d && !(std::isfinite(*d) && *d > 0)) {
      throw ConfigError(fmt::format(
          "{}: measured distance {} m: must be a positive distance in metres (the straight line "
          "between the axle midpoint's start and end marks)",
          runs[i].name, *d));
    }
  }
  if (!(std::isfinite(opt.distance_sigma_m) && opt.distance_sigma_m >= 0)) {
    throw ConfigError(
        fmt::format("distance uncertainty {} m: must be finite and >= 0", opt.distance_sigma_m));
  }
  const double period_s = input.telemetry_period_ms * 1e-3;
  const std::vector<Stretch> parts = stretches(runs, period_s);
  const double cpr = input.encoder_cpr;
  const double rad_per_count = 2.0 * kPi / cpr;
  std::size_t moving = 0;
  for (const Stretch& s : parts) {
    res.frames += s.end - s.begin;
    for (std::size_t k = s.begin + 1; k < s.end; ++k) {
      const Frame& a = (*s.frames)[k - 1];
      const Frame& b = (*s.frames)[k];
      moving += a.enc_left != b.enc_left || a.enc_right != b.enc_right;
    }
  }
  if (moving < 50) {
    throw ConfigError(fmt::format(
        "the logs hold {} telemetry frames with the wheels turning (of {}); at least 50 are "
        "needed: run `ground tx --traj ident --log FILE` first",
        moving, res.frames));
  }

  // ---- 1. kinematics ----
  double r0 = input.wheel_radius_m;
  const double half0 = input.half_track_m;
  double ab[2] = {r0 / (2 * half0), r0 / (2 * half0)};
  {
    ceres::Problem problem;
    const double sigma = 0.01;  // [rad] nominal; the uncertainty uses the fit's own residuals
    for (const Stretch& s : parts) {
      const auto& f = *s.frames;
      std::size_t k0 = s.begin;
      double yaw0 = f[k0].ins_yaw, yaw_prev = yaw0, yaw_un = yaw0;
      for (std::size_t k = s.begin + 1; k < s.end; ++k) {
        yaw_un = unwrap_to(f[k].ins_yaw, yaw_prev);
        yaw_prev = yaw_un;
        if (f[k].t_s - f[k0].t_s >= kAnchorS) {
          k0 = k;
          yaw0 = yaw_un;
          continue;
        }
        const double dr = (f[k].enc_right - f[k0].enc_right) * rad_per_count;
        const double dl = (f[k].enc_left - f[k0].enc_left) * rad_per_count;
        problem.AddResidualBlock(new ceres::AutoDiffCostFunction<YawResidual, 1, 2>(
                                     new YawResidual{dr, dl, yaw_un - yaw0, 1.0 / sigma}),
                                 nullptr, ab);
      }
    }
    const double ab_in[2] = {ab[0], ab[1]};
    problem.SetParameterLowerBound(ab, 0, 0.02 * ab_in[0]);
    problem.SetParameterLowerBound(ab, 1, 0.02 * ab_in[1]);
    const Fit fit = solve(problem, ab, 2, {ab_in[0], ab_in[1]}, {ab_in[0], ab_in[1]},
                          {"right wheel / track", "left wheel / track"}, 1);
    res.yaw_rms_rad = fit.rms * sigma;
    res.yaw_residuals = fit.residuals;
    const bool ok = fit.why[0].empty() && fit.why[1].empty();
    const double a = ab[0], b = ab[1];
    const double q = b / a;
    // ---- 1b. the length scale ----
    const double q_used = ok ? q : 1.0;
    Estimate radius{"wheel_radius_m",
                    "m",
                    "r, the mean effective wheel radius (the length scale)",
                    input.wheel_radius_m,
                    input.wheel_radius_m,
                    0,
                    false,
                    ""};
    double rel_r = 0;  // relative standard uncertainty of r
    {
      double sdd = 0, sd1 = 0;
      std::vector<std::string> used;
      for (std::size_t i = 0; i < opt.measured_distance_m.size(); ++i) {
        if (!opt.measured_distance_m[i]) continue;
        const double d = *opt.measured_distance_m[i];
        const double d1 = unit_displacement(runs[i], q_used, cpr);
        const double odo = d1 * input.wheel_radius_m;
        if (odo < kMinDisplacementM) {
          throw ConfigError(fmt::format(
              "{}: the run ends {:.3f} m from its start (odometry at the input's radius): too "
              "close to scale by a measured distance (at least {:g} m; drive a longer straight "
              "move, e.g. ground tx --traj line --length 2)",
              runs[i].name, odo, kMinDisplacementM));
        }
        if (d / odo > 1.25 || d / odo < 0.8) {
          throw ConfigError(fmt::format(
              "{}: measured distance {:g} m but the odometry says {:.3f} m at the input's radius "
              "{:g} m (a factor {:.3g}): the wrong log, the wrong marks, or the wrong robot.json",
              runs[i].name, d, odo, input.wheel_radius_m, d / odo));
        }
        sdd += d * d1;
        sd1 += d1 * d1;
        used.push_back(
            fmt::format("{} ({:g} m measured, {:.4f} m by odometry at the input's "
                        "radius)",
                        runs[i].name, d, odo));
      }
      if (sd1 > 0) {
        r0 = sdd / sd1;
        radius.value = r0;
        radius.sigma = opt.distance_sigma_m / std::sqrt(sd1);
        radius.identified = true;
        rel_r = radius.sigma / r0;
        res.robot.wheel_radius_m = r0;
        res.scale_source =
            fmt::format("wheel_radius_m from the measured distance{} of {} (+- {:g} m each)",
                        used.size() == 1 ? "" : "s", fmt::join(used, ", "), opt.distance_sigma_m);
      } else {
        res.scale_source = fmt::format(
            "wheel_radius_m = {:.6g} m kept from the input: the length scale (the mean of the two "
            "radii) is not in volts, counts and yaw; give --measured-distance (README \"Bring up "
            "a new robot\")",
            input.wheel_radius_m);
      }
      const AccelScale acc = accel_scale(parts, q_used, rad_per_count, period_s);
      res.accel_radius_m = acc.r;
      res.accel_radius_sigma_m = acc.sigma;
      res.accel_frames = acc.frames;
    }
    if (radius.identified) res.estimates.push_back(radius);
    const double rr = 2.0 * r0 / (1.0 + q), rl = q * rr;
    const double half = r0 / (a + b);
    Estimate ratio{"wheel_radius_ratio",
                   "1",
                   "effective radius of the left wheel / the right's",
                   1.0,
                   1.0,
                   0,
                   false,
                   ""};
    Estimate track{"half_track_m", "m", "R, half the effective wheel separation", half0, half0, 0,
                   false,          ""};
    if (ok) {
      const Eigen::Matrix2d c = fit.cov;  // of (a, b)
      const Eigen::RowVector2d gq(-b / (a * a), 1.0 / a);
      const Eigen::RowVector2d gr(-r0 / ((a + b) * (a + b)), -r0 / ((a + b) * (a + b)));
      ratio.value = q;
      ratio.sigma = std::sqrt((gq * c * gq.transpose())(0, 0));
      ratio.identified = true;
      track.value = half;
      // The fit's (at the scale r0) and the scale's, independent.
      track.sigma = std::hypot(std::sqrt((gr * c * gr.transpose())(0, 0)), rel_r * half);
      track.identified = true;
      res.robot.half_track_m = half;
    } else {
      const std::string why = !fit.why[0].empty() ? fit.why[0] : fit.why[1];
      ratio.why = track.why = fmt::format(
          "the yaw against the wheels does not separate them ({}); needs straight moves and "
          "turns on the spot (--traj ident)",
          why);
    }
    res.estimates.push_back(ratio);
    res.estimates.push_back(track);
    // ---- 2. dynamics ----
    // The dynamics at the (possibly measured) scale: the robot with its radius and track.
    RobotConfig work = input;
    work.wheel_radius_m = r0;
    work.half_track_m = res.robot.half_track_m;
    Model md{};
    md.r_l = ok ? rl : r0;
    md.r_r = ok ? rr : r0;
    md.half = res.robot.half_track_m;
    md.n = input.motor.gear_ratio;
    md.kt0 = input.motor.torque_constant_nm_a;
    md.kb0 = input.motor.backemf_constant_vs_rad;
    md.ra = input.motor.resistance_ohm;
    md.md = input.mass_kg * input.com_offset_m;
    md.meff0 = work.effective_mass_kg();
    md.ieff0 = work.effective_inertia_kgm2();
    md.ticks =
        std::max(1, static_cast<int>(std::lround(static_cast<double>(input.telemetry_period_ms) /
                                                 std::max<int>(1, input.control_period_ms))));
    std::vector<double> x = {1.0, 1.0, 1.0, 1.0, 1.0, 1.0};
    const std::vector<double> x_in = {1.0, 1.0, 1.0, 1.0, 0.0, 0.0};
    ceres::Problem problem2;
    const double wsigma = rad_per_count;  // nominal: one count
    for (const Stretch& s : parts) {
      if (s.end - s.begin < 4) continue;
      const int nres = static_cast<int>(2 * (s.end - s.begin - 2));
      auto* fn = new StretchResidual{&md, s, period_s, 1.0 / wsigma};
      fn->cpr = cpr;
      problem2.AddResidualBlock(
          new ceres::AutoDiffCostFunction<StretchResidual, ceres::DYNAMIC, kDyn>(fn, nres), nullptr,
          x.data());
    }
    for (int i = 0; i < 4; ++i) {
      problem2.SetParameterLowerBound(x.data(), i, 0.2);
      problem2.SetParameterUpperBound(x.data(), i, 5.0);
    }
    problem2.SetParameterLowerBound(x.data(), 4, 0.0);
    problem2.SetParameterUpperBound(x.data(), 4, 1000.0);
    problem2.SetParameterLowerBound(x.data(), 5, 0.0);
    problem2.SetParameterUpperBound(x.data(), 5, 1000.0);
    const std::vector<std::string> names = {"motor_scale_left",    "motor_scale_right",
                                            "effective_mass_kg",   "effective_inertia_kgm2",
                                            "coulomb_friction_nm", "viscous_friction_nms"};
    const Fit f2 = solve(problem2, x.data(), kDyn, {1.0, 1.0, 1.0, 1.0, 1.0, 1.0}, x_in, names, 2);
    res.wheel_rms_rad = f2.rms * wsigma;
    res.wheel_residuals = f2.residuals;
    const double unit[kDyn] = {1.0, 1.0, md.meff0, md.ieff0, kTauUnit, kViscUnit};
    const char* units[kDyn] = {"1", "1", "kg", "kg m^2", "N m", "N m s/rad"};
    const char* docs[kDyn] = {"left motor's K_T and K_b / the input's",
                              "right motor's K_T and K_b / the input's",
                              "m + 2 N^2 J_m / r^2 (what the law's mass is)",
                              "I_c + m d^2 + 2 N^2 J_m R^2 / r^2",
                              "Coulomb friction per wheel (not in robot.json: the law has none)",
                              "viscous friction per wheel (not in robot.json)"};
    for (int i = 0; i < kDyn; ++i) {
      Estimate e{names[i], units[i], docs[i], x_in[i] * unit[i], x[i] * unit[i], 0, false, ""};
      if (i == 2) e.input = input.effective_mass_kg();
      if (i == 3) e.input = input.effective_inertia_kgm2();
      if (f2.why[i].empty()) {
        e.identified = true;
        e.sigma = std::sqrt(std::max(0.0, f2.cov(i, i))) * unit[i];
        // m_eff r^2 is what the wheel angles see: r's uncertainty, twice, on top.
        if (i == 2) e.sigma = std::hypot(e.sigma, 2.0 * rel_r * e.value);
      } else {
        e.why = f2.why[i];
        e.value = e.input;
      }
      res.estimates.push_back(e);
    }
  }

  // ---- the robot with the identified values ----
  RobotConfig& out = res.robot;
  const auto* ml = res.find("motor_scale_left");
  const auto* mr = res.find("motor_scale_right");
  if (ml->identified && mr->identified) {
    const double k = 0.5 * (ml->value + mr->value);
    out.motor.torque_constant_nm_a = input.motor.torque_constant_nm_a * k;
    out.motor.backemf_constant_vs_rad = input.motor.backemf_constant_vs_rad * k;
  }
  const double nj = 2.0 * out.motor.gear_ratio * out.motor.gear_ratio *
                    out.motor.rotor_inertia_kgm2 / (out.wheel_radius_m * out.wheel_radius_m);
  if (const auto* m = res.find("effective_mass_kg"); m->identified) {
    out.mass_kg = m->value - nj;
    if (!(out.mass_kg > 0)) {
      res.unsafe.push_back(fmt::format(
          "mass_kg = {:.4g} kg: the effective mass {:.4g} kg is less than the rotors' reflected "
          "2 N^2 J_m / r^2 = {:.4g} kg (motor.rotor_inertia_kgm2 too large?)",
          out.mass_kg, m->value, nj));
    }
  }
  if (const auto* i = res.find("effective_inertia_kgm2"); i->identified) {
    out.inertia_kgm2 = i->value - out.mass_kg * out.com_offset_m * out.com_offset_m -
                       nj * out.half_track_m * out.half_track_m;
    if (!(out.inertia_kgm2 > 0)) {
      res.unsafe.push_back(fmt::format(
          "inertia_kgm2 = {:.4g} kg m^2: the effective inertia {:.4g} is less than m d^2 + "
          "2 N^2 J_m R^2 / r^2",
          out.inertia_kgm2, i->value));
    }
  }
  try {
    (void)to_wire(out);
  } catch (const ConfigError& e) {
    res.unsafe.push_back(e.what());
  }
  const Estimate* rad = res.find("wheel_radius_m");
  res.kept.clear();
  if (!rad) res.kept.push_back(res.scale_source);
  res.kept.insert(
      res.kept.end(),
      {
          fmt::format(
              "motor.resistance_ohm = {:.6g} ohm and gear_ratio = {:.6g}: only K_T / R_a and "
              "N K_b act on the motion (the fit scales K_T and K_b)",
              input.motor.resistance_ohm, input.motor.gear_ratio),
          fmt::format("motor.rotor_inertia_kgm2 = {:.6g} and com_offset_m = {:.6g} m: the fit sees "
                      "the effective mass and inertia, not how they split",
                      input.motor.rotor_inertia_kgm2, input.com_offset_m),
          "the wheel-radius ratio and each motor's own scale are reported, not written: SET_PARAMS "
          "carries one wheel radius and one motor (PROTOCOL.md 7.5); the robot.json gets the mean",
      });
  return res;
}

}  // namespace ground::ident

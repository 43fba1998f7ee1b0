#include "replay_plot.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>

#include <fmt/core.h>

#include "ground/svg.hpp"

namespace ground::cli::replay {
namespace {

constexpr double kNan = std::numeric_limits<double>::quiet_NaN();
const Eigen::Vector2d kGap{kNan, kNan};

// Colours: the reference is a wide light band (solid, so the legend shows it as drawn), the
// robot a thin saturated line over it; two runs are blue and orange (colour-blind safe).
struct Palette {
  const char* reference;
  const char* actual;
  const char* error;
};
constexpr Palette kSingle = {"#b9d3ec", "#d62728", "#d62728"};
constexpr Palette kComparePalettes[2] = {{"#b9d3ec", "#1f5fa8", "#1f5fa8"},
                                         {"#fdd3ad", "#e8590c", "#e8590c"}};

// One telemetry frame with a reference, in the error panels' terms.
struct TrackPoint {
  double t_host = 0;  // [s] host time (the log's clock)
  double t = 0;       // [s] panel time (trajectory time, later segments continued)
  Eigen::Vector2d ref = Eigen::Vector2d::Zero(), c = Eigen::Vector2d::Zero();
  double along = 0, cross = 0;  // C - p_r in the reference's frame [m] (+ ahead, + left)
  double heading = kNan;        // [rad] direction of the reference velocity (NaN at rest)
  bool saturated = false;
};

// What one run contributes to the figure, in plot coordinates.
struct RunCurves {
  std::vector<Eigen::Vector2d>
      reference;                        // p_r at each telemetry while RUNNING, NaN between segments
  std::vector<Eigen::Vector2d> actual;  // the estimated controlled point C, every telemetry frame
  std::vector<Eigen::Vector2d> error;   // (time [s], |C - p_r| [m])
  std::vector<TrackPoint> track;        // every frame with a reference (NaN t between segments)
  std::optional<double> start_heading;  // [rad] robot heading at the first frame
};

// Time on the error plot: the robot's trajectory time in the first segment; later segments
// (a resumed run restarts its trajectory time at 0) continue on the host clock, so the axis is
// one monotonic run time.
RunCurves curves_of(const LogAnalysis& a) {
  RunCurves c;
  const std::vector<TelemetryPoint>& pts = a.points;
  bool first = true;
  double host_zero = 0, offset = 0, prev_tt = -1e300;
  bool prev_had_ref = false;
  double last_heading = kNan;
  std::optional<std::uint32_t> session;
  auto track_gap = [&] {
    TrackPoint g;
    g.t = kNan;
    c.track.push_back(g);
  };
  for (const TelemetryPoint& p : pts) {
    if (session && p.session != *session) {
      // A new session: the robot's odometry restarted at the origin, so do not join the poses.
      c.actual.push_back(kGap);
      c.reference.push_back(kGap);
    }
    session = p.session;
    c.actual.emplace_back(p.cx, p.cy);
    if (!c.start_heading) c.start_heading = p.tm.theta;
    if (!p.has_ref) {
      if (prev_had_ref) {
        c.error.push_back(kGap);
        c.reference.push_back(kGap);
        track_gap();
      }
      prev_had_ref = false;
      continue;
    }
    const double tt = p.tm.traj_time_s;
    if (first) {
      host_zero = p.t_s - tt;
      first = false;
    } else if (tt < prev_tt - 1e-6) {
      // A new segment: its trajectory time starts over.
      offset = (p.t_s - host_zero) - tt;
      c.error.push_back(kGap);
      c.reference.push_back(kGap);
      track_gap();
    } else if (tt - prev_tt > 0.5) {
      c.error.push_back(kGap);  // telemetry lost for a while: do not draw across it
      track_gap();
    }
    prev_tt = tt;
    prev_had_ref = true;
    c.reference.emplace_back(p.ref_x, p.ref_y);
    c.error.emplace_back(tt + offset, p.err_m);
    TrackPoint k;
    k.t_host = p.t_s;
    k.t = tt + offset;
    k.ref = {p.ref_x, p.ref_y};
    k.c = {p.cx, p.cy};
    const double speed = std::hypot(p.ref_vx, p.ref_vy);
    if (speed > 1e-4) last_heading = k.heading = std::atan2(p.ref_vy, p.ref_vx);
    // At rest (the end of the reference) the frame is the last one it moved in.
    const double h = std::isfinite(k.heading) ? k.heading : last_heading;
    const Eigen::Vector2d e = k.c - k.ref;
    if (std::isfinite(h)) {
      k.along = e.x() * std::cos(h) + e.y() * std::sin(h);
      k.cross = -e.x() * std::sin(h) + e.y() * std::cos(h);
    } else {
      k.along = k.cross = kNan;
    }
    k.saturated = (p.tm.flags & RL_TF_SATURATED) != 0;
    c.track.push_back(k);
  }
  return c;
}

// The magnification of the deviation drawn along the path: the largest 1, 2 or 5 x 10^n
// (at least 1) with k * max_dev at most a tenth of the path's size, so the largest deviation
// is clearly visible and stays beside the path.
double magnification_for(double max_dev_m, double path_size_m) {
  if (!(max_dev_m > 0) || !(path_size_m > 0)) return 1.0;
  const double raw = 0.1 * path_size_m / max_dev_m;
  if (raw < 1) return 1.0;
  const double mag = std::pow(10.0, std::floor(std::log10(raw) + 1e-12));
  const double f = raw / mag;
  return (f >= 5 ? 5.0 : f >= 2 ? 2.0 : 1.0) * mag;
}

std::string times_text(double k) {
  return fmt::format("\u00d7{:g}", k);
}

// A corner of the reference: the middle of a turn between straight stretches. A path that
// turns most of the time (a circle, a figure-eight) has none.
std::vector<double> corner_times(const std::vector<TrackPoint>& track) {
  std::vector<std::pair<double, double>> turns;  // [from, to] panel times
  double running = 0, turning = 0, prev_h = kNan, prev_t = kNan;
  double turn_from = kNan;
  double turn_to = 0;
  for (const TrackPoint& k : track) {
    if (!std::isfinite(k.t)) {
      prev_h = prev_t = kNan;
      continue;
    }
    if (std::isfinite(prev_t) && std::isfinite(k.heading) && std::isfinite(prev_h)) {
      const double dt = k.t - prev_t;
      running += dt;
      const double dpsi = std::remainder(k.heading - prev_h, 2 * M_PI);
      if (dt > 0 && std::fabs(dpsi) / dt > 0.05) {
        turning += dt;
        if (std::isnan(turn_from)) turn_from = prev_t;
        turn_to = k.t;
      } else if (!std::isnan(turn_from) && k.t - turn_to > 0.05) {
        turns.emplace_back(turn_from, turn_to);
        turn_from = kNan;
      }
    }
    if (std::isfinite(k.heading)) {
      prev_h = k.heading;
      prev_t = k.t;
    }
  }
  if (!std::isnan(turn_from)) turns.emplace_back(turn_from, turn_to);
  std::vector<double> out;
  if (!(running > 0) || turning > 0.6 * running) return out;
  for (const auto& [a, b] : turns) out.push_back(0.5 * (a + b));
  return out;
}

// At most max_points points, every k-th (NaN gaps kept): a path drawn at 20 k points is smooth.
std::vector<Eigen::Vector2d> thin(const std::vector<Eigen::Vector2d>& in, std::size_t max_points) {
  if (in.size() <= max_points) return in;
  const std::size_t k = (in.size() + max_points - 1) / max_points;
  std::vector<Eigen::Vector2d> out;
  out.reserve(in.size() / k + 16);
  for (std::size_t i = 0; i < in.size(); ++i) {
    if (!in[i].allFinite() || i % k == 0 || i + 1 == in.size()) out.push_back(in[i]);
  }
  return out;
}

// A time series reduced to the minimum and maximum of each of `buckets` time bins, so peaks
// survive on a long run.
std::vector<Eigen::Vector2d> envelope(const std::vector<Eigen::Vector2d>& in, std::size_t buckets) {
  if (in.size() <= 2 * buckets) return in;
  double t0 = std::numeric_limits<double>::infinity(), t1 = -t0;
  for (const auto& p : in) {
    if (p.allFinite()) {
      t0 = std::min(t0, p.x());
      t1 = std::max(t1, p.x());
    }
  }
  if (!(t1 > t0)) return in;
  const double w = (t1 - t0) / static_cast<double>(buckets);
  std::vector<Eigen::Vector2d> out;
  std::size_t i = 0;
  while (i < in.size()) {
    if (!in[i].allFinite()) {
      out.push_back(in[i++]);
      continue;
    }
    const auto bin = static_cast<long>((in[i].x() - t0) / w);
    Eigen::Vector2d lo = in[i], hi = in[i];
    std::size_t j = i;
    while (j < in.size() && in[j].allFinite() && static_cast<long>((in[j].x() - t0) / w) == bin) {
      if (in[j].y() < lo.y()) lo = in[j];
      if (in[j].y() > hi.y()) hi = in[j];
      ++j;
    }
    if (lo.x() <= hi.x()) {
      out.push_back(lo);
      if (hi != lo) out.push_back(hi);
    } else {
      out.push_back(hi);
      out.push_back(lo);
    }
    i = j;
  }
  return out;
}

// Width and height of a rendered svg::Plot document (its opening tag).
std::pair<double, double> doc_size(const std::string& doc) {
  auto attr = [&](const char* name) {
    const std::string key = std::string(" ") + name + "=\"";
    const std::size_t at = doc.find(key);
    if (at == std::string::npos) return 0.0;
    return std::strtod(doc.c_str() + at + key.size(), nullptr);
  };
  return {attr("width"), attr("height")};
}

// The document nested at (x, y) of an outer SVG: its <svg ...> opening tag gets x and y (and
// drops the namespace, inherited from the outer document).
std::string nested(std::string doc, double x, double y) {
  const std::string open = "<svg xmlns=\"http://www.w3.org/2000/svg\" ";
  if (doc.rfind(open, 0) == 0) {
    doc.replace(0, open.size(), fmt::format("<svg x=\"{:.1f}\" y=\"{:.1f}\" ", x, y));
  }
  return doc;
}

std::string short_name(const std::string& path) {
  return std::filesystem::path(path).filename().string();
}

std::string key_numbers(const LoadedLog& log) {
  const RunSummary& s = log.analysis.summary;
  const bool ran = std::any_of(log.analysis.points.begin(), log.analysis.points.end(),
                               [](const TelemetryPoint& p) { return p.has_ref; });
  std::string t = s.err_samples
                      ? fmt::format("rms {}, max {} after {:g} s", format_length(s.rms_err_m),
                                    format_length(s.max_err_m), log.options.settle_s)
                  : ran ? fmt::format("no error statistics: the run ended before t = {:g} s",
                                      log.options.settle_s)
                        : std::string("never running: no tracking error");
  if (s.h2_cost) t += fmt::format(" · J = {:.3g}", *s.h2_cost);
  t += fmt::format(" · {} telemetry frames over {:.1f} s", s.telemetry, s.duration_s);
  if (s.rx_decoder.crc_errors || s.rx_seq_gaps) {
    t += fmt::format(" · {} CRC errors, {} frames lost", s.rx_decoder.crc_errors, s.rx_seq_gaps);
  }
  if (s.segments > 1)
    t += fmt::format(" · {} segments (resumed; each in its own odometry frame)", s.segments);
  if (log.analysis.parse.torn_tail) t += " · torn tail";
  if (log.analysis.parse.corrupt_records)
    t += fmt::format(" · {} corrupt records", log.analysis.parse.corrupt_records);
  return t;
}

// Panel time of a host time (the nearest frame with a reference), or NaN when the host time is
// more than half a second outside the running part.
double panel_time(const std::vector<TrackPoint>& track, double t_host) {
  double best = kNan, dist = 0.5;
  for (const TrackPoint& k : track) {
    if (!std::isfinite(k.t)) continue;
    const double d = std::fabs(k.t_host - t_host);
    if (d <= dist) {
      dist = d;
      best = k.t;
    }
  }
  return best;
}

}  // namespace

std::string render_figure(const std::vector<const LoadedLog*>& logs) {
  const bool compare = logs.size() > 1;
  const double width = 1040, half = 520;
  std::vector<RunCurves> curves;
  for (const LoadedLog* l : logs) curves.push_back(curves_of(l->analysis));
  const std::string tag_of[2] = {compare ? "A " : "", "B "};

  // ---- path: reference as a wide translucent band, the robot as a thin line over it ----
  svg::Plot path("path of the controlled point C (true scale)");
  path.id("path").labels("x [m]", "y [m]").equal_axes().size(half, 500).legend_below();
  // B's reference is drawn only where it differs from A's (most comparisons share one).
  const bool same_ref = compare && logs[0]->analysis.samples == logs[1]->analysis.samples;
  auto reference_label = [&](std::size_t i) {
    return !compare   ? std::string("reference")
           : same_ref ? std::string("reference (A and B)")
                      : tag_of[i] + "reference";
  };
  for (std::size_t i = 0; i < logs.size(); ++i) {
    if (i == 1 && same_ref) continue;
    const Palette& pal = compare ? kComparePalettes[i] : kSingle;
    path.line(reference_label(i), thin(curves[i].reference, 20000),
              svg::LineStyle(pal.reference, 6.0));
  }
  for (std::size_t i = 0; i < logs.size(); ++i) {
    const Palette& pal = compare ? kComparePalettes[i] : kSingle;
    path.line(tag_of[i] + "robot (C, estimated)", thin(curves[i].actual, 20000),
              svg::LineStyle(pal.actual, 1.6, i == 1 ? "6 3" : ""));
  }
  if (!curves[0].actual.empty()) {
    // The start a hollow ring with the robot's heading, the end a small filled square: on a
    // closed path, where the end is the start, both stay visible.
    path.marker("start", curves[0].actual.front(),
                svg::MarkerStyle("#2ca02c", svg::Shape::kRing, curves[0].start_heading, 9.0));
    for (std::size_t i = 0; i < logs.size(); ++i) {
      if (curves[i].actual.empty()) continue;
      path.marker(tag_of[i] + "end", curves[i].actual.back(),
                  svg::MarkerStyle(compare ? kComparePalettes[i].actual : "#222222",
                                   svg::Shape::kSquare, std::nullopt, 3.5));
    }
  }

  // ---- the deviation magnified: p_r + k (C - p_r) after settling, k a round factor ----
  double max_dev = 0;
  double rx0 = std::numeric_limits<double>::infinity(), rx1 = -rx0, ry0 = rx0, ry1 = -rx0;
  for (std::size_t i = 0; i < logs.size(); ++i) {
    const double settle = logs[i]->options.settle_s;
    for (const TrackPoint& k : curves[i].track) {
      if (!std::isfinite(k.t)) continue;
      rx0 = std::min(rx0, k.ref.x());
      rx1 = std::max(rx1, k.ref.x());
      ry0 = std::min(ry0, k.ref.y());
      ry1 = std::max(ry1, k.ref.y());
      if (k.t >= settle) max_dev = std::max(max_dev, (k.c - k.ref).norm());
    }
  }
  const double path_size = std::isfinite(rx0) ? std::max(rx1 - rx0, ry1 - ry0) : 0.0;
  const double mag = magnification_for(max_dev, path_size);
  const double settle0 = logs[0]->options.settle_s;
  svg::Plot zoom(fmt::format("deviation magnified {} (from t = {:g} s)", times_text(mag), settle0));
  zoom.id("zoom").labels("x [m]", "y [m]").equal_axes().size(half, 500).legend_below();
  for (std::size_t i = 0; i < logs.size(); ++i) {
    if (i == 1 && same_ref) continue;
    const Palette& pal = compare ? kComparePalettes[i] : kSingle;
    zoom.line(reference_label(i), thin(curves[i].reference, 20000),
              svg::LineStyle(pal.reference, 6.0));
  }
  for (std::size_t i = 0; i < logs.size(); ++i) {
    const Palette& pal = compare ? kComparePalettes[i] : kSingle;
    const double settle = logs[i]->options.settle_s;
    std::vector<Eigen::Vector2d> m;
    for (const TrackPoint& k : curves[i].track) {
      if (!std::isfinite(k.t)) {
        if (!m.empty() && m.back().allFinite()) m.push_back(kGap);
        continue;
      }
      if (k.t < settle) continue;
      m.push_back(k.ref + mag * (k.c - k.ref));
    }
    zoom.line(fmt::format("{}robot, deviation {} (p_r + {:g} (C - p_r))", tag_of[i],
                          times_text(mag), mag),
              thin(m, 20000), svg::LineStyle(pal.actual, 1.6, i == 1 ? "6 3" : ""));
    zoom.tag(
        i == 0 ? "robot" : "robot-b",
        fmt::format(R"(data-magnification="{:g}" data-max-deviation-m="{:.9g}")", mag, max_dev));
  }

  // ---- error over time, in mm unless it reaches half a metre ----
  double worst = 0, worst_settled = 0, t_lo = std::numeric_limits<double>::infinity();
  double t_hi = -t_lo;
  for (std::size_t i = 0; i < logs.size(); ++i) {
    for (const TrackPoint& k : curves[i].track) {
      if (!std::isfinite(k.t)) continue;
      const double e = (k.c - k.ref).norm();
      worst = std::max(worst, e);
      if (k.t >= logs[i]->options.settle_s) worst_settled = std::max(worst_settled, e);
      t_lo = std::min(t_lo, k.t);
      t_hi = std::max(t_hi, k.t);
    }
  }
  const bool mm = worst < 0.5;
  const double scale = mm ? 1e3 : 1.0;
  const char* unit = mm ? "mm" : "m";
  // A start-up transient many times the settled error would flatten the trace: the axes then
  // end a little above the settled error and the title says what is off scale.
  const bool clip = worst_settled > 0 && worst > 3 * worst_settled;
  const double y_top = clip ? 1.6 * worst_settled * scale : kNan;
  std::string clip_note =
      clip ? fmt::format(" · before {:g} s up to {}, off scale", settle0, format_length(worst))
           : "";
  svg::Plot err("tracking error |C - p_r|" + clip_note);
  err.id("error")
      .labels("trajectory time [s]", fmt::format("error [{}]", unit))
      .size(width, 330)
      .legend_below();
  if (clip) err.y_range(0, y_top);
  if (std::isfinite(t_lo)) {
    err.line("", {{t_lo, 0.0}}, svg::LineStyle("#ffffff", 0.0, "", 0.0));  // the axis starts at 0
  }
  svg::Plot track("along-track and cross-track error (C - p_r in the reference's frame)" +
                  clip_note);
  track.id("track")
      .labels("trajectory time [s]", fmt::format("error [{}] (+ ahead, + left)", unit))
      .size(width, 330)
      .legend_below();
  if (clip) track.y_range(-y_top, y_top);
  if (std::isfinite(t_lo) && std::isfinite(t_hi)) {
    track.line("", {{t_lo, 0.0}, {t_hi, 0.0}}, svg::LineStyle("#888888", 0.8));
  }

  // Events first, under the traces: saturation periods, corners, resends, lost frames, robot
  // events, warnings.
  const char* kCornerColor = "#7f7f7f";
  const char* kResendColor = "#9467bd";
  const char* kLostColor = "#8c564b";
  const char* kEventColor = "#e377c2";
  const char* kWarnColor = "#bcbd22";
  std::size_t n_corner = 0, n_resend = 0, n_lost = 0, n_event = 0, n_warn = 0;
  double saturated_s = 0;
  for (std::size_t i = 0; i < logs.size(); ++i) {
    const std::vector<TrackPoint>& tr = curves[i].track;
    const std::string who = tag_of[i];
    // Saturation: bands over the frames flagged saturated.
    double from = kNan, last_t = 0;
    auto close_band = [&] {
      if (std::isnan(from)) return;
      const double to = std::max(last_t, from + 0.01);
      for (svg::Plot* pl : {&err, &track}) pl->band(from, to, "#ff7f0e", 0.18, "saturated");
      saturated_s += to - from;
      from = kNan;
    };
    for (const TrackPoint& k : tr) {
      if (!std::isfinite(k.t) || !k.saturated) {
        close_band();
        continue;
      }
      if (std::isnan(from)) from = k.t;
      last_t = k.t;
    }
    close_band();
    if (i == 0 || !same_ref) {
      for (double t : corner_times(tr)) {
        for (svg::Plot* pl : {&err, &track})
          pl->vline(t, svg::LineStyle(kCornerColor, 1.0, "3 3"), "corner", "corner");
        ++n_corner;
      }
    }
    for (const RunEvent& e : logs[i]->analysis.events) {
      const double t = panel_time(tr, e.t_s);
      if (!std::isfinite(t)) continue;
      const char* color = e.kind == "resend"        ? kResendColor
                          : e.kind == "frames_lost" ? kLostColor
                                                    : kEventColor;
      (e.kind == "resend" ? n_resend : e.kind == "frames_lost" ? n_lost : n_event)++;
      for (svg::Plot* pl : {&err, &track})
        pl->vline(t, svg::LineStyle(color, 1.2), e.kind, who + e.text);
    }
    for (const nlohmann::json& n : logs[i]->analysis.notes) {
      if (n.value("level", std::string("info")) == "info") continue;
      const double t = panel_time(tr, n.value("t_s", 0.0));
      if (!std::isfinite(t)) continue;
      ++n_warn;
      for (svg::Plot* pl : {&err, &track})
        pl->vline(t, svg::LineStyle(kWarnColor, 1.6), "warning",
                  who + n.value("text", std::string()));
    }
  }

  for (std::size_t i = 0; i < logs.size(); ++i) {
    const Palette& pal = compare ? kComparePalettes[i] : kSingle;
    std::vector<Eigen::Vector2d> e = envelope(curves[i].error, 3000);
    for (auto& p : e) p.y() *= scale;
    err.line(tag_of[i] + (compare ? "error (estimated)" : "error (estimated)"), std::move(e),
             svg::LineStyle(pal.error, 1.4, i == 1 ? "6 3" : ""));
    std::vector<Eigen::Vector2d> along, cross;
    for (const TrackPoint& k : curves[i].track) {
      along.emplace_back(k.t, k.along * scale);
      cross.emplace_back(k.t, k.cross * scale);
    }
    const char* along_color[2] = {"#1f77b4", "#1f5fa8"};
    const char* cross_color[2] = {"#d62728", "#e8590c"};
    track.line(tag_of[i] + "along-track", envelope(along, 3000),
               svg::LineStyle(along_color[i], 1.3, i == 1 ? "6 3" : ""));
    track.line(tag_of[i] + "cross-track", envelope(cross, 3000),
               svg::LineStyle(cross_color[i], 1.3, i == 1 ? "2 2" : "6 2"));
  }
  // The RMS lines over the traces, dark and labelled at their right end.
  const char* kRmsColor[2] = {"#111111", "#6a3d00"};
  for (std::size_t i = 0; i < logs.size(); ++i) {
    const RunSummary& s = logs[i]->analysis.summary;
    if (!s.err_samples || !std::isfinite(t_hi)) continue;
    const double settle = logs[i]->options.settle_s;
    const double y = s.rms_err_m * scale;
    const double x0 = std::max(settle, t_lo);
    err.line(fmt::format("{}rms after {:g} s (estimated): {}", tag_of[i], settle,
                         format_length(s.rms_err_m)),
             {{x0, y}, {t_hi, y}}, svg::LineStyle(kRmsColor[i], 2.0, i == 1 ? "8 3" : ""));
    err.tag(i == 0 ? "rms" : "rms-b", fmt::format(R"(data-rms-m="{:.9g}")", s.rms_err_m));
    err.text(fmt::format("{}rms {}", tag_of[i], format_length(s.rms_err_m)), {t_hi, y},
             kRmsColor[i], "end", -5, i == 0 ? "rms-label" : "rms-b-label");
    if (const auto truth = recorded_true_error(*logs[i])) {
      const double yt = truth->first * scale;
      err.line(fmt::format("{}rms after {:g} s (true, emulator): {}", tag_of[i], settle,
                           format_length(truth->first)),
               {{x0, yt}, {t_hi, yt}}, svg::LineStyle(kRmsColor[i], 2.0, "2 2"));
      err.tag(i == 0 ? "true-rms" : "true-rms-b",
              fmt::format(R"(data-rms-m="{:.9g}")", truth->first));
      err.text(fmt::format("{}true rms {}", tag_of[i], format_length(truth->first)), {x0, yt},
               kRmsColor[i], "start", -5, i == 0 ? "true-rms-label" : "true-rms-b-label");
    }
  }
  if (std::isfinite(t_hi) && worst > 0) {
    if (settle0 > t_lo && settle0 < t_hi) {
      err.vline(settle0, svg::LineStyle("#777777", 1.0, "4 4"), "settle");
      err.legend_entry(fmt::format("settling ends ({:g} s)", settle0),
                       svg::LineStyle("#777777", 1.0, "4 4"));
    }
  }
  for (svg::Plot* pl : {&err, &track}) {
    if (saturated_s > 0)
      pl->legend_entry(fmt::format("saturated ({:.1f} s)", saturated_s),
                       svg::LineStyle("#ff7f0e", 1.0, "", 0.35), true);
    if (n_corner)
      pl->legend_entry(fmt::format("corner ({})", n_corner),
                       svg::LineStyle(kCornerColor, 1.0, "3 3"));
    if (n_resend)
      pl->legend_entry(fmt::format("samples resent ({})", n_resend),
                       svg::LineStyle(kResendColor, 1.2));
    if (n_lost)
      pl->legend_entry(fmt::format("frames lost ({})", n_lost), svg::LineStyle(kLostColor, 1.2));
    if (n_event)
      pl->legend_entry(fmt::format("robot event ({})", n_event), svg::LineStyle(kEventColor, 1.2));
    if (n_warn)
      pl->legend_entry(fmt::format("warning ({})", n_warn), svg::LineStyle(kWarnColor, 1.6));
  }

  // ---- the page: a header, then the two panels ----
  const std::string path_doc = path.render(), zoom_doc = zoom.render(), err_doc = err.render(),
                    track_doc = track.render();
  const auto [pw, ph] = doc_size(path_doc);
  const auto [zw, zh] = doc_size(zoom_doc);
  const auto [ew, eh] = doc_size(err_doc);
  const auto [tw, th] = doc_size(track_doc);
  const double total_w = std::max({pw + zw, ew, tw, width});
  const double row_h = std::max(ph, zh);
  // Header lines, wrapped at their " · " separators to the page width (12 px Helvetica averages
  // about 6.6 px a character; the 17 px bold title about 10).
  struct Line {
    std::string text, color;
    bool title;
  };
  std::vector<Line> lines;
  auto add_wrapped = [&](const std::string& text, const std::string& color,
                         const std::string& indent) {
    const auto max_chars = static_cast<std::size_t>((total_w - 48) / 6.6);
    std::string line;
    std::size_t from = 0;
    while (from <= text.size()) {
      std::size_t to = text.find(" · ", from);
      const std::string piece =
          text.substr(from, to == std::string::npos ? std::string::npos : to - from);
      if (!line.empty() && line.size() + 3 + piece.size() > max_chars) {
        lines.push_back({line, color, false});
        line = indent + piece;
      } else {
        line += (line.empty() ? "" : " · ") + piece;
      }
      if (to == std::string::npos) break;
      from = to + std::string(" · ").size();
    }
    if (!line.empty()) lines.push_back({line, color, false});
  };
  if (compare) {
    lines.push_back({"A vs B: " + short_name(logs[0]->path) + " and " + short_name(logs[1]->path),
                     "#000", true});
    for (std::size_t i = 0; i < 2; ++i) {
      lines.push_back({fmt::format("{}: {}", i == 0 ? "A" : "B", run_title(*logs[i])),
                       kComparePalettes[i].actual, false});
      add_wrapped(key_numbers(*logs[i]), "#555", "");
    }
  } else {
    lines.push_back({run_title(*logs[0]), "#000", true});
    add_wrapped(short_name(logs[0]->path) + " · " + key_numbers(*logs[0]), "#555", "");
  }
  std::string head;
  double y = 8;
  for (const Line& l : lines) {
    y += l.title ? 20 : 17;
    head +=
        l.title
            ? fmt::format(
                  "<text x=\"24\" y=\"{:.0f}\" font-size=\"17\" font-weight=\"bold\">{}</text>\n",
                  y, svg::escape(l.text))
            : fmt::format("<text x=\"24\" y=\"{:.0f}\" fill=\"{}\">{}</text>\n", y, l.color,
                          svg::escape(l.text));
    if (l.title) y += 4;
  }
  const double header_h = y + 12;
  const double total_h = header_h + row_h + eh + th;
  std::string out = fmt::format(
      "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{0:.0f}\" height=\"{1:.0f}\" viewBox=\"0 "
      "0 {0:.0f} {1:.0f}\" "
      "font-family=\"Helvetica, Arial, sans-serif\" font-size=\"12\">\n"
      "<rect width=\"{0:.0f}\" height=\"{1:.0f}\" fill=\"#fff\"/>\n",
      total_w, total_h);
  out += head;
  out += nested(path_doc, 0, header_h);
  out += nested(zoom_doc, pw, header_h);
  out += nested(err_doc, 0, header_h + row_h);
  out += nested(track_doc, 0, header_h + row_h + eh);
  out += "</svg>\n";
  return out;
}

}  // namespace ground::cli::replay

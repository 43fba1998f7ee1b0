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

// What one run contributes to the figure, in plot coordinates.
struct RunCurves {
  std::vector<Eigen::Vector2d>
      reference;                        // p_r at each telemetry while RUNNING, NaN between segments
  std::vector<Eigen::Vector2d> actual;  // the estimated controlled point C, every telemetry frame
  std::vector<Eigen::Vector2d> error;   // (time [s], |C - p_r| [m])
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
  std::optional<std::uint32_t> session;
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
    } else if (tt - prev_tt > 0.5) {
      c.error.push_back(kGap);  // telemetry lost for a while: do not draw across it
    }
    prev_tt = tt;
    prev_had_ref = true;
    c.reference.emplace_back(p.ref_x, p.ref_y);
    c.error.emplace_back(tt + offset, p.err_m);
  }
  return c;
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

}  // namespace

std::string render_figure(const std::vector<const LoadedLog*>& logs) {
  const bool compare = logs.size() > 1;
  const double width = 780;
  std::vector<RunCurves> curves;
  for (const LoadedLog* l : logs) curves.push_back(curves_of(l->analysis));

  // ---- path: reference as a wide translucent band, the robot as a thin line over it ----
  svg::Plot path("path of the controlled point C");
  path.id("path").labels("x [m]", "y [m]").equal_axes().size(width, 580);
  // B's reference is drawn only where it differs from A's (most comparisons share one).
  const bool same_ref = compare && logs[0]->analysis.samples == logs[1]->analysis.samples;
  for (std::size_t i = 0; i < logs.size(); ++i) {
    if (i == 1 && same_ref) continue;
    const Palette& pal = compare ? kComparePalettes[i] : kSingle;
    const std::string label = !compare   ? "reference"
                              : same_ref ? "reference (A and B)"
                              : i == 0   ? "A reference"
                                         : "B reference";
    path.line(label, thin(curves[i].reference, 20000), svg::LineStyle(pal.reference, 6.0));
  }
  for (std::size_t i = 0; i < logs.size(); ++i) {
    const Palette& pal = compare ? kComparePalettes[i] : kSingle;
    const std::string label =
        compare ? std::string(i == 0 ? "A robot (C, estimated)" : "B robot (C, estimated)")
                : std::string("robot (C, estimated)");
    path.line(label, thin(curves[i].actual, 20000),
              svg::LineStyle(pal.actual, 1.6, i == 1 ? "6 3" : ""));
  }
  if (!curves[0].actual.empty()) {
    // The start with the robot's heading; the end as a cross, which leaves the start visible
    // when a closed path ends where it began.
    path.marker("start", curves[0].actual.front(),
                svg::MarkerStyle("#2ca02c", svg::Shape::kCircle, curves[0].start_heading, 5.5));
    for (std::size_t i = 0; i < logs.size(); ++i) {
      if (curves[i].actual.empty()) continue;
      path.marker(compare ? std::string(i == 0 ? "A end" : "B end") : std::string("end"),
                  curves[i].actual.back(),
                  svg::MarkerStyle(compare ? kComparePalettes[i].actual : "#222222",
                                   svg::Shape::kCross, std::nullopt, 5.0));
    }
  }

  // ---- error over time, in mm unless it reaches half a metre ----
  double worst = 0, t_lo = std::numeric_limits<double>::infinity();
  for (const auto& c : curves) {
    for (const auto& p : c.error) {
      if (p.allFinite()) {
        worst = std::max(worst, p.y());
        t_lo = std::min(t_lo, p.x());
      }
    }
  }
  const bool mm = worst < 0.5;
  const double scale = mm ? 1e3 : 1.0;
  svg::Plot err("tracking error |C - p_r|");
  err.id("error").labels("trajectory time [s]", mm ? "error [mm]" : "error [m]").size(width, 320);
  if (std::isfinite(t_lo)) {
    err.line("", {{t_lo, 0.0}}, svg::LineStyle("#ffffff", 0.0, "", 0.0));  // the axis starts at 0
  }
  for (std::size_t i = 0; i < logs.size(); ++i) {
    const Palette& pal = compare ? kComparePalettes[i] : kSingle;
    std::vector<Eigen::Vector2d> e = envelope(curves[i].error, 3000);
    for (auto& p : e) p.y() *= scale;
    err.line(compare ? std::string(i == 0 ? "A error" : "B error") : std::string("error"),
             std::move(e), svg::LineStyle(pal.error, 1.4, i == 1 ? "6 3" : ""));
  }
  double t_hi = -std::numeric_limits<double>::infinity();
  for (const auto& c : curves) {
    for (const auto& p : c.error) {
      if (p.allFinite()) t_hi = std::max(t_hi, p.x());
    }
  }
  for (std::size_t i = 0; i < logs.size(); ++i) {
    const RunSummary& s = logs[i]->analysis.summary;
    if (!s.err_samples || !std::isfinite(t_hi)) continue;
    const Palette& pal = compare ? kComparePalettes[i] : kSingle;
    const double settle = logs[i]->options.settle_s;
    const double y = s.rms_err_m * scale;
    err.line(fmt::format("{}rms after {:g} s: {}", compare ? (i == 0 ? "A " : "B ") : "", settle,
                         format_length(s.rms_err_m)),
             {{std::max(settle, t_lo), y}, {t_hi, y}}, svg::LineStyle(pal.error, 1.2, "2 3", 0.9));
  }
  if (std::isfinite(t_hi) && worst > 0) {
    const double settle = logs[0]->options.settle_s;
    if (settle > t_lo && settle < t_hi) {
      err.line(fmt::format("settling ends ({:g} s)", settle),
               {{settle, 0.0}, {settle, worst * scale}}, svg::LineStyle("#777777", 1.0, "4 4"));
    }
  }

  // ---- the page: a header, then the two panels ----
  const std::string path_doc = path.render(), err_doc = err.render();
  const auto [pw, ph] = doc_size(path_doc);
  const auto [ew, eh] = doc_size(err_doc);
  const double total_w = std::max({pw, ew, width});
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
  const double total_h = header_h + ph + eh;
  std::string out = fmt::format(
      "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{0:.0f}\" height=\"{1:.0f}\" viewBox=\"0 "
      "0 {0:.0f} {1:.0f}\" "
      "font-family=\"Helvetica, Arial, sans-serif\" font-size=\"12\">\n"
      "<rect width=\"{0:.0f}\" height=\"{1:.0f}\" fill=\"#fff\"/>\n",
      total_w, total_h);
  out += head;
  out += nested(path_doc, 0, header_h);
  out += nested(err_doc, 0, header_h + ph);
  out += "</svg>\n";
  return out;
}

}  // namespace ground::cli::replay

// A small native SVG plot writer: polylines in data coordinates, optional equal axis scales
// (paths in metres), axes with "nice" ticks (1, 2, 5 x 10^k) and a light grid, axis labels,
// a title, a legend and point markers (start/end, with an optional heading arrow).
// Pure: render() returns the document; the caller writes it.
//
//   svg::Plot plot("circle, radius 0.5 m");
//   plot.labels("x [m]", "y [m]").equal_axes();
//   plot.line("reference", points, {"#1f77b4", 2.0});
//   plot.marker("start", points.front(), {"#2ca02c", svg::Shape::kCircle, 0.0});
//   std::string doc = plot.render();
//
// A NaN point breaks a polyline (a gap, e.g. lost telemetry).
#pragma once

#include <Eigen/Core>

#include <limits>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace ground::svg {

struct LineStyle {
  LineStyle(std::string color_ = "#1f77b4", double width = 1.5, std::string dash_ = {},
            double opacity_ = 1.0)
      : color(std::move(color_)), width_px(width), dash(std::move(dash_)), opacity(opacity_) {}
  std::string color;  // any SVG colour
  double width_px;
  std::string dash;  // SVG stroke-dasharray, "" = solid (e.g. "6 4")
  double opacity;
};

// kRing: a hollow circle (its colour is the stroke), which leaves what is under it visible.
enum class Shape { kCircle, kSquare, kTriangle, kCross, kRing };

struct MarkerStyle {
  MarkerStyle(std::string color_ = "#2ca02c", Shape shape_ = Shape::kCircle,
              std::optional<double> heading = std::nullopt, double size = 6.0)
      : color(std::move(color_)), shape(shape_), heading_rad(heading), size_px(size) {}
  std::string color;
  Shape shape;
  std::optional<double> heading_rad;  // draw an arrow in this direction (data frame)
  double size_px;
};

// Tick spacing: 1, 2 or 5 x 10^k giving about `target` intervals over span (span > 0).
double nice_step(double span, int target = 6);
// XML-escapes &, <, >, " and '.
std::string escape(std::string_view text);

class Plot {
 public:
  explicit Plot(std::string title = {}) : title_(std::move(title)) {}

  Plot& labels(std::string x_label, std::string y_label);
  // Same scale on both axes (one metre is as long in x as in y).
  Plot& equal_axes(bool on = true);
  Plot& size(double width_px, double height_px);
  Plot& line(std::string label, std::vector<Eigen::Vector2d> points, LineStyle style = {});
  Plot& marker(std::string label, const Eigen::Vector2d& at, MarkerStyle style = {});
  // Gives the last line (or, with no line yet, nothing) an id (prefixed: "<prefix>-<id>") and
  // optional extra attributes (e.g. data-magnification="100"): its polylines are drawn in a
  // <g> with them, so a reader of the document can find the series.
  Plot& tag(std::string id, std::string attrs = {});
  // A vertical line across the plot area at data x (an event), under the lines, with the class
  // "<prefix>-<cls>" and a tooltip title.
  Plot& vline(double x, LineStyle style, std::string cls = {}, std::string title = {});
  // A shaded band from data x0 to x1 across the plot area (a period), under everything else,
  // with the class "<prefix>-<cls>".
  Plot& band(double x0, double x1, std::string color, double opacity, std::string cls = {});
  // Text at a data point, drawn over the lines with a white halo; anchor: start|middle|end;
  // dy_px moves it up (negative) or down on the page.
  Plot& text(std::string text, const Eigen::Vector2d& at, std::string color = "#000",
             std::string anchor = "start", double dy_px = 0, std::string id = {});
  // A legend entry with no data (e.g. for vline()/band() kinds): a line or a band swatch.
  Plot& legend_entry(std::string label, LineStyle style, bool swatch = false);
  // The legend below the axes, outside the data area, always (the default puts it in the
  // emptiest corner, or beside the plot when every corner has data).
  Plot& legend_below(bool on = true);
  // Fixed axis ranges (instead of the data's bounds); NaN keeps that end automatic.
  Plot& y_range(double lo, double hi);
  // Prefix of the ids in the document ("plot": the clip path is "plot-area"); give each plot
  // its own when several documents are nested in one SVG (ids must be unique in a document).
  Plot& id(std::string prefix);

  // The whole SVG document. An empty plot renders axes over [0, 1] x [0, 1].
  std::string render() const;

 private:
  struct Series {
    std::string label;
    std::vector<Eigen::Vector2d> points;
    LineStyle style;
    std::string gid, gattrs;
    bool swatch = false;  // a legend-only entry drawn as a filled box
  };
  struct VLine {
    double x;
    LineStyle style;
    std::string gid, title;
  };
  struct Band {
    double x0, x1;
    std::string color;
    double opacity;
    std::string gid;
  };
  struct Text {
    std::string text;
    Eigen::Vector2d at;
    std::string color, anchor;
    double dy_px;
    std::string gid;
  };
  struct Marker {
    std::string label;
    Eigen::Vector2d at;
    MarkerStyle style;
  };
  std::string title_, x_label_, y_label_;
  std::string id_ = "plot";
  bool equal_ = false, legend_below_ = false;
  double y_lo_ = std::numeric_limits<double>::quiet_NaN(), y_hi_ = y_lo_;
  std::vector<VLine> vlines_;
  std::vector<Band> bands_;
  std::vector<Text> texts_;
  double width_ = 800, height_ = 600;
  std::vector<Series> series_;
  std::vector<Marker> markers_;
};

}  // namespace ground::svg

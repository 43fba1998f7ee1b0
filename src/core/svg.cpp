// SVG plot writer (see svg.hpp).
#include "ground/svg.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>

namespace ground::svg {

double nice_step(double span, int target) {
  if (!(span > 0) || !std::isfinite(span)) return 1.0;
  const double raw = span / std::max(1, target);
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  const double f = raw / mag;
  const double nice = f < 1.5 ? 1.0 : f < 3.5 ? 2.0 : f < 7.5 ? 5.0 : 10.0;
  return nice * mag;
}

std::string escape(std::string_view text) {
  std::string out;
  out.reserve(text.size());
  for (char c : text) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      case '\'':
        out += "&apos;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

Plot& Plot::labels(std::string x_label, std::string y_label) {
  x_label_ = std::move(x_label);
  y_label_ = std::move(y_label);
  return *this;
}

Plot& Plot::equal_axes(bool on) {
  equal_ = on;
  return *this;
}

Plot& Plot::size(double w, double h) {
  width_ = std::max(200.0, w);
  height_ = std::max(150.0, h);
  return *this;
}

Plot& Plot::line(std::string label, std::vector<Eigen::Vector2d> points, LineStyle style) {
  series_.push_back({std::move(label), std::move(points), std::move(style), {}, {}, false});
  return *this;
}

Plot& Plot::tag(std::string gid, std::string attrs) {
  if (!series_.empty()) {
    series_.back().gid = std::move(gid);
    series_.back().gattrs = std::move(attrs);
  }
  return *this;
}

Plot& Plot::vline(double x, LineStyle style, std::string gid, std::string title) {
  vlines_.push_back({x, std::move(style), std::move(gid), std::move(title)});
  return *this;
}

Plot& Plot::band(double x0, double x1, std::string color, double opacity, std::string gid) {
  bands_.push_back({x0, x1, std::move(color), opacity, std::move(gid)});
  return *this;
}

Plot& Plot::text(std::string t, const Eigen::Vector2d& at, std::string color, std::string anchor,
                 double dy_px, std::string gid) {
  texts_.push_back({std::move(t), at, std::move(color), std::move(anchor), dy_px, std::move(gid)});
  return *this;
}

Plot& Plot::legend_entry(std::string label, LineStyle style, bool swatch) {
  series_.push_back({std::move(label), {}, std::move(style), {}, {}, swatch});
  return *this;
}

Plot& Plot::legend_below(bool on) {
  legend_below_ = on;
  return *this;
}

Plot& Plot::y_range(double lo, double hi) {
  y_lo_ = lo;
  y_hi_ = hi;
  return *this;
}

Plot& Plot::id(std::string prefix) {
  id_ = std::move(prefix);
  return *this;
}

Plot& Plot::marker(std::string label, const Eigen::Vector2d& at, MarkerStyle style) {
  markers_.push_back({std::move(label), at, std::move(style)});
  return *this;
}

namespace {

// Decimals needed to print multiples of step without noise.
int decimals_for(double step) {
  if (step >= 1) return 0;
  return std::clamp(static_cast<int>(std::ceil(-std::log10(step) - 1e-9)), 0, 9);
}

std::string num(double v) {
  return fmt::format("{:.2f}", v);
}

std::string marker_shape(Shape shape, double x, double y, double s, const std::string& color) {
  switch (shape) {
    case Shape::kCircle:
      return fmt::format(
          R"(<circle cx="{}" cy="{}" r="{}" fill="{}" stroke="#000" stroke-width="0.8"/>)", num(x),
          num(y), num(s), color);
    case Shape::kSquare:
      return fmt::format(
          R"(<rect x="{}" y="{}" width="{}" height="{}" fill="{}" stroke="#000" stroke-width="0.8"/>)",
          num(x - s), num(y - s), num(2 * s), num(2 * s), color);
    case Shape::kTriangle:
      return fmt::format(
          R"(<polygon points="{},{} {},{} {},{}" fill="{}" stroke="#000" stroke-width="0.8"/>)",
          num(x), num(y - s), num(x - s), num(y + s), num(x + s), num(y + s), color);
    case Shape::kRing:
      return fmt::format(
          R"(<circle cx="{}" cy="{}" r="{}" fill="none" stroke="{}" stroke-width="2.5"/>)", num(x),
          num(y), num(s), color);
    case Shape::kCross:
      return fmt::format(R"(<path d="M{} {}L{} {}M{} {}L{} {}" stroke="{}" stroke-width="2"/>)",
                         num(x - s), num(y - s), num(x + s), num(y + s), num(x - s), num(y + s),
                         num(x + s), num(y - s), color);
  }
  return {};
}

}  // namespace

std::string Plot::render() const {
  // Data bounds.
  double x0 = std::numeric_limits<double>::infinity(), x1 = -x0, y0 = x0, y1 = -x0;
  auto extend = [&](const Eigen::Vector2d& p) {
    if (!p.allFinite()) return;
    x0 = std::min(x0, p.x());
    x1 = std::max(x1, p.x());
    y0 = std::min(y0, p.y());
    y1 = std::max(y1, p.y());
  };
  for (const auto& s : series_)
    for (const auto& p : s.points) extend(p);
  for (const auto& m : markers_) extend(m.at);
  if (!(x1 >= x0)) {
    x0 = 0;
    x1 = 1;
  }
  if (!(y1 >= y0)) {
    y0 = 0;
    y1 = 1;
  }
  // Degenerate spans (a line along x) get a unit of room; everything gets a 5% margin.
  auto pad = [](double& lo, double& hi, double other_span) {
    double span = hi - lo;
    if (span <= 1e-12) {
      const double w = other_span > 1e-12 ? other_span * 0.1 : 1.0;
      lo -= w;
      hi += w;
      span = hi - lo;
    }
    lo -= 0.05 * span;
    hi += 0.05 * span;
  };
  const double xs0 = x1 - x0, ys0 = y1 - y0;
  pad(x0, x1, ys0);
  pad(y0, y1, xs0);
  if (std::isfinite(y_lo_)) y0 = y_lo_;
  if (std::isfinite(y_hi_)) y1 = y_hi_;
  if (!(y1 > y0)) y1 = y0 + 1;

  // Plot area in pixels.
  const double left = 72, right = 24, top = title_.empty() ? 24 : 44, bottom = 56;
  const double pw = width_ - left - right, ph = height_ - top - bottom;
  double sx = pw / (x1 - x0), sy = ph / (y1 - y0);
  if (equal_) {
    // One scale for both: widen the range of the axis that has room to spare.
    const double s = std::min(sx, sy);
    const double cx = 0.5 * (x0 + x1), cy = 0.5 * (y0 + y1);
    x0 = cx - 0.5 * pw / s;
    x1 = cx + 0.5 * pw / s;
    y0 = cy - 0.5 * ph / s;
    y1 = cy + 0.5 * ph / s;
    sx = sy = s;
  }
  auto px = [&](double x) { return left + (x - x0) * sx; };
  auto py = [&](double y) { return top + (y1 - y) * sy; };

  std::string out;  // the body; the header is added at the end, when the width is known
  double total_width = width_, total_height = height_;
  auto gid_attr = [&](const std::string& gid) {
    return gid.empty() ? std::string() : fmt::format(R"( id="{}")", escape(id_ + "-" + gid));
  };
  // Repeated elements (events, bands) get a class, not an id (ids are unique).
  auto class_attr = [&](const std::string& cls) {
    return cls.empty() ? std::string() : fmt::format(R"( class="{}")", escape(id_ + "-" + cls));
  };
  if (!title_.empty()) {
    out += fmt::format(R"(<text x="{}" y="26" text-anchor="middle" font-size="15">{}</text>)"
                       "\n",
                       num(left + pw / 2), escape(title_));
  }

  // Grid and ticks.
  const double xstep = nice_step(x1 - x0, std::max(3, static_cast<int>(pw / 90)));
  const double ystep = nice_step(y1 - y0, std::max(3, static_cast<int>(ph / 60)));
  const int xd = decimals_for(xstep), yd = decimals_for(ystep);
  out += R"(<g stroke="#e4e4e4" stroke-width="1">)"
         "\n";
  for (double x = std::ceil(x0 / xstep) * xstep; x <= x1 + 1e-9 * xstep; x += xstep) {
    out += fmt::format(R"(<line x1="{0}" y1="{1}" x2="{0}" y2="{2}"/>)"
                       "\n",
                       num(px(x)), num(top), num(top + ph));
  }
  for (double y = std::ceil(y0 / ystep) * ystep; y <= y1 + 1e-9 * ystep; y += ystep) {
    out += fmt::format(R"(<line x1="{1}" y1="{0}" x2="{2}" y2="{0}"/>)"
                       "\n",
                       num(py(y)), num(left), num(left + pw));
  }
  out += "</g>\n";
  out += fmt::format(R"(<rect x="{}" y="{}" width="{}" height="{}" fill="none" stroke="#333"/>)"
                     "\n",
                     num(left), num(top), num(pw), num(ph));
  out += R"(<g fill="#333">)"
         "\n";
  for (double x = std::ceil(x0 / xstep) * xstep; x <= x1 + 1e-9 * xstep; x += xstep) {
    const double v = std::fabs(x) < 1e-9 * xstep ? 0.0 : x;
    out += fmt::format(R"(<line x1="{0}" y1="{1}" x2="{0}" y2="{2}" stroke="#333"/>)"
                       R"(<text x="{0}" y="{3}" text-anchor="middle">{4:.{5}f}</text>)"
                       "\n",
                       num(px(x)), num(top + ph), num(top + ph + 5), num(top + ph + 19), v, xd);
  }
  for (double y = std::ceil(y0 / ystep) * ystep; y <= y1 + 1e-9 * ystep; y += ystep) {
    const double v = std::fabs(y) < 1e-9 * ystep ? 0.0 : y;
    out += fmt::format(R"(<line x1="{1}" y1="{0}" x2="{2}" y2="{0}" stroke="#333"/>)"
                       R"(<text x="{3}" y="{4}" text-anchor="end">{5:.{6}f}</text>)"
                       "\n",
                       num(py(y)), num(left - 5), num(left), num(left - 8), num(py(y) + 4), v, yd);
  }
  out += "</g>\n";
  if (!x_label_.empty()) {
    out += fmt::format(R"(<text x="{}" y="{}" text-anchor="middle">{}</text>)"
                       "\n",
                       num(left + pw / 2), num(height_ - 14), escape(x_label_));
  }
  if (!y_label_.empty()) {
    out += fmt::format(
        R"~(<text x="18" y="{0}" text-anchor="middle" transform="rotate(-90 18 {0})">{1}</text>)~"
        "\n",
        num(top + ph / 2), escape(y_label_));
  }

  // Data, clipped to the plot area.
  const std::string clip_id = escape(id_ + "-area");
  out += fmt::format(R"(<clipPath id="{}"><rect x="{}" y="{}" width="{}" height="{}"/></clipPath>)"
                     "\n",
                     clip_id, num(left), num(top), num(pw), num(ph));
  out += fmt::format(
      R"~(<g clip-path="url(#{})" fill="none" stroke-linejoin="round" stroke-linecap="round">)~"
      "\n",
      clip_id);
  for (const auto& b : bands_) {
    const double a = px(std::min(b.x0, b.x1)), z = px(std::max(b.x0, b.x1));
    out += fmt::format(
        R"(<rect{} x="{}" y="{}" width="{}" height="{}" fill="{}" fill-opacity="{}" stroke="none"/>)"
        "\n",
        class_attr(b.gid), num(a), num(top), num(std::max(0.8, z - a)), num(ph), b.color,
        b.opacity);
  }
  for (const auto& v : vlines_) {
    out += fmt::format(
        R"(<line{0} x1="{3}" y1="{4}" x2="{3}" y2="{5}" stroke="{1}" stroke-width="{2}")",
        class_attr(v.gid), v.style.color, v.style.width_px, num(px(v.x)), num(top), num(top + ph));
    if (!v.style.dash.empty()) out += fmt::format(R"( stroke-dasharray="{}")", v.style.dash);
    if (v.style.opacity < 1) out += fmt::format(R"( stroke-opacity="{}")", v.style.opacity);
    out += v.title.empty() ? "/>\n" : fmt::format("><title>{}</title></line>\n", escape(v.title));
  }
  for (const auto& s : series_) {
    if (!s.gid.empty())
      out += fmt::format("<g{}{}{}>\n", gid_attr(s.gid), s.gattrs.empty() ? "" : " ", s.gattrs);
    std::string attrs =
        fmt::format(R"(stroke="{}" stroke-width="{}")", s.style.color, s.style.width_px);
    if (!s.style.dash.empty()) attrs += fmt::format(R"( stroke-dasharray="{}")", s.style.dash);
    if (s.style.opacity < 1) attrs += fmt::format(R"( stroke-opacity="{}")", s.style.opacity);
    std::string pts;
    auto flush = [&] {
      if (!pts.empty())
        out += fmt::format(R"(<polyline {} points="{}"/>)"
                           "\n",
                           attrs, pts);
      pts.clear();
    };
    for (const auto& p : s.points) {
      if (!p.allFinite()) {
        flush();
        continue;
      }
      if (!pts.empty()) pts += ' ';
      pts += num(px(p.x())) + "," + num(py(p.y()));
    }
    flush();
    if (!s.gid.empty()) out += "</g>\n";
  }
  out += "</g>\n";
  for (const auto& m : markers_) {
    if (!m.at.allFinite()) continue;
    const double x = px(m.at.x()), y = py(m.at.y());
    if (m.style.heading_rad) {
      const double len = 4 * m.style.size_px, h = *m.style.heading_rad;
      const double ex = x + len * std::cos(h), ey = y - len * std::sin(h);
      const double a = 0.45, hl = 1.6 * m.style.size_px;
      out += fmt::format(
          R"(<path d="M{} {}L{} {}M{} {}L{} {}L{} {}" fill="none" stroke="{}" stroke-width="2"/>)"
          "\n",
          num(x), num(y), num(ex), num(ey), num(ex - hl * std::cos(h - a)),
          num(ey + hl * std::sin(h - a)), num(ex), num(ey), num(ex - hl * std::cos(h + a)),
          num(ey + hl * std::sin(h + a)), m.style.color);
    }
    out += marker_shape(m.style.shape, x, y, m.style.size_px, m.style.color) + "\n";
  }

  for (const auto& t : texts_) {
    if (!t.at.allFinite()) continue;
    out += fmt::format(
        R"(<text{} x="{}" y="{}" text-anchor="{}" fill="{}" stroke="#fff" stroke-width="3" )"
        R"(paint-order="stroke" font-weight="bold">{}</text>)"
        "\n",
        gid_attr(t.gid), num(px(t.at.x())), num(py(t.at.y()) + t.dy_px), t.anchor, t.color,
        escape(t.text));
  }

  // Legend: below the axes (legend_below), or top right inside the plot.
  std::vector<std::pair<const std::string*, int>>
      entries;  // label, index (series >= 0, marker < 0)
  for (std::size_t i = 0; i < series_.size(); ++i) {
    if (!series_[i].label.empty()) entries.push_back({&series_[i].label, static_cast<int>(i)});
  }
  for (std::size_t i = 0; i < markers_.size(); ++i) {
    if (!markers_[i].label.empty())
      entries.push_back({&markers_[i].label, -1 - static_cast<int>(i)});
  }
  if (!entries.empty()) {
    std::size_t longest = 0;
    for (const auto& e : entries) longest = std::max(longest, e.first->size());
    const double lw = 44 + 7.0 * static_cast<double>(longest),
                 lh = 8 + 18.0 * static_cast<double>(entries.size());
    // The corner of the plot whose legend box covers the fewest data points.
    double lx = left + pw - lw - 8, ly = top + 8;
    std::size_t best = std::numeric_limits<std::size_t>::max();
    const double corners[4][2] = {{left + pw - lw - 8, top + 8},
                                  {left + 8, top + 8},
                                  {left + pw - lw - 8, top + ph - lh - 8},
                                  {left + 8, top + ph - lh - 8}};
    for (const auto& c : corners) {
      std::size_t covered = 0;
      auto inside = [&](const Eigen::Vector2d& p) {
        if (!p.allFinite()) return;
        const double x = px(p.x()), y = py(p.y());
        covered += x >= c[0] - 4 && x <= c[0] + lw + 4 && y >= c[1] - 4 && y <= c[1] + lh + 4;
      };
      for (const auto& sr : series_)
        for (const auto& p : sr.points) inside(p);
      for (const auto& m : markers_) inside(m.at);
      if (covered < best) {
        best = covered;
        lx = c[0];
        ly = c[1];
      }
    }
    // Entry positions (relative to the box): one column, or rows under the x label when below.
    std::vector<std::pair<double, double>> at;
    double box_w = lw, box_h = lh;
    if (legend_below_) {
      double x = 0, y = 0, row_w = 0;
      for (const auto& e : entries) {
        const double w = 44 + 6.6 * static_cast<double>(e.first->size()) + 10;
        if (x > 0 && x + w > pw) {
          x = 0;
          y += 18;
        }
        at.emplace_back(x, y);
        x += w;
        row_w = std::max(row_w, x);
      }
      box_w = row_w + 4;
      box_h = y + 26;
      lx = left;
      ly = height_ - 4;
      total_height = height_ + box_h + 6;
    } else {
      for (std::size_t k = 0; k < entries.size(); ++k)
        at.emplace_back(0.0, 18.0 * static_cast<double>(k));
      if (best > 0) {
        // Every corner would hide data: put the legend beside the plot, widening the page.
        lx = left + pw + 12;
        ly = top;
        total_width = width_ + lw + 16;
      }
    }
    out += fmt::format(
        R"(<g{}><rect x="{}" y="{}" width="{}" height="{}" fill="#fff" fill-opacity="0.85" stroke="#999"/>)"
        "\n",
        gid_attr("legend"), num(lx), num(ly), num(box_w), num(box_h));
    for (std::size_t k = 0; k < entries.size(); ++k) {
      const double ex = lx + at[k].first, cy = ly + 13 + at[k].second;
      const int idx = entries[k].second;
      if (idx >= 0) {
        const Series& sr = series_[static_cast<std::size_t>(idx)];
        const LineStyle& st = sr.style;
        if (sr.swatch) {
          out += fmt::format(
              R"(<rect x="{}" y="{}" width="26" height="10" fill="{}" fill-opacity="{}"/>)",
              num(ex + 8), num(cy - 5), st.color, std::max(0.3, st.opacity));
        } else {
          out += fmt::format(
              R"(<line x1="{}" y1="{}" x2="{}" y2="{}" stroke="{}" stroke-width="{}"{}/>)",
              num(ex + 8), num(cy), num(ex + 34), num(cy), st.color, st.width_px,
              st.dash.empty() ? "" : fmt::format(R"( stroke-dasharray="{}")", st.dash));
        }
      } else {
        const MarkerStyle& st = markers_[static_cast<std::size_t>(-1 - idx)].style;
        out += marker_shape(st.shape, ex + 21, cy, std::min(5.0, st.size_px), st.color);
      }
      out += fmt::format(R"(<text x="{}" y="{}">{}</text>)"
                         "\n",
                         num(ex + 40), num(cy + 4), escape(*entries[k].first));
    }
    out += "</g>\n";
  }
  out += "</svg>\n";
  return fmt::format(
             R"(<svg xmlns="http://www.w3.org/2000/svg" width="{0}" height="{1}" viewBox="0 0 {0} {1}" )"
             R"(font-family="Helvetica, Arial, sans-serif" font-size="12">)"
             "\n",
             total_width, total_height) +
         fmt::format(R"(<rect width="{}" height="{}" fill="#fff"/>)"
                     "\n",
                     total_width, total_height) +
         out;
}

}  // namespace ground::svg

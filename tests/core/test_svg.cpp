// SVG writer: tick steps, escaping, equal scales, gaps, legend placement.
#include "ground/svg.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <regex>
#include <sstream>

namespace ground::svg {
namespace {

using ::testing::HasSubstr;
using ::testing::Not;

TEST(Svg, NiceSteps) {
  EXPECT_DOUBLE_EQ(nice_step(1.0, 5), 0.2);  // raw 0.2 -> 2 x 10^-1
  EXPECT_DOUBLE_EQ(nice_step(1.0, 10), 0.1);
  EXPECT_DOUBLE_EQ(nice_step(7.0, 6), 1.0);     // raw 1.17 -> 1
  EXPECT_DOUBLE_EQ(nice_step(3.0, 6), 0.5);     // raw 0.5 -> 5 x 10^-1
  EXPECT_DOUBLE_EQ(nice_step(250.0, 6), 50.0);  // raw 41.7 -> 5 x 10^1
  EXPECT_DOUBLE_EQ(nice_step(0.0, 6), 1.0);     // degenerate
}

TEST(Svg, Escapes) {
  EXPECT_EQ(escape("a<b & \"c\" > 'd'"), "a&lt;b &amp; &quot;c&quot; &gt; &apos;d&apos;");
}

// The numbers of every <polyline points="..."> in order.
std::vector<std::vector<double>> polylines(const std::string& doc) {
  std::vector<std::vector<double>> out;
  const std::regex re(R"(<polyline [^>]*points="([^"]*)\")");
  for (auto it = std::sregex_iterator(doc.begin(), doc.end(), re); it != std::sregex_iterator();
       ++it) {
    std::vector<double> nums;
    std::string s = (*it)[1];
    for (char& c : s)
      if (c == ',') c = ' ';
    std::istringstream in(s);
    double v;
    while (in >> v) nums.push_back(v);
    out.push_back(nums);
  }
  return out;
}

TEST(Svg, EqualAxesUseOneScale) {
  // A 2 m x 1 m rectangle: with equal axes, 1 m spans the same pixels in x and in y.
  Plot plot("t");
  plot.equal_axes().size(800, 600);
  plot.line("box", {{0, 0}, {2, 0}, {2, 1}, {0, 1}, {0, 0}});
  const auto lines = polylines(plot.render());
  ASSERT_EQ(lines.size(), 1u);
  const auto& p = lines[0];
  ASSERT_EQ(p.size(), 10u);
  const double x_per_m = (p[2] - p[0]) / 2.0;  // (0,0) -> (2,0)
  const double y_per_m = (p[3] - p[5]) / 1.0;  // (2,0) -> (2,1): screen y grows downwards
  EXPECT_NEAR(x_per_m, y_per_m, 0.02);
  EXPECT_GT(x_per_m, 100);
}

TEST(Svg, NanBreaksALine) {
  Plot plot;
  plot.line("gappy", {{0, 0}, {1, 1}, {NAN, NAN}, {2, 2}, {3, 1}});
  EXPECT_EQ(polylines(plot.render()).size(), 2u);
}

TEST(Svg, DocumentHasAxesLabelsLegendAndMarkers) {
  Plot plot("path <test>");
  plot.labels("x [m]", "y [m]").equal_axes();
  plot.line("reference", {{0, 0}, {1, 0}}, {"#123456", 2.0, "4 2"});
  plot.marker("start", {0, 0}, {"#00ff00", Shape::kCircle, 0.5});
  const std::string doc = plot.render();
  EXPECT_EQ(doc.rfind("<svg xmlns=\"http://www.w3.org/2000/svg\"", 0), 0u);
  EXPECT_THAT(doc, HasSubstr("</svg>\n"));
  EXPECT_THAT(doc, HasSubstr("path &lt;test&gt;"));
  EXPECT_THAT(doc, HasSubstr(">x [m]</text>"));
  EXPECT_THAT(doc, HasSubstr(">y [m]</text>"));
  EXPECT_THAT(doc, HasSubstr(">reference</text>"));
  EXPECT_THAT(doc, HasSubstr(">start</text>"));
  EXPECT_THAT(doc, HasSubstr("stroke-dasharray=\"4 2\""));
  EXPECT_THAT(doc, HasSubstr("<circle"));
  // Tick labels in metres: 0.0 and 1.0 appear on the x axis (step 0.1 or 0.2 here).
  EXPECT_THAT(doc, HasSubstr(">0.0</text>"));
  EXPECT_THAT(doc, HasSubstr(">1.0</text>"));
  // Nothing unescaped slipped into text.
  EXPECT_THAT(doc, Not(HasSubstr("<test>")));
}

TEST(Svg, LegendMovesOutsideWhenEveryCornerIsBusy) {
  // A filled grid of points covers every corner: the page widens for the legend.
  std::vector<Eigen::Vector2d> pts;
  for (int i = 0; i <= 40; ++i)
    for (int j = 0; j <= 40; ++j) pts.emplace_back(i, (i % 2) ? j : 40 - j);
  Plot busy;
  busy.size(800, 600).line("dense", pts);
  EXPECT_THAT(busy.render(), Not(HasSubstr("width=\"800\" height=\"600\"")));
  Plot sparse;
  sparse.size(800, 600).line("diagonal", {{0, 0}, {1, 1}});
  EXPECT_THAT(sparse.render(), HasSubstr("width=\"800\" height=\"600\""));
}

}  // namespace
}  // namespace ground::svg

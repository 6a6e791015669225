#include "mpdm/viz/plot.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>

#include "mpdm/common/error.h"

namespace mpdm::viz {
namespace {

using ::testing::ElementsAre;
using ::testing::HasSubstr;

constexpr Color kFrame{40, 40, 40, 255};  // the data area's border, as plot.cc draws it

// The rows of the data area's top and bottom border and the columns of its left and right
// border, found by walking out of the image centre (which lies inside the data area).
struct Borders {
  int top = -1, bottom = -1, left = -1, right = -1;
};

Borders FindBorders(const Image& im) {
  Borders b;
  const int cx = im.width() / 2, cy = im.height() / 2;
  for (int y = cy; y >= 0 && b.top < 0; --y)
    if (im.At(cx, y) == kFrame) b.top = y;
  for (int y = cy; y < im.height() && b.bottom < 0; ++y)
    if (im.At(cx, y) == kFrame) b.bottom = y;
  for (int x = cx; x >= 0 && b.left < 0; --x)
    if (im.At(x, cy) == kFrame) b.left = x;
  for (int x = cx; x < im.width() && b.right < 0; ++x)
    if (im.At(x, cy) == kFrame) b.right = x;
  return b;
}

// A 0..10 x 0..10 panel without grid, legend or labels.
Axes Plain() {
  return {.x_range = Range{0, 10},
          .y_range = Range{0, 10},
          .legend = LegendPosition::kNone,
          .grid = false};
}

Figure One(Axes ax) { return {.width = 400, .height = 300, .panels = {std::move(ax)}}; }

TEST(NiceTicks, MatchHandComputedHeckbertTicks) {
  // range = nice(8) = 10, step = round-nice(10 / 4) = 2.
  EXPECT_THAT(NiceTicks(0, 8, 5), ElementsAre(0, 2, 4, 6, 8));
  // range = nice(15.8) = 20, step = round-nice(4) = 5, from floor(-3.7 / 5) to ceil(12.1 / 5).
  EXPECT_THAT(NiceTicks(-3.7, 12.1, 6), ElementsAre(-5, 0, 5, 10, 15));
  // range = nice(100) = 100, step = round-nice(20) = 20.
  EXPECT_THAT(NiceTicks(0, 100, 6), ElementsAre(0, 20, 40, 60, 80, 100));
  // range = nice(0.84) = 1, step = round-nice(0.25) = 0.2.
  const std::vector<double> unit = NiceTicks(0.13, 0.97, 5);
  ASSERT_EQ(unit.size(), 6u);
  for (std::size_t i = 0; i < unit.size(); ++i) EXPECT_NEAR(unit[i], 0.2 * i, 1e-12);
  // lo == hi widened by 10 %: [2.7, 3.3], range 1, step 0.2, ticks 2.6 .. 3.4.
  const std::vector<double> flat = NiceTicks(3, 3, 6);
  ASSERT_EQ(flat.size(), 5u);
  EXPECT_NEAR(flat.front(), 2.6, 1e-12);
  EXPECT_NEAR(flat.back(), 3.4, 1e-12);
}

TEST(NiceTicks, EndsOnATickAddNoExtraTick) {
  // step 0.2; 0.6 / 0.2 is 2.9999999999999996 in doubles, whose floor would add a tick at 0.4.
  const std::vector<double> t = NiceTicks(0.6, 1.4, 5);
  ASSERT_EQ(t.size(), 5u);
  EXPECT_NEAR(t.front(), 0.6, 1e-12);
  EXPECT_NEAR(t.back(), 1.4, 1e-12);
}

TEST(NiceTicks, RefusesBadRanges) {
  EXPECT_THROW(NiceTicks(1, 0), std::invalid_argument);
  EXPECT_THROW(NiceTicks(0, std::nan("")), std::invalid_argument);
  EXPECT_THROW(NiceTicks(0, 1, 1), std::invalid_argument);
}

TEST(TickLabels, UseTheDecimalsOfTheSpacing) {
  EXPECT_THAT(TickLabels({0, 0.2, 0.4}), ElementsAre("0.0", "0.2", "0.4"));
  EXPECT_THAT(TickLabels({-5, 0, 5}), ElementsAre("-5", "0", "5"));
  EXPECT_THAT(TickLabels({-0.05, 0, 0.05}), ElementsAre("-0.05", "0.00", "0.05"));
}

TEST(Figure, HorizontalLineLandsOnItsRow) {
  Axes ax = Plain();
  ax.lines.push_back({.x = {0, 10}, .y = {2.5, 2.5}, .line_width = 3});
  const Image im = One(ax).Render();
  const Borders b = FindBorders(im);
  ASSERT_GT(b.bottom - b.top, 100);
  // y = 2.5 is a quarter of the way up from the bottom border.
  const int row = static_cast<int>(std::lround(b.bottom - 0.25 * (b.bottom - b.top)));
  const int col = (b.left + b.right) / 2;
  bool found = false;
  for (int y = row - 2; y <= row + 1; ++y) found = found || im.At(col, y) == PaletteColor(0);
  EXPECT_TRUE(found) << "no series colour around row " << row;
  // Away from the line the data area is background.
  EXPECT_EQ(im.At(col, row - 20), kWhite);
  EXPECT_EQ(im.At(col, row + 20), kWhite);
  EXPECT_EQ(im.At(col, (b.top + row) / 2), kWhite);
}

TEST(Figure, AutoRangeLeavesHeadroomAboveAPeak) {
  // y data 0..3: nice ticks 0, 1, 2, 3 put the peak on the frame; one more step puts it at 3/4.
  Axes ax{.x_range = Range{0, 10}, .legend = LegendPosition::kNone, .grid = false};
  ax.lines.push_back({.x = {0, 10}, .y = {0, 0}});
  ax.lines.push_back({.x = {0, 10}, .y = {3, 3}, .line_width = 3});
  const Image im = One(ax).Render();
  const Borders b = FindBorders(im);
  const int row = static_cast<int>(std::lround(b.bottom - 0.75 * (b.bottom - b.top)));
  bool found = false;
  for (int y = row - 2; y <= row + 1; ++y)
    found = found || im.At((b.left + b.right) / 2, y) == PaletteColor(1);
  EXPECT_TRUE(found) << "no series colour around row " << row;
}

TEST(Figure, StackedBarsStackInSeriesOrder) {
  Axes ax = Plain();
  ax.bar_width = 2;
  ax.bars.push_back({.x = {5}, .height = {2}});
  ax.bars.push_back({.x = {5}, .height = {3}});
  const Image im = One(ax).Render();
  const Borders b = FindBorders(im);
  const auto row_of = [&](double y) {
    return static_cast<int>(std::lround(b.bottom - y / 10 * (b.bottom - b.top)));
  };
  const int col = (b.left + b.right) / 2;
  EXPECT_EQ(im.At(col, row_of(1)), PaletteColor(0));
  EXPECT_EQ(im.At(col, row_of(3.5)), PaletteColor(1));
  EXPECT_EQ(im.At(col, row_of(7)), kWhite);
}

TEST(Figure, NonFinitePointsAreSkippedCountedAndBreakTheLine) {
  Axes ax = Plain();
  // Joined, 0 -> 10 would cross the middle at y = 5.
  ax.lines.push_back({.x = {0, 5, 10}, .y = {5, std::nan(""), 5}, .line_width = 3});
  ax.scatters.push_back({.x = {1, INFINITY}, .y = {1, 1}});
  PlotStats stats;
  const Image im = One(ax).Render(&stats);
  EXPECT_EQ(stats.drawn_points, 3);
  EXPECT_EQ(stats.skipped_points, 2);
  const Borders b = FindBorders(im);
  const int row = (b.top + b.bottom) / 2;
  for (int y = row - 3; y <= row + 3; ++y)
    EXPECT_EQ(im.At((b.left + b.right) / 2, y), kWhite) << "row " << y;
}

TEST(Figure, RefusesEmptyAndInconsistentInput) {
  try {
    Figure{}.Render();
    FAIL() << "an empty figure rendered";
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(e.what(), HasSubstr("no panels"));
  }
  try {
    One(Axes{.title = "speeds"}).Render();
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(e.what(), HasSubstr("panel 0 ('speeds')"));
  }
  Axes all_nan;
  all_nan.lines.push_back({.x = {1}, .y = {std::nan("")}});
  EXPECT_THROW(One(all_nan).Render(), std::invalid_argument);
  Axes mismatched;
  mismatched.lines.push_back({.x = {1, 2}, .y = {1}});
  try {
    One(mismatched).Render();
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(e.what(), HasSubstr("line 0"));
  }
  Axes negative;
  negative.bars.push_back({.x = {1}, .height = {-1}});
  EXPECT_THROW(One(negative).Render(), std::invalid_argument);
  Axes reversed = Plain();
  reversed.y_range = Range{1, 0};
  EXPECT_THROW(One(reversed).Render(), std::invalid_argument);
}

TEST(Figure, SavePngRoundTripsAndNamesABadPath) {
  Axes ax = Plain();
  ax.lines.push_back({.label = "a", .x = {0, 10}, .y = {0, 10}});
  const Figure f{.title = "t", .columns = 2, .panels = {ax, ax}};
  const std::string path = (std::filesystem::temp_directory_path() / "viz_plot_test.png").string();
  f.SavePng(path);
  const Image back = Image::ReadPng(path);
  const Image direct = f.Render();
  ASSERT_EQ(back.width(), f.width);
  ASSERT_EQ(back.height(), f.height);
  for (int y = 0; y < back.height(); y += 7)
    for (int x = 0; x < back.width(); x += 7) ASSERT_EQ(back.At(x, y), direct.At(x, y));
  std::remove(path.c_str());
  try {
    f.SavePng("/nonexistent-dir/plot.png");
    FAIL();
  } catch (const FileError& e) {
    EXPECT_THAT(e.what(), HasSubstr("/nonexistent-dir/plot.png"));
  }
}

TEST(ReliabilityDiagram, LeavesOutEmptyBinsAndSpansTheUnitSquare) {
  const std::vector<double> conf = {0.05, 0.15, 0.25}, acc = {0.1, 0.0, 0.3};
  const std::vector<long> counts = {4, 0, 6};
  const Axes ax = ReliabilityDiagram(conf, acc, counts, "calibration");
  ASSERT_EQ(ax.bars.size(), 1u);
  EXPECT_EQ(ax.bars[0].x.size(), 2u);  // the empty bin is not a zero bar
  EXPECT_NEAR(ax.bars[0].x[1], 2.5 / 3, 1e-12);
  EXPECT_EQ(ax.x_range->hi, 1);
  EXPECT_NO_THROW(One(ax).Render());
  EXPECT_THROW(ReliabilityDiagram(conf, acc, std::vector<long>{1}, ""), std::invalid_argument);
}

TEST(Image, RefusesBadSizesAndPixels) {
  EXPECT_THROW(Image(0, 10), std::invalid_argument);
  Image im(3, 2, Color{1, 2, 3, 255});
  EXPECT_EQ(im.At(2, 1), (Color{1, 2, 3, 255}));
  EXPECT_THROW(im.At(3, 0), std::out_of_range);
  im.Set(0, 0, Color{200, 100, 50, 128});
  const Color c = im.At(0, 0);  // stored premultiplied: within rounding
  EXPECT_NEAR(c.r, 200, 1);
  EXPECT_NEAR(c.g, 100, 1);
  EXPECT_NEAR(c.b, 50, 1);
  EXPECT_EQ(c.a, 128);
}

}  // namespace
}  // namespace mpdm::viz

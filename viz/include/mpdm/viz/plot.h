#pragma once
// Publication-style figures as PNG: one or more axes panels holding line, scatter and stacked-bar
// series, with nice-number ticks, axis labels, titles and a legend. A figure is plain data built
// by the caller and drawn in one call; nothing is drawn until Render/SavePng.
//
// Non-finite points (NaN, inf; e.g. an empty TTLC bin) are SKIPPED, never refused: a line breaks
// at them (the points on either side are not joined), scatter points and bars are left out, and
// the number left out is reported in PlotStats so that callers can tell gaps from data.

#include <optional>
#include <span>
#include <string>
#include <vector>

#include "mpdm/viz/image.h"

namespace mpdm::viz {

enum class Marker { kNone, kCircle, kSquare, kTriangle };

// Colour of a series: an explicit colour, else a palette index (PaletteColor), else (-1) the
// next palette colour of the panel, counting its bar series, then lines, then scatters.
struct SeriesColor {
  int palette_index = -1;
  std::optional<Color> explicit_color{};
};

struct LineSeries {
  std::string label{};  // "" = not in the legend
  std::vector<double> x{}, y{};
  SeriesColor color{};
  double line_width = 2.0;  // px
  bool dashed = false;
  Marker marker = Marker::kNone;
};

struct ScatterSeries {
  std::string label{};
  std::vector<double> x{}, y{};
  SeriesColor color{};
  Marker marker = Marker::kCircle;
  double marker_size = 6.0;  // px, diameter
};

// Bars of all bar series of a panel that share an x value (exactly) are stacked, in the order of
// the series, from 0 upwards; heights must be >= 0 where finite.
struct BarSeries {
  std::string label{};
  std::vector<double> x{}, height{};
  SeriesColor color{};
};

enum class LegendPosition { kNone, kTopRight, kTopLeft, kBottomRight, kBottomLeft, kOutsideRight };

struct Range {
  double lo = 0, hi = 1;
};

struct Axes {
  std::string title{}, x_label{}, y_label{};
  // Without a range an axis spans the data extended to the enclosing nice ticks (bars include 0);
  // y gets one tick step more where the data come within 2 % of an end tick other than 0.
  std::optional<Range> x_range{}, y_range{};
  std::vector<LineSeries> lines{};
  std::vector<ScatterSeries> scatters{};
  std::vector<BarSeries> bars{};
  double bar_width = 0.8;  // in x units
  LegendPosition legend = LegendPosition::kTopRight;
  bool grid = true;  // light grid lines at the ticks
};

struct PlotStats {
  long drawn_points = 0;    // finite points of lines and scatters, finite bars
  long skipped_points = 0;  // non-finite ones
};

// Panels are laid out row-major in `columns` columns, all the same size.
struct Figure {
  int width = 900, height = 560;  // px
  std::string title{};
  int columns = 1;
  std::vector<Axes> panels{};

  // Throws std::invalid_argument naming the figure/panel/series for: no panels, a panel without
  // any finite data and without both ranges, x and y of different lengths, a negative bar, an
  // empty or reversed range, a size below 100 x 80 px per panel. `stats` (optional) counts points.
  Image Render(PlotStats* stats = nullptr) const;
  // Render, then Image::SavePng (mpdm::FileError naming the path).
  void SavePng(const std::string& path, PlotStats* stats = nullptr) const;
};

// Heckbert's nice numbers ("Nice numbers for graph labels", Graphics Gems, 1990): about
// `target_count` ticks (>= 2) that are multiples of 1, 2 or 5 times a power of ten, from the
// largest tick <= lo to the smallest tick >= hi. lo == hi is widened by 1 (or 10 %) each side.
// Preconditions (std::invalid_argument): lo, hi finite, lo <= hi, target_count >= 2.
std::vector<double> NiceTicks(double lo, double hi, int target_count = 6);
// The tick labels as drawn: every tick with the decimals its spacing needs ("0.2", "10").
std::vector<std::string> TickLabels(const std::vector<double>& ticks);

// A reliability diagram: observed accuracy (bars) and accuracy against mean confidence (line
// with markers) of equal-width confidence bins over [0, 1], with the diagonal of perfect
// calibration. Bins with count 0 are left out. The spans are one entry per bin, same length.
Axes ReliabilityDiagram(std::span<const double> confidence, std::span<const double> accuracy,
                        std::span<const long> counts, std::string title);

}  // namespace mpdm::viz

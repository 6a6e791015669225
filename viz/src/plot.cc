#include "mpdm/viz/plot.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <numbers>
#include <stdexcept>

#include "cairo_canvas.h"
#include "mpdm/common/error.h"

namespace mpdm::viz {
namespace {

using internal::DrawText;
using internal::HAlign;
using internal::SetColor;
using internal::TextStyle;
using internal::VAlign;

constexpr Color kFrameColor{40, 40, 40, 255};
constexpr Color kGridColor{225, 225, 225, 255};
constexpr double kTickLength = 5;
constexpr double kLegendSwatch = 24;

// Heckbert's nicenum: a 1, 2, 5 or 10 times a power of ten near x (> 0), rounded to the nearest
// or taken as the next one up.
double NiceNumber(double x, bool round) {
  const double exponent = std::floor(std::log10(x));
  const double f = x / std::pow(10.0, exponent);
  double nice;
  if (round) {
    nice = f < 1.5 ? 1 : f < 3 ? 2 : f < 7 ? 5 : 10;
  } else {
    nice = f <= 1 ? 1 : f <= 2 ? 2 : f <= 5 ? 5 : 10;
  }
  return nice * std::pow(10.0, exponent);
}

struct Extent {
  double lo = std::numeric_limits<double>::infinity();
  double hi = -std::numeric_limits<double>::infinity();
  void Add(double v) {
    lo = std::min(lo, v);
    hi = std::max(hi, v);
  }
  bool empty() const { return lo > hi; }
};

// A panel's axis: the range shown and its ticks.
struct Axis {
  Range range;
  std::vector<double> ticks;
};

// `headroom`: a data extreme within 2 % of the span from the end tick gets one more tick, so that
// a peak does not run into the frame; an end tick at 0 (a natural bound) stays the end.
Axis MakeAxis(const std::optional<Range>& given, const Extent& data, const std::string& where,
              bool headroom) {
  if (given) {
    MPDM_CHECK_ARGUMENT(
        std::isfinite(given->lo) && std::isfinite(given->hi) && given->lo < given->hi, where,
        "range must be finite with lo < hi");
    Axis a{*given, {}};
    const double eps = 1e-9 * (given->hi - given->lo);
    for (const double t : NiceTicks(given->lo, given->hi)) {
      if (t >= given->lo - eps && t <= given->hi + eps) a.ticks.push_back(t);
    }
    return a;
  }
  Axis a{{}, NiceTicks(data.lo, data.hi)};
  if (headroom && a.ticks.size() >= 2) {
    const double step = a.ticks[1] - a.ticks[0], span = a.ticks.back() - a.ticks.front();
    if (a.ticks.back() != 0 && data.hi > a.ticks.back() - 0.02 * span)
      a.ticks.push_back(a.ticks.back() + step);
    if (a.ticks.front() != 0 && data.lo < a.ticks.front() + 0.02 * span)
      a.ticks.insert(a.ticks.begin(), a.ticks.front() - step);
  }
  a.range = {a.ticks.front(), a.ticks.back()};
  return a;
}

struct Rect {
  double x, y, w, h;
};

// Maps data coordinates onto a panel's data area.
struct Transform {
  Rect area;
  Range xr, yr;
  double X(double x) const { return area.x + (x - xr.lo) / (xr.hi - xr.lo) * area.w; }
  double Y(double y) const { return area.y + area.h - (y - yr.lo) / (yr.hi - yr.lo) * area.h; }
};

bool Finite(double x, double y) { return std::isfinite(x) && std::isfinite(y); }

void CheckSameLength(std::size_t nx, std::size_t ny, const std::string& where) {
  MPDM_CHECK_ARGUMENT(nx == ny, where,
                      "x has " + std::to_string(nx) + " values but y " + std::to_string(ny));
}

void MarkerPath(cairo_t* cr, Marker m, double x, double y, double size) {
  const double r = size / 2;
  switch (m) {
    case Marker::kNone:
      return;
    case Marker::kCircle:
      cairo_new_sub_path(cr);
      cairo_arc(cr, x, y, r, 0, 2 * std::numbers::pi);
      return;
    case Marker::kSquare:
      cairo_rectangle(cr, x - r, y - r, size, size);
      return;
    case Marker::kTriangle:
      cairo_move_to(cr, x, y - r * 1.2);
      cairo_line_to(cr, x + r * 1.1, y + r * 0.8);
      cairo_line_to(cr, x - r * 1.1, y + r * 0.8);
      cairo_close_path(cr);
      return;
  }
}

// The colours of a panel's series, resolved once for drawing and legend.
struct PanelColors {
  std::vector<Color> bars, lines, scatters;
};

PanelColors ResolveColors(const Axes& ax) {
  PanelColors c;
  int next = 0;
  const auto pick = [&](const SeriesColor& s) {
    const int auto_index = next++;
    if (s.explicit_color) return *s.explicit_color;
    return PaletteColor(s.palette_index >= 0 ? s.palette_index : auto_index);
  };
  for (const BarSeries& s : ax.bars) c.bars.push_back(pick(s.color));
  for (const LineSeries& s : ax.lines) c.lines.push_back(pick(s.color));
  for (const ScatterSeries& s : ax.scatters) c.scatters.push_back(pick(s.color));
  return c;
}

// Validated data of a panel: extents, stacked bar bottoms, counts.
struct PanelData {
  Extent x, y;
  std::vector<std::vector<double>> bar_bottom;  // per bar series, per bar (NaN: skipped)
  long drawn = 0, skipped = 0;
};

// Checks a line's or scatter's points and adds them to the panel's extents and counts.
void AddPoints(const std::vector<double>& x, const std::vector<double>& y, const std::string& name,
               PanelData& d) {
  CheckSameLength(x.size(), y.size(), name);
  for (std::size_t k = 0; k < x.size(); ++k) {
    if (!Finite(x[k], y[k])) {
      ++d.skipped;
      continue;
    }
    ++d.drawn;
    d.x.Add(x[k]);
    d.y.Add(y[k]);
  }
}

PanelData Examine(const Axes& ax, const std::string& where) {
  PanelData d;
  for (std::size_t i = 0; i < ax.lines.size(); ++i)
    AddPoints(ax.lines[i].x, ax.lines[i].y, where + " line " + std::to_string(i), d);
  for (std::size_t i = 0; i < ax.scatters.size(); ++i)
    AddPoints(ax.scatters[i].x, ax.scatters[i].y, where + " scatter " + std::to_string(i), d);
  if (!ax.bars.empty()) {
    MPDM_CHECK_ARGUMENT(std::isfinite(ax.bar_width) && ax.bar_width > 0, where + " bar_width",
                        "must be positive and finite");
  }
  std::map<double, double> top;
  for (std::size_t i = 0; i < ax.bars.size(); ++i) {
    const BarSeries& s = ax.bars[i];
    const std::string name = where + " bars " + std::to_string(i);
    CheckSameLength(s.x.size(), s.height.size(), name);
    d.bar_bottom.emplace_back(s.x.size(), std::nan(""));
    for (std::size_t k = 0; k < s.x.size(); ++k) {
      if (!Finite(s.x[k], s.height[k])) {
        ++d.skipped;
        continue;
      }
      MPDM_CHECK_ARGUMENT(s.height[k] >= 0, name,
                          "bar heights must be >= 0, got " + FormatNumber(s.height[k]));
      ++d.drawn;
      double& t = top[s.x[k]];
      d.bar_bottom.back()[k] = t;
      t += s.height[k];
      d.x.Add(s.x[k] - ax.bar_width / 2);
      d.x.Add(s.x[k] + ax.bar_width / 2);
      d.y.Add(0);
      d.y.Add(t);
    }
  }
  return d;
}

struct LegendEntry {
  std::string label;
  Color color;
  enum Kind { kBar, kLine, kScatter } kind;
  bool dashed = false;
  Marker marker = Marker::kNone;
};

std::vector<LegendEntry> LegendEntries(const Axes& ax, const PanelColors& colors) {
  std::vector<LegendEntry> out;
  // Bars top-down, so that the legend reads like the stack.
  for (std::size_t i = ax.bars.size(); i-- > 0;) {
    if (!ax.bars[i].label.empty())
      out.push_back({ax.bars[i].label, colors.bars[i], LegendEntry::kBar});
  }
  for (std::size_t i = 0; i < ax.lines.size(); ++i) {
    const LineSeries& s = ax.lines[i];
    if (!s.label.empty())
      out.push_back({s.label, colors.lines[i], LegendEntry::kLine, s.dashed, s.marker});
  }
  for (std::size_t i = 0; i < ax.scatters.size(); ++i) {
    const ScatterSeries& s = ax.scatters[i];
    if (!s.label.empty())
      out.push_back({s.label, colors.scatters[i], LegendEntry::kScatter, false, s.marker});
  }
  return out;
}

constexpr double kLegendFont = 12, kLegendRow = 18, kLegendPad = 8;

double LegendWidth(cairo_t* cr, const std::vector<LegendEntry>& entries) {
  double w = 0;
  for (const LegendEntry& e : entries)
    w = std::max(w, internal::TextWidth(cr, e.label, {.size = kLegendFont}));
  return w + kLegendSwatch + 3 * kLegendPad;
}

void DrawLegend(cairo_t* cr, const std::vector<LegendEntry>& entries, LegendPosition pos,
                const Rect& area) {
  if (entries.empty() || pos == LegendPosition::kNone) return;
  const double w = LegendWidth(cr, entries);
  const double h = kLegendRow * static_cast<double>(entries.size()) + kLegendPad;
  const double gap = 8;
  double x = area.x + area.w - w - gap, y = area.y + gap;
  if (pos == LegendPosition::kTopLeft || pos == LegendPosition::kBottomLeft) x = area.x + gap;
  if (pos == LegendPosition::kBottomLeft || pos == LegendPosition::kBottomRight)
    y = area.y + area.h - h - gap;
  if (pos == LegendPosition::kOutsideRight) x = area.x + area.w + gap;
  cairo_rectangle(cr, x + 0.5, y + 0.5, w, h);
  SetColor(cr, kWhite, 0.9);
  cairo_fill_preserve(cr);
  SetColor(cr, {190, 190, 190, 255});
  cairo_set_line_width(cr, 1);
  cairo_stroke(cr);
  for (std::size_t i = 0; i < entries.size(); ++i) {
    const LegendEntry& e = entries[i];
    const double cy = y + kLegendPad / 2 + kLegendRow * (static_cast<double>(i) + 0.5);
    const double sx = x + kLegendPad;
    SetColor(cr, e.color);
    if (e.kind == LegendEntry::kBar) {
      cairo_rectangle(cr, sx + 4, cy - 6, kLegendSwatch - 8, 12);
      cairo_fill(cr);
    } else {
      if (e.kind == LegendEntry::kLine) {
        const double dash[] = {6, 4};
        cairo_set_dash(cr, dash, e.dashed ? 2 : 0, 0);
        cairo_set_line_width(cr, 2);
        cairo_move_to(cr, sx, cy);
        cairo_line_to(cr, sx + kLegendSwatch, cy);
        cairo_stroke(cr);
        cairo_set_dash(cr, nullptr, 0, 0);
      }
      MarkerPath(cr, e.marker, sx + kLegendSwatch / 2, cy, 7);
      cairo_fill(cr);
    }
    DrawText(cr, sx + kLegendSwatch + kLegendPad, cy, e.label,
             {.size = kLegendFont, .v = VAlign::kMiddle});
  }
}

void DrawSeries(cairo_t* cr, const Axes& ax, const PanelData& data, const PanelColors& colors,
                const Transform& t) {
  cairo_save(cr);
  cairo_rectangle(cr, t.area.x, t.area.y, t.area.w, t.area.h);
  cairo_clip(cr);
  for (std::size_t i = 0; i < ax.bars.size(); ++i) {
    const BarSeries& s = ax.bars[i];
    SetColor(cr, colors.bars[i]);
    for (std::size_t k = 0; k < s.x.size(); ++k) {
      const double bottom = data.bar_bottom[i][k];
      if (std::isnan(bottom)) continue;
      const double x0 = t.X(s.x[k] - ax.bar_width / 2), x1 = t.X(s.x[k] + ax.bar_width / 2);
      const double y0 = t.Y(bottom), y1 = t.Y(bottom + s.height[k]);
      cairo_rectangle(cr, x0, y1, x1 - x0, y0 - y1);
    }
    cairo_fill(cr);
  }
  cairo_set_line_join(cr, CAIRO_LINE_JOIN_ROUND);
  cairo_set_line_cap(cr, CAIRO_LINE_CAP_BUTT);
  for (std::size_t i = 0; i < ax.lines.size(); ++i) {
    const LineSeries& s = ax.lines[i];
    SetColor(cr, colors.lines[i]);
    const double dash[] = {3 * s.line_width, 2 * s.line_width};
    cairo_set_dash(cr, dash, s.dashed ? 2 : 0, 0);
    cairo_set_line_width(cr, s.line_width);
    bool pen_down = false;
    for (std::size_t k = 0; k < s.x.size(); ++k) {
      if (!Finite(s.x[k], s.y[k])) {
        pen_down = false;  // a gap: the points on either side stay apart
        continue;
      }
      if (pen_down) {
        cairo_line_to(cr, t.X(s.x[k]), t.Y(s.y[k]));
      } else {
        cairo_move_to(cr, t.X(s.x[k]), t.Y(s.y[k]));
      }
      pen_down = true;
    }
    cairo_stroke(cr);
    cairo_set_dash(cr, nullptr, 0, 0);
    if (s.marker != Marker::kNone) {
      for (std::size_t k = 0; k < s.x.size(); ++k) {
        if (Finite(s.x[k], s.y[k]))
          MarkerPath(cr, s.marker, t.X(s.x[k]), t.Y(s.y[k]), 2.5 * s.line_width + 2);
      }
      cairo_fill(cr);
    }
  }
  for (std::size_t i = 0; i < ax.scatters.size(); ++i) {
    const ScatterSeries& s = ax.scatters[i];
    SetColor(cr, colors.scatters[i]);
    for (std::size_t k = 0; k < s.x.size(); ++k) {
      if (Finite(s.x[k], s.y[k])) MarkerPath(cr, s.marker, t.X(s.x[k]), t.Y(s.y[k]), s.marker_size);
    }
    cairo_fill(cr);
  }
  cairo_restore(cr);
}

void DrawFrameAndTicks(cairo_t* cr, const Axes& ax, const Transform& t, const Axis& xa,
                       const Axis& ya) {
  const Rect& a = t.area;
  cairo_set_line_width(cr, 1);
  if (ax.grid) {
    SetColor(cr, kGridColor);
    for (const double v : xa.ticks) {
      const double x = std::round(t.X(v)) + 0.5;
      cairo_move_to(cr, x, a.y);
      cairo_line_to(cr, x, a.y + a.h);
    }
    for (const double v : ya.ticks) {
      const double y = std::round(t.Y(v)) + 0.5;
      cairo_move_to(cr, a.x, y);
      cairo_line_to(cr, a.x + a.w, y);
    }
    cairo_stroke(cr);
  }
  SetColor(cr, kFrameColor);
  const std::vector<std::string> xl = TickLabels(xa.ticks), yl = TickLabels(ya.ticks);
  const TextStyle tick_style{.size = 12, .color = kFrameColor};
  for (std::size_t i = 0; i < xa.ticks.size(); ++i) {
    const double x = std::round(t.X(xa.ticks[i])) + 0.5;
    cairo_move_to(cr, x, a.y + a.h);
    cairo_line_to(cr, x, a.y + a.h + kTickLength);
    TextStyle s = tick_style;
    s.h = HAlign::kCenter;
    s.v = VAlign::kTop;
    DrawText(cr, x, a.y + a.h + kTickLength + 2, xl[i], s);
  }
  for (std::size_t i = 0; i < ya.ticks.size(); ++i) {
    const double y = std::round(t.Y(ya.ticks[i])) + 0.5;
    cairo_move_to(cr, a.x - kTickLength, y);
    cairo_line_to(cr, a.x, y);
    TextStyle s = tick_style;
    s.h = HAlign::kRight;
    s.v = VAlign::kMiddle;
    DrawText(cr, a.x - kTickLength - 3, y, yl[i], s);
  }
  SetColor(cr, kFrameColor);
  cairo_stroke(cr);
  cairo_rectangle(cr, std::round(a.x) + 0.5, std::round(a.y) + 0.5, std::round(a.w),
                  std::round(a.h));
  cairo_stroke(cr);
}

void DrawPanel(cairo_t* cr, const Axes& ax, const Rect& cell, const std::string& where,
               PlotStats& stats) {
  const PanelData data = Examine(ax, where);
  stats.drawn_points += data.drawn;
  stats.skipped_points += data.skipped;
  if ((data.x.empty() && !ax.x_range) || (data.y.empty() && !ax.y_range)) {
    ThrowInvalidArgument(where, "has no finite data and no range to show");
  }
  // Lines commonly span the x axis end to end; only y gets headroom.
  const Axis xa = MakeAxis(ax.x_range, data.x, where + " x_range", false);
  const Axis ya = MakeAxis(ax.y_range, data.y, where + " y_range", true);
  const PanelColors colors = ResolveColors(ax);
  const std::vector<LegendEntry> legend = LegendEntries(ax, colors);

  const double left = ax.y_label.empty() ? 52 : 72;
  const double bottom = ax.x_label.empty() ? 30 : 52;
  const double top = ax.title.empty() ? 14 : 34;
  double right = 18;
  if (ax.legend == LegendPosition::kOutsideRight && !legend.empty())
    right += LegendWidth(cr, legend) + 8;
  Rect area{cell.x + left, cell.y + top, cell.w - left - right, cell.h - top - bottom};
  if (area.w < 40 || area.h < 30) ThrowInvalidArgument(where, "too small to draw (figure size)");
  const Transform t{area, xa.range, ya.range};

  cairo_rectangle(cr, area.x, area.y, area.w, area.h);
  SetColor(cr, kWhite);
  cairo_fill(cr);
  DrawFrameAndTicks(cr, ax, t, xa, ya);
  DrawSeries(cr, ax, data, colors, t);
  // The frame again over the data, so that bars ending at the border do not hide it.
  SetColor(cr, kFrameColor);
  cairo_set_line_width(cr, 1);
  cairo_rectangle(cr, std::round(area.x) + 0.5, std::round(area.y) + 0.5, std::round(area.w),
                  std::round(area.h));
  cairo_stroke(cr);

  DrawText(cr, area.x + area.w / 2, cell.y + 8, ax.title,
           {.size = 14, .bold = true, .h = HAlign::kCenter, .v = VAlign::kTop});
  DrawText(cr, area.x + area.w / 2, cell.y + cell.h - 6, ax.x_label,
           {.size = 13, .h = HAlign::kCenter, .v = VAlign::kBottom});
  DrawText(cr, cell.x + 8, area.y + area.h / 2, ax.y_label,
           {.size = 13, .h = HAlign::kCenter, .v = VAlign::kTop, .angle = std::numbers::pi / 2});
  DrawLegend(cr, legend, ax.legend, area);
}

}  // namespace

std::vector<double> NiceTicks(double lo, double hi, int target_count) {
  MPDM_CHECK_ARGUMENT(
      std::isfinite(lo) && std::isfinite(hi) && lo <= hi, "ticks range",
      "must be finite with lo <= hi, got [" + FormatNumber(lo) + ", " + FormatNumber(hi) + "]");
  MPDM_CHECK_ARGUMENT(target_count >= 2, "target_count", "must be >= 2");
  if (lo == hi) {
    const double d = lo == 0 ? 1 : 0.1 * std::abs(lo);
    lo -= d;
    hi += d;
  }
  const double range = NiceNumber(hi - lo, false);
  const double step = NiceNumber(range / (target_count - 1), true);
  // The tolerance keeps an end that lies on a tick (0.6 / 0.2 = 2.9999...) from adding one more.
  const double k0 = std::floor(lo / step + 1e-9), k1 = std::ceil(hi / step - 1e-9);
  std::vector<double> ticks;
  for (double k = k0; k <= k1; ++k) ticks.push_back(k == 0 ? 0.0 : k * step);
  return ticks;
}

std::vector<std::string> TickLabels(const std::vector<double>& ticks) {
  int decimals = 0;
  if (ticks.size() >= 2) {
    const double step = std::abs(ticks[1] - ticks[0]);
    if (step > 0)
      decimals = std::clamp(static_cast<int>(-std::floor(std::log10(step) + 1e-9)), 0, 12);
  }
  std::vector<std::string> out;
  char buf[64];
  for (const double t : ticks) {
    std::snprintf(buf, sizeof buf, "%.*f", decimals, t);
    std::string s = buf;
    if (s.find_first_not_of("-0.") == std::string::npos && s[0] == '-') s.erase(0, 1);  // no "-0"
    out.push_back(s);
  }
  return out;
}

Image Figure::Render(PlotStats* stats) const {
  MPDM_CHECK_ARGUMENT(!panels.empty(), "figure", "has no panels to draw");
  MPDM_CHECK_ARGUMENT(columns >= 1, "figure columns", "must be >= 1");
  const int cols = std::min<int>(columns, static_cast<int>(panels.size()));
  const int rows = (static_cast<int>(panels.size()) + cols - 1) / cols;
  const double title_h = title.empty() ? 0 : 34;
  const double cell_w = static_cast<double>(width) / cols;
  const double cell_h = (height - title_h) / rows;
  MPDM_CHECK_ARGUMENT(cell_w >= 100 && cell_h >= 80, "figure size",
                      "needs at least 100 x 80 px per panel, got " + std::to_string(width) + " x " +
                          std::to_string(height) + " for " + std::to_string(rows) + " x " +
                          std::to_string(cols) + " panels");
  Image image(width, height, kWhite);
  PlotStats local;
  {
    internal::Canvas canvas(image);
    cairo_t* cr = canvas.cr();
    DrawText(cr, width / 2.0, 8, title,
             {.size = 16, .bold = true, .h = HAlign::kCenter, .v = VAlign::kTop});
    for (std::size_t i = 0; i < panels.size(); ++i) {
      const int r = static_cast<int>(i) / cols, c = static_cast<int>(i) % cols;
      const Rect cell{c * cell_w, title_h + r * cell_h, cell_w, cell_h};
      std::string where = "figure panel " + std::to_string(i);
      if (!panels[i].title.empty()) where += " ('" + panels[i].title + "')";
      DrawPanel(cr, panels[i], cell, where, local);
    }
  }
  if (stats) *stats = local;
  return image;
}

void Figure::SavePng(const std::string& path, PlotStats* stats) const {
  Render(stats).SavePng(path);
}

Axes ReliabilityDiagram(std::span<const double> confidence, std::span<const double> accuracy,
                        std::span<const long> counts, std::string title) {
  MPDM_CHECK_ARGUMENT(confidence.size() == accuracy.size() && counts.size() == accuracy.size(),
                      "reliability bins", "confidence, accuracy and counts differ in length");
  MPDM_CHECK_ARGUMENT(!counts.empty(), "reliability bins", "need at least one bin");
  const double width = 1.0 / static_cast<double>(counts.size());
  BarSeries bars{.label = "accuracy per bin",
                 .color = {.explicit_color = Color{158, 198, 225, 255}}};
  LineSeries curve{.label = "accuracy vs mean confidence",
                   .color = {.palette_index = 0},
                   .marker = Marker::kCircle};
  for (std::size_t b = 0; b < counts.size(); ++b) {
    if (counts[b] <= 0) continue;
    bars.x.push_back((static_cast<double>(b) + 0.5) * width);
    bars.height.push_back(accuracy[b]);
    curve.x.push_back(confidence[b]);
    curve.y.push_back(accuracy[b]);
  }
  Axes ax{.title = std::move(title),
          .x_label = "confidence of the predicted class",
          .y_label = "observed accuracy",
          .x_range = Range{0, 1},
          .y_range = Range{0, 1},
          .bar_width = 0.92 * width,
          .legend = LegendPosition::kTopLeft};
  ax.lines.push_back({.label = "perfect calibration",
                      .x = {0, 1},
                      .y = {0, 1},
                      .color = {.explicit_color = Color{120, 120, 120, 255}},
                      .line_width = 1.5,
                      .dashed = true});
  ax.lines.push_back(std::move(curve));
  ax.bars.push_back(std::move(bars));
  return ax;
}

}  // namespace mpdm::viz

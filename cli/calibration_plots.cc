#include "calibration_plots.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "mpdm/calibration/validation.h"
#include "mpdm/common/error.h"
#include "mpdm/common/statistics.h"

namespace mpdm::cli {

viz::LineSeries EmpiricalCdf(std::span<const double> values, const std::string& label,
                             std::size_t max_points) {
  CheckArgument(max_points >= 2, "max_points", "must be >= 2");
  std::vector<double> sorted;
  sorted.reserve(values.size());
  for (double v : values) {
    if (std::isfinite(v)) sorted.push_back(v);
  }
  std::sort(sorted.begin(), sorted.end());
  viz::LineSeries line;
  line.label = label;
  const std::size_t n = sorted.size();
  const std::size_t m = std::min(n, max_points);
  for (std::size_t j = 0; j < m; ++j) {
    const std::size_t k = m == 1 ? 0 : (j * (n - 1) + (m - 1) / 2) / (m - 1);
    line.x.push_back(sorted[k]);
    line.y.push_back(static_cast<double>(k + 1) / static_cast<double>(n));
  }
  return line;
}

viz::Figure ValidationCdfFigure(std::span<const SampleSide> sides, const std::string& title) {
  CheckArgument(sides.size() >= 2, "sides", "needs the reference and at least one other");
  for (const SampleSide& side : sides) {
    CheckArgument(side.samples != nullptr, "sides", "'" + side.label + "' has no samples");
  }
  viz::Figure figure;
  figure.title = title;
  figure.columns = 3;
  const TrafficSamples& reference = *sides.front().samples;
  for (const SampleStatistic& stat : SampleStatistics()) {
    bool present = true;
    std::vector<double> pooled;
    for (const SampleSide& side : sides) {
      const std::vector<double>& v = side.samples->*stat.values;
      present = present && Compared(stat, reference, *side.samples) &&
                std::any_of(v.begin(), v.end(), [](double x) { return std::isfinite(x); });
      for (double x : v) {
        if (std::isfinite(x)) pooled.push_back(x);
      }
    }
    if (!present) continue;
    viz::Axes axes;
    axes.x_label = *stat.unit != '\0' ? stat.unit : stat.name;  // the lane has no unit
    axes.y_label = "share at or below";
    axes.title = std::string(stat.short_name) + ": KS D";
    for (std::size_t i = 0; i < sides.size(); ++i) {
      const std::vector<double>& v = sides[i].samples->*stat.values;
      axes.lines.push_back(EmpiricalCdf(v, sides[i].label));
      if (i == 0) continue;
      char d[32];
      std::snprintf(d, sizeof(d), "%s %.3f", i == 1 ? "" : " /",
                    KolmogorovSmirnov(reference.*stat.values, v).d);
      axes.title += d;
    }
    const double lo = Percentile(pooled, 0.01), hi = Percentile(pooled, 0.99);
    if (hi > lo) axes.x_range = viz::Range{lo, hi};
    axes.y_range = viz::Range{0.0, 1.0};
    axes.legend =
        figure.panels.empty() ? viz::LegendPosition::kBottomRight : viz::LegendPosition::kNone;
    figure.panels.push_back(std::move(axes));
  }
  const int rows = static_cast<int>((figure.panels.size() + 2) / 3);
  figure.width = 1200;
  figure.height = 80 + 300 * std::max(1, rows);
  return figure;
}

}  // namespace mpdm::cli

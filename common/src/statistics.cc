#include "mpdm/common/statistics.h"

#include <algorithm>
#include <cmath>
#include <numeric>

namespace mpdm {

double Percentile(std::vector<double> values, double q) {
  std::sort(values.begin(), values.end());
  return SortedQuantile(values, q);
}

double SortedQuantile(std::span<const double> sorted, double p) {
  if (sorted.empty()) return 0.0;
  const double h = std::clamp(p, 0.0, 1.0) * static_cast<double>(sorted.size() - 1);
  const auto lo = static_cast<std::size_t>(std::floor(h));
  const std::size_t hi = std::min(lo + 1, sorted.size() - 1);
  return sorted[lo] + (h - static_cast<double>(lo)) * (sorted[hi] - sorted[lo]);
}

Summary Summarise(std::span<const double> samples) {
  std::vector<double> v;
  v.reserve(samples.size());
  for (double x : samples) {
    if (std::isfinite(x)) v.push_back(x);
  }
  Summary s;
  s.n = v.size();
  if (v.empty()) return s;
  std::sort(v.begin(), v.end());
  s.mean = std::accumulate(v.begin(), v.end(), 0.0) / static_cast<double>(v.size());
  if (v.size() > 1) {
    double ss = 0;
    for (double x : v) ss += (x - s.mean) * (x - s.mean);
    s.stddev = std::sqrt(ss / static_cast<double>(v.size() - 1));
  }
  s.min = v.front();
  s.max = v.back();
  s.p05 = SortedQuantile(v, 0.05);
  s.p10 = SortedQuantile(v, 0.10);
  s.p25 = SortedQuantile(v, 0.25);
  s.median = SortedQuantile(v, 0.50);
  s.p75 = SortedQuantile(v, 0.75);
  s.p90 = SortedQuantile(v, 0.90);
  s.p95 = SortedQuantile(v, 0.95);
  return s;
}

}  // namespace mpdm

#pragma once
// Order statistics shared by every report (calibration, closed-loop summaries, demos, benchmarks).

#include <cstddef>
#include <span>
#include <vector>

namespace mpdm {

// The q-quantile of `values` (q in [0, 1], clamped), linearly interpolated between order
// statistics (the "type 7" rule of Hyndman & Fan, R's and NumPy's default); 0 for no values.
double Percentile(std::vector<double> values, double q);
// The same of values already sorted ascending (no copy).
double SortedQuantile(std::span<const double> sorted, double q);

struct Summary {
  std::size_t n = 0;
  double mean = 0, stddev = 0;  // stddev with n - 1 (0 for n < 2)
  double min = 0, p05 = 0, p10 = 0, p25 = 0, median = 0, p75 = 0, p90 = 0, p95 = 0, max = 0;
};

// Quantiles as Percentile. Non-finite samples are ignored; an empty input gives n = 0 and zeros.
Summary Summarise(std::span<const double> samples);

}  // namespace mpdm

#pragma once
// The validation figure of `mpdm calibrate`: real and generated traffic side by side as
// empirical distribution functions, one panel per statistic the validation compares
// (mpdm::SampleStatistics), so that where two samples part shows at a glance, not only their
// Kolmogorov-Smirnov distance.

#include <span>
#include <string>
#include <vector>

#include "mpdm/calibration/calibration.h"
#include "mpdm/viz/plot.h"

namespace mpdm::cli {

// The empirical distribution function of the finite values: the order statistics x_(k) against
// (k + 1) / n, thinned to at most max_points (>= 2) evenly spaced ranks, the first and last kept.
// Empty (no finite value) gives an empty series.
viz::LineSeries EmpiricalCdf(std::span<const double> values, const std::string& label,
                             std::size_t max_points = 400);

struct SampleSide {
  std::string label;  // legend ("highD recording 06")
  const TrafficSamples* samples = nullptr;
};

// One panel per statistic that every side has values of, holding each side's EmpiricalCdf. The
// first side is the reference (the real data): a panel's title, the statistic's short name,
// gives the KS distance of each other side to it. The x axis spans the pooled 1 % to 99 %
// quantiles (a few extreme gaps would squash the rest). Preconditions (std::invalid_argument):
// at least two sides, none null.
viz::Figure ValidationCdfFigure(std::span<const SampleSide> sides, const std::string& title);

}  // namespace mpdm::cli

#pragma once
// Order statistics shared by every report (closed-loop summaries, demos, benchmarks).

#include <vector>

namespace mpdm {

// The q-quantile of `values` (q in [0, 1], clamped), linearly interpolated between order
// statistics (the "type 7" rule of R and NumPy's default); 0 for no values.
double Percentile(std::vector<double> values, double q);

}  // namespace mpdm

#pragma once
// A scalar function of arc length given by samples, linearly interpolated and held constant
// beyond the first and last sample. Lane centre offsets and widths along the road use it.

#include <vector>

namespace mpdm {

class PiecewiseLinear {
 public:
  // A constant function.
  explicit PiecewiseLinear(double value = 0.0);
  // Preconditions: xs and ys have the same non-zero size, xs strictly increasing, all finite.
  PiecewiseLinear(std::vector<double> xs, std::vector<double> ys);

  double operator()(double x) const;
  const std::vector<double>& xs() const { return xs_; }
  const std::vector<double>& ys() const { return ys_; }

 private:
  std::vector<double> xs_;
  std::vector<double> ys_;
};

}  // namespace mpdm

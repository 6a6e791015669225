#include "mpdm/common/piecewise_linear.h"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <sstream>
#include <string>
#include <utility>

#include "mpdm/common/error.h"

namespace mpdm {

namespace {}  // namespace

PiecewiseLinear::PiecewiseLinear(double value) : xs_{0.0}, ys_{value} {
  MPDM_CHECK_ARGUMENT(std::isfinite(value), "value", "must be finite, got " + FormatNumber(value));
}

PiecewiseLinear::PiecewiseLinear(std::vector<double> xs, std::vector<double> ys)
    : xs_(std::move(xs)), ys_(std::move(ys)) {
  MPDM_CHECK_ARGUMENT(!xs_.empty(), "xs", "must hold at least one sample");
  MPDM_CHECK_ARGUMENT(
      ys_.size() == xs_.size(), "ys",
      "has " + std::to_string(ys_.size()) + " values for " + std::to_string(xs_.size()) + " xs");
  for (std::size_t i = 0; i < xs_.size(); ++i) {
    MPDM_CHECK_ARGUMENT(
        std::isfinite(xs_[i]), "xs",
        "xs[" + std::to_string(i) + "] is not finite (" + FormatNumber(xs_[i]) + ")");
    MPDM_CHECK_ARGUMENT(
        std::isfinite(ys_[i]), "ys",
        "ys[" + std::to_string(i) + "] is not finite (" + FormatNumber(ys_[i]) + ")");
    if (i > 0) {
      MPDM_CHECK_ARGUMENT(xs_[i] > xs_[i - 1], "xs",
                          "must be strictly increasing, but xs[" + std::to_string(i) + "] = " +
                              FormatNumber(xs_[i]) + " follows " + FormatNumber(xs_[i - 1]));
    }
  }
}

double PiecewiseLinear::operator()(double x) const {
  // NaN would fail every comparison below and index past the end.
  if (std::isnan(x)) return std::numeric_limits<double>::quiet_NaN();
  if (x <= xs_.front()) return ys_.front();
  if (x >= xs_.back()) return ys_.back();
  // xs_.front() < x < xs_.back(), so the bound lies in [1, size - 1].
  const auto hi =
      static_cast<std::size_t>(std::upper_bound(xs_.begin(), xs_.end(), x) - xs_.begin());
  const std::size_t lo = hi - 1;
  const double t = (x - xs_[lo]) / (xs_[hi] - xs_[lo]);
  return ys_[lo] + t * (ys_[hi] - ys_[lo]);
}

}  // namespace mpdm

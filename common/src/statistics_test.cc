#include "mpdm/common/statistics.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

namespace mpdm {
namespace {

TEST(PercentileTest, InterpolatesBetweenOrderStatistics) {
  EXPECT_DOUBLE_EQ(Percentile({}, 0.5), 0.0);
  EXPECT_DOUBLE_EQ(Percentile({3, 1, 2}, 0.5), 2.0);  // unsorted input
  EXPECT_DOUBLE_EQ(Percentile({1, 2}, 1.0), 2.0);
  EXPECT_DOUBLE_EQ(Percentile({1, 2}, 0.0), 1.0);
  // NumPy: np.percentile([10, 20, 30, 40], 90) = 37.
  EXPECT_DOUBLE_EQ(Percentile({40, 10, 30, 20}, 0.9), 37.0);
  EXPECT_DOUBLE_EQ(Percentile({5}, 0.99), 5.0);
  EXPECT_DOUBLE_EQ(Percentile({1, 2}, 7.0), 2.0);  // q clamped
}

TEST(SummariseTest, QuantilesMeanAndSpread) {
  const std::vector<double> x = {5, 1, 4, 2, 3, std::nan("")};
  const Summary s = Summarise(x);
  EXPECT_EQ(s.n, 5u);
  EXPECT_DOUBLE_EQ(s.mean, 3.0);
  EXPECT_DOUBLE_EQ(s.stddev, std::sqrt(2.5));
  EXPECT_DOUBLE_EQ(s.median, 3.0);
  EXPECT_DOUBLE_EQ(s.p25, 2.0);
  EXPECT_DOUBLE_EQ(s.p10, 1.4);  // 1 + 0.4 (2 - 1)
  EXPECT_DOUBLE_EQ(s.min, 1.0);
  EXPECT_DOUBLE_EQ(s.max, 5.0);
  EXPECT_EQ(Summarise(std::vector<double>{}).n, 0u);
}

}  // namespace
}  // namespace mpdm

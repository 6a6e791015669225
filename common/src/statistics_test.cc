#include "mpdm/common/statistics.h"

#include <gtest/gtest.h>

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

}  // namespace
}  // namespace mpdm

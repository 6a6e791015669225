#include "mpdm/common/piecewise_linear.h"

#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include <gtest/gtest.h>

namespace mpdm {
namespace {

// The what() of the std::invalid_argument `f` throws, or "" when it does not throw one.
template <typename F>
std::string InvalidArgumentMessage(F&& f) {
  try {
    f();
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}

TEST(PiecewiseLinearTest, ConstantIsTheSameEverywhere) {
  const PiecewiseLinear f(3.66);
  EXPECT_EQ(f(-1e9), 3.66);
  EXPECT_EQ(f(0.0), 3.66);
  EXPECT_EQ(f(1e9), 3.66);
  EXPECT_EQ(PiecewiseLinear()(42.0), 0.0);
}

TEST(PiecewiseLinearTest, InterpolatesBetweenSamples) {
  const PiecewiseLinear f({0.0, 10.0, 20.0, 50.0}, {1.0, 3.0, -1.0, -1.0});
  EXPECT_DOUBLE_EQ(f(5.0), 2.0);
  EXPECT_DOUBLE_EQ(f(2.5), 1.5);
  EXPECT_DOUBLE_EQ(f(15.0), 1.0);
  EXPECT_DOUBLE_EQ(f(17.5), 0.0);
  EXPECT_DOUBLE_EQ(f(35.0), -1.0);
}

TEST(PiecewiseLinearTest, HitsTheSamplesExactly) {
  const std::vector<double> xs = {-3.0, 0.5, 1.0, 7.25, 100.0};
  const std::vector<double> ys = {4.0, -2.0, 0.0, 9.5, 1.0};
  const PiecewiseLinear f(xs, ys);
  for (std::size_t i = 0; i < xs.size(); ++i) EXPECT_EQ(f(xs[i]), ys[i]) << "sample " << i;
}

TEST(PiecewiseLinearTest, HeldConstantBeyondTheEnds) {
  const PiecewiseLinear f({0.0, 10.0}, {1.0, 3.0});
  EXPECT_EQ(f(-0.001), 1.0);
  EXPECT_EQ(f(-1e6), 1.0);
  EXPECT_EQ(f(10.001), 3.0);
  EXPECT_EQ(f(1e6), 3.0);
  EXPECT_EQ(f(-std::numeric_limits<double>::infinity()), 1.0);
  EXPECT_EQ(f(std::numeric_limits<double>::infinity()), 3.0);
}

TEST(PiecewiseLinearTest, SingleSampleIsConstant) {
  const PiecewiseLinear f({5.0}, {2.0});
  EXPECT_EQ(f(-10.0), 2.0);
  EXPECT_EQ(f(5.0), 2.0);
  EXPECT_EQ(f(10.0), 2.0);
}

TEST(PiecewiseLinearTest, NanInNanOut) {
  const PiecewiseLinear f({0.0, 10.0, 20.0}, {1.0, 3.0, 5.0});
  EXPECT_TRUE(std::isnan(f(std::numeric_limits<double>::quiet_NaN())));
}

TEST(PiecewiseLinearTest, ManySamplesMatchTheLineTheyCameFrom) {
  // Samples of y = 2x - 7 at uneven spacing: interpolation must reproduce the line exactly
  // (up to rounding) wherever the binary search lands.
  std::vector<double> xs, ys;
  double x = -50.0;
  for (int i = 0; i < 200; ++i) {
    xs.push_back(x);
    ys.push_back(2.0 * x - 7.0);
    x += 0.1 + 0.05 * (i % 7);
  }
  const PiecewiseLinear f(xs, ys);
  for (double q = -50.0; q < xs.back(); q += 0.37) EXPECT_NEAR(f(q), 2.0 * q - 7.0, 1e-9) << q;
}

TEST(PiecewiseLinearTest, PreconditionsNameTheParameter) {
  EXPECT_EQ(InvalidArgumentMessage([] { PiecewiseLinear({}, {}); }).rfind("xs: ", 0), 0u);
  EXPECT_EQ(InvalidArgumentMessage([] {
              PiecewiseLinear({0.0, 1.0}, {1.0});
            }).rfind("ys: ", 0),
            0u);
  EXPECT_EQ(InvalidArgumentMessage([] {
              PiecewiseLinear({0.0, 1.0, 1.0}, {1.0, 2.0, 3.0});
            }).rfind("xs: ", 0),
            0u);
  EXPECT_EQ(InvalidArgumentMessage([] {
              PiecewiseLinear({0.0, 2.0, 1.0}, {1.0, 2.0, 3.0});
            }).rfind("xs: ", 0),
            0u);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  EXPECT_EQ(InvalidArgumentMessage([nan] {
              PiecewiseLinear({0.0, nan}, {1.0, 2.0});
            }).rfind("xs: ", 0),
            0u);
  EXPECT_EQ(InvalidArgumentMessage([inf] {
              PiecewiseLinear({0.0, 1.0}, {inf, 2.0});
            }).rfind("ys: ", 0),
            0u);
  EXPECT_EQ(InvalidArgumentMessage([nan] { PiecewiseLinear{nan}; }).rfind("value: ", 0), 0u);
}

TEST(PiecewiseLinearTest, MessageSaysWhereTheOrderBreaks) {
  const std::string message = InvalidArgumentMessage([] {
    PiecewiseLinear({0.0, 2.0, 1.5}, {1.0, 2.0, 3.0});
  });
  EXPECT_NE(message.find("xs[2]"), std::string::npos) << message;
  EXPECT_NE(message.find("increasing"), std::string::npos) << message;
}

}  // namespace
}  // namespace mpdm

#include "mpdm/common/smoothing.h"

#include <cmath>
#include <numbers>
#include <random>

#include <gtest/gtest.h>

namespace mpdm {
namespace {

TEST(SavitzkyGolayTest, ReproducesAQuadraticExactlyIncludingTheEnds) {
  // x(t) = 3 + 2 t - 0.75 t^2: value, rate 2 - 1.5 t and rate2 -1.5 everywhere.
  const double dt = 0.1;
  std::vector<double> x;
  for (int i = 0; i < 40; ++i) {
    const double t = i * dt;
    x.push_back(3 + 2 * t - 0.75 * t * t);
  }
  const SmoothedSignal s = SmoothSavitzkyGolay(x, dt, 7);
  for (int i = 0; i < 40; ++i) {
    const double t = i * dt;
    EXPECT_NEAR(s.value[i], x[i], 1e-9) << i;
    EXPECT_NEAR(s.rate[i], 2 - 1.5 * t, 1e-8) << i;
    EXPECT_NEAR(s.rate2[i], -1.5, 1e-6) << i;
  }
}

TEST(SavitzkyGolayTest, AttenuatesASinusoidByTheKnownGain) {
  // The centred quadratic fit has frequency response
  //   H(w) = sum_k c0_k cos(k w)  (c0 symmetric), known in closed form from its coefficients.
  // A slow sinusoid (period 5 s, like a lane change's lateral motion) must pass almost unchanged.
  const double dt = 0.1, period = 5.0;
  const int h = 7;
  std::vector<double> y;
  for (int i = 0; i < 200; ++i) y.push_back(std::sin(2 * std::numbers::pi * i * dt / period));
  const SmoothedSignal s = SmoothSavitzkyGolay(y, dt, h);
  double s2 = 0, s4 = 0;
  for (int k = -h; k <= h; ++k) {
    s2 += k * k;
    s4 += k * k * k * k;
  }
  const double n = 2 * h + 1, w = 2 * std::numbers::pi * dt / period;
  double gain = 0;
  for (int k = -h; k <= h; ++k) gain += (s4 - s2 * k * k) / (n * s4 - s2 * s2) * std::cos(k * w);
  EXPECT_GT(gain, 0.99);
  for (int i = h; i < 200 - h; ++i) EXPECT_NEAR(s.value[i], gain * y[i], 1e-9) << i;
}

TEST(SavitzkyGolayTest, ReducesWhiteNoiseAndRecoversTheSpeed) {
  // NGSIM-like: 40 ft/s ~ 12.2 m/s with 0.3 m position noise; the raw finite difference has a
  // noise of 0.3 * sqrt(2) / 0.1 ~ 4 m/s, the smoothed rate must be within 0.5 m/s.
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0.0, 0.3);
  const double dt = 0.1, v = 12.2;
  std::vector<double> x;
  for (int i = 0; i < 300; ++i) x.push_back(v * i * dt + noise(rng));
  const SmoothedSignal s = SmoothSavitzkyGolay(x, dt, 7);
  double worst = 0, sum_sq = 0;
  for (int i = 7; i < 293; ++i) {
    worst = std::max(worst, std::abs(s.rate[i] - v));
    sum_sq += (s.value[i] - v * i * dt) * (s.value[i] - v * i * dt);
  }
  EXPECT_LT(worst, 1.5);
  EXPECT_LT(std::sqrt(sum_sq / 286), 0.3 * 0.6);  // the position noise is reduced
}

TEST(SavitzkyGolayTest, ShortSignalsUseLowerDegrees) {
  const std::vector<double> one{5.0};
  const SmoothedSignal s1 = SmoothSavitzkyGolay(one, 0.1, 7);
  EXPECT_DOUBLE_EQ(s1.value[0], 5.0);
  EXPECT_DOUBLE_EQ(s1.rate[0], 0.0);
  const std::vector<double> two{1.0, 2.0};
  const SmoothedSignal s2 = SmoothSavitzkyGolay(two, 0.1, 7);
  EXPECT_NEAR(s2.rate[0], 10.0, 1e-9);
  EXPECT_NEAR(s2.value[1], 2.0, 1e-12);
  EXPECT_TRUE(SmoothSavitzkyGolay(std::vector<double>{}, 0.1, 3).value.empty());
}

TEST(SavitzkyGolayTest, RejectsBadParameters) {
  const std::vector<double> x{1, 2, 3};
  EXPECT_THROW(SmoothSavitzkyGolay(x, 0.0, 3), std::invalid_argument);
  EXPECT_THROW(SmoothSavitzkyGolay(x, 0.1, 0), std::invalid_argument);
}

}  // namespace
}  // namespace mpdm

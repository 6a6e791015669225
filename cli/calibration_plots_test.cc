#include "calibration_plots.h"

#include <cmath>
#include <limits>
#include <stdexcept>

#include <gtest/gtest.h>

namespace mpdm::cli {
namespace {

TEST(EmpiricalCdfTest, StepsAtTheOrderStatisticsOfTheFiniteValues) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const viz::LineSeries line = EmpiricalCdf(std::vector<double>{3.0, nan, 1.0, 2.0}, "real");
  EXPECT_EQ(line.label, "real");
  EXPECT_EQ(line.x, (std::vector<double>{1.0, 2.0, 3.0}));
  ASSERT_EQ(line.y.size(), 3u);
  EXPECT_DOUBLE_EQ(line.y[0], 1.0 / 3.0);
  EXPECT_DOUBLE_EQ(line.y[1], 2.0 / 3.0);
  EXPECT_DOUBLE_EQ(line.y[2], 1.0);
  EXPECT_TRUE(EmpiricalCdf(std::vector<double>{nan}, "none").x.empty());
  EXPECT_THROW(EmpiricalCdf(std::vector<double>{1.0}, "x", 1), std::invalid_argument);
}

TEST(EmpiricalCdfTest, ThinsToEvenlySpacedRanksKeepingBothEnds) {
  std::vector<double> v;
  for (int i = 1000; i >= 0; --i) v.push_back(i);
  const viz::LineSeries line = EmpiricalCdf(v, "", 11);
  ASSERT_EQ(line.x.size(), 11u);
  for (std::size_t j = 0; j < 11; ++j) {
    EXPECT_DOUBLE_EQ(line.x[j], 100.0 * static_cast<double>(j));
    EXPECT_DOUBLE_EQ(line.y[j], (100.0 * static_cast<double>(j) + 1.0) / 1001.0);
  }
}

TrafficSamples Samples(double speed_offset, bool full_traffic) {
  TrafficSamples t;
  for (int i = 0; i < 50; ++i) {
    t.speed_mps.push_back(speed_offset + i);
    t.time_headway_s.push_back(1.0 + 0.01 * i);
    if (full_traffic) t.lane.push_back(1 + i % 3);
  }
  return t;
}

TEST(ValidationCdfFigureTest, OnePanelPerStatisticEverySideHasWithTheKsDistanceInItsTitle) {
  const TrafficSamples real = Samples(0.0, true);
  const TrafficSamples apart = Samples(100.0, true);  // speeds disjoint from the real ones: D = 1
  const TrafficSamples same = Samples(0.0, true);
  const std::vector<SampleSide> sides = {{"real", &real}, {"apart", &apart}, {"same", &same}};
  const viz::Figure f = ValidationCdfFigure(sides, "validation");
  // Speed, time headway and lane: the other statistics have no values.
  ASSERT_EQ(f.panels.size(), 3u);
  EXPECT_EQ(f.panels[0].title, "speed: KS D 1.000 / 0.000");
  EXPECT_EQ(f.panels[1].title, "time headway: KS D 0.000 / 0.000");
  EXPECT_EQ(f.panels[2].title, "lane: KS D 0.000 / 0.000");
  ASSERT_EQ(f.panels[0].lines.size(), 3u);
  EXPECT_EQ(f.panels[0].lines[1].label, "apart");
  // The x axis spans the pooled 1 % to 99 % quantiles of the speeds 0..49 and 100..149 (x2).
  ASSERT_TRUE(f.panels[0].x_range.has_value());
  EXPECT_LT(f.panels[0].x_range->lo, 2.0);
  EXPECT_GT(f.panels[0].x_range->hi, 147.0);
  const viz::Image image = f.Render();
  EXPECT_EQ(image.width(), f.width);

  // A side without full traffic drops the lane panel.
  const TrafficSamples pieces = Samples(0.0, false);
  const std::vector<SampleSide> mixed = {{"real", &real}, {"pieces", &pieces}};
  EXPECT_EQ(ValidationCdfFigure(mixed, "").panels.size(), 2u);

  EXPECT_THROW(ValidationCdfFigure(std::vector<SampleSide>{{"real", &real}}, ""),
               std::invalid_argument);
  EXPECT_THROW(ValidationCdfFigure(std::vector<SampleSide>{{"real", &real}, {"x", nullptr}}, ""),
               std::invalid_argument);
}

}  // namespace
}  // namespace mpdm::cli

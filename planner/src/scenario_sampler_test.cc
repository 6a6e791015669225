#include "mpdm/planner/scenario_sampler.h"

#include <cmath>
#include <numeric>

#include <gtest/gtest.h>

namespace mpdm {
namespace {

double WeightSum(const std::vector<Scenario>& s) {
  return std::accumulate(s.begin(), s.end(), 0.0,
                         [](double a, const Scenario& x) { return a + x.weight; });
}

TEST(ScenarioSamplerTest, MostLikelyFirstWithItsExactProbability) {
  const std::vector<std::array<double, 3>> p = {{0.7, 0.2, 0.1}, {0.1, 0.8, 0.1}};
  const std::vector<char> sampled = {1, 1};
  const std::vector<Scenario> s = SampleScenarios(p, sampled, {});
  ASSERT_GE(s.size(), 2u);
  EXPECT_EQ(s[0].behavior, (std::vector<int>{0, 1}));
  EXPECT_NEAR(s[0].probability, 0.56, 1e-12);
  EXPECT_NEAR(s[0].weight, 0.56, 1e-12);
  EXPECT_NEAR(WeightSum(s), 1.0, 1e-12);
  for (std::size_t k = 2; k < s.size(); ++k) EXPECT_LE(s[k].weight, s[k - 1].weight);
}

TEST(ScenarioSamplerTest, WeightsConvergeToTheLikelihoods) {
  // One vehicle: the three scenarios' weights estimate 0.5, 0.3, 0.2.
  const std::vector<std::array<double, 3>> p = {{0.5, 0.3, 0.2}};
  ScenarioSamplerOptions o;
  o.draws = 20000;
  const std::vector<Scenario> s = SampleScenarios(p, std::vector<char>{1}, o);
  ASSERT_EQ(s.size(), 3u);
  EXPECT_NEAR(s[0].weight, 0.5, 1e-12);
  EXPECT_EQ(s[1].behavior[0], 1);
  EXPECT_NEAR(s[1].weight, 0.3, 0.01);
  EXPECT_NEAR(s[2].weight, 0.2, 0.01);
}

TEST(ScenarioSamplerTest, UnsampledAndUnlikelyBehavioursAreNeverDrawn) {
  const std::vector<std::array<double, 3>> p = {{0.4, 0.3, 0.3}, {0.6, 0.39, 0.01}};
  ScenarioSamplerOptions o;
  o.draws = 2000;
  o.min_likelihood = 0.02;
  const std::vector<Scenario> s = SampleScenarios(p, std::vector<char>{0, 1}, o);
  ASSERT_EQ(s.size(), 2u);  // vehicle 0 fixed at LK, vehicle 1 LK or LCL (LCR pruned)
  for (const Scenario& x : s) {
    EXPECT_EQ(x.behavior[0], 0);
    EXPECT_NE(x.behavior[1], 2);
  }
  EXPECT_NEAR(s[0].probability, 0.6 / 0.99, 1e-12);
}

TEST(ScenarioSamplerTest, CapsTheCountAndIsDeterministic) {
  std::vector<std::array<double, 3>> p(8, {0.4, 0.3, 0.3});
  std::vector<char> sampled(8, 1);
  ScenarioSamplerOptions o;
  o.max_scenarios = 5;
  const std::vector<Scenario> a = SampleScenarios(p, sampled, o);
  const std::vector<Scenario> b = SampleScenarios(p, sampled, o);
  ASSERT_EQ(a.size(), 5u);
  EXPECT_NEAR(WeightSum(a), 1.0, 1e-12);
  for (std::size_t k = 0; k < a.size(); ++k) {
    EXPECT_EQ(a[k].behavior, b[k].behavior);
    EXPECT_EQ(a[k].weight, b[k].weight);
  }
  o.max_scenarios = 1;
  EXPECT_EQ(SampleScenarios(p, sampled, o).size(), 1u);
}

TEST(ScenarioSamplerTest, RefusesBadLikelihoods) {
  const std::vector<char> one = {1};
  EXPECT_THROW(SampleScenarios(std::vector<std::array<double, 3>>(1, {0.0, 0.0, 0.0}), one, {}),
               std::invalid_argument);
  EXPECT_THROW(
      SampleScenarios(std::vector<std::array<double, 3>>(1, {std::nan(""), 0.0, 1.0}), one, {}),
      std::invalid_argument);
  EXPECT_THROW(SampleScenarios(std::vector<std::array<double, 3>>{}, one, {}),
               std::invalid_argument);
}

}  // namespace
}  // namespace mpdm

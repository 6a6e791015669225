#include "mpdm/policies/mobil.h"

#include <cmath>
#include <stdexcept>
#include <string>

#include <gtest/gtest.h>

namespace mpdm {
namespace {

MobilAccelerations Example() {
  MobilAccelerations acc;
  acc.self_now = -1.0;
  acc.self_after = 0.5;
  acc.new_follower_now = 0.2;
  acc.new_follower_after = -0.6;
  acc.old_follower_now = -0.4;
  acc.old_follower_after = 0.3;
  return acc;
}

TEST(MobilTest, HandComputedIncentiveWithTheKeepRightBias) {
  const MobilParams p;  // politeness 0.3, threshold 0.2, bias 0.1
  // Own advantage 1.5; others 0.3 * (-0.8 + 0.7) = -0.03.
  const MobilResult left = EvaluateMobil(p, Example(), /*to_left=*/true);
  EXPECT_NEAR(left.incentive, 1.5 - 0.03 - 0.2 - 0.1, 1e-12);
  EXPECT_TRUE(left.safe);
  EXPECT_TRUE(left.change());
  const MobilResult right = EvaluateMobil(p, Example(), /*to_left=*/false);
  EXPECT_NEAR(right.incentive, 1.5 - 0.03 - 0.2 + 0.1, 1e-12);
  EXPECT_NEAR(right.incentive - left.incentive, 2.0 * p.bias_right, 1e-12);
}

TEST(MobilTest, BiasMakesAMarginalChangeRightButNotLeft) {
  const MobilParams p;
  MobilAccelerations acc;
  acc.self_now = 0.0;
  acc.self_after = 0.25;  // between threshold - bias (0.1) and threshold + bias (0.3)
  EXPECT_FALSE(EvaluateMobil(p, acc, /*to_left=*/true).change());
  EXPECT_NEAR(EvaluateMobil(p, acc, true).incentive, -0.05, 1e-12);
  EXPECT_TRUE(EvaluateMobil(p, acc, /*to_left=*/false).change());
  EXPECT_NEAR(EvaluateMobil(p, acc, false).incentive, 0.15, 1e-12);
}

TEST(MobilTest, PolitenessWeighsTheOthers) {
  MobilParams p;
  p.bias_right = 0.0;
  MobilAccelerations acc;
  acc.self_after = 1.0;
  acc.new_follower_now = 0.5;
  acc.new_follower_after = -2.5;  // the new follower loses 3 m/s^2
  p.politeness = 0.0;
  EXPECT_NEAR(EvaluateMobil(p, acc, true).incentive, 0.8, 1e-12);
  p.politeness = 1.0;  // altruist: the follower's loss outweighs the gain
  EXPECT_NEAR(EvaluateMobil(p, acc, true).incentive, 1.0 - 3.0 - 0.2, 1e-12);
  EXPECT_FALSE(EvaluateMobil(p, acc, true).change());
}

TEST(MobilTest, UnsafeNewFollowerVetoesAnyIncentive) {
  const MobilParams p;  // b_safe = 4
  MobilAccelerations acc;
  acc.self_now = -3.0;
  acc.self_after = 1.0;
  acc.new_follower_after = -4.5;
  const MobilResult r = EvaluateMobil(p, acc, false);
  EXPECT_FALSE(r.safe);
  EXPECT_GT(r.incentive, 0.0);
  EXPECT_FALSE(r.change());
  acc.new_follower_after = -4.0;  // exactly b_safe is still acceptable
  EXPECT_TRUE(EvaluateMobil(p, acc, false).safe);
  // Cutting in so close that oneself must brake hard is unsafe too.
  acc.self_after = -4.2;
  EXPECT_FALSE(EvaluateMobil(p, acc, false).safe);
}

TEST(MobilTest, ValidateNamesTheField) {
  const auto expect_names = [](MobilParams p, const std::string& field) {
    try {
      Validate(p);
      ADD_FAILURE() << field << " was accepted";
    } catch (const std::invalid_argument& e) {
      EXPECT_EQ(std::string(e.what()).rfind(field + ":", 0), 0u) << e.what();
    }
  };
  EXPECT_NO_THROW(Validate(MobilParams{}));
  MobilParams p;
  p.politeness = -0.1;
  expect_names(p, "politeness");
  p = {};
  p.threshold = std::nan("");
  expect_names(p, "threshold");
  p = {};
  p.bias_right = -0.1;
  expect_names(p, "bias_right");
  p = {};
  p.safe_braking = 0.0;
  expect_names(p, "safe_braking");
}

}  // namespace
}  // namespace mpdm

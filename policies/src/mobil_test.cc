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

// IDM written out for the test (v0 30, T 1.5, s0 2, a 1, b 1.5, delta 4: IdmParams' defaults).
double Idm(double v, double gap, double v_lead) {
  const double s_star = 2.0 + v * 1.5 + v * (v - v_lead) / (2.0 * std::sqrt(1.5));
  return 1.0 - std::pow(v / 30.0, 4) - (std::isinf(gap) ? 0.0 : std::pow(s_star / gap, 2));
}

TEST(MobilTest, AccelerationsOfASceneByHand) {
  MobilScene scene;
  scene.speed = 25;
  scene.length = 5;
  const IdmParams idm;
  // Alone on the road: free acceleration before and after, nobody else concerned.
  MobilAccelerations acc = MobilAccelerationsOf(idm, scene);
  EXPECT_NEAR(acc.self_now, Idm(25, INFINITY, 0), 1e-12);
  EXPECT_NEAR(acc.self_after, acc.self_now, 1e-12);
  EXPECT_EQ(acc.new_follower_now, 0.0);
  EXPECT_EQ(acc.old_follower_after, 0.0);

  scene.leader = {.exists = true, .gap = 30, .speed = 22};
  scene.follower = {.exists = true, .gap = 25, .speed = 26};
  scene.target_leader = {.exists = true, .gap = 60, .speed = 28};
  scene.target_follower = {.exists = true, .gap = 15, .speed = 27};
  acc = MobilAccelerationsOf(idm, scene);
  EXPECT_NEAR(acc.self_now, Idm(25, 30, 22), 1e-12);
  EXPECT_NEAR(acc.self_after, Idm(25, 60, 28), 1e-12);
  // The new follower now follows the target leader across the gap the decider would fill.
  EXPECT_NEAR(acc.new_follower_now, Idm(27, 15 + 5 + 60, 28), 1e-12);
  EXPECT_NEAR(acc.new_follower_after, Idm(27, 15, 25), 1e-12);
  EXPECT_NEAR(acc.old_follower_now, Idm(26, 25, 25), 1e-12);
  EXPECT_NEAR(acc.old_follower_after, Idm(26, 25 + 5 + 30, 22), 1e-12);

  scene.leader = {};  // the old follower drives free once the decider has left
  EXPECT_NEAR(MobilAccelerationsOf(idm, scene).old_follower_after, Idm(26, INFINITY, 0), 1e-12);
}

TEST(MobilTest, BrakingFloorCapsOnlyWhatIsHarderThanSafe) {
  MobilAccelerations acc;
  acc.self_now = 0.3;
  acc.self_after = -13.5;  // a vehicle alongside
  acc.new_follower_now = -1.0;
  acc.new_follower_after = -4.5;
  acc.old_follower_now = -4.0;
  acc.old_follower_after = 0.8;
  const MobilAccelerations f = WithBrakingFloor(acc, 4.0);
  EXPECT_EQ(f.self_now, 0.3);
  EXPECT_EQ(f.self_after, -4.0);
  EXPECT_EQ(f.new_follower_now, -1.0);
  EXPECT_EQ(f.new_follower_after, -4.0);
  EXPECT_EQ(f.old_follower_now, -4.0);
  EXPECT_EQ(f.old_follower_after, 0.8);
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

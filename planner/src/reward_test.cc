#include "mpdm/planner/reward.h"

#include <gtest/gtest.h>

#include "mpdm/forward_sim/simulator.h"
#include "planner_test_scenes.h"

namespace mpdm {
namespace {

World::Vehicle At(const Road& road, std::int64_t id, int lane, double s, double speed) {
  World::Vehicle v;
  v.id = id;
  v.state.x = s;
  v.state.y = road.lane(lane).centre_offset(s);
  v.state.speed = speed;
  return v;
}

TEST(RewardTest, CruisingAloneAtTheDesiredSpeedScoresProgressOnly) {
  const Road road = testing::StraightRoad();
  World world(&road, {At(road, 0, 2, 100, 25.0)});
  RewardWeights w;
  RolloutScorer scorer(w, {}, 25.0, 4.0, world, 0);
  // Move the ego by hand at exactly 25 m/s for 4 s in 0.2 s steps.
  for (int k = 1; k <= 20; ++k) {
    VehicleState s = world.vehicle(0).state;
    s.x = 100 + 25.0 * 0.2 * k;
    world.SetState(0, s);
    world.Update();
    scorer.Observe(world, 0.2);
  }
  const RewardTerms r = scorer.Finish(world);
  EXPECT_NEAR(r.efficiency, w.progress * 1.0, 1e-9);  // 100 m = 25 m/s * 4 s
  EXPECT_EQ(r.safety, 0.0);
  EXPECT_EQ(r.comfort, 0.0);
  EXPECT_EQ(r.navigation, 0.0);
  EXPECT_FALSE(scorer.collided());
}

TEST(RewardTest, CollisionAndCloseLeaderCostSafety) {
  const Road road = testing::StraightRoad();
  World world(&road, {At(road, 0, 2, 100, 20.0), At(road, 1, 2, 104, 10.0)});
  RewardWeights w;
  RolloutScorer scorer(w, {}, 20.0, 4.0, world, 0);
  scorer.Observe(world, 0.2);
  EXPECT_TRUE(scorer.collided());  // 4 m apart with 4.5 m long boxes
  // TTC = gap / closing speed = (4 - 4.5) / 10 < 0: the hinge saturates above 1.
  EXPECT_LT(scorer.Finish(world).safety, -w.collision);
}

TEST(RewardTest, RouteLaneAndExitUrgency) {
  const Road road = testing::StraightRoad();
  EXPECT_EQ(LaneDistance(road, 1, 3, 100), 2);
  EXPECT_EQ(LaneDistance(road, 3, 1, 100), 2);
  EXPECT_EQ(LaneDistance(road, 2, 2, 100), 0);
  World world(&road, {At(road, 0, 1, 100, 20.0)});
  RewardWeights w;
  RoutePreference route;
  route.target_lane = 3;
  RolloutScorer far(w, route, 20.0, 4.0, world, 0);
  EXPECT_NEAR(far.Finish(world).navigation, -2 * w.route_lane, 1e-12);
  route.exit_s = 100 + w.exit_horizon / 2;
  RolloutScorer near(w, route, 20.0, 4.0, world, 0);
  EXPECT_NEAR(near.Finish(world).navigation, -2 * w.route_lane - w.exit_urgency * 2 * 0.5, 1e-12);
}

TEST(RewardTest, ConsistencyPrefersThePreviousTarget) {
  RewardWeights w;
  const EgoPolicy lk{LateralIntent::kKeep, SpeedVariant::kKeep};
  const EgoPolicy lk_acc{LateralIntent::kKeep, SpeedVariant::kAccelerate};
  EXPECT_EQ(ConsistencyReward(w, lk, 2, std::nullopt), 0.0);
  EXPECT_EQ(ConsistencyReward(w, lk, 2, PreviousDecision{lk, 2}), 0.0);
  EXPECT_EQ(ConsistencyReward(w, lk_acc, 2, PreviousDecision{lk, 2}), -w.switch_speed);
  EXPECT_EQ(ConsistencyReward(w, lk, 1, PreviousDecision{lk, 2}), -w.switch_target);
}

}  // namespace
}  // namespace mpdm

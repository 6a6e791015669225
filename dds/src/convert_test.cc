#include "mpdm/dds/convert.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace mpdm::dds {
namespace {

StateSample Good() {
  return {
      .id = 12,
      .stamp = 3.2,
      .state =
          {.x = 100, .y = -5.5, .heading = 0.02, .speed = 24, .accel = -0.5, .curvature = 0.001},
      .shape = {.length = 4.6, .width = 1.9},
      .lane_id = 2};
}

TEST(ConvertTest, StateMessagesRoundTripEveryField) {
  const StateSample s = Good();
  const mpdm_msgs_TrackedVehicleState tracked = ToTrackedMsg(s);
  EXPECT_EQ(tracked.vehicle_id, 12);
  const mpdm_msgs_EgoState ego = ToEgoMsg(s);
  EXPECT_EQ(ego.ego_id, 12);
  for (const StateSample& back : {FromMsg(tracked), FromMsg(ego)}) {
    EXPECT_EQ(back.id, s.id);
    EXPECT_EQ(back.stamp, s.stamp);
    EXPECT_EQ(back.state.x, s.state.x);
    EXPECT_EQ(back.state.y, s.state.y);
    EXPECT_EQ(back.state.heading, s.state.heading);
    EXPECT_EQ(back.state.speed, s.state.speed);
    EXPECT_EQ(back.state.accel, s.state.accel);
    EXPECT_EQ(back.state.curvature, s.state.curvature);
    EXPECT_EQ(back.shape.length, s.shape.length);
    EXPECT_EQ(back.shape.width, s.shape.width);
    EXPECT_EQ(back.lane_id, s.lane_id);
  }
}

Decision SampleDecision() {
  Decision d;
  d.policy = {LateralIntent::kLeft, SpeedVariant::kAccelerate};
  d.target_lane = 1;
  d.trajectory = {{0.0, 1, 2, 0.1, 20, 0.5}, {0.2, 5, 2.1, 0.1, 20.1, 0.4}};
  PolicyEvaluation e;
  e.policy = {LateralIntent::kKeep, SpeedVariant::kKeep};
  e.target_lane = 2;
  e.scenarios = 6;
  e.expected = -1.5;
  e.worst = -3;
  e.cvar = -2.5;
  e.score = -2;
  e.safe = false;
  d.evaluations = {e};
  d.scenarios_sampled = 6;
  d.deadline_hit = true;
  d.planning_seconds = 0.012;
  d.input_stamp = 7.3;
  return d;
}

TEST(ConvertTest, DecisionMessageCarriesTheDecision) {
  const Decision d = SampleDecision();
  const DecisionMessage message(d, 99);
  const mpdm_msgs_PlannerDecision& m = message.msg();
  EXPECT_EQ(m.ego_id, 99);
  EXPECT_STREQ(m.policy, "LCL-accelerate");
  ASSERT_EQ(m.evaluations._length, 1u);
  EXPECT_STREQ(m.evaluations._buffer[0].policy, "LK-keep");
  EXPECT_EQ(m.evaluations._buffer[0].cvar, -2.5);
  EXPECT_FALSE(m.evaluations._buffer[0].safe);
  EXPECT_STREQ(m.fallback_reason, "");

  const ReceivedDecision back = FromMsg(m);
  ASSERT_TRUE(back.policy.has_value());
  EXPECT_EQ(*back.policy, d.policy);
  EXPECT_EQ(back.target_lane, 1);
  ASSERT_EQ(back.trajectory.size(), 2u);
  EXPECT_EQ(back.trajectory[1].x, 5);
  EXPECT_EQ(back.trajectory[1].speed, 20.1);
  EXPECT_EQ(back.stamp, 7.3);
  EXPECT_EQ(back.scenarios, 6);
  EXPECT_TRUE(back.deadline_hit);
  EXPECT_EQ(back.planning_time, 0.012);
  EXPECT_EQ(back.evaluations, 1u);
  EXPECT_FALSE(back.fallback);
}

TEST(ConvertTest, FallbackAndUnknownPolicyNames) {
  Decision d = SampleDecision();
  d.fallback = true;
  d.fallback_reason = "ego stale: no EgoState for 0.50 s";
  const DecisionMessage message(d, 1);
  EXPECT_TRUE(FromMsg(message.msg()).fallback);
  EXPECT_EQ(FromMsg(message.msg()).fallback_reason, d.fallback_reason);

  mpdm_msgs_PlannerDecision m = message.msg();
  char bogus[] = "fly";
  m.policy = bogus;
  const ReceivedDecision r = FromMsg(m);
  EXPECT_FALSE(r.policy.has_value());
  EXPECT_EQ(r.policy_name, "fly");
}

TEST(ConvertTest, PredictionMessageListsEveryVehicle) {
  BehaviorLikelihood a{.id = 4, .p = {0.8, 0.15, 0.05}, .source = LikelihoodSource::kPadded};
  BehaviorLikelihood b{.id = 9, .p = {0.9, 0.1, 0.0}, .source = LikelihoodSource::kPrior};
  const PredictionMessage message({a, b}, 1.5, 3, "cv");
  const mpdm_msgs_BehaviorPrediction& m = message.msg();
  EXPECT_STREQ(m.model, "cv");
  EXPECT_EQ(m.stamp, 1.5);
  ASSERT_EQ(m.vehicles._length, 2u);
  EXPECT_EQ(m.vehicles._buffer[0].vehicle_id, 4);
  EXPECT_EQ(m.vehicles._buffer[0].p_change_left, 0.15);
  EXPECT_EQ(m.vehicles._buffer[0].source, mpdm_msgs_SOURCE_PADDED);
  EXPECT_EQ(m.vehicles._buffer[1].source, mpdm_msgs_SOURCE_PRIOR);
}

}  // namespace
}  // namespace mpdm::dds

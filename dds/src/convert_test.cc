#include "mpdm/dds/convert.h"

#include <gtest/gtest.h>

#include <gmock/gmock.h>

#include <cmath>
#include <functional>
#include <limits>

#include "mpdm/common/error.h"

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

// A road with a curve, an on-ramp that ends and a lane whose width varies: every field is used.
Road TestRoad() {
  SyntheticRoadSpec spec;
  spec.main_lanes = 3;
  spec.length = 800;
  spec.curvature = 1e-3;
  spec.extra_lanes = {{.kind = LaneKind::kOnRamp, .s_begin = 100, .s_end = 400}};
  const Road base = Road::FromSpec(spec);
  std::vector<Lane> lanes = base.lanes();
  lanes[1].width = PiecewiseLinear({0.0, 400.0, 800.0}, {3.5, 3.8, 3.6});
  return Road("test", base.reference(), lanes);
}

TEST(ConvertTest, RoadMessageRoundTripsTheRoad) {
  const Road road = TestRoad();
  const RoadMessage message(road, 7);
  EXPECT_EQ(message.msg().version, 7u);
  const Road back = RoadFromMsg(message.msg());
  EXPECT_EQ(back.location(), "test");
  EXPECT_EQ(back.reference().points(), road.reference().points());
  ASSERT_EQ(back.lanes().size(), 4u);
  for (std::size_t i = 0; i < road.lanes().size(); ++i) {
    const Lane& a = road.lanes()[i];
    const Lane& b = back.lanes()[i];
    EXPECT_EQ(b.id, a.id);
    EXPECT_EQ(b.kind, a.kind);
    EXPECT_EQ(b.s_begin, a.s_begin);
    EXPECT_EQ(b.s_end, a.s_end);
    EXPECT_EQ(b.centre_offset.xs(), a.centre_offset.xs());
    EXPECT_EQ(b.centre_offset.ys(), a.centre_offset.ys());
    EXPECT_EQ(b.width.xs(), a.width.xs());
    EXPECT_EQ(b.width.ys(), a.width.ys());
  }
  EXPECT_EQ(back.lanes()[3].kind, LaneKind::kOnRamp);
  EXPECT_DOUBLE_EQ(back.lane(2).width(200.0), 3.65);
}

// Each corruption is refused by name, never a crash or a silently different road.
TEST(ConvertTest, ABadRoadMessageIsRefusedNamingTheField) {
  const Road road = TestRoad();
  const auto refused = [&](const std::function<void(mpdm_msgs_RoadDescription&)>& corrupt,
                           const std::string& expected) {
    const RoadMessage message(road, 1);
    mpdm_msgs_RoadDescription msg = message.msg();
    // Corruptions write into copies of the buffers the message owns.
    std::vector<mpdm_msgs_Point2D> points(msg.reference._buffer,
                                          msg.reference._buffer + msg.reference._length);
    std::vector<mpdm_msgs_LaneGeometry> lanes(msg.lanes._buffer,
                                              msg.lanes._buffer + msg.lanes._length);
    msg.reference._buffer = points.data();
    msg.lanes._buffer = lanes.data();
    std::vector<double> knots(lanes[0].width._buffer,
                              lanes[0].width._buffer + lanes[0].width._length);
    lanes[0].width._buffer = knots.data();
    corrupt(msg);
    try {
      RoadFromMsg(msg);
      ADD_FAILURE() << "accepted; expected: " << expected;
    } catch (const InputError& e) {
      EXPECT_THAT(e.what(), ::testing::HasSubstr(expected));
    }
  };
  refused([](auto& m) { m.reference._length = 1; }, "reference has 1 points");
  refused([](auto& m) { m.reference._buffer[3].y = NAN; }, "reference point 3 not finite");
  refused([](auto& m) { m.lanes._length = 0; }, "0 lanes");
  refused([](auto& m) { m.lanes._length = 100000; }, "100000 lanes");
  refused([](auto& m) { m.lanes._buffer[2].kind = 9; }, "lane 3: unknown kind 9");
  refused([](auto& m) { m.lanes._buffer[0].width._buffer[0] = -1; }, "width");
  refused([](auto& m) { m.lanes._buffer[0].width._length = 0; },
          "lane 1 width: 1 knots and 0 values");
  refused([](auto& m) { m.lanes._buffer[1].id = 1; }, "lane");
  refused([](auto& m) { m.lanes._buffer[1].s_end = m.lanes._buffer[1].s_begin; }, "lane");
  refused([](auto& m) { m.lanes._buffer[1].centre_s._length = 3; }, "lane 2 centre");
}

}  // namespace
}  // namespace mpdm::dds

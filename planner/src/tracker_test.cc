#include "mpdm/planner/tracker.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <limits>

namespace mpdm {
namespace {

using ::testing::HasSubstr;

class TrackerTest : public ::testing::Test {
 protected:
  TrackerTest() : road_(Road::FromSpec(Spec())), tracker_(&road_) {}
  static SyntheticRoadSpec Spec() {
    SyntheticRoadSpec spec;
    spec.main_lanes = 3;
    return spec;
  }
  static StateSample At(std::int64_t id, double stamp, int lane = 2) {
    return {.id = id,
            .stamp = stamp,
            .state = {.x = 50 + 25 * stamp, .y = -5.49, .speed = 25},
            .shape = {},
            .lane_id = lane};
  }

  Road road_;
  SceneTracker tracker_;
};

TEST_F(TrackerTest, CheckSampleRejectsBadSamplesWithTheirReason) {
  const Road& road = road_;
  EXPECT_EQ(CheckSample(At(12, 3.2), road), std::nullopt);
  StateSample off = At(12, 3.2);
  off.lane_id = 0;  // off the lanes is a position, not an error
  EXPECT_EQ(CheckSample(off, road), std::nullopt);

  const auto with = [](auto change) {
    StateSample s = At(12, 3.2);
    change(s);
    return s;
  };
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(CheckSample(with([&](StateSample& s) { s.state.x = nan; }), road),
            DropReason::kNonFinite);
  EXPECT_EQ(CheckSample(with([&](StateSample& s) { s.stamp = nan; }), road),
            DropReason::kNonFinite);
  EXPECT_EQ(CheckSample(with([](StateSample& s) { s.shape.width = INFINITY; }), road),
            DropReason::kNonFinite);
  EXPECT_EQ(CheckSample(with([](StateSample& s) { s.state.speed = 1e6; }), road),
            DropReason::kAbsurdSpeed);
  EXPECT_EQ(CheckSample(with([](StateSample& s) { s.state.speed = -1; }), road),
            DropReason::kAbsurdSpeed);
  EXPECT_EQ(CheckSample(with([](StateSample& s) { s.state.accel = -25; }), road),
            DropReason::kAbsurdAccel);
  EXPECT_EQ(CheckSample(with([](StateSample& s) { s.shape.length = 0; }), road),
            DropReason::kAbsurdShape);
  EXPECT_EQ(CheckSample(with([](StateSample& s) { s.lane_id = 9; }), road),
            DropReason::kUnknownLane);
  EXPECT_EQ(CheckSample(with([](StateSample& s) { s.lane_id = -1; }), road),
            DropReason::kUnknownLane);
}

TEST(DropCountersTest, SummariseTheNonZeroReasons) {
  DropCounters c;
  EXPECT_EQ(c.Summary(), "none");
  c.Count(DropReason::kUnknownLane);
  c.Count(DropReason::kAbsurdSpeed);
  c.Count(DropReason::kAbsurdSpeed);
  EXPECT_EQ(c.total(), 3);
  EXPECT_EQ(c[DropReason::kAbsurdSpeed], 2);
  EXPECT_EQ(c.Summary(), "absurd_speed=2 unknown_lane=1");
}

TEST_F(TrackerTest, KeepsTwoSecondsOfHistoryPerVehicle) {
  for (int k = 0; k < 35; ++k) {
    ASSERT_TRUE(tracker_.AddVehicle(At(7, 0.1 * k), 1, 0.1 * k));
    ASSERT_TRUE(tracker_.AddEgo(At(1, 0.1 * k), 1, 0.1 * k));
  }
  const PlanningInput input = tracker_.Input();
  EXPECT_DOUBLE_EQ(input.stamp, 3.4);
  ASSERT_EQ(input.vehicles.size(), 1u);
  EXPECT_EQ(input.vehicles[0].id, 7);
  ASSERT_EQ(input.vehicles[0].history.size(), 20u);
  EXPECT_DOUBLE_EQ(input.vehicles[0].now().x, 50 + 25 * 3.4);
  EXPECT_DOUBLE_EQ(input.vehicles[0].history.front().x, 50 + 25 * 1.5);
  EXPECT_EQ(input.ego.id, 1);
  EXPECT_EQ(tracker_.drops().total(), 0);
}

TEST_F(TrackerTest, OnlyVehiclesWithinSensingRangeReachThePlanner) {
  StateSample far = At(8, 1.0);
  far.state.x += 151.0;
  StateSample near = At(9, 1.0);
  near.state.x += 149.0;
  ASSERT_TRUE(tracker_.AddVehicle(far, 1, 1.0));
  ASSERT_TRUE(tracker_.AddVehicle(near, 1, 1.0));
  ASSERT_TRUE(tracker_.AddEgo(At(1, 1.0), 1, 1.0));
  const PlanningInput input = tracker_.Input();
  ASSERT_EQ(input.vehicles.size(), 1u);
  EXPECT_EQ(input.vehicles[0].id, 9);
  EXPECT_EQ(tracker_.vehicle_count(), 2u);  // still tracked
}

TEST_F(TrackerTest, BadSamplesAreDroppedAndCountedByReason) {
  StateSample nan = At(3, 1.0);
  nan.state.y = std::numeric_limits<double>::quiet_NaN();
  StateSample fast = At(4, 1.0);
  fast.state.speed = 1e6;
  EXPECT_FALSE(tracker_.AddVehicle(nan, 1, 0));
  EXPECT_FALSE(tracker_.AddVehicle(fast, 1, 0));
  EXPECT_FALSE(tracker_.AddVehicle(At(5, 1.0, /*lane=*/17), 1, 0));
  EXPECT_FALSE(tracker_.AddEgo(fast, 1, 0));
  EXPECT_EQ(tracker_.vehicle_count(), 0u);  // none of them became a vehicle
  EXPECT_FALSE(tracker_.has_ego());

  EXPECT_TRUE(tracker_.AddVehicle(At(6, 1.0), 1, 0));
  EXPECT_FALSE(tracker_.AddVehicle(At(6, 1.0), 1, 0.01));  // duplicate
  EXPECT_FALSE(tracker_.AddVehicle(At(6, 0.9), 1, 0.02));  // out of order
  EXPECT_TRUE(tracker_.AddVehicle(At(6, 1.1), 1, 0.1));

  const DropCounters& d = tracker_.drops();
  EXPECT_EQ(d[DropReason::kNonFinite], 1);
  EXPECT_EQ(d[DropReason::kAbsurdSpeed], 2);
  EXPECT_EQ(d[DropReason::kUnknownLane], 1);
  EXPECT_EQ(d[DropReason::kDuplicateStamp], 1);
  EXPECT_EQ(d[DropReason::kOutOfOrder], 1);
  EXPECT_EQ(d.total(), 6);
  EXPECT_EQ(tracker_.accepted(), 2);
}

TEST_F(TrackerTest, ANewWriterRestartsTheHistory) {
  for (int k = 0; k < 10; ++k) ASSERT_TRUE(tracker_.AddEgo(At(1, 5 + 0.1 * k), 1, 0.1 * k));
  // A restarted source replays from its start: older stamps, but from another writer.
  EXPECT_TRUE(tracker_.AddEgo(At(1, 0.0), 2, 1.5));
  EXPECT_EQ(tracker_.Input().ego.history.size(), 1u);
  EXPECT_EQ(tracker_.drops().total(), 0);
}

TEST_F(TrackerTest, ForgetsSilentVehiclesAndDisposedOnes) {
  tracker_.AddVehicle(At(7, 0.0), 1, 0.0);
  tracker_.AddVehicle(At(8, 0.0), 1, 0.0);
  tracker_.AddVehicle(At(8, 0.5), 1, 0.5);
  tracker_.Forget(1.2);  // 7 silent for 1.2 s, 8 for 0.7 s
  EXPECT_EQ(tracker_.vehicle_count(), 1u);
  tracker_.RemoveVehicle(8);
  EXPECT_EQ(tracker_.vehicle_count(), 0u);
}

TEST_F(TrackerTest, StalenessNamesTheStream) {
  EXPECT_THAT(tracker_.Staleness(0).value_or(""), HasSubstr("no ego state"));
  tracker_.AddEgo(At(1, 0.0), 1, 10.0);
  tracker_.AddVehicle(At(7, 0.0), 1, 10.0);
  EXPECT_EQ(tracker_.Staleness(10.2), std::nullopt);
  tracker_.AddEgo(At(1, 0.5), 1, 10.5);
  // Vehicles silent for 0.5 s while the ego is fresh: the vehicle stream is stale.
  EXPECT_THAT(tracker_.Staleness(10.5).value_or(""), HasSubstr("vehicles stale"));
  EXPECT_THAT(tracker_.Staleness(11.0).value_or(""), HasSubstr("ego stale"));
}

TEST_F(TrackerTest, TheEgoIsNotAlsoAnOtherVehicle) {
  tracker_.AddEgo(At(1, 0.0), 1, 0);
  tracker_.AddVehicle(At(1, 0.0), 1, 0);
  tracker_.AddVehicle(At(2, 0.0), 1, 0);
  const PlanningInput input = tracker_.Input();
  ASSERT_EQ(input.vehicles.size(), 1u);
  EXPECT_EQ(input.vehicles[0].id, 2);
}

TEST(TrackerRangeTest, RangeIsMeasuredAlongTheRoad) {
  // A ring road of radius 100 m: 155 m along the lane is a chord of 200 sin(0.775) = 140 m, so a
  // Euclidean range of 150 m would let the vehicle in.
  SyntheticRoadSpec spec;
  spec.main_lanes = 1;
  spec.length = 300;
  spec.curvature = 0.01;
  const Road road = Road::FromSpec(spec);
  SceneTracker tracker(&road);
  const auto at = [&](std::int64_t id, double s) {
    const Eigen::Vector2d p = road.reference().PointAt(s);
    return StateSample{
        .id = id, .stamp = 0, .state = {.x = p.x(), .y = p.y(), .speed = 20}, .shape = {}};
  };
  ASSERT_TRUE(tracker.AddEgo(at(1, 10), 1, 0));
  ASSERT_TRUE(tracker.AddVehicle(at(2, 165), 1, 0));
  ASSERT_TRUE(tracker.AddVehicle(at(3, 150), 1, 0));
  ASSERT_NEAR((road.reference().PointAt(165) - road.reference().PointAt(10)).norm(), 140.0, 0.5);
  const PlanningInput input = tracker.Input();
  ASSERT_EQ(input.vehicles.size(), 1u);
  EXPECT_EQ(input.vehicles[0].id, 3);
}

TEST_F(TrackerTest, AWorldFrameTracksEveryoneAndForgetsWhoLeftIt) {
  const auto vehicle = [&](std::int64_t id, double x) {
    World::Vehicle v;
    v.id = id;
    v.state = {.x = x, .y = -5.49, .speed = 25};
    return v;
  };
  for (int k = 0; k < 3; ++k) {
    const double dx = 2.5 * k;
    std::vector<World::Vehicle> vs = {vehicle(7, 80 + dx), vehicle(1, 50 + dx)};
    if (k < 2) vs.push_back(vehicle(9, 120 + dx));  // leaves the world after frame 1
    tracker_.ObserveFrame(World(&road_, vs), 1, 0.1 * k);
  }
  const PlanningInput input = tracker_.Input();
  EXPECT_EQ(input.ego.id, 1);
  EXPECT_EQ(input.ego.history.size(), 3u);
  ASSERT_EQ(input.vehicles.size(), 1u);
  EXPECT_EQ(input.vehicles[0].id, 7);
  EXPECT_EQ(input.vehicles[0].history.size(), 3u);
  EXPECT_DOUBLE_EQ(input.vehicles[0].now().x, 85.0);
  EXPECT_DOUBLE_EQ(input.stamp, 0.2);
}

TEST_F(TrackerTest, InputWithoutEgoIsALogicError) {
  EXPECT_THROW(tracker_.Input(), std::logic_error);
}

}  // namespace
}  // namespace mpdm

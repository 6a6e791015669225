#include "mpdm/dds/tracker.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <limits>

namespace mpdm::dds {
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

TEST_F(TrackerTest, InputWithoutEgoIsALogicError) {
  EXPECT_THROW(tracker_.Input(), std::logic_error);
}

}  // namespace
}  // namespace mpdm::dds

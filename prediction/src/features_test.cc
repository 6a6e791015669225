#include "mpdm/prediction/features.h"

#include <cmath>

#include <gtest/gtest.h>

namespace mpdm {
namespace {

// Three straight lanes 3.66 m wide: centres at d = -1.83 (lane 1), -5.49 (2), -9.15 (3).
Road ThreeLanes() {
  SyntheticRoadSpec spec;
  spec.main_lanes = 3;
  spec.length = 1000;
  return Road::FromSpec(spec);
}

double Centre(int lane) { return -(lane - 0.5) * 3.66; }

// A vehicle at constant speed in a lane, observed for `frames` frames ending at s.
VehicleHistory Steady(const Road& road, std::int64_t id, int lane, double s, double v,
                      int frames = kHistoryFrames) {
  VehicleHistory h;
  h.id = id;
  for (int k = frames - 1; k >= 0; --k) {
    h.states.push_back(Observe(road, s - v * 0.1 * k, Centre(lane), v, 0.0, 0.0));
  }
  return h;
}

int Slot(NeighborSlot s) { return static_cast<int>(s); }

TEST(SelectNeighborsTest, PicksTheEightVehiclesOfTheProtocol) {
  const Road road = ThreeLanes();
  std::vector<VehicleHistory> v = {
      Steady(road, 1, 2, 100, 20),  // 0: target, lane 2
      Steady(road, 2, 2, 130, 20),  // 1: front
      Steady(road, 3, 2, 160, 20),  // 2: second ahead, not chosen
      Steady(road, 4, 2, 80, 20),   // 3: rear
      Steady(road, 5, 1, 95, 20),   // 4: left closest (5 m behind)
      Steady(road, 6, 1, 110, 20),  // 5: ahead of the left closest
      Steady(road, 7, 1, 60, 20),   // 6: behind the left closest
      Steady(road, 8, 3, 240, 20),  // 7: right closest (the only one in lane 3)
  };
  const std::array<int, kNeighbors> nb = SelectNeighbors(v, 0, road);
  EXPECT_EQ(nb[Slot(NeighborSlot::kFront)], 1);
  EXPECT_EQ(nb[Slot(NeighborSlot::kRear)], 3);
  EXPECT_EQ(nb[Slot(NeighborSlot::kLeftClosest)], 4);
  EXPECT_EQ(nb[Slot(NeighborSlot::kLeftFront)], 5);
  EXPECT_EQ(nb[Slot(NeighborSlot::kLeftRear)], 6);
  EXPECT_EQ(nb[Slot(NeighborSlot::kRightClosest)], 7);
  EXPECT_EQ(nb[Slot(NeighborSlot::kRightFront)], -1);
  EXPECT_EQ(nb[Slot(NeighborSlot::kRightRear)], -1);
}

TEST(SelectNeighborsTest, AMissingLaneAndAMissingFrontVehicleAreVirtual) {
  const Road road = ThreeLanes();
  std::vector<VehicleHistory> v = {
      Steady(road, 1, 1, 100, 20),  // target in the leftmost lane
      Steady(road, 2, 1, 70, 20),   // rear only
      Steady(road, 3, 2, 100, 20),  // right, level with the target
  };
  const std::array<int, kNeighbors> nb = SelectNeighbors(v, 0, road);
  EXPECT_EQ(nb[Slot(NeighborSlot::kFront)], -1);
  EXPECT_EQ(nb[Slot(NeighborSlot::kRear)], 1);
  for (NeighborSlot s :
       {NeighborSlot::kLeftClosest, NeighborSlot::kLeftFront, NeighborSlot::kLeftRear}) {
    EXPECT_EQ(nb[Slot(s)], -1) << ToString(s);
  }
  EXPECT_EQ(nb[Slot(NeighborSlot::kRightClosest)], 2);
}

TEST(SelectNeighborsTest, TiesGoToTheVehicleAhead) {
  const Road road = ThreeLanes();
  std::vector<VehicleHistory> v = {
      Steady(road, 1, 2, 100, 20), Steady(road, 2, 1, 95, 20),  // 5 m behind
      Steady(road, 3, 1, 105, 20),                              // 5 m ahead: the closest
  };
  const std::array<int, kNeighbors> nb = SelectNeighbors(v, 0, road);
  EXPECT_EQ(nb[Slot(NeighborSlot::kLeftClosest)], 2);
  EXPECT_EQ(nb[Slot(NeighborSlot::kLeftRear)], 1);
  EXPECT_EQ(nb[Slot(NeighborSlot::kLeftFront)], -1);
}

TEST(SelectNeighborsTest, VehiclesSeenForLessThanTwoSecondsAreNotCandidates) {
  const Road road = ThreeLanes();
  std::vector<VehicleHistory> v = {
      Steady(road, 1, 2, 100, 20),
      Steady(road, 2, 2, 110, 20, 5),  // just appeared 10 m ahead
      Steady(road, 3, 2, 140, 20),
  };
  EXPECT_EQ(SelectNeighbors(v, 0, road)[Slot(NeighborSlot::kFront)], 2);
}

TEST(VirtualNeighborTest, StandsOneHundredMetresAwayAtTheLaneCentre) {
  const Road road = ThreeLanes();
  VehicleHistory target;
  // Lane 2, 0.4 m left of its centre, 20 m/s along and 0.5 m/s to the left.
  for (int k = 0; k < kHistoryFrames; ++k) {
    target.states.push_back(Observe(road, 50 + 2.0 * k, Centre(2) + 0.4, 20, 0.5, 0.02));
  }
  const VehicleHistory front = VirtualNeighbor(target, NeighborSlot::kFront, road);
  ASSERT_EQ(front.states.size(), target.states.size());
  EXPECT_DOUBLE_EQ(front.last().s, target.last().s + 100);
  EXPECT_NEAR(front.last().d, Centre(2), 1e-12);
  EXPECT_DOUBLE_EQ(front.last().v_long, 20);
  EXPECT_DOUBLE_EQ(front.last().v_lat, 0);
  EXPECT_DOUBLE_EQ(front.last().d_centre, 0);
  EXPECT_DOUBLE_EQ(VirtualNeighbor(target, NeighborSlot::kRightRear, road).last().s,
                   target.last().s - 100);
  EXPECT_NEAR(VirtualNeighbor(target, NeighborSlot::kRightRear, road).last().d, Centre(3), 1e-12);
  EXPECT_DOUBLE_EQ(VirtualNeighbor(target, NeighborSlot::kLeftClosest, road).last().s,
                   target.last().s + 100);

  // Lane 1 has no left neighbour: the virtual vehicle stands where that lane would be.
  VehicleHistory edge;
  for (int k = 0; k < kHistoryFrames; ++k) {
    edge.states.push_back(Observe(road, 50 + 2.0 * k, Centre(1), 20, 0, 0));
  }
  EXPECT_NEAR(VirtualNeighbor(edge, NeighborSlot::kLeftRear, road).last().d, Centre(1) + 3.66,
              1e-12);
}

TEST(FeaturesTest, ManeuverFeaturesAreRelativeToTheLastFrame) {
  const Road road = ThreeLanes();
  VehicleHistory h;
  for (int k = 0; k < kHistoryFrames; ++k) {
    // Drifting left at 0.3 m/s from 0.2 m right of the lane-2 centre, 15 m/s.
    h.states.push_back(Observe(road, 10 + 1.5 * k, Centre(2) - 0.2 + 0.03 * k, 15, 0.3, 0.02));
  }
  std::vector<float> f(kHistoryFrames * kManeuverFeatures);
  ManeuverFeatures(h, f);
  const float* first = f.data();
  const float* last = f.data() + (kHistoryFrames - 1) * kManeuverFeatures;
  EXPECT_NEAR(first[0], -0.03 * 19, 1e-5);   // x_lat
  EXPECT_NEAR(first[1], -1.5 * 19, 1e-4);    // x_long
  EXPECT_NEAR(first[2], -0.2 / 3.66, 1e-6);  // d_lat_clc
  EXPECT_FLOAT_EQ(first[3], 15);
  EXPECT_FLOAT_EQ(first[4], 0.3f);
  EXPECT_FLOAT_EQ(first[5], 0.02f);
  EXPECT_FLOAT_EQ(last[0], 0);
  EXPECT_FLOAT_EQ(last[1], 0);
  EXPECT_NEAR(last[2], (-0.2 + 0.03 * 19) / 3.66, 1e-6);

  VehicleHistory n = Steady(road, 2, 1, 40, 18);
  std::vector<float> c(kConnectionFeatures);
  ConnectionFeatures(h, n, c);
  EXPECT_NEAR(c[0], 40 - (10 + 1.5 * 19), 1e-4);
  EXPECT_NEAR(c[1], Centre(1) - (Centre(2) - 0.2 + 0.03 * 19), 1e-5);
  EXPECT_FLOAT_EQ(c[2], 15);
  EXPECT_FLOAT_EQ(c[3], 0.3f);
  EXPECT_FLOAT_EQ(c[4], 18);
  EXPECT_FLOAT_EQ(c[5], 0);
  EXPECT_THROW(ManeuverFeatures(Steady(road, 3, 1, 0, 1, 5), f), std::invalid_argument);
}

}  // namespace
}  // namespace mpdm

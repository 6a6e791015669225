#include "mpdm/forward_sim/collision.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numbers>
#include <random>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

namespace mpdm {
namespace {

constexpr double kLaneWidth = 3.6;
constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kQuarter = std::numbers::pi / 4.0;

double Centre(int lane) { return -(lane - 0.5) * kLaneWidth; }

Road MakeRoad(double curvature = 0.0, double length = 200.0) {
  SyntheticRoadSpec spec;
  spec.main_lanes = 3;
  spec.lane_width = kLaneWidth;
  spec.length = length;
  spec.curvature = curvature;
  return Road::FromSpec(spec);
}

// Default shape: 4.5 m x 1.8 m.
World::Vehicle At(const Road& road, std::int64_t id, double s, double d, double speed = 10.0,
                  double heading_rel = 0.0) {
  World::Vehicle v;
  v.id = id;
  const Eigen::Vector2d p = road.reference().ToCartesian({s, d});
  v.state.x = p.x();
  v.state.y = p.y();
  v.state.heading = road.reference().HeadingAt(s) + heading_rel;
  v.state.speed = speed;
  return v;
}

OrientedBox Box(double x, double y, double heading, double length, double width) {
  return {x, y, heading, length, width};
}

void ExpectOverlap(const OrientedBox& a, const OrientedBox& b, bool expected) {
  EXPECT_EQ(Overlap(a, b), expected);
  EXPECT_EQ(Overlap(b, a), expected) << "not symmetric";
}

TEST(OverlapTest, AxisAlignedTouchingCounts) {
  const OrientedBox a = Box(0.0, 0.0, 0.0, 4.0, 2.0);
  ExpectOverlap(a, Box(4.0, 0.0, 0.0, 4.0, 2.0), true);   // edges at x = 2 meet
  ExpectOverlap(a, Box(4.0, 2.0, 0.0, 4.0, 2.0), true);   // corners meet at (2, 1)
  ExpectOverlap(a, Box(0.0, -2.0, 0.0, 4.0, 2.0), true);  // long sides meet
  ExpectOverlap(a, Box(4.0 + 1e-9, 0.0, 0.0, 4.0, 2.0), false);
  ExpectOverlap(a, Box(0.0, 2.0 + 1e-9, 0.0, 4.0, 2.0), false);
  ExpectOverlap(a, Box(3.0, 0.5, 0.0, 4.0, 2.0), true);
}

// Square a (side 2, axis aligned) and square b (side 2, turned 45 deg) with centre (c, c). The
// bounding boxes overlap for c < 1 + sqrt(2) = 2.414, but along the diagonal the centres are
// c sqrt(2) apart against radii sqrt(2) (a's corner) + 1 (b's edge): b is clear of a exactly when
// c > 1 + 1 / sqrt(2) = 1.7071. Only b's own axes can find that gap.
TEST(OverlapTest, SeparatedByADiagonalAxis) {
  const OrientedBox a = Box(0.0, 0.0, 0.0, 2.0, 2.0);
  const double touch = 1.0 + 1.0 / std::sqrt(2.0);
  ExpectOverlap(a, Box(1.9, 1.9, kQuarter, 2.0, 2.0), false);
  ExpectOverlap(a, Box(touch + 1e-9, touch + 1e-9, kQuarter, 2.0, 2.0), false);
  ExpectOverlap(a, Box(touch - 1e-9, touch - 1e-9, kQuarter, 2.0, 2.0), true);
  ExpectOverlap(a, Box(1.6, 1.6, kQuarter, 2.0, 2.0), true);
  // The same with both turned by 0.3 rad about the origin: nothing depends on the frame.
  const double r = 0.3;
  const auto turned = [r](double x, double y, double heading) {
    return Box(x * std::cos(r) - y * std::sin(r), x * std::sin(r) + y * std::cos(r), heading + r,
               2.0, 2.0);
  };
  ExpectOverlap(turned(0.0, 0.0, 0.0), turned(1.9, 1.9, kQuarter), false);
  ExpectOverlap(turned(0.0, 0.0, 0.0), turned(1.6, 1.6, kQuarter), true);
}

TEST(OverlapTest, RotatedSideBySide) {
  // Two 4.5 x 1.8 boxes turned by 0.7 rad, offset along their common lateral axis.
  const double h = 0.7;
  const OrientedBox a = Box(3.0, -1.0, h, 4.5, 1.8);
  const auto offset = [&](double lateral, double along) {
    return Box(3.0 - lateral * std::sin(h) + along * std::cos(h),
               -1.0 + lateral * std::cos(h) + along * std::sin(h), h, 4.5, 1.8);
  };
  ExpectOverlap(a, offset(1.8 - 1e-9, 1.0), true);
  ExpectOverlap(a, offset(1.8 + 1e-9, 1.0), false);
  ExpectOverlap(a, offset(0.5, 4.5 - 1e-9), true);
  ExpectOverlap(a, offset(0.5, 4.5 + 1e-9), false);
}

TEST(OverlapTest, ContainingAndCrossing) {
  const OrientedBox big = Box(1.0, 2.0, 0.7, 10.0, 6.0);
  ExpectOverlap(big, Box(1.5, 1.7, -0.3, 1.0, 0.5), true);  // wholly inside
  ExpectOverlap(big, big, true);
  // A cross: no corner of either lies in the other, yet they overlap.
  ExpectOverlap(Box(0.0, 0.0, 0.2, 10.0, 0.5),
                Box(0.0, 0.0, 0.2 + std::numbers::pi / 2.0, 10.0, 0.5), true);
}

TEST(OverlapTest, BoxOfVehicle) {
  World::Vehicle v;
  v.state.x = 3.0;
  v.state.y = -4.0;
  v.state.heading = 0.25;
  v.shape.length = 5.0;
  v.shape.width = 2.0;
  const OrientedBox b = BoxOf(v);
  EXPECT_EQ(b.x, 3.0);
  EXPECT_EQ(b.y, -4.0);
  EXPECT_EQ(b.heading, 0.25);
  EXPECT_EQ(b.length, 5.0);
  EXPECT_EQ(b.width, 2.0);
}

TEST(FindCollisionsTest, HandBuiltScene) {
  const Road road = MakeRoad();
  const std::vector<World::Vehicle> vehicles = {
      At(road, 0, 10.0, Centre(1)),
      At(road, 1, 14.0, Centre(1)),  // 0.5 m into vehicle 0
      At(road, 2, 30.0, Centre(1)),
      At(road, 3, 30.0, Centre(2)),        // beside 2, 1.8 m clear
      At(road, 4, 60.0, Centre(2) - 1.2),  // reaches into lane 3 ...
      At(road, 5, 62.0, Centre(3) + 0.7),  // ... and into this one, 1.7 m across
      // Both astride the 1/2 line, 1.0 m across: found in both lanes, reported once.
      At(road, 6, 100.0, Centre(1) - 1.3),
      At(road, 7, 103.0, Centre(2) + 1.3),
      At(road, 8, 150.0, Centre(3)),
      At(road, 9, 155.0, Centre(3)),  // 0.5 m clear of 8
      // Off the lanes, left of lane 1 (whose left edge is the reference line d = 0).
      At(road, 10, 170.0, 1.5),
      At(road, 11, 172.0, 2.5),
      // Lane 1 reaching over the road edge, and a vehicle on the shoulder that does not reach in.
      At(road, 12, 185.0, Centre(1) + 1.0),
      At(road, 13, 186.0, 0.95),
  };
  const World world(&road, vehicles);
  ASSERT_EQ(world.vehicle(4).pose.other_lane_id, 3);
  ASSERT_EQ(world.vehicle(5).pose.other_lane_id, 0);
  ASSERT_EQ(world.vehicle(10).pose.lane_id, 0);
  ASSERT_EQ(world.vehicle(13).pose.lane_id, 0);
  ASSERT_EQ(world.vehicle(13).pose.other_lane_id, 0);
  const std::vector<std::pair<int, int>> expected = {{0, 1}, {4, 5}, {6, 7}, {10, 11}, {12, 13}};
  EXPECT_EQ(FindCollisions(world), expected);
}

TEST(FindCollisionsTest, EmptyAndSingle) {
  const Road road = MakeRoad();
  EXPECT_TRUE(FindCollisions(World(&road, {})).empty());
  EXPECT_TRUE(FindCollisions(World(&road, {At(road, 1, 10.0, Centre(2))})).empty());
}

// Random dense traffic, straight and on bends (on a right-hand bend the lanes are inside the curve,
// where s distances exceed the Euclidean ones): the lane-pruned search finds exactly the pairs of
// the all-pairs test.
TEST(FindCollisionsTest, MatchesAllPairs) {
  for (double curvature : {0.0, -0.01, 0.01}) {
    const Road road = MakeRoad(curvature, 250.0);
    std::mt19937 rng(7);
    // Some on the shoulders either side and some past the end of the road, off the lanes.
    std::uniform_real_distribution<double> s(0.0, 290.0), d(-3.0 * kLaneWidth - 1.5, 1.5),
        heading(-0.3, 0.3), length(3.5, 12.0);
    for (int trial = 0; trial < 20; ++trial) {
      std::vector<World::Vehicle> vehicles;
      for (int i = 0; i < 80; ++i) {
        World::Vehicle v = At(road, i, s(rng), d(rng), 10.0, heading(rng));
        v.shape.length = length(rng);
        vehicles.push_back(v);
      }
      const World world(&road, vehicles);
      std::vector<std::pair<int, int>> expected;
      for (int i = 0; i < 80; ++i) {
        for (int j = i + 1; j < 80; ++j) {
          if (Overlap(BoxOf(world.vehicle(static_cast<std::size_t>(i))),
                      BoxOf(world.vehicle(static_cast<std::size_t>(j))))) {
            expected.emplace_back(i, j);
          }
        }
      }
      ASSERT_FALSE(expected.empty());
      int off_lanes = 0;
      for (const World::Vehicle& v : world.vehicles()) off_lanes += v.pose.lane_id == 0 ? 1 : 0;
      ASSERT_GT(off_lanes, 0);
      ASSERT_EQ(FindCollisions(world), expected) << "curvature " << curvature << " trial " << trial;
    }
  }
}

// Own lane: 20 m/s behind a 10 m/s leader, 30 - 4.5 = 25.5 m between bumpers: 2.55 s.
TEST(TimeToCollisionTest, KnownByHand) {
  const Road road = MakeRoad();
  World world(&road, {At(road, 1, 10.0, Centre(1), 20.0), At(road, 2, 40.0, Centre(1), 10.0)});
  EXPECT_NEAR(TimeToCollision(world, 0), 2.55, 1e-12);
  EXPECT_EQ(TimeToCollision(world, 1), kInf);  // no leader

  // A faster leader: never.
  world = World(&road, {At(road, 1, 10.0, Centre(1), 20.0), At(road, 2, 40.0, Centre(1), 25.0)});
  EXPECT_EQ(TimeToCollision(world, 0), kInf);

  // Reaching into lane 2, whose leader is nearer: 15 - 4.5 = 10.5 m at 10 m/s closing.
  world = World(&road, {At(road, 1, 10.0, Centre(1) - 1.0, 20.0),
                        At(road, 2, 40.0, Centre(1), 10.0), At(road, 3, 25.0, Centre(2), 10.0)});
  ASSERT_EQ(world.vehicle(0).pose.other_lane_id, 2);
  EXPECT_NEAR(TimeToCollision(world, 0), 1.05, 1e-12);

  // Overlapping along s and closing: now.
  world = World(&road, {At(road, 1, 10.0, Centre(1), 20.0), At(road, 2, 13.0, Centre(1), 10.0)});
  EXPECT_EQ(TimeToCollision(world, 0), 0.0);
  EXPECT_THROW(TimeToCollision(world, 2), std::out_of_range);
}

TEST(TimeToCollisionTest, UsesSpeedAlongTheRoad) {
  const Road road = MakeRoad();
  // 20 m/s at 0.6 rad to the road: 20 cos 0.6 = 16.507 m/s along it.
  const World world(&road,
                    {At(road, 1, 10.0, Centre(2), 20.0, 0.6), At(road, 2, 40.0, Centre(2), 10.0)});
  const double half_extent = 0.5 * (4.5 * std::sin(0.6) + 1.8 * std::cos(0.6));
  ASSERT_GT(half_extent, 1.8);  // reaches into lane 1 but lane 1 is empty
  EXPECT_NEAR(TimeToCollision(world, 0), 25.5 / (20.0 * std::cos(0.6) - 10.0), 1e-12);
}

TEST(AtFaultTest, OnlyWhenHittingFromBehindOrMovingIntoTheOther) {
  SyntheticRoadSpec spec;
  spec.main_lanes = 3;
  const Road road = Road::FromSpec(spec);
  const auto at = [&](std::int64_t id, double s, double y, double heading) {
    World::Vehicle v;
    v.id = id;
    v.state.x = s;
    v.state.y = y;
    v.state.heading = heading;
    v.state.speed = 20;
    return v;
  };
  const double y2 = road.lane(2).centre_offset(100);
  // Vehicle 0 behind the other in its lane: at fault.
  EXPECT_TRUE(AtFault(World(&road, {at(0, 100, y2, 0), at(1, 104, y2, 0)}), 0, 1));
  // Vehicle 0 ahead, rear-ended while keeping its lane: not at fault.
  EXPECT_FALSE(AtFault(World(&road, {at(0, 104, y2, 0), at(1, 100, y2, 0)}), 0, 1));
  // Vehicle 0 ahead but steering left into a vehicle behind it on the left: at fault.
  const double y1 = road.lane(1).centre_offset(100);
  EXPECT_TRUE(AtFault(World(&road, {at(0, 102, y2 + 1.0, 0.1), at(1, 100, y1, 0)}), 0, 1));
  // Vehicle 1 ahead-left cutting in (heading 0.1 rad to the right at 20 m/s: 2 m/s sideways)
  // onto vehicle 0's front corner: not 0's fault, 1's.
  const World cut(&road, {at(0, 100, y2, 0), at(1, 103, y2 + 2.0, -0.1)});
  EXPECT_FALSE(AtFault(cut, 0, 1));
  EXPECT_TRUE(AtFault(cut, 1, 0));
  // ... but once it has settled in the lane (no sideways motion), running into it is.
  EXPECT_TRUE(AtFault(World(&road, {at(0, 100, y2, 0), at(1, 103, y2 + 0.3, 0)}), 0, 1));
}

}  // namespace
}  // namespace mpdm

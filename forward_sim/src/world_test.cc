#include "mpdm/forward_sim/world.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <optional>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include <gtest/gtest.h>

namespace mpdm {
namespace {

constexpr double kLaneWidth = 3.6;
constexpr double kInf = std::numeric_limits<double>::infinity();

// Lane i (1 = leftmost) has its centre at d = -(i - 0.5) * 3.6: -1.8, -5.4, -9.0.
double Centre(int lane) { return -(lane - 0.5) * kLaneWidth; }

Road StraightRoad(int lanes = 3) {
  SyntheticRoadSpec spec;
  spec.main_lanes = lanes;
  spec.lane_width = kLaneWidth;
  spec.length = 200.0;
  return Road::FromSpec(spec);
}

World::Vehicle At(const Road& road, std::int64_t id, double s, double d, double heading_rel = 0.0,
                  double speed = 10.0, double length = 4.0, double width = 1.8) {
  World::Vehicle v;
  v.id = id;
  v.shape.length = length;
  v.shape.width = width;
  const Eigen::Vector2d p = road.reference().ToCartesian({s, d});
  v.state.x = p.x();
  v.state.y = p.y();
  v.state.heading = road.reference().HeadingAt(s) + heading_rel;
  v.state.speed = speed;
  return v;
}

TEST(WorldTest, PosesOnAStraightRoad) {
  const Road road = StraightRoad();
  // The reference line is the x axis from the origin and the lanes lie below it (right of it).
  World::Vehicle v;
  v.id = 7;
  v.state.x = 50.0;
  v.state.y = Centre(2) + 0.3;
  v.state.heading = 0.1;
  v.state.speed = 20.0;
  const World world(&road, {v});
  const RoadPose& pose = world.vehicle(0).pose;
  EXPECT_NEAR(pose.s, 50.0, 1e-12);
  EXPECT_NEAR(pose.d, -5.1, 1e-12);
  EXPECT_EQ(pose.lane_id, 2);
  EXPECT_NEAR(pose.d_centre, 0.3, 1e-12);
  EXPECT_DOUBLE_EQ(pose.lane_width, kLaneWidth);
  EXPECT_NEAR(pose.heading_rel, 0.1, 1e-15);
  EXPECT_NEAR(pose.v_long, 20.0 * std::cos(0.1), 1e-12);
  EXPECT_NEAR(pose.v_lat, 20.0 * std::sin(0.1), 1e-12);
  EXPECT_EQ(pose.other_lane_id, 0);  // 0.3 + 0.5 * (4.5 sin 0.1 + 1.8 cos 0.1) = 1.42 < 1.8
  EXPECT_EQ(world.IndexOf(7), 0);
  EXPECT_EQ(world.IndexOf(8), -1);
}

TEST(WorldTest, HeadingRelativeIsWrapped) {
  const Road road = StraightRoad();
  World::Vehicle v = At(road, 1, 20.0, Centre(1));
  v.state.heading = 4.0 * std::numbers::pi + 3.0;  // two turns and 3 rad
  World world(&road, {v});
  EXPECT_NEAR(world.vehicle(0).pose.heading_rel, 3.0, 1e-12);
  v.state.heading = 3.5;  // 3.5 - 2 pi
  world.SetState(0, v.state);
  world.Update();
  EXPECT_NEAR(world.vehicle(0).pose.heading_rel, 3.5 - 2.0 * std::numbers::pi, 1e-12);
  EXPECT_LT(world.vehicle(0).pose.v_long, 0.0);  // driving the wrong way
}

// FromSpec samples a curved reference at vertices on the circle every 0.01 rad (R = 200 m,
// 300 m: 150 chords). A point on the radius through the middle of chord m projects onto that
// chord's midpoint, which is at distance R cos(0.005) from the centre and at s = (m + 0.5) times
// the chord length; the reference heading there is the chord's, (m + 0.5) * 0.01.
TEST(WorldTest, PosesOnACurvedRoad) {
  SyntheticRoadSpec spec;
  spec.main_lanes = 3;
  spec.lane_width = kLaneWidth;
  spec.length = 300.0;
  spec.curvature = 0.005;
  const Road road = Road::FromSpec(spec);
  const double r = 200.0;
  const double delta = 0.01;
  const double chord = 2.0 * r * std::sin(0.5 * delta);
  const double mid_radius = r * std::cos(0.5 * delta);
  std::vector<World::Vehicle> vehicles;
  struct Case {
    int m;
    double d;
    double heading_rel;
    int lane;
  };
  const Case cases[] = {{40, Centre(2) + 0.4, 0.05, 2},
                        {10, Centre(1) - 0.2, -0.02, 1},
                        {120, Centre(3) + 0.1, 0.0, 3},
                        {77, 1.0, 0.0, 0}};  // left of lane 1: off the lanes
  for (const Case& c : cases) {
    const double theta = (c.m + 0.5) * delta;
    World::Vehicle v;
    v.id = c.m;
    // Left of the reference is towards the centre (0, r) of this left-hand curve.
    const double rho = mid_radius - c.d;
    v.state.x = rho * std::sin(theta);
    v.state.y = r - rho * std::cos(theta);
    v.state.heading = theta + c.heading_rel;
    v.state.speed = 15.0;
    vehicles.push_back(v);
  }
  const World world(&road, vehicles);
  for (std::size_t i = 0; i < std::size(cases); ++i) {
    const Case& c = cases[i];
    const RoadPose& pose = world.vehicle(i).pose;
    SCOPED_TRACE("chord " + std::to_string(c.m));
    EXPECT_NEAR(pose.s, (c.m + 0.5) * chord, 1e-9);
    EXPECT_NEAR(pose.d, c.d, 1e-9);
    EXPECT_EQ(pose.lane_id, c.lane);
    EXPECT_NEAR(pose.heading_rel, c.heading_rel, 1e-9);
    EXPECT_NEAR(pose.v_long, 15.0 * std::cos(c.heading_rel), 1e-8);
    if (c.lane != 0) {
      EXPECT_NEAR(pose.d_centre, c.d - Centre(c.lane), 1e-9);
      EXPECT_DOUBLE_EQ(pose.lane_width, kLaneWidth);
    } else {
      // Off the lanes, against the nearest lane (the road frame's rule, shared with the
      // prediction's features; the world's poses used to read 0 here).
      EXPECT_NEAR(pose.d_centre, c.d - Centre(1), 1e-9);
      EXPECT_DOUBLE_EQ(pose.lane_width, kLaneWidth);
      // 1.0 m left of the reference with a half width of 0.9 m: the footprint reaches 0.1 m.
      EXPECT_EQ(pose.other_lane_id, 0);
    }
  }
}

// Driving along the curve, the hinted projection of every update must agree with the exact one.
TEST(WorldTest, UpdateFollowsAVehicleAroundACurve) {
  SyntheticRoadSpec spec;
  spec.main_lanes = 3;
  spec.lane_width = kLaneWidth;
  spec.length = 600.0;
  spec.curvature = 0.004;
  const Road road = Road::FromSpec(spec);
  World world(&road, {At(road, 1, 5.0, Centre(2), 0.0, 30.0)});
  for (int k = 0; k < 180; ++k) {
    VehicleState st = world.vehicle(0).state;
    // Drift outwards slowly and follow the road's heading.
    const double s = world.vehicle(0).pose.s + 3.0;
    const Eigen::Vector2d p = road.reference().ToCartesian({s, Centre(2) - 0.02 * k});
    st.x = p.x();
    st.y = p.y();
    st.heading = road.reference().HeadingAt(s);
    world.SetState(0, st);
    world.Update();
    const RoadPose& pose = world.vehicle(0).pose;
    const std::optional<LanePosition> exact = road.Locate(p);
    ASSERT_TRUE(exact.has_value());
    ASSERT_NEAR(pose.s, exact->s, 1e-9) << "step " << k;
    ASSERT_NEAR(pose.d, exact->d, 1e-9) << "step " << k;
    ASSERT_EQ(pose.lane_id, exact->lane_id) << "step " << k;
    ASSERT_NEAR(pose.heading_rel, 0.0, 1e-9) << "step " << k;
  }
  EXPECT_EQ(world.vehicle(0).pose.lane_id, 3);  // drifted 3.6 m right
}

TEST(WorldTest, FootprintReachingIntoTheNextLane) {
  const Road road = StraightRoad();
  const std::vector<World::Vehicle> vehicles = {
      // Half width 0.9: reaches past the lane edge at 1.8 when |d_centre| > 0.9.
      At(road, 1, 10.0, Centre(2) + 1.0),  // into lane 1 (left)
      At(road, 2, 20.0, Centre(2) - 1.0),  // into lane 3 (right)
      At(road, 3, 30.0, Centre(2) + 0.5),  // inside
      // Rotated by 0.2 rad: half extent 0.5 (4 sin 0.2 + 1.8 cos 0.2) = 1.279, so 0.55 + 1.279
      // passes 1.8; 0.5 + 1.279 does not.
      At(road, 4, 40.0, Centre(2) + 0.55, 0.2), At(road, 5, 50.0, Centre(2) + 0.5, 0.2),
      At(road, 6, 60.0, Centre(3) - 1.0),  // rightmost lane: nothing to the right
      At(road, 7, 70.0, Centre(1) + 1.0),  // leftmost lane: nothing to the left
  };
  const World world(&road, vehicles);
  const int expected[] = {1, 3, 0, 1, 0, 0, 0};
  for (std::size_t i = 0; i < vehicles.size(); ++i) {
    EXPECT_EQ(world.vehicle(i).pose.other_lane_id, expected[i]) << "vehicle " << i + 1;
  }
  EXPECT_EQ(world.LaneOccupants(1), (std::vector<int>{0, 3, 6}));
  EXPECT_EQ(world.LaneOccupants(2), (std::vector<int>{0, 1, 2, 3, 4}));
  EXPECT_EQ(world.LaneOccupants(3), (std::vector<int>{1, 5}));
  EXPECT_TRUE(world.LaneOccupants(0).empty());
  EXPECT_TRUE(world.LaneOccupants(4).empty());
  EXPECT_TRUE(world.LaneOccupants(-1).empty());
}

// Hand-placed scene, lengths 4 m unless noted (half lengths 2):
//   lane 1: A s=10, B s=30 (5 m long), C s=50 astride lanes 1/2 (centre in lane 2)
//   lane 2: D s=20, C s=50, E s=70
//   lane 3: F s=100, G s=103 (overlapping along s)
class LeaderFollowerTest : public ::testing::Test {
 protected:
  enum : int { A, B, C, D, E, F, G };
  LeaderFollowerTest()
      : road_(StraightRoad()),
        world_(&road_, {At(road_, 100, 10.0, Centre(1), 0.0, 11.0),
                        At(road_, 101, 30.0, Centre(1), 0.0, 12.0, 5.0),
                        At(road_, 102, 50.0, Centre(2) + 1.2, 0.0, 13.0),
                        At(road_, 103, 20.0, Centre(2), 0.0, 14.0),
                        At(road_, 104, 70.0, Centre(2), 0.0, 15.0),
                        At(road_, 105, 100.0, Centre(3), 0.0, 16.0),
                        At(road_, 106, 103.0, Centre(3), 0.0, 17.0)}) {}

  void ExpectNeighbor(const Neighbor& n, int index, double gap) {
    EXPECT_EQ(n.index, index);
    if (index < 0) {
      EXPECT_FALSE(n.exists());
      EXPECT_EQ(n.gap, kInf);
      return;
    }
    EXPECT_NEAR(n.gap, gap, 1e-12);
    EXPECT_NEAR(n.speed, world_.vehicle(static_cast<std::size_t>(index)).state.speed, 1e-12);
  }

  Road road_;
  World world_;
};

TEST_F(LeaderFollowerTest, LaneLists) {
  EXPECT_EQ(world_.vehicle(C).pose.lane_id, 2);
  EXPECT_EQ(world_.vehicle(C).pose.other_lane_id, 1);
  EXPECT_EQ(world_.LaneOccupants(1), (std::vector<int>{A, B, C}));
  EXPECT_EQ(world_.LaneOccupants(2), (std::vector<int>{D, C, E}));
  EXPECT_EQ(world_.LaneOccupants(3), (std::vector<int>{F, G}));
}

TEST_F(LeaderFollowerTest, OwnLane) {
  ExpectNeighbor(world_.Leader(A, 1), B, (30.0 - 2.5) - (10.0 + 2.0));  // 15.5
  ExpectNeighbor(world_.Leader(B, 1), C, (50.0 - 2.0) - (30.0 + 2.5));  // 15.5
  ExpectNeighbor(world_.Leader(C, 1), -1, 0.0);                         // front of lane 1
  ExpectNeighbor(world_.Follower(A, 1), -1, 0.0);                       // back of lane 1
  ExpectNeighbor(world_.Follower(C, 1), B, (50.0 - 2.0) - (30.0 + 2.5));
  ExpectNeighbor(world_.Leader(D, 2), C, (50.0 - 2.0) - (20.0 + 2.0));  // 26
  ExpectNeighbor(world_.Leader(C, 2), E, (70.0 - 2.0) - (50.0 + 2.0));  // 16
  ExpectNeighbor(world_.Leader(E, 2), -1, 0.0);
  ExpectNeighbor(world_.Follower(D, 2), -1, 0.0);
  ExpectNeighbor(world_.Follower(E, 2), C, 16.0);
}

TEST_F(LeaderFollowerTest, OtherLanes) {
  ExpectNeighbor(world_.Leader(A, 2), D, (20.0 - 2.0) - (10.0 + 2.0));    // 6
  ExpectNeighbor(world_.Follower(B, 2), D, (30.0 - 2.5) - (20.0 + 2.0));  // 5.5
  ExpectNeighbor(world_.Leader(B, 2), C, (50.0 - 2.0) - (30.0 + 2.5));    // 15.5
  ExpectNeighbor(world_.Follower(D, 1), A, (20.0 - 2.0) - (10.0 + 2.0));  // 6
  ExpectNeighbor(world_.Leader(E, 3), F, (100.0 - 2.0) - (70.0 + 2.0));   // 26
  ExpectNeighbor(world_.Follower(F, 2), E, 26.0);
  ExpectNeighbor(world_.Leader(A, 3), F, (100.0 - 2.0) - (10.0 + 2.0));
  ExpectNeighbor(world_.Leader(F, 1), -1, 0.0);
  ExpectNeighbor(world_.Leader(A, 4), -1, 0.0);  // no such lane
  ExpectNeighbor(world_.Leader(A, 0), -1, 0.0);
}

TEST_F(LeaderFollowerTest, OverlapAlongSGivesANegativeGap) {
  ExpectNeighbor(world_.Leader(F, 3), G, (103.0 - 2.0) - (100.0 + 2.0));  // -1
  ExpectNeighbor(world_.Follower(G, 3), F, -1.0);
}

TEST_F(LeaderFollowerTest, AtAPoint) {
  // A point at s = 60 with half length 2 in lane 2: E ahead, C behind.
  ExpectNeighbor(world_.LeaderAt(2, 60.0, 2.0, -1), E, (70.0 - 2.0) - 62.0);
  ExpectNeighbor(world_.FollowerAt(2, 60.0, 2.0, -1), C, 58.0 - 52.0);
  ExpectNeighbor(world_.LeaderAt(2, 60.0, 2.0, E), -1, 0.0);
  ExpectNeighbor(world_.FollowerAt(2, 60.0, 2.0, C), D, 58.0 - 22.0);
  // Where A would be after moving to lane 2 at s = 45: C (which A is not) is ahead.
  ExpectNeighbor(world_.LeaderAt(2, 45.0, 2.0, A), C, 48.0 - 47.0);
  ExpectNeighbor(world_.FollowerAt(2, 45.0, 2.0, A), D, 43.0 - 22.0);
  // The excluded vehicle is skipped even away from its own s.
  ExpectNeighbor(world_.LeaderAt(1, 0.0, 2.0, A), B, 27.5 - 2.0);
  ExpectNeighbor(world_.FollowerAt(1, 100.0, 2.0, C), B, 98.0 - 32.5);
  ExpectNeighbor(world_.LeaderAt(1, 200.0, 2.0, -1), -1, 0.0);
  ExpectNeighbor(world_.FollowerAt(3, 0.0, 2.0, -1), -1, 0.0);
}

TEST(WorldTest, EqualSIsOrderedByIndex) {
  const Road road = StraightRoad();
  // Side by side in lane 2: one centred in it, the other reaching into it from lane 3.
  const World world(&road, {At(road, 1, 40.0, Centre(2)), At(road, 2, 40.0, Centre(3) + 1.2)});
  EXPECT_EQ(world.LaneOccupants(2), (std::vector<int>{0, 1}));
  EXPECT_EQ(world.Leader(0, 2).index, 1);
  EXPECT_EQ(world.Follower(1, 2).index, 0);
  EXPECT_FALSE(world.Leader(1, 2).exists());
  EXPECT_FALSE(world.Follower(0, 2).exists());
  EXPECT_NEAR(world.Leader(0, 2).gap, -4.0, 1e-12);
}

TEST(WorldTest, RejectsBadVehicles) {
  const Road road = StraightRoad();
  const auto expect_error = [&road](std::vector<World::Vehicle> vehicles, const std::string& text) {
    try {
      const World world(&road, std::move(vehicles));
      ADD_FAILURE() << "accepted; expected " << text;
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(text), std::string::npos) << e.what();
    }
  };
  const World::Vehicle ok = At(road, 42, 10.0, Centre(1));
  World::Vehicle bad = ok;
  expect_error({At(road, 1, 10.0, Centre(1)), ok, At(road, 42, 30.0, Centre(2))},
               "vehicle 42: the id is used by more than one vehicle");
  bad.state.x = std::numeric_limits<double>::quiet_NaN();
  expect_error({bad}, "vehicle 42: state is not finite");
  bad = ok;
  bad.state.curvature = kInf;
  expect_error({bad}, "vehicle 42: state is not finite");
  bad = ok;
  bad.state.speed = -1.0;
  expect_error({bad}, "vehicle 42: speed must not be negative");
  bad = ok;
  bad.shape.length = 0.0;
  expect_error({bad}, "vehicle 42: shape must be positive");
  bad = ok;
  bad.shape.width = -1.0;
  expect_error({bad}, "vehicle 42: shape must be positive");
  bad = ok;
  bad.limits.max_decel = -8.0;
  expect_error({bad}, "vehicle 42: limits.max_decel");
  EXPECT_THROW(World(nullptr, {}), std::invalid_argument);
}

TEST(WorldTest, SetStatesIsAllOrNothing) {
  const Road road = StraightRoad();
  World world(&road, {At(road, 5, 10.0, Centre(1)), At(road, 6, 20.0, Centre(1))});
  std::vector<VehicleState> states = {world.vehicle(0).state, world.vehicle(1).state};
  states[0].x += 1.0;
  states[1].heading = std::numeric_limits<double>::quiet_NaN();
  try {
    world.SetStates(states);
    ADD_FAILURE() << "NaN accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("vehicle 6"), std::string::npos) << e.what();
  }
  EXPECT_NEAR(world.vehicle(0).state.x, 10.0, 1e-12);
  EXPECT_THROW(world.SetStates({states[0]}), std::invalid_argument);
  EXPECT_THROW(world.SetState(2, states[0]), std::out_of_range);
  EXPECT_THROW(world.SetState(1, states[1]), std::invalid_argument);
  EXPECT_FALSE(std::isnan(world.vehicle(1).state.heading));
}

// Brute force: the lane lists hold exactly the vehicles whose lane or other lane it is, sorted by
// (s, index), and every leader / follower is the nearest such vehicle on its side.
void ExpectConsistent(const World& world) {
  const int n = static_cast<int>(world.size());
  for (const Lane& lane : world.road().lanes()) {
    std::vector<int> expected;
    for (int j = 0; j < n; ++j) {
      const RoadPose& p = world.vehicle(static_cast<std::size_t>(j)).pose;
      if (p.lane_id == lane.id || p.other_lane_id == lane.id) expected.push_back(j);
    }
    const auto s_of = [&world](int j) { return world.vehicle(static_cast<std::size_t>(j)).pose.s; };
    std::sort(expected.begin(), expected.end(),
              [&](int a, int b) { return s_of(a) < s_of(b) || (s_of(a) == s_of(b) && a < b); });
    ASSERT_EQ(world.LaneOccupants(lane.id), expected) << "lane " << lane.id;
    for (int i = 0; i < n; ++i) {
      const double si = s_of(i);
      int lead = -1, follow = -1;
      for (int j : expected) {
        if (j == i) continue;
        const bool ahead = s_of(j) > si || (s_of(j) == si && j > i);
        if (ahead && (lead < 0 || s_of(j) < s_of(lead) || (s_of(j) == s_of(lead) && j < lead))) {
          lead = j;
        }
        if (!ahead &&
            (follow < 0 || s_of(j) > s_of(follow) || (s_of(j) == s_of(follow) && j > follow))) {
          follow = j;
        }
      }
      ASSERT_EQ(world.Leader(static_cast<std::size_t>(i), lane.id).index, lead);
      ASSERT_EQ(world.Follower(static_cast<std::size_t>(i), lane.id).index, follow);
    }
  }
  for (int j = 0; j < n; ++j) {
    ASSERT_EQ(world.IndexOf(world.vehicle(static_cast<std::size_t>(j)).id), j);
  }
}

TEST(WorldTest, LaneListsStayConsistentUnderMotion) {
  const Road road = StraightRoad(4);
  std::mt19937 rng(12345);
  std::uniform_real_distribution<double> s0(0.0, 150.0), d0(-4.0 * kLaneWidth, 0.0),
      speed(5.0, 35.0), jitter(-0.05, 0.05);
  std::vector<World::Vehicle> vehicles;
  for (int i = 0; i < 60; ++i) vehicles.push_back(At(road, 1000 + i, s0(rng), d0(rng), 0.0, 0.0));
  World world(&road, vehicles);
  ExpectConsistent(world);
  std::vector<double> speeds;
  for (int i = 0; i < 60; ++i) speeds.push_back(speed(rng));
  std::vector<VehicleState> states(world.size());
  for (int step = 0; step < 100; ++step) {
    for (std::size_t i = 0; i < world.size(); ++i) {
      VehicleState st = world.vehicle(i).state;
      // Overtaking at up to 3 m per step, with lateral wander that crosses dividing lines.
      st.x += speeds[i] * 0.1;
      st.y = std::clamp(st.y + 10.0 * jitter(rng), -4.0 * kLaneWidth, 0.0);
      states[i] = st;
    }
    world.SetStates(states);
    ASSERT_NO_FATAL_FAILURE(ExpectConsistent(world)) << "step " << step;
  }
}

TEST(WorldTest, AddAndRemoveKeepIndicesConsistent) {
  const Road road = StraightRoad();
  World world(&road, {At(road, 10, 10.0, Centre(1)), At(road, 11, 20.0, Centre(1)),
                      At(road, 12, 30.0, Centre(2)), At(road, 13, 40.0, Centre(1))});
  EXPECT_EQ(world.LaneOccupants(1), (std::vector<int>{0, 1, 3}));
  world.Remove(1);  // vehicle 13 moves into index 1
  ASSERT_EQ(world.size(), 3u);
  EXPECT_EQ(world.vehicle(1).id, 13);
  EXPECT_EQ(world.IndexOf(13), 1);
  EXPECT_EQ(world.IndexOf(11), -1);
  EXPECT_EQ(world.LaneOccupants(1), (std::vector<int>{0, 1}));
  EXPECT_EQ(world.Leader(0, 1).index, 1);
  EXPECT_NEAR(world.Leader(0, 1).gap, 26.0, 1e-12);
  ExpectConsistent(world);

  world.Add(At(road, 14, 25.0, Centre(1)));
  ASSERT_EQ(world.size(), 4u);
  EXPECT_EQ(world.IndexOf(14), 3);
  EXPECT_EQ(world.vehicle(3).pose.lane_id, 1);
  EXPECT_EQ(world.LaneOccupants(1), (std::vector<int>{0, 3, 1}));
  EXPECT_EQ(world.Leader(0, 1).index, 3);
  ExpectConsistent(world);
  EXPECT_THROW(world.Add(At(road, 12, 90.0, Centre(3))), std::invalid_argument);
  EXPECT_EQ(world.size(), 4u);

  world.Remove(3);  // the last one: nothing moves
  EXPECT_EQ(world.IndexOf(14), -1);
  ExpectConsistent(world);
  world.Remove(0);
  world.Remove(0);
  world.Remove(0);
  EXPECT_EQ(world.size(), 0u);
  EXPECT_TRUE(world.LaneOccupants(1).empty());
  EXPECT_THROW(world.Remove(0), std::out_of_range);
  world.Update();
}

}  // namespace
}  // namespace mpdm

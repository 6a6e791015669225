#include "mpdm/forward_sim/recorded_state.h"

#include <gtest/gtest.h>

#include <cmath>

namespace mpdm {
namespace {

Road Straight() {
  SyntheticRoadSpec spec;
  spec.main_lanes = 3;
  return Road::FromSpec(spec);
}

TEST(RecordedStateTest, SpeedAccelerationAndCurvatureFromTheDerivatives) {
  const Road road = Straight();
  // Turning left at 20 m/s with 2 m/s^2 sideways: kappa = a_lat / v^2 = 0.005, no acceleration
  // along the path.
  TrackPoint turning{.x = 100, .y = -5.5, .vx = 20, .vy = 0, .ax = 0, .ay = 2, .heading = 0};
  VehicleState s = StateOf(road, turning);
  EXPECT_DOUBLE_EQ(s.x, 100);
  EXPECT_DOUBLE_EQ(s.y, -5.5);
  EXPECT_DOUBLE_EQ(s.speed, 20);
  EXPECT_NEAR(s.accel, 0, 1e-12);
  EXPECT_NEAR(s.curvature, 0.005, 1e-12);
  // A 3-4-5 velocity accelerating along itself at 5 m/s^2: straight path.
  TrackPoint along{.x = 100, .y = -5.5, .vx = 3, .vy = 4, .ax = 3, .ay = 4, .heading = 0.9273};
  s = StateOf(road, along);
  EXPECT_DOUBLE_EQ(s.speed, 5);
  EXPECT_NEAR(s.accel, 5, 1e-12);
  EXPECT_NEAR(s.curvature, 0, 1e-12);
  EXPECT_NEAR(s.heading, 0.9273, 1e-12);  // the road runs along +x
}

TEST(RecordedStateTest, AtACrawlTheRecordedAccelerationAlongTheRoadAndNoCurvature) {
  const Road road = Straight();
  // 0.3 m/s with a sideways jitter that would read as kappa = 0.5 / 0.027 = 18.5 1/m.
  const TrackPoint crawl{.x = 100, .y = -5.5, .vx = 0.3, .vy = 0, .ax = -1.5, .ay = 0.5};
  const VehicleState s = StateOf(road, crawl);
  EXPECT_DOUBLE_EQ(s.speed, 0.3);
  EXPECT_DOUBLE_EQ(s.accel, -1.5);
  EXPECT_DOUBLE_EQ(s.curvature, 0);
}

TEST(RecordedStateTest, HeadingIsTheRoadsDirectionPlusTheRecordedOne) {
  SyntheticRoadSpec spec;
  spec.main_lanes = 2;
  spec.length = 1000;
  spec.curvature = 0.001;  // the reference turns left by 0.001 rad per metre from heading 0
  const Road road = Road::FromSpec(spec);
  const Eigen::Vector2d at = road.reference().PointAt(300);
  const TrackPoint p{.x = at.x(), .y = at.y(), .vx = 20, .heading = 0.02};
  // The reference is a polyline of chords 2 m long: its heading is exact to within one chord's
  // turn, 0.002 rad.
  EXPECT_NEAR(StateOf(road, p).heading, 0.3 + 0.02, 0.002);
  EXPECT_NEAR(StateOf(road, p).heading, road.reference().HeadingAt(300) + 0.02, 1e-12);
}

}  // namespace
}  // namespace mpdm

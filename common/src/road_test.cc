#include "mpdm/common/road.h"

#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include <gtest/gtest.h>

namespace mpdm {
namespace {

using Eigen::Vector2d;
constexpr double kWidth = 3.66;

template <typename F>
std::string InvalidArgumentMessage(F&& f) {
  try {
    f();
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}

bool StartsWith(const std::string& text, const std::string& prefix) {
  return text.rfind(prefix, 0) == 0;
}

Lane MakeLane(int id, double s_begin, double s_end, double centre, double width = kWidth) {
  Lane lane;
  lane.id = id;
  lane.s_begin = s_begin;
  lane.s_end = s_end;
  lane.centre_offset = PiecewiseLinear(centre);
  lane.width = PiecewiseLinear(width);
  return lane;
}

// US-101 style: auxiliary lane 6 in the middle, on-ramp 7 before it and off-ramp 8 after it, all
// in the slot right of lane 5 since none overlaps another.
SyntheticRoadSpec Us101Spec() {
  SyntheticRoadSpec spec;
  spec.location = "us-101";
  spec.extra_lanes = {{LaneKind::kAuxiliary, 150.0, 450.0},
                      {LaneKind::kOnRamp, 0.0, 150.0},
                      {LaneKind::kOffRamp, 450.0, 640.0}};
  return spec;
}

TEST(RoadTest, LaneKindNames) {
  EXPECT_STREQ(ToString(LaneKind::kMain), "main");
  EXPECT_STREQ(ToString(LaneKind::kAuxiliary), "auxiliary");
  EXPECT_STREQ(ToString(LaneKind::kOnRamp), "on-ramp");
  EXPECT_STREQ(ToString(LaneKind::kOffRamp), "off-ramp");
}

TEST(RoadTest, FromSpecMainLanesLeftToRight) {
  const Road road = Road::FromSpec(SyntheticRoadSpec{});
  EXPECT_EQ(road.location(), "synthetic");
  ASSERT_EQ(road.lanes().size(), 5u);
  EXPECT_DOUBLE_EQ(road.reference().length(), 640.0);
  for (int i = 1; i <= 5; ++i) {
    const Lane& lane = road.lane(i);
    EXPECT_EQ(lane.id, i);
    EXPECT_EQ(lane.kind, LaneKind::kMain);
    EXPECT_TRUE(road.IsMain(i));
    EXPECT_EQ(lane.s_begin, 0.0);
    EXPECT_EQ(lane.s_end, 640.0);
    // The reference line is the left edge of lane 1.
    EXPECT_NEAR(lane.centre_offset(100.0), -(i - 0.5) * kWidth, 1e-12);
    EXPECT_NEAR(lane.LeftEdge(100.0), -(i - 1) * kWidth, 1e-12);
    EXPECT_NEAR(lane.width(300.0), kWidth, 1e-12);
  }
  EXPECT_FALSE(road.HasLane(0));
  EXPECT_FALSE(road.HasLane(6));
  EXPECT_FALSE(road.IsMain(6));
}

TEST(RoadTest, SpanRunsFromTheFirstLaneBeginToTheLastLaneEnd) {
  const Road spec = Road::FromSpec(SyntheticRoadSpec{});
  EXPECT_EQ(spec.s_begin(), 0.0);
  EXPECT_EQ(spec.s_end(), 640.0);
  // Lanes 1..5 over [30 + 10 k, 600 - 10 k], k = id - 1, listed last lane first.
  std::vector<Lane> lanes(spec.lanes().rbegin(), spec.lanes().rend());
  for (Lane& l : lanes) {
    l.s_begin = 30.0 + 10.0 * (l.id - 1);
    l.s_end = 600.0 - 10.0 * (l.id - 1);
  }
  const Road road("test", spec.reference(), lanes);
  EXPECT_EQ(road.s_begin(), 30.0);
  EXPECT_EQ(road.s_end(), 600.0);
}

TEST(RoadTest, LaneCentresAre366Apart) {
  const Road road = Road::FromSpec(SyntheticRoadSpec{});
  const Polyline lane1 = road.LaneCentre(1);
  for (int i = 2; i <= 5; ++i) {
    const Polyline centre = road.LaneCentre(i);
    ASSERT_EQ(centre.points().size(), lane1.points().size());
    for (std::size_t k = 0; k < centre.points().size(); ++k) {
      // Straight along +x, so the centre of lane i is at y = -(i - 0.5) * 3.66.
      EXPECT_NEAR(centre.points()[k].y(), -(i - 0.5) * kWidth, 1e-12);
      EXPECT_NEAR(centre.points()[k].x(), lane1.points()[k].x(), 1e-12);
    }
  }
}

TEST(RoadTest, LaneCentreCoversTheLaneIncludingBothEnds) {
  const Road road = Road::FromSpec(Us101Spec());
  // Lane 6 spans [150, 450]: 300 m at no more than 70 m is 5 even steps of 60 m.
  const Polyline centre = road.LaneCentre(6, 70.0);
  ASSERT_EQ(centre.points().size(), 6u);
  for (std::size_t k = 0; k < centre.points().size(); ++k) {
    EXPECT_NEAR(centre.points()[k].x(), 150.0 + 60.0 * k, 1e-9);
    EXPECT_NEAR(centre.points()[k].y(), -5.5 * kWidth, 1e-12);
  }
  EXPECT_NEAR(road.LaneCentre(1).length(), 640.0, 1e-9);
  EXPECT_EQ(road.LaneCentre(1).points().size(), 129u);  // default 5 m step
  EXPECT_TRUE(StartsWith(InvalidArgumentMessage([&road] { road.LaneCentre(1, 0.0); }), "step: "));
  EXPECT_THROW(road.LaneCentre(42), std::out_of_range);
}

TEST(RoadTest, ExtendedDownstreamContinuesTheMainLanesThatReachTheEnd) {
  SyntheticRoadSpec spec;
  spec.main_lanes = 2;
  spec.length = 400.0;
  spec.extra_lanes = {{LaneKind::kOnRamp, 100.0, 250.0}};
  const Road road = Road::FromSpec(spec);
  const Road longer = road.ExtendedDownstream(600.0);
  EXPECT_NEAR(longer.reference().length(), 1000.0, 1e-9);
  EXPECT_NEAR(longer.lane(1).s_end, 1000.0, 1e-9);
  EXPECT_NEAR(longer.lane(2).s_end, 1000.0, 1e-9);
  EXPECT_NEAR(longer.lane(3).s_end, 250.0, 1e-9);  // the ramp ends where it ended
  // Beyond the old end the lanes keep their offsets: a point 3.66 m right of lane 1's centre at
  // s = 900 m is in lane 2.
  const double d1 = road.lane(1).centre_offset(399.0);
  EXPECT_EQ(longer.LaneAt(900.0, d1), 1);
  EXPECT_EQ(longer.LaneAt(900.0, d1 - 3.66), 2);
  EXPECT_FALSE(road.LaneAt(900.0, d1).has_value());
  EXPECT_THROW(road.ExtendedDownstream(-1.0), std::invalid_argument);
  EXPECT_NEAR(road.ExtendedDownstream(0.0).lane(1).s_end, 400.0, 1e-9);
}

TEST(RoadTest, NeighboursAtTheRoadEdges) {
  const Road road = Road::FromSpec(SyntheticRoadSpec{});
  EXPECT_EQ(road.LeftOf(1, 100.0), std::nullopt);
  EXPECT_EQ(road.RightOf(5, 100.0), std::nullopt);
  EXPECT_EQ(road.LeftOf(3, 100.0), 2);
  EXPECT_EQ(road.RightOf(3, 100.0), 4);
  EXPECT_EQ(road.RightOf(1, 0.0), 2);
  EXPECT_EQ(road.LeftOf(5, 640.0), 4);
  EXPECT_THROW(road.LeftOf(9, 100.0), std::out_of_range);
}

TEST(RoadTest, ExtraLanesShareTheSlotRightOfTheMainLanes) {
  const Road road = Road::FromSpec(Us101Spec());
  ASSERT_EQ(road.lanes().size(), 8u);
  EXPECT_EQ(road.lane(6).kind, LaneKind::kAuxiliary);
  EXPECT_EQ(road.lane(7).kind, LaneKind::kOnRamp);
  EXPECT_EQ(road.lane(8).kind, LaneKind::kOffRamp);
  for (int id = 6; id <= 8; ++id) {
    EXPECT_FALSE(road.IsMain(id));
    EXPECT_NEAR(road.lane(id).centre_offset(0.0), -5.5 * kWidth, 1e-12);
  }
  EXPECT_EQ(road.lane(7).s_begin, 0.0);
  EXPECT_EQ(road.lane(7).s_end, 150.0);
  // Whichever of them exists at s is right of lane 5.
  EXPECT_EQ(road.RightOf(5, 50.0), 7);
  EXPECT_EQ(road.RightOf(5, 300.0), 6);
  EXPECT_EQ(road.RightOf(5, 600.0), 8);
  EXPECT_EQ(road.LeftOf(7, 50.0), 5);
  EXPECT_EQ(road.LeftOf(8, 600.0), 5);
  EXPECT_EQ(road.RightOf(7, 50.0), std::nullopt);
  EXPECT_EQ(road.LeftOf(6, 50.0), 5);  // lanes left of it exist even where it does not
  EXPECT_NEAR(road.DividingOffset(5, 6, 300.0), -5.0 * kWidth, 1e-12);
}

TEST(RoadTest, OverlappingExtraLanesAreStackedToTheRight) {
  SyntheticRoadSpec spec;
  spec.extra_lanes = {{LaneKind::kAuxiliary, 100.0, 500.0},
                      {LaneKind::kOnRamp, 0.0, 150.0},
                      {LaneKind::kOffRamp, 450.0, 640.0},
                      {LaneKind::kAuxiliary, 200.0, 300.0}};
  const Road road = Road::FromSpec(spec);
  EXPECT_NEAR(road.lane(6).centre_offset(0.0), -5.5 * kWidth, 1e-12);
  EXPECT_NEAR(road.lane(7).centre_offset(0.0), -6.5 * kWidth, 1e-12);  // overlaps 6
  EXPECT_NEAR(road.lane(8).centre_offset(0.0), -6.5 * kWidth, 1e-12);  // overlaps 6, not 7
  EXPECT_NEAR(road.lane(9).centre_offset(0.0), -6.5 * kWidth, 1e-12);  // overlaps 6 only
  // Where both exist, 7 is right of 6.
  EXPECT_EQ(road.RightOf(5, 120.0), 6);
  EXPECT_EQ(road.RightOf(6, 120.0), 7);
  EXPECT_EQ(road.LeftOf(7, 120.0), 6);
  // Before lane 6 starts there is a lane-wide gap between 5 and 7: not neighbours.
  EXPECT_EQ(road.RightOf(5, 50.0), std::nullopt);
  EXPECT_EQ(road.LeftOf(7, 50.0), std::nullopt);
  EXPECT_EQ(road.LaneAt(50.0, -5.5 * kWidth), std::nullopt);
  EXPECT_EQ(road.LaneAt(50.0, -6.5 * kWidth), 7);
}

TEST(RoadTest, RampExistsOnlyOnPartOfTheRoad) {
  SyntheticRoadSpec spec;
  spec.extra_lanes = {{LaneKind::kOnRamp, 0.0, 100.0}};
  const Road road = Road::FromSpec(spec);
  const double ramp_centre = -5.5 * kWidth;
  EXPECT_TRUE(road.lane(6).ExistsAt(100.0));
  EXPECT_FALSE(road.lane(6).ExistsAt(100.1));
  EXPECT_EQ(road.LaneAt(50.0, ramp_centre), 6);
  EXPECT_EQ(road.LaneAt(200.0, ramp_centre), std::nullopt);
  EXPECT_EQ(road.RightOf(5, 50.0), 6);
  EXPECT_EQ(road.RightOf(5, 200.0), std::nullopt);
  const auto on_ramp = road.Locate(Vector2d(60.0, ramp_centre - 0.3));
  ASSERT_TRUE(on_ramp.has_value());
  EXPECT_EQ(on_ramp->lane_id, 6);
  EXPECT_NEAR(on_ramp->d_centre, -0.3, 1e-12);
  EXPECT_FALSE(road.Locate(Vector2d(160.0, ramp_centre)).has_value());
}

TEST(RoadTest, LaneAtOnDividingLinesAndOffTheRoad) {
  // 4 m lanes keep every edge exactly representable, so d can sit exactly on a line.
  SyntheticRoadSpec spec;
  spec.lane_width = 4.0;
  const Road road = Road::FromSpec(spec);
  EXPECT_EQ(road.DividingOffset(1, 2, 10.0), -4.0);
  EXPECT_EQ(road.DividingOffset(4, 5, 10.0), -16.0);
  // On the line both strips contain d; the tie goes to the left lane (lower id).
  EXPECT_EQ(road.LaneAt(10.0, -4.0), 1);
  EXPECT_EQ(road.LaneAt(10.0, -4.0 - 1e-9), 2);
  EXPECT_EQ(road.LaneAt(10.0, -4.0 + 1e-9), 1);
  EXPECT_EQ(road.LaneAt(10.0, -10.0), 3);
  // The outer edges still belong to the road; beyond them is off it.
  EXPECT_EQ(road.LaneAt(10.0, 0.0), 1);
  EXPECT_EQ(road.LaneAt(10.0, -20.0), 5);
  EXPECT_EQ(road.LaneAt(10.0, 0.01), std::nullopt);
  EXPECT_EQ(road.LaneAt(10.0, -20.01), std::nullopt);
  EXPECT_EQ(road.LaneAt(-1.0, -2.0), std::nullopt);
  EXPECT_EQ(road.LaneAt(641.0, -2.0), std::nullopt);
  EXPECT_EQ(road.LaneAt(0.0, -2.0), 1);
  EXPECT_EQ(road.LaneAt(640.0, -2.0), 1);
}

TEST(RoadTest, LaneEdgesBelongToTheLane) {
  // Whatever the rounding, a point on a lane's own edge as Lane reports it is in that lane or in
  // the neighbour sharing the edge.
  const Road road = Road::FromSpec(SyntheticRoadSpec{});
  for (const Lane& lane : road.lanes()) {
    for (double s : {0.0, 123.4, 640.0}) {
      const auto right = road.LaneAt(s, lane.RightEdge(s));
      const auto left = road.LaneAt(s, lane.LeftEdge(s));
      ASSERT_TRUE(right.has_value());
      ASSERT_TRUE(left.has_value());
      EXPECT_TRUE(*right == lane.id || *right == lane.id + 1) << lane.id;
      EXPECT_TRUE(*left == lane.id || *left == lane.id - 1) << lane.id;
    }
  }
  EXPECT_NEAR(road.DividingOffset(1, 2, 10.0), -kWidth, 1e-12);
  EXPECT_NEAR(road.DividingOffset(4, 5, 10.0), -4 * kWidth, 1e-12);
}

TEST(RoadTest, OverlappingStripsGoToTheNearestCentre) {
  // Lane 2 is wide enough to overlap half of lane 1.
  const Road road("test", Polyline::Straight({0, 0}, 0, 100),
                  {MakeLane(1, 0, 100, -1.5, 3.0), MakeLane(2, 0, 100, -4.0, 5.0)});
  EXPECT_EQ(road.LaneAt(50.0, -2.0), 1);  // 0.5 from lane 1's centre, 2.0 from lane 2's
  EXPECT_EQ(road.LaneAt(50.0, -2.9), 2);  // 1.4 from lane 1's centre, 1.1 from lane 2's
}

TEST(RoadTest, LocateOnAStraightRoad) {
  const Road road = Road::FromSpec(SyntheticRoadSpec{});
  const auto position = road.Locate(Vector2d(100.0, -5.0));
  ASSERT_TRUE(position.has_value());
  EXPECT_EQ(position->lane_id, 2);
  EXPECT_NEAR(position->s, 100.0, 1e-12);
  EXPECT_NEAR(position->d, -5.0, 1e-12);
  EXPECT_NEAR(position->d_centre, -5.0 + 1.5 * kWidth, 1e-12);
  EXPECT_NEAR(position->width, kWidth, 1e-12);
  EXPECT_FALSE(road.Locate(Vector2d(100.0, 1.0)).has_value());
  const auto frenet = road.Locate(FrenetPoint{320.0, -17.0});
  ASSERT_TRUE(frenet.has_value());
  EXPECT_EQ(frenet->lane_id, 5);
}

TEST(RoadTest, CurvedRoadFollowsItsArc) {
  SyntheticRoadSpec spec;
  spec.curvature = 1.0 / 500.0;  // left turn; the centre of the arc is at (0, 500)
  const Road road = Road::FromSpec(spec);
  const double radius = 500.0;
  const Vector2d centre(0.0, radius);
  const Polyline& reference = road.reference();
  // Sampled every 2 m or less.
  ASSERT_GE(reference.points().size(), 321u);
  for (const Vector2d& p : reference.points()) EXPECT_NEAR((p - centre).norm(), radius, 1e-9);
  EXPECT_NEAR(reference.points().front().x(), 0.0, 1e-12);
  EXPECT_NEAR(reference.points().front().y(), 0.0, 1e-12);
  EXPECT_NEAR(reference.HeadingAt(0.0), 0.0, 0.01);
  EXPECT_NEAR(reference.CurvatureAt(300.0), 1.0 / radius, 1e-8);

  // Lane centres are concentric arcs outside the reference, to within the sagitta of a chord.
  const double step = 640.0 / radius / 320.0;
  const double sagitta = radius * (1.0 - std::cos(step / 2));
  for (int i = 1; i <= 5; ++i) {
    const Polyline lane_centre = road.LaneCentre(i);
    for (const Vector2d& p : lane_centre.points()) {
      EXPECT_NEAR((p - centre).norm(), radius + (i - 0.5) * kWidth, sagitta + 1e-9);
    }
  }

  // A point at angle phi round the arc in the middle of lane 2: s = R phi and d_centre = 0 within
  // the chord bounds of polyline_test.cc (arc versus chord, foot versus ray, sagitta).
  for (double phi = 0.1; phi < 1.2; phi += 0.1) {
    const double r = radius + 1.5 * kWidth;
    const Vector2d p = centre + r * Vector2d(std::sin(phi), -std::cos(phi));
    const auto position = road.Locate(p);
    ASSERT_TRUE(position.has_value()) << phi;
    EXPECT_EQ(position->lane_id, 2);
    const double s_bound = radius * (phi + step / 2) * step * step / 24 +
                           (r - radius) * std::tan(step / 2) + r * std::pow(step, 3) / 48;
    EXPECT_NEAR(position->s, radius * phi, s_bound + 1e-9);
    EXPECT_NEAR(position->d_centre, 0.0, r * std::pow(std::tan(step / 2), 2) / 2 + 1e-9);
  }
}

TEST(RoadTest, RightHandCurveKeepsLanesInside) {
  SyntheticRoadSpec spec;
  spec.curvature = -1.0 / 300.0;
  const Road road = Road::FromSpec(spec);
  const Vector2d centre(0.0, -300.0);
  const Polyline lane5 = road.LaneCentre(5);
  // Inside the turn the offset chords sit up to a sagitta nearer the centre.
  const double step = 640.0 / 300.0 / 320.0;
  const double sagitta = 300.0 * (1.0 - std::cos(step / 2));
  for (const Vector2d& p : lane5.points()) {
    EXPECT_NEAR((p - centre).norm(), 300.0 - 4.5 * kWidth, sagitta + 1e-6);
  }
  const auto position = road.Locate(road.LaneCentre(3).PointAt(200.0));
  ASSERT_TRUE(position.has_value());
  EXPECT_EQ(position->lane_id, 3);
}

TEST(RoadTest, UnknownLaneMessage) {
  const Road road = Road::FromSpec(Us101Spec());
  try {
    road.lane(9);
    FAIL() << "lane 9 should not exist";
  } catch (const std::out_of_range& e) {
    EXPECT_STREQ(e.what(), "unknown lane 9 on road us-101");
  }
  EXPECT_THROW(road.DividingOffset(5, 9, 0.0), std::out_of_range);
}

TEST(RoadTest, SpecValidationNamesTheField) {
  const auto error = [](auto change) {
    SyntheticRoadSpec spec = Us101Spec();
    change(spec);
    return InvalidArgumentMessage([&spec] { Road::FromSpec(spec); });
  };
  EXPECT_TRUE(StartsWith(error([](SyntheticRoadSpec& s) { s.main_lanes = 0; }), "main_lanes: "));
  EXPECT_TRUE(StartsWith(error([](SyntheticRoadSpec& s) { s.lane_width = 0.0; }), "lane_width: "));
  EXPECT_TRUE(StartsWith(error([](SyntheticRoadSpec& s) { s.lane_width = -3.0; }), "lane_width: "));
  EXPECT_TRUE(StartsWith(error([](SyntheticRoadSpec& s) { s.length = 0.0; }), "length: "));
  EXPECT_TRUE(StartsWith(
      error([](SyntheticRoadSpec& s) { s.length = std::numeric_limits<double>::quiet_NaN(); }),
      "length: "));
  // 640 m at 1/200 m is 3.2 rad, more than a half turn.
  EXPECT_TRUE(
      StartsWith(error([](SyntheticRoadSpec& s) { s.curvature = 1.0 / 200.0; }), "curvature: "));
  EXPECT_TRUE(
      StartsWith(error([](SyntheticRoadSpec& s) { s.curvature = -1.0 / 200.0; }), "curvature: "));
  // A right-hand curve tighter than the road is wide.
  EXPECT_TRUE(StartsWith(error([](SyntheticRoadSpec& s) {
                           s.extra_lanes.clear();
                           s.length = 10.0;
                           s.curvature = -1.0 / 15.0;
                         }),
                         "curvature: "));
  EXPECT_TRUE(StartsWith(error([](SyntheticRoadSpec& s) { s.extra_lanes[2].s_end = 700.0; }),
                         "extra_lanes[2]: "));
  EXPECT_TRUE(StartsWith(error([](SyntheticRoadSpec& s) { s.extra_lanes[1].s_begin = -1.0; }),
                         "extra_lanes[1]: "));
  EXPECT_TRUE(StartsWith(error([](SyntheticRoadSpec& s) { s.extra_lanes[0].s_begin = 500.0; }),
                         "extra_lanes[0]: "));
  EXPECT_EQ(error([](SyntheticRoadSpec&) {}), "");
}

TEST(RoadTest, ConstructorSortsLanesById) {
  const Road road(
      "test", Polyline::Straight({0, 0}, 0, 100),
      {MakeLane(3, 0, 100, -9.15), MakeLane(1, 0, 100, -1.83), MakeLane(2, 0, 100, -5.49)});
  ASSERT_EQ(road.lanes().size(), 3u);
  for (int i = 0; i < 3; ++i) EXPECT_EQ(road.lanes()[i].id, i + 1);
  EXPECT_EQ(road.lane(2).centre_offset(0.0), -5.49);
  EXPECT_EQ(road.RightOf(1, 50.0), 2);
}

TEST(RoadTest, ConstructorValidationNamesTheLane) {
  const Polyline reference = Polyline::Straight({0, 0}, 0, 100);
  const auto error = [&reference](std::vector<Lane> lanes) {
    return InvalidArgumentMessage([&] { Road("i-80", reference, lanes); });
  };
  std::string message =
      error({MakeLane(1, 0, 100, -1.83), MakeLane(2, 0, 100, -5.49), MakeLane(2, 0, 100, -9.15)});
  EXPECT_TRUE(StartsWith(message, "lane 2 on road i-80: ")) << message;
  EXPECT_NE(message.find("more than one"), std::string::npos) << message;
  EXPECT_TRUE(StartsWith(error({MakeLane(0, 0, 100, -1.83)}), "lane 0 on road i-80: "));
  EXPECT_TRUE(StartsWith(error({MakeLane(-3, 0, 100, -1.83)}), "lane -3 on road i-80: "));
  message = error({MakeLane(1, 0, 100, -1.83), MakeLane(4, 50, 50, -5.49)});
  EXPECT_TRUE(StartsWith(message, "lane 4 on road i-80: ")) << message;
  EXPECT_NE(message.find("s_begin"), std::string::npos) << message;
  EXPECT_TRUE(StartsWith(error({MakeLane(5, 0, 100, -1.83, 0.0)}), "lane 5 on road i-80: "));
  Lane varying = MakeLane(6, 0, 100, -1.83);
  varying.width = PiecewiseLinear({0.0, 50.0}, {3.5, -0.1});
  EXPECT_TRUE(StartsWith(error({varying}), "lane 6 on road i-80: "));
}

TEST(RoadTest, RoadWithoutLanesHasNoLaneAnywhere) {
  const Road road("", Polyline::Straight({0, 0}, 0, 1), {});
  EXPECT_EQ(road.LaneAt(0.5, 0.0), std::nullopt);
  EXPECT_FALSE(road.Locate(Vector2d(0.5, 0.0)).has_value());
  EXPECT_FALSE(road.HasLane(1));
}

TEST(RoadTest, EstimatedLanesWithAGapAreNotNeighbours) {
  // Lanes from data: 1 and 2 share a line to within 0.3 m; a 1.5 m shoulder separates 2 and 3.
  const Road road("est", Polyline::Straight({0, 0}, 0, 100),
                  {MakeLane(1, 0, 100, -1.8, 3.6), MakeLane(2, 0, 100, -5.55, 3.6),
                   MakeLane(3, 0, 100, -10.65, 3.6)});
  EXPECT_EQ(road.RightOf(1, 50.0), 2);
  EXPECT_EQ(road.LeftOf(2, 50.0), 1);
  EXPECT_EQ(road.RightOf(2, 50.0), std::nullopt);
  EXPECT_EQ(road.LeftOf(3, 50.0), std::nullopt);
  EXPECT_NEAR(road.DividingOffset(1, 2, 50.0), -3.675, 1e-12);
}

TEST(RoadFrameTest, AStateInTheRoadFrameOnAStraightRoad) {
  SyntheticRoadSpec spec;
  spec.main_lanes = 3;
  spec.length = 500;
  const Road road = Road::FromSpec(spec);
  const double centre2 = road.lane(2).centre_offset(100);
  // 0.3 m left of lane 2's centre, heading 0.1 rad left of the road, 20 m/s.
  const RoadFrame f = road.FrameOf({100, centre2 + 0.3}, 0.1, 20);
  EXPECT_NEAR(f.s, 100, 1e-9);
  EXPECT_NEAR(f.d, centre2 + 0.3, 1e-9);
  EXPECT_NEAR(f.heading_rel, 0.1, 1e-12);
  EXPECT_NEAR(f.v_long, 20 * std::cos(0.1), 1e-12);
  EXPECT_NEAR(f.v_lat, 20 * std::sin(0.1), 1e-12);
  EXPECT_EQ(f.lane_id, 2);
  EXPECT_NEAR(f.d_centre, 0.3, 1e-9);
  EXPECT_DOUBLE_EQ(f.lane_width, 3.66);
  // The same searched near a hint.
  EXPECT_NEAR(road.FrameOf({100, centre2 + 0.3}, 0.1, 20, 98.0).s, 100, 1e-9);

  // 2 m left of lane 1's left edge: off the lanes, measured against lane 1.
  const double d_off = road.lane(1).LeftEdge(100) + 2.0;
  const RoadFrame off = road.FrameAt(100, d_off, 20, 0, 0);
  EXPECT_EQ(off.lane_id, 0);
  EXPECT_NEAR(off.d_centre, 0.5 * 3.66 + 2.0, 1e-9);
  EXPECT_DOUBLE_EQ(off.lane_width, 3.66);
  // Past the end of every lane there is nothing to measure against.
  const RoadFrame beyond = road.FrameAt(600, centre2, 20, 0, 0);
  EXPECT_EQ(beyond.lane_id, 0);
  EXPECT_EQ(beyond.d_centre, 0.0);
  EXPECT_EQ(beyond.lane_width, 3.66);
}

}  // namespace
}  // namespace mpdm

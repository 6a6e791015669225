#include "mpdm/viz/scene_frame.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>

namespace mpdm::viz {
namespace {

using ::testing::HasSubstr;

// 200 m x 30 m onto 1200 x 300 px: 6 px/m along the road, 10 px/m across.
ViewOptions View() { return {.center = {50, 3}}; }

double Distance(Color a, Color b) { return std::hypot(a.r - b.r, a.g - b.g, a.b - b.b); }

TEST(RenderSceneFrame, EgoAtTheCameraCentreColoursTheCentrePixel) {
  SceneFrame f;
  f.vehicles.push_back({.x = 50, .y = 3, .role = VehicleRole::kEgo});
  const Image im = RenderSceneFrame(f, View());
  ASSERT_EQ(im.width(), 1200);
  ASSERT_EQ(im.height(), 300);
  EXPECT_EQ(im.At(600, 150), kEgoColor);
  // 2.25 m (13.5 px) ahead of the centre is past the front; 0.9 m (9 px) up is past the side.
  EXPECT_EQ(im.At(600 + 16, 150), kRoadColor);
  EXPECT_EQ(im.At(600, 150 - 11), kRoadColor);
  EXPECT_EQ(im.At(600 + 10, 150 - 6), kEgoColor);
}

TEST(RenderSceneFrame, LeftIsUpAndHeadingTurnsTheBox) {
  SceneFrame f;
  // 5 m to the left of the centre, i.e. 50 px above it; a box turned by 90 degrees spans
  // 2.25 m (22.5 px) up and down and 0.9 m (5.4 px) sideways.
  f.vehicles.push_back({.x = 50, .y = 8, .heading = M_PI / 2, .role = VehicleRole::kHighlighted});
  const Image im = RenderSceneFrame(f, View());
  EXPECT_EQ(im.At(600, 100), kHighlightedColor);
  EXPECT_EQ(im.At(600, 100 - 18), kHighlightedColor);
  EXPECT_EQ(im.At(600 + 9, 100), kRoadColor);
  EXPECT_EQ(im.At(600, 150), kRoadColor);
}

TEST(RenderSceneFrame, VehicleOutsideTheWindowIsNotDrawn) {
  const Image empty = RenderSceneFrame(SceneFrame{}, View());
  SceneFrame f;
  f.vehicles.push_back({.x = 50 + 150,
                        .y = 3,
                        .label = "far",
                        .behavior = std::array<double, 3>{0.2, 0.4, 0.4},
                        .ground_truth = "LC now"});
  const Image im = RenderSceneFrame(f, View());
  for (int y = 0; y < im.height(); ++y)
    for (int x = 0; x < im.width(); ++x) ASSERT_EQ(im.At(x, y), empty.At(x, y)) << x << "," << y;
  // One straddling the right edge (its centre 99 m ahead, 594 px right of the centre) is drawn.
  f.vehicles[0].x = 50 + 99;
  EXPECT_EQ(RenderSceneFrame(f, View()).At(1195, 150), kOtherColor);
}

TEST(RenderSceneFrame, ArrowOpacityIsTheLikelihood) {
  // The straight-ahead arrow's shaft 8.25 m ahead of the centre (6 m past the front), on the
  // vehicle's row: a translucent fill over the road, i.e. road + p * (arrow - road).
  const Color arrow = BehaviorColor(0);
  double previous = -1;
  for (const double p : {0.1, 0.2, 0.6, 0.9}) {
    SceneFrame f;
    f.vehicles.push_back({.x = 50, .y = 3, .behavior = std::array<double, 3>{p, 0, 0}});
    const Color c = RenderSceneFrame(f, View()).At(649, 150);
    EXPECT_NEAR(c.r, kRoadColor.r + p * (arrow.r - kRoadColor.r), 2) << "p " << p;
    EXPECT_NEAR(c.g, kRoadColor.g + p * (arrow.g - kRoadColor.g), 2) << "p " << p;
    EXPECT_NEAR(c.b, kRoadColor.b + p * (arrow.b - kRoadColor.b), 2) << "p " << p;
    const double d = Distance(c, kRoadColor);
    EXPECT_GT(d, previous) << "p " << p;
    previous = d;
  }
}

TEST(RenderSceneFrame, LaneChangeArrowsPointToTheirSide) {
  // LCL alone: drawn above the vehicle's row (left is up), nothing below.
  SceneFrame f;
  f.vehicles.push_back({.x = 50, .y = 3, .behavior = std::array<double, 3>{0, 1, 0}});
  const Image im = RenderSceneFrame(f, View());
  // Half-way along the arrow: 2.75 + 3.75 m ahead, 1.5 m (15 px) to the left.
  const int col = 600 + static_cast<int>(std::lround((2.75 + 3.75) * 6));
  EXPECT_EQ(im.At(col, 150 - 15), BehaviorColor(1));
  EXPECT_EQ(im.At(col, 150 + 15), kRoadColor);
}

TEST(RenderSceneFrame, LaneLinesAndPlanAreDrawnAtTheirOffsets) {
  SceneFrame f;
  f.lane_lines.push_back({.points = {{-100, 3 + 10}, {300, 3 + 10}}});  // 100 px up
  f.ego_plan = {{0, 3 - 5}, {100, 3 - 5}};                              // 50 px down
  const Image im = RenderSceneFrame(f, View());
  EXPECT_EQ(im.At(300, 50), kLaneLineColor);
  EXPECT_LT(Distance(im.At(300, 200), kPlanColor), Distance(kRoadColor, kPlanColor) * 0.15);
  EXPECT_EQ(im.At(300, 150), kRoadColor);
}

TEST(RenderSceneFrame, RefusesBadInputNamingIt) {
  SceneFrame f;
  f.vehicles.push_back({.x = std::nan(""), .label = "car 7"});
  try {
    RenderSceneFrame(f, View());
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(e.what(), HasSubstr("vehicle 0 ('car 7')"));
  }
  f.vehicles[0].x = 0;
  f.vehicles[0].width = 0;
  EXPECT_THROW(RenderSceneFrame(f, View()), std::invalid_argument);
  ViewOptions v = View();
  v.window_length = 0;
  EXPECT_THROW(RenderSceneFrame(SceneFrame{}, v), std::invalid_argument);
  v = View();
  v.width_px = 0;
  EXPECT_THROW(RenderSceneFrame(SceneFrame{}, v), std::invalid_argument);
}

}  // namespace
}  // namespace mpdm::viz

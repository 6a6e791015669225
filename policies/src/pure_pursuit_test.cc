#include "mpdm/policies/pure_pursuit.h"

#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string>
#include <vector>

#include <gtest/gtest.h>

namespace mpdm {
namespace {

TEST(PurePursuitTest, LookaheadIsSpeedTimesTimeClamped) {
  const PurePursuitParams p;  // 1.2 s, [6, 40] m
  EXPECT_DOUBLE_EQ(LookaheadDistance(p, 0.0), 6.0);
  EXPECT_DOUBLE_EQ(LookaheadDistance(p, 10.0), 12.0);
  EXPECT_DOUBLE_EQ(LookaheadDistance(p, 30.0), 36.0);
  EXPECT_DOUBLE_EQ(LookaheadDistance(p, 50.0), 40.0);
  EXPECT_DOUBLE_EQ(LookaheadDistance(p, std::nan("")), 6.0);
}

TEST(PurePursuitTest, StraightPathGivesTwoSinAlphaOverL) {
  const Polyline path = Polyline::Straight({0.0, 0.0}, 0.0, 200.0);
  VehicleState s;
  s.x = 10.0;
  s.y = 1.5;
  s.heading = 0.1;
  // Projection at s = 10, target (30, 0).
  const double alpha = std::atan2(-1.5, 20.0) - 0.1;
  const double distance = std::hypot(20.0, 1.5);
  EXPECT_NEAR(PurePursuitCurvature(s, path, 20.0), 2.0 * std::sin(alpha) / distance, 1e-12);

  // On the line and aligned: straight on.
  s = {};
  s.x = 50.0;
  EXPECT_NEAR(PurePursuitCurvature(s, path, 20.0), 0.0, 1e-15);
  // Right of the line, aligned: turn left.
  s.y = -2.0;
  EXPECT_GT(PurePursuitCurvature(s, path, 20.0), 0.0);
}

TEST(PurePursuitTest, TargetBeyondTheEndLiesOnTheExtension) {
  const Polyline path = Polyline::Straight({0.0, 0.0}, 0.0, 20.0);
  VehicleState s;
  s.x = 15.0;
  s.y = 0.5;
  s.heading = -0.05;
  // Target at s = 35 on the extended last segment: (35, 0).
  const double alpha = std::atan2(-0.5, 20.0) + 0.05;
  EXPECT_NEAR(PurePursuitCurvature(s, path, 20.0), 2.0 * std::sin(alpha) / std::hypot(20.0, 0.5),
              1e-12);
}

TEST(PurePursuitTest, TargetPointFormIsTheSameLaw) {
  VehicleState s;
  s.x = 3.0;
  s.y = -1.0;
  s.heading = 2.0;
  const Eigen::Vector2d target(-4.0, 9.0);
  const double alpha = std::atan2(10.0, -7.0) - 2.0;
  EXPECT_NEAR(PurePursuitCurvatureTo(s, target), 2.0 * std::sin(alpha) / std::hypot(7.0, 10.0),
              1e-12);
  EXPECT_EQ(PurePursuitCurvatureTo(s, {3.0, -1.0}), 0.0);
}

// A counter-clockwise circle of radius r about the origin, starting at (r, 0).
Polyline Circle(double r, int segments) {
  std::vector<Eigen::Vector2d> points;
  for (int k = 0; k <= segments; ++k) {
    const double a = 2.0 * std::numbers::pi * k / segments;
    points.emplace_back(r * std::cos(a), r * std::sin(a));
  }
  return Polyline(std::move(points));
}

TEST(PurePursuitTest, OnACircleTangentTheCurvatureIsOneOverR) {
  constexpr double kRadius = 50.0;
  const Polyline circle = Circle(kRadius, 3600);
  VehicleState s;
  s.x = kRadius * std::cos(0.3);
  s.y = kRadius * std::sin(0.3);
  s.heading = 0.3 + 0.5 * std::numbers::pi;
  EXPECT_NEAR(PurePursuitCurvature(s, circle, 12.0), 1.0 / kRadius, 1e-4 / kRadius);
}

TEST(PurePursuitTest, ClosedLoopOnACircleConvergesToOneOverR) {
  constexpr double kRadius = 50.0;
  const Polyline circle = Circle(kRadius, 1800);
  const PurePursuitParams params;
  const VehicleLimits limits;
  VehicleState s;  // on the circle, tangent, but driving straight
  s.x = kRadius;
  s.heading = 0.5 * std::numbers::pi;
  s.speed = 10.0;  // 2 m/s^2 lateral on the circle, within the vehicle's limits
  double worst_late = 0.0;
  for (int step = 0; step < 300; ++step) {  // 30 s, almost once round
    Control c;
    c.curvature = PurePursuitCurvature(s, circle, LookaheadDistance(params, s.speed));
    s = StepVehicle(s, c, limits, 0.1);
    if (step >= 150) worst_late = std::max(worst_late, std::abs(std::hypot(s.x, s.y) - kRadius));
  }
  EXPECT_NEAR(s.curvature, 1.0 / kRadius, 0.01 / kRadius);
  EXPECT_LT(worst_late, 0.05);
}

TEST(PurePursuitTest, ValidateNamesTheField) {
  const auto expect_names = [](PurePursuitParams p, const std::string& field) {
    try {
      Validate(p);
      ADD_FAILURE() << field << " was accepted";
    } catch (const std::invalid_argument& e) {
      EXPECT_EQ(std::string(e.what()).rfind(field + ":", 0), 0u) << e.what();
    }
  };
  EXPECT_NO_THROW(Validate(PurePursuitParams{}));
  PurePursuitParams p;
  p.lookahead_time = 0.0;
  expect_names(p, "lookahead_time");
  p = {};
  p.min_lookahead = -1.0;
  expect_names(p, "min_lookahead");
  p = {};
  p.max_lookahead = 5.0;  // below min_lookahead
  expect_names(p, "max_lookahead");
}

}  // namespace
}  // namespace mpdm

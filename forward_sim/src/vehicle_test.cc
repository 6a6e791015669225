#include "mpdm/forward_sim/vehicle.h"

#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>
#include <string>

#include <gtest/gtest.h>

namespace mpdm {
namespace {

// Limits loose enough that only the one under test binds.
VehicleLimits Loose() {
  VehicleLimits l;
  l.max_accel = 100.0;
  l.max_decel = 100.0;
  l.max_speed = 1000.0;
  l.max_curvature = 10.0;
  l.max_curvature_rate = 1000.0;
  l.max_lateral_accel = 1e6;
  return l;
}

TEST(VehicleLimitsTest, DefaultsAreValid) { EXPECT_NO_THROW(Validate(VehicleLimits{})); }

TEST(VehicleLimitsTest, NamesTheBadField) {
  const double bad[] = {0.0, -1.0, std::numeric_limits<double>::quiet_NaN(),
                        std::numeric_limits<double>::infinity()};
  const struct {
    double VehicleLimits::*field;
    const char* name;
  } fields[] = {{&VehicleLimits::max_accel, "max_accel"},
                {&VehicleLimits::max_decel, "max_decel"},
                {&VehicleLimits::max_speed, "max_speed"},
                {&VehicleLimits::max_curvature, "max_curvature"},
                {&VehicleLimits::max_curvature_rate, "max_curvature_rate"},
                {&VehicleLimits::max_lateral_accel, "max_lateral_accel"}};
  for (const auto& f : fields) {
    for (double value : bad) {
      VehicleLimits limits;
      limits.*f.field = value;
      try {
        Validate(limits);
        ADD_FAILURE() << f.name << " = " << value << " accepted";
      } catch (const std::invalid_argument& e) {
        // The message starts with the field name, so max_curvature is not mistaken for
        // max_curvature_rate.
        EXPECT_EQ(std::string(e.what()).rfind(std::string(f.name) + ":", 0), 0u) << e.what();
      }
    }
  }
}

TEST(StepVehicleTest, StraightAtConstantSpeed) {
  VehicleState s;
  s.x = 1.0;
  s.y = -2.0;
  s.heading = 0.5;
  s.speed = 10.0;
  const VehicleState n = StepVehicle(s, {0.0, 0.0}, Loose(), 0.1);
  EXPECT_NEAR(n.x, 1.0 + std::cos(0.5), 1e-12);
  EXPECT_NEAR(n.y, -2.0 + std::sin(0.5), 1e-12);
  EXPECT_DOUBLE_EQ(n.heading, 0.5);
  EXPECT_DOUBLE_EQ(n.speed, 10.0);
}

// A vehicle already at curvature k moves on the circle of radius 1/k through its start point, with
// centre one radius to its left; after arc length L it has turned by k L.
TEST(StepVehicleTest, ConstantCurvatureLandsOnTheCircle) {
  const double k = 0.05;
  const double h0 = 0.3;
  VehicleState s;
  s.x = 1.0;
  s.y = 2.0;
  s.heading = h0;
  s.speed = 10.0;
  s.curvature = k;
  const double cx = s.x - std::sin(h0) / k;
  const double cy = s.y + std::cos(h0) / k;
  const double dt = 0.1;
  for (int step = 1; step <= 100; ++step) {
    s = StepVehicle(s, {0.0, k}, Loose(), dt);
    const double arc = 10.0 * dt * step;
    const double h = h0 + k * arc;
    // Each step rounds at ~1e-16 relative to 20 m coordinates; 100 steps stay far below 1e-10.
    ASSERT_NEAR(s.x, cx + std::sin(h) / k, 1e-10) << "step " << step;
    ASSERT_NEAR(s.y, cy - std::cos(h) / k, 1e-10) << "step " << step;
    ASSERT_NEAR(s.heading, h, 1e-12);
    ASSERT_DOUBLE_EQ(s.curvature, k);
  }
  // 100 m on a 20 m radius: 5 rad, well past a half turn, still on the circle.
  EXPECT_NEAR(std::hypot(s.x - cx, s.y - cy), 1.0 / k, 1e-10);
}

// The chord formula switches to its series below a half angle of 0.05 rad; both sides must agree
// with the circle.
TEST(StepVehicleTest, TinyCurvatureMatchesTheStraightLimit) {
  for (double k : {1e-15, 1e-9, 1e-4, 0.0099, 0.0101, 0.05}) {
    VehicleState s;
    s.heading = -1.0;
    s.speed = 10.0;
    s.curvature = k;
    const VehicleState n = StepVehicle(s, {0.0, k}, Loose(), 1.0);  // 10 m: half angle 5 k
    const double cx = std::sin(-1.0) / k * -1.0;
    const double cy = std::cos(-1.0) / k;
    const double h = -1.0 + 10.0 * k;
    // Against the textbook circle (which itself loses ~1e-16 / k of precision) ...
    EXPECT_NEAR(n.x, cx + std::sin(h) / k, 1e-15 / k + 1e-12) << k;
    EXPECT_NEAR(n.y, cy - std::cos(h) / k, 1e-15 / k + 1e-12) << k;
    // ... and the straight line, from which the arc departs by its sagitta L^2 k / 2.
    EXPECT_NEAR(n.x, 10.0 * std::cos(-1.0), 50.0 * k + 1e-12) << k;
    EXPECT_NEAR(n.y, 10.0 * std::sin(-1.0), 50.0 * k + 1e-12) << k;
  }
}

TEST(StepVehicleTest, CurvatureRateLimitBinds) {
  VehicleLimits limits = Loose();
  limits.max_curvature_rate = 0.1;
  VehicleState s;
  s.speed = 5.0;
  VehicleState n = StepVehicle(s, {0.0, 0.2}, limits, 0.1);
  EXPECT_NEAR(n.curvature, 0.01, 1e-15);
  s.curvature = 0.05;
  n = StepVehicle(s, {0.0, -1.0}, limits, 0.2);
  EXPECT_NEAR(n.curvature, 0.03, 1e-15);
  // Within the rate: reached exactly.
  n = StepVehicle(s, {0.0, 0.055}, limits, 0.1);
  EXPECT_DOUBLE_EQ(n.curvature, 0.055);
  // The heading turns by the applied (limited) curvature over the arc.
  EXPECT_NEAR(n.heading, 0.055 * 0.5, 1e-15);
}

TEST(StepVehicleTest, CurvatureBound) {
  VehicleLimits limits = Loose();
  limits.max_curvature = 0.2;
  VehicleState s;
  s.speed = 0.5;  // below 1 m/s the lateral bound uses 1 m/s: a_lat = 1e6 does not bind
  EXPECT_DOUBLE_EQ(StepVehicle(s, {0.0, 5.0}, limits, 0.1).curvature, 0.2);
  EXPECT_DOUBLE_EQ(StepVehicle(s, {0.0, -5.0}, limits, 0.1).curvature, -0.2);
}

TEST(StepVehicleTest, LateralAccelerationLimitBinds) {
  VehicleLimits limits = Loose();
  limits.max_lateral_accel = 4.0;
  VehicleState s;
  s.speed = 20.0;
  s.curvature = 0.009;
  // At 20 m/s: |k| <= 4 / 400 = 0.01.
  VehicleState n = StepVehicle(s, {0.0, 0.2}, limits, 0.1);
  EXPECT_NEAR(n.curvature, 0.01, 1e-17);
  EXPECT_NEAR(n.speed * n.speed * n.curvature, 4.0, 1e-12);
  n = StepVehicle(s, {0.0, -0.2}, limits, 0.1);
  EXPECT_NEAR(n.curvature, -0.01, 1e-17);
  // Speeding up within the step: the bound holds at the end speed 20.3 m/s too.
  n = StepVehicle(s, {3.0, 0.2}, limits, 0.1);
  EXPECT_NEAR(n.curvature, 4.0 / (20.3 * 20.3), 1e-15);
  // It wins over the rate limit: a vehicle on a bend too tight for its speed straightens at once.
  limits.max_curvature_rate = 0.01;
  s.curvature = 0.05;
  n = StepVehicle(s, {0.0, 0.05}, limits, 0.1);
  EXPECT_NEAR(n.curvature, 0.01, 1e-17);
  // Near standstill the bound uses 1 m/s: 4 / 1 = 4, so max_curvature binds instead.
  limits = Loose();
  limits.max_lateral_accel = 4.0;
  s.speed = 0.0;
  s.curvature = 0.0;
  EXPECT_DOUBLE_EQ(StepVehicle(s, {0.0, 8.0}, limits, 0.1).curvature, 4.0);
}

TEST(StepVehicleTest, AccelerationIsClamped) {
  const VehicleLimits limits;  // 3 up, 8 down
  VehicleState s;
  s.speed = 10.0;
  VehicleState n = StepVehicle(s, {50.0, 0.0}, limits, 0.1);
  EXPECT_DOUBLE_EQ(n.accel, 3.0);
  EXPECT_NEAR(n.speed, 10.3, 1e-14);
  EXPECT_NEAR(n.x, 10.15 * 0.1, 1e-14);  // midpoint speed
  n = StepVehicle(s, {-50.0, 0.0}, limits, 0.1);
  EXPECT_DOUBLE_EQ(n.accel, -8.0);
  EXPECT_NEAR(n.speed, 9.2, 1e-14);
}

// Constant deceleration b from v0 stops after v0 / b and v0^2 / 2b. The model integrates speed
// exactly for piecewise constant acceleration, so only rounding separates the sum of the steps from
// the closed form: ~30 additions of numbers below 10 m, each rounding by < 1e-15, bound the error
// by 1e-13; 1e-12 leaves slack.
TEST(StepVehicleTest, BrakingStopsAtZeroAfterTheAnalyticDistance) {
  const VehicleLimits limits;
  for (double v0 : {10.0, 13.7, 0.3}) {
    VehicleState s;
    s.speed = v0;
    s.heading = 0.25;
    const double dt = 0.1;
    // 1.25 s for 10 m/s: the stop falls inside a step for 13.7 m/s and 0.3 m/s.
    const int steps = static_cast<int>(std::ceil(v0 / 8.0 / dt)) + 5;
    for (int k = 0; k < steps; ++k) {
      s = StepVehicle(s, {-20.0, 0.0}, limits, dt);
      ASSERT_GE(s.speed, 0.0);
    }
    EXPECT_EQ(s.speed, 0.0) << v0;
    const double distance = v0 * v0 / (2.0 * 8.0);
    EXPECT_NEAR(std::hypot(s.x, s.y), distance, 1e-12) << v0;
    EXPECT_NEAR(std::atan2(s.y, s.x), 0.25, 1e-12);
    // At rest it stays put under continued braking.
    const VehicleState rest = StepVehicle(s, {-8.0, 0.1}, limits, dt);
    EXPECT_EQ(rest.speed, 0.0);
    EXPECT_EQ(rest.x, s.x);
    EXPECT_EQ(rest.y, s.y);
  }
}

TEST(StepVehicleTest, SpeedCappedAtMaxSpeedWithExactDistance) {
  VehicleLimits limits;
  limits.max_speed = 30.0;
  VehicleState s;
  s.speed = 29.9;
  // Reaches 30 after 0.1 / 3 s, then holds it.
  const VehicleState n = StepVehicle(s, {3.0, 0.0}, limits, 0.1);
  EXPECT_EQ(n.speed, 30.0);
  const double t = 0.1 / 3.0;
  EXPECT_NEAR(n.x, 0.5 * (29.9 + 30.0) * t + 30.0 * (0.1 - t), 1e-12);
  // Already above the cap (e.g. limits tightened): held at the cap.
  s.speed = 35.0;
  EXPECT_EQ(StepVehicle(s, {0.0, 0.0}, limits, 0.1).speed, 30.0);
}

TEST(StepVehicleTest, FullTurnReturnsToStart) {
  const double k = 0.1;
  VehicleState s;
  s.speed = 2.0 * std::numbers::pi / k / 100.0;  // one circumference in 100 steps of 1 s
  s.curvature = k;
  for (int i = 0; i < 100; ++i) s = StepVehicle(s, {0.0, k}, Loose(), 1.0);
  EXPECT_NEAR(s.x, 0.0, 1e-11);
  EXPECT_NEAR(s.y, 0.0, 1e-11);
  EXPECT_NEAR(s.heading, 2.0 * std::numbers::pi, 1e-12);
}

}  // namespace
}  // namespace mpdm

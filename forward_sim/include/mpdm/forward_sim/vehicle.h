#pragma once
// Vehicle model of the forward simulation: a kinematic bicycle written in terms of path curvature
// (kappa = tan(steer) / wheelbase), with bounded curvature, curvature rate, longitudinal and
// lateral acceleration. The reference point is the vehicle's centre.

#include <cmath>
#include <cstdint>
#include <optional>
#include <string>

namespace mpdm {

struct VehicleLimits {
  double max_accel = 3.0;           // m/s^2
  double max_decel = 8.0;           // m/s^2, positive (full braking)
  double max_speed = 45.0;          // m/s
  double max_curvature = 0.2;       // 1/m (about 5 m turning radius)
  double max_curvature_rate = 0.1;  // 1/(m s)
  double max_lateral_accel = 4.0;   // m/s^2: |kappa| <= a_lat / v^2 at speed
};

// Throws std::invalid_argument naming the first non-positive or non-finite field.
void Validate(const VehicleLimits& limits);

struct VehicleShape {
  double length = 4.5;  // m
  double width = 1.8;   // m
};

// Kinematic state in the Cartesian (world) frame.
struct VehicleState {
  double x = 0, y = 0;   // centre, m
  double heading = 0;    // rad
  double speed = 0;      // m/s, >= 0 (no reversing on a highway)
  double accel = 0;      // m/s^2, last applied
  double curvature = 0;  // 1/m, last applied
};

// What is wrong with a state and shape, or nullopt for a valid pair: every field finite, speed
// >= 0, length and width positive ("state is not finite (x = nan)", "speed must not be negative,
// got -1", ...). The one rule of a valid vehicle, which the world and the planner's input check.
std::optional<std::string> StateProblem(const VehicleState& state, const VehicleShape& shape);
// !StateProblem(state, shape), inline and without building a message: for the checks on every
// simulation step. (A sum of finite values that overflows only sends a valid state the long way.)
inline bool IsValidState(const VehicleState& s, const VehicleShape& shape) {
  return std::isfinite(s.x + s.y + s.heading + s.speed + s.accel + s.curvature) && s.speed >= 0 &&
         shape.length > 0 && shape.width > 0 && std::isfinite(shape.length + shape.width);
}

// What a driver commands; the model clamps it to the limits.
struct Control {
  double accel = 0;      // m/s^2
  double curvature = 0;  // 1/m, desired path curvature
};

// One step of length dt: the commanded curvature is reached at most at max_curvature_rate and
// clamped to the curvature and lateral-acceleration bounds; acceleration is clamped to
// [-max_decel, max_accel] and speed to [0, max_speed]. Heading and position integrate the arc
// exactly for constant speed and curvature over the step (midpoint speed).
VehicleState StepVehicle(const VehicleState& state, const Control& control,
                         const VehicleLimits& limits, double dt);

}  // namespace mpdm

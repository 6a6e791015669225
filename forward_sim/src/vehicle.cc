#include "mpdm/forward_sim/vehicle.h"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <string>

#include "mpdm/common/error.h"

namespace mpdm {

namespace {

// Below this half turn angle (rad) sin(x)/x is evaluated by its series, which is exact to rounding
// there (the first omitted term, x^8 / 9!, is below 1.1e-16), free of the 0/0 of the straight-line
// limit, and cheaper than sin: nearly every highway step turns by less than 0.1 rad.
constexpr double kSeriesHalfAngle = 0.05;

double Sinc(double x) {
  if (std::abs(x) < kSeriesHalfAngle) {
    const double x2 = x * x;
    // Multiplications by the reciprocals: three chained divisions cost more than the sin.
    constexpr double k1 = 1.0 / 6.0, k2 = 1.0 / 20.0, k3 = 1.0 / 42.0;
    return 1.0 - x2 * k1 * (1.0 - x2 * k2 * (1.0 - x2 * k3));
  }
  return std::sin(x) / x;
}

}  // namespace

std::optional<std::string> StateProblem(const VehicleState& s, const VehicleShape& shape) {
  if (IsValidState(s, shape)) return std::nullopt;
  const double fields[] = {s.x, s.y, s.heading, s.speed, s.accel, s.curvature};
  const char* names[] = {"x", "y", "heading", "speed", "accel", "curvature"};
  for (int f = 0; f < 6; ++f) {
    if (!std::isfinite(fields[f])) {
      return std::string("state is not finite (") + names[f] + " = " + FormatNumber(fields[f]) +
             ")";
    }
  }
  if (s.speed < 0) return "speed must not be negative, got " + FormatNumber(s.speed);
  if (!(shape.length > 0 && shape.width > 0 && std::isfinite(shape.length) &&
        std::isfinite(shape.width))) {
    return "shape must be positive and finite, got length " + FormatNumber(shape.length) +
           " width " + FormatNumber(shape.width);
  }
  return std::nullopt;
}

void Validate(const VehicleLimits& limits) {
  CheckPositive(limits.max_accel, "max_accel");
  CheckPositive(limits.max_decel, "max_decel");
  CheckPositive(limits.max_speed, "max_speed");
  CheckPositive(limits.max_curvature, "max_curvature");
  CheckPositive(limits.max_curvature_rate, "max_curvature_rate");
  CheckPositive(limits.max_lateral_accel, "max_lateral_accel");
}

VehicleState StepVehicle(const VehicleState& state, const Control& control,
                         const VehicleLimits& limits, double dt) {
  const double v0 = state.speed;
  const double accel = std::clamp(control.accel, -limits.max_decel, limits.max_accel);

  // Speed is piecewise linear in time within the step: it ramps at `accel` until it hits a speed
  // bound and then stays there. Integrating that exactly makes the stopping distance v0^2 / 2b
  // independent of where the stop falls inside a step.
  double v1 = v0 + accel * dt;
  double ds;
  if (v1 <= 0.0 && accel < 0.0) {
    const double t_stop = v0 / -accel;
    ds = 0.5 * v0 * t_stop;
    v1 = 0.0;
  } else if (v1 > limits.max_speed && accel > 0.0 && v0 < limits.max_speed) {
    const double t_reach = (limits.max_speed - v0) / accel;
    v1 = limits.max_speed;
    ds = 0.5 * (v0 + v1) * t_reach + v1 * (dt - t_reach);
  } else {
    v1 = std::clamp(v1, 0.0, limits.max_speed);
    ds = 0.5 * (v0 + v1) * dt;
  }

  // The larger of the two end speeds is the largest speed within the step (speed is monotone), so
  // this bound holds the lateral acceleration over the whole step, not only at one end.
  const double v_bound = std::max({v0, v1, 1.0});
  const double kappa_bound =
      std::min(limits.max_curvature, limits.max_lateral_accel / (v_bound * v_bound));
  const double max_change = limits.max_curvature_rate * dt;
  double kappa =
      std::clamp(control.curvature, state.curvature - max_change, state.curvature + max_change);
  // The comfort and grip bounds win over the rate limit: a vehicle that speeds up on a bend must
  // straighten at once rather than exceed its lateral acceleration.
  kappa = std::clamp(kappa, -kappa_bound, kappa_bound);

  // Chord of the arc: length ds * sinc(phi / 2) along the mean heading. Unlike the textbook
  // (sin(h + phi) - sin h) / kappa it loses no precision as kappa -> 0.
  const double phi = kappa * ds;
  const double half = 0.5 * phi;
  const double chord = ds * Sinc(half);
  const double mean_heading = state.heading + half;

  VehicleState next;
  next.x = state.x + chord * std::cos(mean_heading);
  next.y = state.y + chord * std::sin(mean_heading);
  next.heading = state.heading + phi;
  next.speed = v1;
  next.accel = accel;
  next.curvature = kappa;
  return next;
}

}  // namespace mpdm

#pragma once
// Pure pursuit (Coulter 1992): the curvature that takes the vehicle through a point of the path a
// look-ahead distance ahead. Lateral control of lane keeping and lane changes.

#include "mpdm/common/polyline.h"
#include "mpdm/forward_sim/vehicle.h"

namespace mpdm {

struct PurePursuitParams {
  double lookahead_time = 1.2;  // s: look-ahead distance = speed * time, clamped below
  double min_lookahead = 6.0;   // m
  double max_lookahead = 40.0;  // m
};

void Validate(const PurePursuitParams& p);
double LookaheadDistance(const PurePursuitParams& p, double speed);

// kappa = 2 sin(alpha) / L_d, alpha the angle between the heading and the line to the target
// point at arc length s_vehicle + L_d on `path`, where s_vehicle is the vehicle's projection.
double PurePursuitCurvature(const VehicleState& state, const Polyline& path, double lookahead);

// The same law for a given target point: kappa = 2 sin(alpha) / L with L the distance to it (0
// when the target is at the vehicle). For targets computed without a polyline (lane keeping
// evaluates the lane centre directly on the road's reference line).
double PurePursuitCurvatureTo(const VehicleState& state, const Eigen::Vector2d& target);

}  // namespace mpdm
